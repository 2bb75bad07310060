//! OpEn's PANOC (`optimization_engine`) on the NMPC's problem: a measured peer of our NMPC,
//! for `python -m baselines.bench.nmpc` (through `baselines/peers/open_panoc.py`).
//!
//! ```text
//! cargo run --release --example open_panoc -- --scenario circle_obstacles --mode alm --seed 0
//! ```
//!
//! ## Formulation
//!
//! Single shooting over the Nc·2 normalised inputs z ∈ [−1, 1]^{2Nc} (OpEn's box set U),
//! a_j = a_max z_j, held after Nc, with the scenario's discrete model ζ_{k+1} = F(ζ_k, a_k)
//! (`fishenv_core::model::step`, the env's integrator and dt) and the NMPC's defaults
//! (`NmpcConfig::default()`: Np = 5 without obstacles, 10 with them, Nc = 3):
//!
//! ```text
//! f(z) = Σ_{k=1..Np} Q ‖p_k − p_ref(t+kT)‖² + W ‖ṗ_k − ṗ_ref(t+kT)‖² + R ‖a_{k−1}‖²
//!                    + Σ_o S_obs (u_k² + v_k²) / (‖p_k − c_o‖² + ζ)            (Eq. 19–20)
//! g_{o,k}(z) = d_req,o − ‖p_k − c_o(t+kT)‖ ≤ 0   for the 3 nearest obstacles o, k = 1..Np
//! ```
//!
//! with d_req = max(d_safe, r_o + r_body) + margin, as the NMPC's clearance constraint.
//! The gradient of f (and JF1(z)ᵀ d of the constraints) is one forward simulation with the
//! crate's analytic Jacobians (`fishenv_core::model::step_with_jacobians`) and one adjoint
//! (backward) pass: λ_Np = ∇ℓ_Np, λ_k = ∇ℓ_k + A_kᵀ λ_{k+1}, ∂f/∂a_k += B_kᵀ λ_{k+1}.
//!
//! * `--mode penalty`: PANOC on f(z) + ρ Σ max(0, g_{o,k})² (`--penalty-weight` ρ, default
//!   the NMPC's quadratic slack weight 1e6), box U: the penalty-only PANOC.
//! * `--mode alm`: OpEn's augmented Lagrangian (AlmFactory/AlmProblem/AlmOptimizer) with
//!   F1(z) = (g_{o,k}) ∈ C = (−∞, 0]^{3Np}, multipliers in Y = [0, 1e12]^{3Np}; the inner
//!   problems are PANOC on U. The clearance holds up to OpEn's `--delta-tolerance`
//!   (‖F1 − Π_C(F1 + y/c)‖) where the solve converges. The penalty restarts at
//!   `--initial-penalty` each step; the multipliers are what OpEn's cache keeps from the
//!   last solve (`--multipliers kept`, OpEn's own behaviour when none are given; `shifted`:
//!   the last solution's shifted one stage; `zero`).
//! * `--mode pm`: the same constraints as OpEn's penalty method, F2(z) = max(0, g) = 0.
//!
//! Without obstacles (SCurve, Cloverleaf) every mode is plain PANOC on f over U. Each step is
//! warm-started from the previous solution shifted by one input block. Only the solver call
//! (building the optimizer and `solve`) is timed. A solve that returns an error (no finite
//! solution) leaves the shifted plan as the action and counts as a failure; one that stops
//! without converging (iteration limit) still gives its iterate, counted as `not_converged`.
//!
//! Prints one JSON line per episode.

mod ocp;

use std::time::Instant;

use ocp::{gradient_errors, Ocp};

use fishenv_core::agents::nmpc::NmpcConfig;
use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use optimization_engine::alm::{AlmCache, AlmFactory, AlmOptimizer, AlmProblem, NO_MAPPING};
use optimization_engine::alm::{NO_JACOBIAN_MAPPING, NO_SET};
use optimization_engine::constraints::Rectangle;
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{FunctionCallResult, Problem};

