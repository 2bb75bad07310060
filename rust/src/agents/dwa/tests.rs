//! DWA's unit tests (the reference act, the sweep equal to it bit for bit).

use super::*;
use crate::agents::estimator::{disturbed_step, ground_velocity, CurrentModel};
use crate::env::{FishEnv, OBS_DIM};
use crate::model::{PSI, U, V};
use crate::scenario::ScenarioConfig;

impl Dwa {
    /// `act` as it was before the per-axis tables (db51c66), verbatim: the reference the
    /// tabulated rollouts must equal bit for bit.
    fn act_reference(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        let Target { start, state, a_max, dist, escaping, goal, ref_dir, ref_speed } =
            self.target(situation)?;
        let c = self.config;
        let obstacles = situation.obstacles;
        let required = |i: usize| situation.required_clearance(&obstacles[i], c.clearance_margin);
        let steps = (c.horizon / c.rollout_dt).round().max(1.0) as usize;
        let n = c.samples_per_axis;
        let mut best = (f64::INFINITY, Control::zeros());
        let mut safest = (f64::NEG_INFINITY, Control::zeros());
        let mut admissible = 0;
        let n_obstacles = obstacles.len();
        for i in 0..n {
            for j in 0..n {
                let span = (n - 1) as f64;
                let a = Control::new(
                    a_max * (2.0 * i as f64 / span - 1.0),
                    a_max * (2.0 * j as f64 / span - 1.0),
                );
                let mut x = state;
                // Squared distances in the loop; one square root per obstacle at the end.
                let closest = &mut self.closest_sq[..n_obstacles];
                closest.fill(f64::INFINITY);
                let mut blocked = false;
                for step in 1..=steps {
                    let lead = if c.predict_obstacles { step as f64 * c.rollout_dt } else { 0.0 };
                    // Positions drift by c·dt per step in a current (the model's own step
                    // in calm water).
                    x = disturbed_step(
                        &situation.model,
                        &dist,
                        situation.integrator,
                        &x,
                        &a,
                        c.rollout_dt,
                    );
                    for (o, (req_sq, best)) in
                        self.required_sq.iter().zip(closest.iter_mut()).enumerate()
                    {
                        let centre = situation.predicted_centre(o, lead);
                        let d_sq = (x[X] - centre[0]).powi(2) + (x[Y] - centre[1]).powi(2);
                        *best = best.min(d_sq);
                        blocked |= d_sq < *req_sq;
                    }
                    if blocked {
                        break;
                    }
                }
                let min_clearance = closest
                    .iter()
                    .enumerate()
                    .map(|(k, d_sq)| d_sq.sqrt() - required(k))
                    .fold(f64::INFINITY, f64::min);
                if min_clearance > safest.0 {
                    safest = (min_clearance, a);
                }
                if min_clearance < 0.0 || !x.iter().all(|v| v.is_finite()) {
                    continue;
                }
                admissible += 1;
                let (s, co) = x[PSI].sin_cos();
                let (vx, vy) = ground_velocity(x[U], x[V], s, co, dist.current);
                let speed = (vx * vx + vy * vy).sqrt();
                // (1 − cos θ)/2 of the angle θ between motion and reference direction.
                let alignment =
                    if speed > 1e-9 { (vx * ref_dir[0] + vy * ref_dir[1]) / speed } else { 1.0 };
                let dx = x[X] - goal[0];
                let dy = x[Y] - goal[1];
                let cost = c.goal_weight * (dx * dx + dy * dy).sqrt()
                    + c.heading_weight * 0.5 * (1.0 - alignment)
                    + c.clearance_weight
                        * (1.0 - min_clearance.min(c.clearance_cap) / c.clearance_cap)
                    + c.speed_weight * (speed - ref_speed).abs();
                if cost < best.0 {
                    best = (cost, a);
                }
            }
        }
        let (action, _) = self.conclude(start, a_max, escaping, n, best, safest, admissible);
        Ok(action)
    }
}

