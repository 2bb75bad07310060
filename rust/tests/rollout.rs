//! `run_episode`: what an episode records, where it stops.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{EndReason, FishEnv};
use fishenv_core::rollout::{run_episode, Episode};
use fishenv_core::scenario::ScenarioConfig;

use crate::presets;

fn pp() -> PurePursuit {
    PurePursuit::new(PurePursuitConfig::default()).unwrap()
}

/// Every record has one row per state (after reset and after each step) or per action.
fn assert_lengths(e: &Episode, slots: usize) {
    let n = e.actions.len();
    assert_eq!(e.states.len(), n + 1);
    assert_eq!(e.times.len(), n + 1);
    assert_eq!(e.infos.len(), n);
    assert_eq!(e.act_times.len(), n);
    assert_eq!(e.fallbacks.len(), n);
    assert_eq!(e.obstacle_distances.len(), (n + 1) * slots);
}

/// On every preset, an episode stops at the first step with an end reason and reports it.
#[test]
fn an_episode_stops_at_its_end_reason() {
    for config in presets() {
        let name = config.name.clone();
        let mut env = FishEnv::new(config).unwrap();
        let e = run_episode(&mut env, &mut pp(), Some(3), None, true).unwrap();
        let slots = env.config().obstacle_slots();
        assert_lengths(&e, slots);
        let last = e.infos.last().unwrap();
        assert!(e.end_reason.is_some(), "{name}");
        assert_eq!(last.end_reason, e.end_reason, "{name}");
        assert!(e.infos[..e.infos.len() - 1].iter().all(|i| i.end_reason.is_none()), "{name}");
        assert!(e.act_times.iter().all(|t| t.is_finite() && *t >= 0.0));
        // The last state recorded is the env's.
        assert_eq!(e.states.last().unwrap(), env.state().as_slice(), "{name}");
        assert_eq!(*e.times.last().unwrap(), env.time());
    }
}

/// `max_steps` cuts the episode short (no end reason), and `reset_env = false` continues
/// from the caller's reset.
#[test]
fn max_steps_is_respected() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    let mut agent = Dwa::new(DwaConfig::default()).unwrap();
    let e = run_episode(&mut env, &mut agent, Some(0), Some(25), true).unwrap();
    assert_lengths(&e, 3);
    assert_eq!((e.actions.len(), e.end_reason), (25, None));
    assert_eq!(env.steps(), 25);
    // Zero steps: the state after reset alone.
    let e = run_episode(&mut env, &mut agent, Some(0), Some(0), true).unwrap();
    assert_eq!((e.states.len(), e.actions.len()), (1, 0));
    // The caller's own reset (seed 0 again): the same 25 steps.
    let first = run_episode(&mut env, &mut agent, Some(0), Some(25), true).unwrap();
    env.reset(Some(0)).unwrap();
    let again = run_episode(&mut env, &mut agent, None, Some(25), false).unwrap();
    assert_eq!(first.actions, again.actions);
    assert_eq!(first.states, again.states);
}

/// The episode's actions pass through float32, as a Python caller's would, and the report's
/// fallback flag is recorded per step.
#[test]
fn actions_are_float32_values_and_fallbacks_come_from_the_report() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    let mut agent = Dwa::new(DwaConfig::default()).unwrap();
    let e = run_episode(&mut env, &mut agent, Some(0), None, true).unwrap();
    assert_eq!(e.end_reason, Some(EndReason::Goal));
    assert!(e.actions.iter().flatten().all(|a| *a == *a as f32 as f64));
    assert_eq!(*e.fallbacks.last().unwrap(), agent.last_report().fallback);
}