/// The longest prediction horizon this example sizes its stack buffers for.
const MAX_NP: usize = 32;
/// Obstacles (nearest first) with clearance constraints, as the NMPC's default.
const MAX_M: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Penalty,
    Alm,
    Pm,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Multipliers {
    Shifted,
    Kept,
    Zero,
}

#[derive(Debug, Clone)]
struct Settings {
    scenario: String,
    mode: Mode,
    seed: u64,
    /// PANOC's tolerance (the inner problems' final one in ALM/PM).
    tolerance: f64,
    /// ALM/PM: the constraint tolerance δ.
    delta_tolerance: f64,
    /// ALM/PM: the first inner problem's tolerance.
    initial_tolerance: f64,
    initial_penalty: f64,
    penalty_update_factor: f64,
    inner_tolerance_update_factor: f64,
    max_outer: usize,
    max_inner: usize,
    lbfgs: usize,
    /// Penalty mode: ρ on the squared clearance violations.
    penalty_weight: f64,
    /// ALM: each step's first multipliers: what OpEn's cache keeps from the last solve
    /// (default), the last solution's shifted one stage, or zero.
    multipliers: Multipliers,
    /// Compare the adjoint gradients with central differences at every step (stderr).
    check_gradients: bool,
    /// Print each step that did not converge or whose plan breaks the clearance (stderr).
    trace: bool,
}

impl Default for Settings {
    fn default() -> Self {
        // opengen's defaults (tolerance, initial_tolerance, delta_tolerance 1e-4, initial
        // penalty 1e3, penalty update ×5, inner tolerance update ×0.1, 10 outer and 500
        // inner iterations, L-BFGS memory 10).
        Settings {
            scenario: "circle_obstacles".into(),
            mode: Mode::Alm,
            seed: 0,
            tolerance: 1e-4,
            delta_tolerance: 1e-4,
            initial_tolerance: 1e-4,
            initial_penalty: 1e3,
            penalty_update_factor: 5.0,
            inner_tolerance_update_factor: 0.1,
            max_outer: 10,
            max_inner: 500,
            lbfgs: 10,
            penalty_weight: 1e6,
            multipliers: Multipliers::Kept,
            check_gradients: false,
            trace: false,
        }
    }
}

fn parse_args() -> Result<Settings, String> {
    let mut s = Settings::default();
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let switch = match flag.as_str() {
            "--check-gradients" => Some(&mut s.check_gradients),
            "--trace" => Some(&mut s.trace),
            _ => None,
        };
        if let Some(on) = switch {
            *on = true;
            continue;
        }
        let value = args.next().ok_or(format!("{flag} needs a value"))?;
        let real = || value.parse::<f64>().map_err(|e| format!("{flag} {value}: {e}"));
        let int = || value.parse::<usize>().map_err(|e| format!("{flag} {value}: {e}"));
        match flag.as_str() {
            "--scenario" => s.scenario = value.clone(),
            "--mode" => {
                s.mode = match value.as_str() {
                    "penalty" => Mode::Penalty,
                    "alm" => Mode::Alm,
                    "pm" => Mode::Pm,
                    _ => return Err(format!("--mode must be penalty, alm or pm, got {value}")),
                }
            }
            "--multipliers" => {
                s.multipliers = match value.as_str() {
                    "shifted" => Multipliers::Shifted,
                    "kept" => Multipliers::Kept,
                    "zero" => Multipliers::Zero,
                    _ => return Err(format!("--multipliers: shifted, kept or zero, not {value}")),
                }
            }
            "--seed" => s.seed = value.parse().map_err(|e| format!("--seed {value}: {e}"))?,
            "--tolerance" => s.tolerance = real()?,
            "--delta-tolerance" => s.delta_tolerance = real()?,
            "--initial-tolerance" => s.initial_tolerance = real()?,
            "--initial-penalty" => s.initial_penalty = real()?,
            "--penalty-update-factor" => s.penalty_update_factor = real()?,
            "--inner-tolerance-update-factor" => s.inner_tolerance_update_factor = real()?,
            "--max-outer" => s.max_outer = int()?,
            "--max-inner" => s.max_inner = int()?,
            "--lbfgs" => s.lbfgs = int()?,
            "--penalty-weight" => s.penalty_weight = real()?,
            _ => return Err(format!("unknown flag {flag}")),
        }
    }
    Ok(s)
}