/// The tabulated rollouts (calm water, Euler) and the stepped ones (a disturbance, RK4)
/// choose what the straightforward loop chose, bit for bit, and report the same, on every
/// preset, in currents, with RK4, without obstacle prediction and with other windows.
#[test]
fn act_equals_the_straightforward_rollouts_bit_for_bit() {
    let configs = [
        DwaConfig::default(),
        DwaConfig { predict_obstacles: false, ..DwaConfig::default() },
        DwaConfig { samples_per_axis: 2, horizon: 0.35, ..DwaConfig::default() },
        DwaConfig { samples_per_axis: 6, horizon: 2.0, rollout_dt: 0.3, ..DwaConfig::default() },
        DwaConfig { current_model: CurrentModel::Oracle, ..DwaConfig::default() },
        DwaConfig { current_model: CurrentModel::Estimated, ..DwaConfig::default() },
    ];
    let presets = [
        "SCurve",
        "Cloverleaf",
        "CircleObstacles",
        "Track",
        "RandomTrack",
        "RandomTrackCurrents",
        "MovingObstacles",
        "RandomTrackMoving",
    ];
    let mut compared = 0;
    for (k, config) in configs.iter().enumerate() {
        for (p, name) in presets.iter().enumerate() {
            let mut scenario = ScenarioConfig::preset(name).unwrap();
            if (k + p) % 3 == 0 {
                scenario.integrator = Integrator::Rk4;
            }
            let mut env = FishEnv::new(scenario).unwrap();
            env.reset(Some(k as u64 + 11)).unwrap();
            let mut fast = Dwa::new(*config).unwrap();
            fast.reset(&env.situation().unwrap()).unwrap();
            let mut reference = fast.clone();
            let mut obs = [0.0f32; OBS_DIM];
            for step in 0..120 {
                let situation = env.situation().unwrap();
                let a = fast.act(&situation).unwrap();
                let b = reference.act_reference(&situation).unwrap();
                let what = format!("{name}, config {k}, step {step}");
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{what}");
                let (mut x, mut y) = (fast.last, reference.last);
                (x.solve_time, y.solve_time) = (0.0, 0.0);
                assert_eq!(x.cost.to_bits(), y.cost.to_bits(), "{what}");
                if !x.cost.is_nan() {
                    assert_eq!(x, y, "{what}");
                }
                assert_eq!(fast.disturbance, reference.disturbance, "{what}");
                compared += 1;
                if env.step(a, &mut obs).unwrap().end_reason.is_some() {
                    break;
                }
            }
        }
    }
    assert!(compared > 3000, "{compared} steps compared");
}

/// A DWA that has acted `steps` times on CircleObstacles.
fn acted(steps: usize) -> Dwa {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    dwa.validate().unwrap();
    dwa.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..steps {
        let action = dwa.act(&env.situation().unwrap()).unwrap();
        dwa.validate().unwrap();
        env.step(action, &mut obs).unwrap();
    }
    dwa
}

#[test]
fn buffers_and_report_must_fit_the_config() {
    acted(0).validate().unwrap();
    let broken = |change: &dyn Fn(&mut Dwa)| {
        let mut dwa = acted(3);
        change(&mut dwa);
        match dwa.validate() {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("expected a config error, got {other:?}"),
        }
    };
    assert_eq!(broken(&|a| a.config.samples_per_axis = 0), "samples_per_axis");
    assert_eq!(broken(&|a| a.config.rollout_dt = 2.4e-11), "rollout_dt");
    assert_eq!(broken(&|a| a.config.horizon = -1.0), "horizon");
    assert_eq!(broken(&|a| a.cursor = a.history.len()), "history");
    assert_eq!(broken(&|a| a.history_len = a.history.len() + 1), "history");
    assert_eq!(broken(&|a| a.history.clear()), "history");
    assert_eq!(broken(&|a| a.escape_side = 0.5), "escape_side");
    assert_eq!(broken(&|a| a.escape_until = f64::NAN), "escape_until");
    assert_eq!(broken(&|a| a.last.samples = 7), "last_solve.samples");
    assert_eq!(broken(&|a| a.last.admissible = 0), "last_solve.fallback");
    assert_eq!(broken(&|a| a.last.solve_time = f64::INFINITY), "last_solve.solve_time");
    assert_eq!(broken(&|a| a.disturbance.current = [0.1, 0.0]), "disturbance");
}
