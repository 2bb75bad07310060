//! NMPC in closed loop on the paper's presets: the accuracy and clearance the issue asks for.

use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::env::FishEnv;
use fishenv_core::rollout::{run_episode, Episode};
use fishenv_core::scenario::ScenarioConfig;

pub fn run(config: ScenarioConfig, nmpc: NmpcConfig) -> Episode {
    let mut env = FishEnv::new(config).unwrap();
    let mut agent = Nmpc::new(nmpc).unwrap();
    run_episode(&mut env, &mut agent, Some(0), None).unwrap()
}

pub fn summary(name: &str, e: &Episode, n_obs: usize) {
    let max_ct = e.infos.iter().map(|i| i.cross_track_error.abs()).fold(0.0, f64::max);
    let max_tr = e.infos.iter().map(|i| i.tracking_error).fold(0.0, f64::max);
    let mut times: Vec<f64> = e.act_times.clone();
    times.sort_by(f64::total_cmp);
    let q = |p: f64| times[((times.len() - 1) as f64 * p) as usize] * 1e6;
    let mut mins = vec![f64::INFINITY; n_obs];
    for (i, row) in e.obstacle_distances.chunks(n_obs.max(1)).enumerate() {
        let _ = i;
        for (m, d) in mins.iter_mut().zip(row) {
            *m = m.min(*d);
        }
    }
    let fallbacks = e.fallbacks.iter().filter(|f| **f).count();
    println!(
        "{name}: steps {} end {:?} max_ct {max_ct:.4} max_tr {max_tr:.4} min_obs {mins:?} fallbacks {fallbacks} t50 {:.0}us t95 {:.0}us t99 {:.0}us",
        e.infos.len(), e.end_reason, q(0.5), q(0.95), q(0.99)
    );
}

#[test]
#[ignore]
fn print_nmpc_on_presets() {
    for (name, c) in [
        ("SCurve", ScenarioConfig::s_curve()),
        ("Cloverleaf", ScenarioConfig::cloverleaf()),
        ("CircleObstacles", ScenarioConfig::circle_obstacles()),
    ] {
        let n = c.obstacles.len();
        let e = run(c, NmpcConfig::default());
        summary(name, &e, n);
    }
}

/// Seconds after the fish passes each obstacle's arc length until |cross-track| ≤ `within`
/// and stays there for the following second (or the episode ends).
pub fn recovery_times(e: &Episode, config: &ScenarioConfig, within: f64) -> Vec<f64> {
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let path = env.scenario().unwrap().path.clone();
    let dt = config.dt;
    config
        .obstacles
        .iter()
        .map(|o| {
            let s_o = path.project(o.centre).s;
            let pass = e.infos.iter().position(|i| i.progress >= s_o).expect("passed");
            let hold = (1.0 / dt) as usize;
            let back = (pass..e.infos.len())
                .find(|&k| {
                    e.infos[k..(k + hold).min(e.infos.len())]
                        .iter()
                        .all(|i| i.cross_track_error.abs() <= within)
                })
                .unwrap_or(e.infos.len());
            (back - pass) as f64 * dt
        })
        .collect()
}

#[test]
#[ignore]
fn print_recovery() {
    let c = ScenarioConfig::circle_obstacles();
    let e = run(c.clone(), NmpcConfig::default());
    println!("recovery {:?}", recovery_times(&e, &c, 0.05));
}