/// The preset of a snake_case name, a preset name or a gymnasium id (fishenv/SCurve-v0).
fn scenario(name: &str) -> Result<ScenarioConfig, String> {
    let preset = name.trim_start_matches("fishenv/").trim_end_matches("-v0");
    match preset {
        "s_curve" => Ok(ScenarioConfig::s_curve()),
        "cloverleaf" => Ok(ScenarioConfig::cloverleaf()),
        "circle_obstacles" => Ok(ScenarioConfig::circle_obstacles()),
        _ => ScenarioConfig::preset(preset).map_err(|e| e.to_string()),
    }
}

/// What one solve returned.
struct Solve {
    converged: bool,
    inner: usize,
    outer: usize,
    /// The last penalty parameter c (ALM/PM; 0 for PANOC).
    penalty: f64,
    /// ALM: ‖y⁺ − y‖/c at exit; PM: ‖F2‖.
    infeasibility: f64,
}

/// The solver's state across control steps.
struct Solver {
    settings: Settings,
    n1: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
    zeros: Vec<f64>,
    y_max: Vec<f64>,
    panoc: PANOCCache,
    alm: Option<AlmCache>,
    /// The last multipliers (ALM).
    y: Vec<f64>,
}

impl Solver {
    fn new(settings: Settings, nz: usize, n1: usize) -> Self {
        let panoc = PANOCCache::new(nz, settings.tolerance, settings.lbfgs);
        let alm = (n1 > 0 && settings.mode != Mode::Penalty).then(|| {
            let (a, b) = if settings.mode == Mode::Alm { (n1, 0) } else { (0, n1) };
            AlmCache::new(PANOCCache::new(nz, settings.tolerance, settings.lbfgs), a, b)
        });
        Solver {
            settings,
            n1,
            lower: vec![-1.0; nz],
            upper: vec![1.0; nz],
            zeros: vec![0.0; n1],
            y_max: vec![1e12; n1],
            panoc,
            alm,
            y: vec![0.0; n1],
        }
    }

