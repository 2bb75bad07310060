//! Snapshots (pickle): a restored env or agent continues bit-identically; bad bytes are refused
//! with an error naming `state`.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::{snapshot, Error};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{allocations_during, presets};

/// Steps both envs with the same seeded random actions (resetting on ends) and asserts equal
/// outputs and states, bit for bit; returns the number of resets.
fn assert_same_future(a: &mut FishEnv, b: &mut FishEnv, steps: usize, what: &str) -> usize {
    let mut resets = 0;
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let (mut oa, mut ob) = ([0.0f32; OBS_DIM], [0.0f32; OBS_DIM]);
    for k in 0..steps {
        let action = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let (ia, ib) = (a.step(action, &mut oa).unwrap(), b.step(action, &mut ob).unwrap());
        assert_eq!(oa.map(f32::to_bits), ob.map(f32::to_bits), "{what}: obs at step {k}");
        assert_eq!(ia, ib, "{what}: info at step {k}");
        assert_eq!(a.state(), b.state(), "{what}: state at step {k}");
        if ia.end_reason.is_some() {
            let (ra, rb) = (a.reset(None).unwrap(), b.reset(None).unwrap());
            assert_eq!(ra.map(f32::to_bits), rb.map(f32::to_bits), "{what}: reset after {k}");
            resets += 1;
        }
    }
    resets
}

#[test]
fn restored_envs_continue_bit_identically_through_resets() {
    for mut config in presets() {
        // Tight enough that random actions end episodes within the run.
        config.lose_track_distance = 0.5;
        let name = config.name.clone();
        let mut env = FishEnv::new(config).unwrap();
        // Before the first reset too: the copy's first reset equals the original's.
        let mut fresh = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        env.reset(Some(11)).unwrap();
        fresh.reset(Some(11)).unwrap();
        assert_same_future(&mut env, &mut fresh, 50, &name);
        let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        let resets = assert_same_future(&mut env, &mut copy, 600, &name);
        assert!(resets >= 1, "{name}: no episode ended in 600 steps");
    }
}

#[test]
fn a_restored_env_steps_without_allocating() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    env.record_trail(true);
    env.reset(Some(1)).unwrap();
    let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
    // The restored trail holds one point; its capacity must cover the next steps as the
    // original's does.
    let mut obs = [0.0f32; OBS_DIM];
    let count = allocations_during(|| {
        for _ in 0..200 {
            copy.step([0.3, 0.1], &mut obs).unwrap();
        }
    });
    assert_eq!(count, 0);
    // The copy kept its trail: it draws what the original draws after the same steps.
    for _ in 0..200 {
        env.step([0.3, 0.1], &mut obs).unwrap();
    }
    assert_eq!(copy.render(64, 64).unwrap().pixels, env.render(64, 64).unwrap().pixels);
}

#[test]
fn restored_agents_act_bit_identically() {
    let config = ScenarioConfig::circle_obstacles();
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    nmpc.reset(&env.situation().unwrap()).unwrap();
    dwa.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..60 {
        let a = nmpc.act(&env.situation().unwrap()).unwrap();
        dwa.act(&env.situation().unwrap()).unwrap();
        env.step(a, &mut obs).unwrap();
    }
    // The copies rebuild clarabel's solver (NMPC) from the data its equilibration came from.
    let mut nmpc_copy: Nmpc =
        snapshot::from_bytes("Nmpc", &snapshot::to_bytes("Nmpc", &nmpc)).expect("NMPC snapshot");
    let mut dwa_copy: Dwa =
        snapshot::from_bytes("Dwa", &snapshot::to_bytes("Dwa", &dwa)).expect("DWA snapshot");
    let mut env_copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
    for k in 0..150 {
        let (a, b) = (
            nmpc.act(&env.situation().unwrap()).unwrap(),
            nmpc_copy.act(&env_copy.situation().unwrap()).unwrap(),
        );
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "NMPC action at step {k}");
        assert_eq!(nmpc.last_solve().status, nmpc_copy.last_solve().status);
        let (c, d) = (
            dwa.act(&env.situation().unwrap()).unwrap(),
            dwa_copy.act(&env_copy.situation().unwrap()).unwrap(),
        );
        assert_eq!(c.map(f64::to_bits), d.map(f64::to_bits), "DWA action at step {k}");
        env.step(a, &mut obs).unwrap();
        env_copy.step(b, &mut obs).unwrap();
    }
}

fn state_error(result: Result<FishEnv, Error>) -> String {
    match result {
        Err(e @ Error::InvalidArgument { .. }) => {
            let text = e.to_string();
            assert!(text.starts_with("invalid `state`: "), "{text}");
            text
        }
        other => panic!("expected an InvalidArgument error, got {other:?}"),
    }
}

#[test]
fn damaged_foreign_and_other_version_snapshots_are_refused() {
    let mut env = FishEnv::new(ScenarioConfig::s_curve()).unwrap();
    env.reset(Some(3)).unwrap();
    let bytes = env.snapshot();
    assert!(state_error(FishEnv::from_snapshot(b"not a snapshot")).contains("not a fishenv"));
    assert!(state_error(FishEnv::from_snapshot(&bytes[..bytes.len() / 2])).contains("damaged"));
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(state_error(FishEnv::from_snapshot(&longer)).contains("trailing"));
    let nmpc = snapshot::to_bytes("Nmpc", &Nmpc::new(NmpcConfig::default()).unwrap());
    assert!(state_error(FishEnv::from_snapshot(&nmpc)).contains("a Nmpc snapshot"));
    // The version string is stored as written; another version's snapshot is refused.
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let at = bytes.windows(version.len()).position(|w| w == version).expect("version stored");
    let mut other = bytes.clone();
    other[at] = b'9';
    assert!(state_error(FishEnv::from_snapshot(&other)).contains("cannot be restored"));
}