    fn solve(&mut self, ocp: &Ocp, z: &mut [f64]) -> Result<Solve, String> {
        let bounds = Rectangle::new(Some(&self.lower), Some(&self.upper));
        let f = |u: &[f64], c: &mut f64| -> FunctionCallResult {
            *c = ocp.cost(u);
            Ok(())
        };
        let df = |u: &[f64], g: &mut [f64]| -> FunctionCallResult {
            ocp.gradient(u, g);
            Ok(())
        };
        let s = &self.settings;
        let Some(cache) = self.alm.as_mut() else {
            let problem = Problem::new(&bounds, df, f);
            let mut panoc =
                PANOCOptimizer::new(problem, &mut self.panoc).with_max_iter(s.max_inner);
            let status = panoc.solve(z).map_err(|e| format!("{e:?}"))?;
            return Ok(Solve {
                converged: status.exit_status() == ExitStatus::Converged,
                inner: status.iterations(),
                outer: 1,
                penalty: 0.0,
                infeasibility: 0.0,
            });
        };
        let n1 = self.n1;
        let f1 = |u: &[f64], out: &mut [f64]| -> FunctionCallResult {
            ocp.constraints(u, out);
            Ok(())
        };
        let jf1 = |u: &[f64], d: &[f64], out: &mut [f64]| -> FunctionCallResult {
            ocp.constraints_jt(u, d, out, false);
            Ok(())
        };
        let f2 = |u: &[f64], out: &mut [f64]| -> FunctionCallResult {
            ocp.violations(u, out);
            Ok(())
        };
        let jf2 = |u: &[f64], d: &[f64], out: &mut [f64]| -> FunctionCallResult {
            ocp.constraints_jt(u, d, out, true);
            Ok(())
        };
        let status = if s.mode == Mode::Alm {
            let set_c = Rectangle::new(None, Some(&self.zeros));
            let set_y = Rectangle::new(Some(&self.zeros), Some(&self.y_max));
            let factory = AlmFactory::new(
                f,
                df,
                Some(f1),
                Some(jf1),
                NO_MAPPING,
                NO_JACOBIAN_MAPPING,
                Some(set_c),
                0,
            );
            let problem = AlmProblem::new(
                bounds,
                Some(set_c),
                Some(set_y),
                |u: &[f64], xi: &[f64], c: &mut f64| factory.psi(u, xi, c),
                |u: &[f64], xi: &[f64], g: &mut [f64]| factory.d_psi(u, xi, g),
                Some(f1),
                NO_MAPPING,
                n1,
                0,
            );
            let mut optimizer = configure(AlmOptimizer::new(cache, problem), s);
            optimizer = match s.multipliers {
                Multipliers::Kept => optimizer, // what the cache holds from the last solve
                Multipliers::Shifted => optimizer.with_initial_lagrange_multipliers(&self.y),
                Multipliers::Zero => optimizer.with_initial_lagrange_multipliers(&self.zeros),
            };
            optimizer.solve(z).map_err(|e| format!("{e:?}"))?
        } else {
            let factory = AlmFactory::new(
                f,
                df,
                NO_MAPPING,
                NO_JACOBIAN_MAPPING,
                Some(f2),
                Some(jf2),
                NO_SET,
                n1,
            );
            let problem = AlmProblem::new(
                bounds,
                NO_SET,
                NO_SET,
                |u: &[f64], xi: &[f64], c: &mut f64| factory.psi(u, xi, c),
                |u: &[f64], xi: &[f64], g: &mut [f64]| factory.d_psi(u, xi, g),
                NO_MAPPING,
                Some(f2),
                0,
                n1,
            );
            configure(AlmOptimizer::new(cache, problem), s)
                .solve(z)
                .map_err(|e| format!("{e:?}"))?
        };
        if let Some(y) = status.lagrange_multipliers() {
            self.y.copy_from_slice(y);
        }
        Ok(Solve {
            converged: status.exit_status() == ExitStatus::Converged,
            inner: status.num_inner_iterations(),
            outer: status.num_outer_iterations(),
            penalty: status.penalty(),
            infeasibility: match self.settings.mode {
                Mode::Alm => status.delta_y_norm_over_c(),
                _ => status.f2_norm(),
            },
        })
    }

    /// The multipliers shifted one stage for the next step (the last stage's kept).
    fn shift_multipliers(&mut self, np: usize) {
        for row in self.y.chunks_mut(np) {
            row.rotate_left(1);
            row[np - 1] = row[np - 2];
        }
    }
}

/// The ALM/PM settings shared by both formulations.
fn configure<'a, A, B, C, D, E, F, G>(
    optimizer: AlmOptimizer<'a, A, B, C, D, E, F, G>,
    s: &Settings,
) -> AlmOptimizer<'a, A, B, C, D, E, F, G>
where
    A: Fn(&[f64], &mut [f64]) -> FunctionCallResult,
    B: Fn(&[f64], &mut [f64]) -> FunctionCallResult,
    C: Fn(&[f64], &[f64], &mut [f64]) -> FunctionCallResult,
    D: Fn(&[f64], &[f64], &mut f64) -> FunctionCallResult,
    E: optimization_engine::constraints::Constraint,
    F: optimization_engine::constraints::Constraint,
    G: optimization_engine::constraints::Constraint,
{
    optimizer
        .with_delta_tolerance(s.delta_tolerance)
        .with_epsilon_tolerance(s.tolerance)
        .with_initial_inner_tolerance(s.initial_tolerance.max(s.tolerance))
        .with_inner_tolerance_update_factor(s.inner_tolerance_update_factor)
        .with_initial_penalty(s.initial_penalty)
        .with_penalty_update_factor(s.penalty_update_factor)
        .with_max_outer_iterations(s.max_outer)
        .with_max_inner_iterations(s.max_inner)
}

/// numpy's default (linear) percentile of sorted values.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

fn run(settings: Settings) -> Result<String, String> {
    let config = scenario(&settings.scenario)?;
    let safety = config.safety_distance;
    let mut env = FishEnv::new(config).map_err(|e| e.to_string())?;
    env.reset(Some(settings.seed)).map_err(|e| e.to_string())?;
    let nmpc = NmpcConfig::default();
    let (np, nc, m) = {
        let s = env.situation().map_err(|e| e.to_string())?;
        let with = !s.obstacles.is_empty() || s.limits.sensing_range.is_some();
        let np = nmpc.prediction_horizon.unwrap_or(if with { 10 } else { 5 });
        let nc = nmpc.control_horizon.unwrap_or(3).min(np);
        (np, nc, nmpc.constrained_obstacles.min(s.obstacles.len()).min(MAX_M))
    };
    let nz = 2 * nc;
    let penalty = if settings.mode == Mode::Penalty { settings.penalty_weight } else { 0.0 };
    let mut solver = Solver::new(settings.clone(), nz, m * np);
    let mut z = vec![0.0; nz];
    let mut obs = [0.0f32; OBS_DIM];
    let (mut times, mut inner, mut outer) = (Vec::new(), 0usize, 0usize);
    let (mut failures, mut not_converged) = (0usize, 0usize);
    let mut min_distance = env.obstacle_distances().iter().copied().fold(f64::INFINITY, f64::min);
    let (mut max_cross, mut max_tracking) = (0.0f64, 0.0f64);
    let mut max_predicted_violation = 0.0f64;
    let mut g = vec![0.0; m * np];
    let end = loop {
        let situation = env.situation().map_err(|e| e.to_string())?;
        let mut ocp = Ocp {
            situation: &situation,
            state: situation.checked_state().map_err(|e| e.to_string())?,
            np,
            nc,
            dt: situation.limits.dt,
            a_max: situation.limits.max_acceleration,
            refs: [([0.0; 2], [0.0; 2]); MAX_NP],
            nearest: [usize::MAX; MAX_M],
            m,
            required: [0.0; MAX_M],
            config: nmpc.clone(),
            penalty,
        };
        for k in 1..=np {
            ocp.refs[k - 1] = situation.reference.state_at(situation.time + k as f64 * ocp.dt);
        }
        // The m nearest obstacles by their circles, as they are now (as the NMPC picks them).
        let p = situation.position();
        let mut order: Vec<usize> = (0..situation.obstacles.len()).collect();
        let gap = |i: usize| {
            let o = &situation.obstacles[i];
            o.centre_distance(p) - o.radius
        };
        order.sort_by(|&a, &b| gap(a).total_cmp(&gap(b)));
        for (slot, &o) in order.iter().take(m).enumerate() {
            ocp.nearest[slot] = o;
            ocp.required[slot] =
                situation.required_clearance(&situation.obstacles[o], nmpc.clearance_margin);
        }
        if settings.check_gradients {
            let (ef, ec) = gradient_errors(&ocp, &z);
            eprintln!(
                "step {}: gradient error {ef:.2e}, constraint JT error {ec:.2e}",
                times.len()
            );
        }
        let shifted = z.clone();
        let start = Instant::now();
        let result = solver.solve(&ocp, &mut z);
        times.push(start.elapsed().as_secs_f64());
        match result {
            Ok(solve) => {
                inner += solve.inner;
                outer += solve.outer;
                not_converged += usize::from(!solve.converged);
                let mut worst = f64::NEG_INFINITY;
                if m > 0 {
                    ocp.constraints(&z, &mut g);
                    worst = g.iter().copied().fold(worst, f64::max);
                    max_predicted_violation = max_predicted_violation.max(worst);
                }
                if settings.trace && (!solve.converged || worst > 1e-3) {
                    eprintln!(
                        "step {}: converged {}, outer {}, inner {}, c {:.3e}, infeasibility \
                         {:.3e}, worst predicted g {worst:.4} m, fish-obstacle {:.4} m",
                        times.len() - 1,
                        solve.converged,
                        solve.outer,
                        solve.inner,
                        solve.penalty,
                        solve.infeasibility,
                        env.obstacle_distances().iter().copied().fold(f64::INFINITY, f64::min),
                    );
                }
            }
            Err(_) => {
                failures += 1;
                z.copy_from_slice(&shifted);
            }
        }
        let action = [z[0].clamp(-1.0, 1.0), z[1].clamp(-1.0, 1.0)];
        // Warm start: a_1 … a_{Nc−1}, a_{Nc−1}.
        z.rotate_left(2);
        if nc > 1 {
            let (a, b) = (z[nz - 4], z[nz - 3]);
            z[nz - 2] = a;
            z[nz - 1] = b;
        }
        if m > 0 && np > 1 && settings.multipliers == Multipliers::Shifted {
            solver.shift_multipliers(np);
        }
        let info = env.step(action, &mut obs).map_err(|e| e.to_string())?;
        min_distance = min_distance.min(info.min_obstacle_distance);
        max_cross = max_cross.max(info.cross_track_error.abs());
        max_tracking = max_tracking.max(info.tracking_error);
        if let Some(reason) = info.end_reason {
            break (reason, info.safety_violations);
        }
    };
    let steps = times.len();
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let us = |p: f64| percentile(&sorted, p) * 1e6;
    let json_number = |x: f64| if x.is_finite() { format!("{x}") } else { "null".into() };
    let mode = match settings.mode {
        Mode::Penalty => "penalty",
        Mode::Alm => "alm",
        Mode::Pm => "pm",
    };
    Ok(format!(
        concat!(
            "{{\"scenario\": \"{}\", \"mode\": \"{}\", \"seed\": {}, \"np\": {}, \"nc\": {}, ",
            "\"constraints\": {}, \"median_us\": {:.3}, \"p95_us\": {:.3}, \"p99_us\": {:.3}, ",
            "\"max_cross_track_m\": {}, \"max_tracking_m\": {}, \"min_obstacle_m\": {}, ",
            "\"safety_distance_m\": {}, \"min_clearance_to_safety_m\": {}, ",
            "\"safety_violations\": {}, \"collisions\": {}, \"max_predicted_violation_m\": {}, ",
            "\"end\": \"{}\", \"steps\": {}, \"failures\": {}, \"not_converged\": {}, ",
            "\"mean_inner_iterations\": {:.3}, \"mean_outer_iterations\": {:.3}, ",
            "\"tolerance\": {}, \"delta_tolerance\": {}, \"initial_penalty\": {}, ",
            "\"penalty_weight\": {}, \"multipliers\": \"{:?}\"}}"
        ),
        settings.scenario,
        mode,
        settings.seed,
        np,
        nc,
        m * np,
        us(50.0),
        us(95.0),
        us(99.0),
        json_number(max_cross),
        json_number(max_tracking),
        json_number(min_distance),
        safety,
        json_number(min_distance - safety),
        end.1,
        usize::from(end.0 == EndReason::Collision),
        json_number(if m > 0 { max_predicted_violation } else { f64::NAN }),
        end.0.name(),
        steps,
        failures,
        not_converged,
        inner as f64 / steps as f64,
        outer as f64 / steps as f64,
        settings.tolerance,
        settings.delta_tolerance,
        settings.initial_penalty,
        settings.penalty_weight,
        settings.multipliers,
    ))
}

fn main() {
    let settings = match parse_args() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("open_panoc: {e}");
            std::process::exit(2);
        }
    };
    match run(settings) {
        Ok(line) => println!("{line}"),
        Err(e) => {
            eprintln!("open_panoc: {e}");
            std::process::exit(1);
        }
    }
}
