//! A learned policy as a reference agent: a small multilayer perceptron (tanh hidden layers,
//! tanh output onto the action box) evaluated in Rust, on features built from the
//! [`Situation`] alone.
//!
//! The features ([`FEATURE_DIM`] float32 entries) are:
//!
//! | index | content | unit |
//! |---|---|---|
//! | 0..29 | the env's observation layout ([`crate::observation`]), computed from the situation | see there |
//! | 29, 30 | the current the agent predicts with (its [`CurrentModel`]) in the body frame, clipped to ±5 | m/s |
//! | 31, 32 | the body-acceleration bias estimate, clipped to ±5 | m/s² |
//! | 33 | the sampling time T | s |
//! | 34..37 | per observed obstacle slot: the gap d − max(d_safe, r + r_body), clipped to [0, 2] (2: empty) | m |
//! | 37..40 | per slot: the closing speed, the fish's ground velocity (with the current) less the obstacle's, towards its centre, clipped to ±2 (0: empty) | m/s |
//! | 40..60 | in the path frame (x along the path's tangent at the fish's projection, y left of it): the fish's ground velocity (2), the five reference points (10), the three obstacle centres (6; empty: (10, 0)), the current (2), each clipped as its body-frame twin | m/s, m |
//!
//! Entries 0..29 equal the env's own observation (calm water, no observation noise: the
//! situation's state is the env's), so a policy
//! trained on the observation reads the same numbers. The disturbance entries come from the
//! same estimator as offset-free NMPC (`current_model="estimated"`, the default): a memoryless
//! network cannot tell a current from its own error, an estimate can. T is there because the
//! expert it imitates plans differently at different sampling times. The gaps and closing
//! speeds say in two numbers per obstacle what the observation spreads over body-frame
//! coordinates padded with 10 m: how close the constraint is and how fast it comes.
//!
//! The path-frame entries and the path-frame output ([`OutputFrame::Path`]) make the
//! network's job independent of the fish's heading, which the expert does not steer (the
//! body's sway makes any heading usable): in the path frame the expert's action is nearly
//! the same function of the geometry whatever the heading, and the agent turns it into body
//! accelerations itself, a ⟂ rotation by the heading error (features 2 and 3).
//!
//! [`MlpWeights`] are plain arrays (written by `baselines.learning.dagger` as `.npz`);
//! `fishenv.agents.MLP` loads the shipped ones.

use serde::{Deserialize, Serialize};
use std::time::Instant;

use super::estimator::{applied_control, CurrentModel, Disturbance, Estimator, EstimatorConfig};
use super::report::{Detail, Report};
use super::situation::Situation;
use super::Agent;
use crate::error::{Error, Result};
use crate::model::{PSI, X, Y};
use crate::observation::{
    self, Observation, N_LOOKAHEAD, N_OBSTACLES, OBSTACLE_OFFSET, OBS_DIM, PROGRESS_INDEX,
};
use crate::obstacles::insert_nearest;
use crate::schema::{self, Keyword};
use crate::snapshot::Restore;

/// Index of the first disturbance feature (the current, body frame).
pub const CURRENT_FEATURE: usize = OBS_DIM;
/// Index of the first bias feature.
pub const BIAS_FEATURE: usize = OBS_DIM + 2;
/// Index of the sampling-time feature.
pub const DT_FEATURE: usize = OBS_DIM + 4;
/// Index of the first obstacle gap.
pub const GAP_FEATURE: usize = OBS_DIM + 5;
/// Index of the first closing speed.
pub const CLOSING_FEATURE: usize = GAP_FEATURE + N_OBSTACLES;
/// Index of the first path-frame entry (the ground velocity).
pub const PATH_FEATURE: usize = CLOSING_FEATURE + N_OBSTACLES;
/// Length of the feature vector.
pub const FEATURE_DIM: usize = PATH_FEATURE + 2 + 2 * N_LOOKAHEAD + 2 * N_OBSTACLES + 2;
/// Largest gap feature (m): an empty slot's.
const GAP_BOUND: f64 = 2.0;
/// Bound on the closing speed feature (m/s).
const CLOSING_BOUND: f64 = 2.0;
/// Clip of the disturbance features (m/s and m/s²).
const DISTURBANCE_BOUND: f64 = 5.0;
/// Widest layer accepted (keeps the work memory fixed and small).
pub const MAX_WIDTH: usize = 1024;

/// One feature vector.
pub type Features = [f32; FEATURE_DIM];

/// The feature names, in index order (`fishenv.agents.MLP.feature_names`).
pub fn feature_names() -> Vec<String> {
    let mut names: Vec<String> = ["u", "v", "sin_heading_error", "cos_heading_error"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    names.push("cross_track_error".into());
    names.push("along_track_error".into());
    for k in 1..=N_LOOKAHEAD {
        names.push(format!("reference_{k}_x"));
        names.push(format!("reference_{k}_y"));
    }
    for k in 0..N_OBSTACLES {
        for part in ["x", "y", "radius", "present"] {
            names.push(format!("obstacle_{k}_{part}"));
        }
    }
    names.push("progress".into());
    for name in ["current_surge", "current_sway", "bias_surge", "bias_sway", "dt"] {
        names.push(name.into());
    }
    for part in ["gap", "closing_speed"] {
        for k in 0..N_OBSTACLES {
            names.push(format!("obstacle_{k}_{part}"));
        }
    }
    names.push("path_velocity_x".into());
    names.push("path_velocity_y".into());
    for k in 1..=N_LOOKAHEAD {
        names.push(format!("path_reference_{k}_x"));
        names.push(format!("path_reference_{k}_y"));
    }
    for k in 0..N_OBSTACLES {
        names.push(format!("path_obstacle_{k}_x"));
        names.push(format!("path_obstacle_{k}_y"));
    }
    names.push("path_current_x".into());
    names.push("path_current_y".into());

    debug_assert_eq!(names.len(), FEATURE_DIM);
    names
}

/// Settings of [`Mlp`] (and of the feature extractor the imitation rollouts use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Where the disturbance features come from. Default: estimated (offset-free).
    pub current_model: CurrentModel,
}

impl Default for MlpConfig {
    fn default() -> Self {
        MlpConfig { current_model: CurrentModel::Estimated }
    }
}

/// Every `MLP(**config)` keyword.
pub static KEYWORDS: &[Keyword<MlpConfig>] = &[super::estimator::current_model_keyword!(MlpConfig)];

impl MlpConfig {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(KEYWORDS, self)
    }
}

/// One dense layer: y = W x + b, W row-major (`outputs` rows of `inputs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenseLayer {
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// W, row-major, `outputs × inputs`.
    pub weight: Vec<f32>,
    /// b, `outputs`.
    pub bias: Vec<f32>,
}

/// The frame of the network's two outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum OutputFrame {
    /// The normalised body accelerations themselves.
    #[default]
    Body,
    /// √2 times the outputs are the normalised acceleration in the path frame; the agent
    /// rotates it into the body frame by the heading error and clips each axis to [-1, 1]
    /// (√2: a corner of the body's box, turned by 45°, still fits).
    Path,
}

impl OutputFrame {
    /// The names in a weights file.
    pub const NAMES: &'static [&'static str] = &["body", "path"];

    /// Parses "body" or "path".
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "body" => Ok(OutputFrame::Body),
            "path" => Ok(OutputFrame::Path),
            _ => Err(Error::argument(
                "weights.output_frame",
                format!("must be \"body\" or \"path\", got {name:?}"),
            )),
        }
    }
}

/// The network: features standardised by (f − mean) / scale, then the layers, [`tanh`] after
/// each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpWeights {
    /// The frame of the outputs.
    pub output_frame: OutputFrame,
    /// The layers, first to last; the first takes [`FEATURE_DIM`] inputs, the last gives 2.
    pub layers: Vec<DenseLayer>,
    /// Mean of each feature over the training data.
    pub feature_mean: Vec<f32>,
    /// Scale of each feature (its standard deviation, floored), > 0.
    pub feature_scale: Vec<f32>,
}

impl MlpWeights {
    /// Checks the shapes chain from [`FEATURE_DIM`] to 2, no layer is wider than
    /// [`MAX_WIDTH`], and every number is finite (scales > 0); errors name the array.
    pub fn validate(&self) -> Result<()> {
        if self.layers.is_empty() {
            return Err(Error::argument("weights", "must hold at least one layer"));
        }
        let n = self.layers.len();
        let mut width = FEATURE_DIM;
        for (i, layer) in self.layers.iter().enumerate() {
            let name = |part: &str| format!("weights.layers[{i}].{part}");
            if layer.inputs != width {
                return Err(Error::argument(
                    name("weight"),
                    format!("must take {width} inputs (the previous width), got {}", layer.inputs),
                ));
            }
            let last = i + 1 == n;
            if last && layer.outputs != 2 {
                return Err(Error::argument(
                    name("weight"),
                    format!(
                        "the last layer must give 2 outputs (the action), got {}",
                        layer.outputs
                    ),
                ));
            }
            if !(1..=MAX_WIDTH).contains(&layer.outputs) {
                return Err(Error::argument(
                    name("weight"),
                    format!("must have 1 to {MAX_WIDTH} outputs, got {}", layer.outputs),
                ));
            }
            if layer.weight.len() != layer.inputs * layer.outputs {
                return Err(Error::argument(
                    name("weight"),
                    format!(
                        "must hold {} x {} numbers, got {}",
                        layer.outputs,
                        layer.inputs,
                        layer.weight.len()
                    ),
                ));
            }
            if layer.bias.len() != layer.outputs {
                return Err(Error::argument(
                    name("bias"),
                    format!("must hold {} numbers, got {}", layer.outputs, layer.bias.len()),
                ));
            }
            for (part, values) in [("weight", &layer.weight), ("bias", &layer.bias)] {
                if let Some(j) = values.iter().position(|w| !w.is_finite()) {
                    return Err(Error::argument(
                        name(part),
                        format!("must be finite, got {} at flat index {j}", values[j]),
                    ));
                }
            }
            width = layer.outputs;
        }
        for (name, values) in [
            ("weights.feature_mean", &self.feature_mean),
            ("weights.feature_scale", &self.feature_scale),
        ] {
            if values.len() != FEATURE_DIM {
                return Err(Error::argument(
                    name,
                    format!("must hold {FEATURE_DIM} numbers, got {}", values.len()),
                ));
            }
            if let Some(j) = values.iter().position(|v| !v.is_finite()) {
                return Err(Error::argument(
                    name,
                    format!("must be finite, got {} at index {j}", values[j]),
                ));
            }
        }
        if !self.feature_scale.iter().all(|s| *s > 0.0) {
            return Err(Error::argument("weights.feature_scale", "must be > 0"));
        }
        Ok(())
    }

    /// Parameters (weights and biases).
    pub fn parameters(&self) -> usize {
        self.layers.iter().map(|l| l.weight.len() + l.bias.len()).sum()
    }

    /// Widest layer's outputs.
    pub(crate) fn max_width(&self) -> usize {
        self.layers.iter().map(|l| l.outputs).max().unwrap_or(0).max(FEATURE_DIM)
    }

    /// The normalised body action for `features` (each in [-1, 1]): the network's output,
    /// turned from the path frame if its output is there; `a`, `b` as for `forward`.
    pub(crate) fn action(&self, features: &Features, a: &mut [f32], b: &mut [f32]) -> [f64; 2] {
        let y = self.forward(features, a, b);
        match self.output_frame {
            OutputFrame::Body => y,
            OutputFrame::Path => {
                let (sin, cos) = (f64::from(features[2]), f64::from(features[3]));
                let (px, py) = (std::f64::consts::SQRT_2 * y[0], std::f64::consts::SQRT_2 * y[1]);
                // Path → body: a rotation by minus the heading error.
                let (bx, by) = observation::to_body(px, py, sin, cos);
                [bx.clamp(-1.0, 1.0), by.clamp(-1.0, 1.0)]
            }
        }
    }

    /// The network's output for `features` (each in [-1, 1]); `a`, `b` are work memory of at
    /// least the widest layer's size.
    pub(crate) fn forward(&self, features: &Features, a: &mut [f32], b: &mut [f32]) -> [f64; 2] {
        for (k, x) in a.iter_mut().take(FEATURE_DIM).enumerate() {
            *x = (features[k] - self.feature_mean[k]) / self.feature_scale[k];
        }
        let (mut input, mut output) = (a, b);
        for layer in &self.layers {
            let x = &input[..layer.inputs];
            for (o, (row, bias)) in
                output.iter_mut().zip(layer.weight.chunks_exact(layer.inputs).zip(&layer.bias))
            {
                // Four partial sums: independent chains the compiler can keep in vector lanes.
                let mut acc = [0.0f32; 4];
                let (rc, rr) = row.split_at(row.len() / 4 * 4);
                let (xc, xr) = x.split_at(rc.len());
                for (w, v) in rc.chunks_exact(4).zip(xc.chunks_exact(4)) {
                    for l in 0..4 {
                        acc[l] += w[l] * v[l];
                    }
                }
                let tail: f32 = rr.iter().zip(xr).map(|(w, v)| w * v).sum();
                *o = tanh((acc[0] + acc[1]) + (acc[2] + acc[3]) + tail + bias);
            }
            std::mem::swap(&mut input, &mut output);
        }
        [f64::from(input[0]), f64::from(input[1])]
    }
}

/// Builds the features of a situation and keeps the disturbance estimator behind them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FeatureExtractor {
    config: MlpConfig,
    estimator: Estimator,
    disturbance: Disturbance,
}

impl FeatureExtractor {
    /// An extractor with `config` (checked).
    pub fn new(config: MlpConfig) -> Result<Self> {
        config.validate()?;
        Ok(FeatureExtractor { config, ..FeatureExtractor::default() })
    }

    /// Forgets the estimate (an episode's start).
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.disturbance = Disturbance::default();
    }

    /// The disturbance the last features held.
    pub fn disturbance(&self) -> Disturbance {
        self.disturbance
    }

    /// The features of `situation` into `out`; updates the estimator with its measurement.
    pub fn features(&mut self, situation: &Situation, out: &mut Features) -> Result<()> {
        let state = situation.checked_state()?;
        self.disturbance = self.config.current_model.disturbance(
            &mut self.estimator,
            &EstimatorConfig::default(),
            situation,
            &state,
        )?;
        let reference = &situation.reference;
        let position = [state[X], state[Y]];
        let heading = state[PSI].sin_cos();
        // The projection the env observes with: the local one from the fish's arc length.
        let projection = reference.path.project_near(position, reference.path_arc_length);
        let [tangent_cos, tangent_sin] = projection.tangent;
        let t = situation.time;
        let mut lookahead = [[0.0; 2]; N_LOOKAHEAD];
        for (k, p) in lookahead.iter_mut().enumerate() {
            let s = reference.arc_length_at(t + (k + 1) as f64 * observation::LOOKAHEAD_STEP);
            *p = reference.point_at(s).position;
        }
        let along_track_error = reference.progress - reference.arc_length_at(t);
        let mut raw = [0.0f64; OBS_DIM];
        observation::write_tracking(
            &mut raw,
            &state,
            heading,
            &projection,
            along_track_error,
            &lookahead,
        );
        let mut nearest = [(f64::INFINITY, usize::MAX); N_OBSTACLES];
        for (i, o) in situation.obstacles.iter().enumerate() {
            insert_nearest(&mut nearest, o.centre_distance(position), i);
        }
        observation::write_obstacles(&mut raw, &nearest, situation.obstacles, position, heading);
        raw[PROGRESS_INDEX] = reference.progress / reference.length();
        let mut obs: Observation = [0.0; OBS_DIM];
        observation::clip_range(&raw, &mut obs, 0..OBSTACLE_OFFSET);
        observation::clip_range(&raw, &mut obs, OBSTACLE_OFFSET..OBS_DIM);
        out[..OBS_DIM].copy_from_slice(&obs);
        let clip = |x: f64| x.clamp(-DISTURBANCE_BOUND, DISTURBANCE_BOUND) as f32;
        let [cx, cy] = self.disturbance.current;
        let (bx, by) = observation::to_body(cx, cy, heading.0, heading.1);
        out[CURRENT_FEATURE] = clip(bx);
        out[CURRENT_FEATURE + 1] = clip(by);
        out[BIAS_FEATURE] = clip(self.disturbance.bias[0]);
        out[BIAS_FEATURE + 1] = clip(self.disturbance.bias[1]);
        out[DT_FEATURE] = situation.limits.dt as f32;
        let (s, c) = heading;
        let ground = super::estimator::ground_velocity(
            state[crate::model::U],
            state[crate::model::V],
            s,
            c,
            self.disturbance.current,
        );
        for (k, &(d, i)) in nearest.iter().enumerate() {
            let (gap, closing) = match situation.obstacles.get(i) {
                Some(o) => {
                    let gap = d - situation.required_clearance(o, 0.0);
                    let v = situation.obstacle_velocity(i);
                    let (rx, ry) = (o.centre[0] - position[0], o.centre[1] - position[1]);
                    let closing = match d > 0.0 {
                        true => ((ground.0 - v[0]) * rx + (ground.1 - v[1]) * ry) / d,
                        false => 0.0,
                    };
                    (gap.clamp(0.0, GAP_BOUND), closing.clamp(-CLOSING_BOUND, CLOSING_BOUND))
                }
                None => (GAP_BOUND, 0.0),
            };
            out[GAP_FEATURE + k] = gap as f32;
            out[CLOSING_FEATURE + k] = closing as f32;
        }
        // The path frame: the body-frame rotation with the tangent's heading.
        let path = |x: f64, y: f64| observation::to_body(x, y, tangent_sin, tangent_cos);
        let clip = |v: f64, bound: f64| v.clamp(-bound, bound) as f32;
        let mut k = PATH_FEATURE;
        // (x, y) world-frame, rotated into the path frame; `None`: an empty slot's (10, 0).
        let mut put = |xy: Option<(f64, f64)>, bound: f64| {
            let (px, py) = xy.map_or((observation::POSITION_BOUND, 0.0), |(x, y)| path(x, y));
            out[k] = clip(px, bound);
            out[k + 1] = clip(py, bound);
            k += 2;
        };
        put(Some(ground), observation::SPEED_BOUND);
        for p in &lookahead {
            put(Some((p[0] - position[0], p[1] - position[1])), observation::POSITION_BOUND);
        }
        for &(_, i) in &nearest {
            let centre = situation.obstacles.get(i).map(|o| o.centre);
            let offset = centre.map(|c| (c[0] - position[0], c[1] - position[1]));
            put(offset, observation::POSITION_BOUND);
        }
        put(Some((cx, cy)), DISTURBANCE_BOUND);
        Ok(())
    }

    /// Records the normalised action applied after the last features (the estimator predicts
    /// the next measurement from it).
    pub fn applied(&mut self, action: [f64; 2], a_max: f64) {
        self.estimator.applied(applied_control(action, a_max));
    }

    /// Checks the estimator and disturbance are finite.
    pub fn validate(&self) -> Result<()> {
        self.config.validate()?;
        self.estimator.validate("estimator")?;
        self.config.current_model.check_disturbance(&self.disturbance)
    }
}

/// Whether [`Mlp`]'s last action came from the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MlpStatus {
    /// `act` has not run since `reset`.
    NotRun,
    /// The network gave the action (it has no fallback: its output is always in the box).
    Ok,
}

impl MlpStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            MlpStatus::NotRun => "not_run",
            MlpStatus::Ok => "ok",
        }
    }
}

impl crate::agents::AgentStatus for MlpStatus {
    fn name(self) -> &'static str {
        MlpStatus::name(self)
    }
}

/// The learned policy as an agent: [`FeatureExtractor`] then [`MlpWeights`]. Allocates its
/// work memory at construction; `act` allocates nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    weights: MlpWeights,
    extractor: FeatureExtractor,
    #[serde(skip)]
    work: (Vec<f32>, Vec<f32>),
    // Diagnostics only: a restored agent starts without them.
    #[serde(skip, default = "no_features")]
    features: Features,
    status: MlpStatus,
    solve_time: f64,
    ready: bool,
}

/// tanh in float32 as Eigen's `ptanh_float` computes it: x·P(x²)/Q(x²), a 13/6 rational
/// approximation on |x| ≤ 7.9053 (tanh is ±1 in float32 beyond), within a few ulps of the
/// true value (`tanh_is_accurate`). libm's `tanhf` costs about as much as all of a 128-wide
/// layer's multiply-adds; this costs a dozen arithmetic instructions.
#[inline]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const ALPHA: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = ALPHA[6];
    for a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    let mut q = BETA[3];
    for b in BETA[..3].iter().rev() {
        q = q * x2 + b;
    }
    x * p / q
}

fn no_features() -> Features {
    [0.0; FEATURE_DIM]
}

impl Mlp {
    /// The agent for `weights` (checked) with `config`.
    pub fn new(config: MlpConfig, weights: MlpWeights) -> Result<Self> {
        weights.validate()?;
        let mut agent = Mlp {
            weights,
            extractor: FeatureExtractor::new(config)?,
            work: (Vec::new(), Vec::new()),
            features: [0.0; FEATURE_DIM],
            status: MlpStatus::NotRun,
            solve_time: 0.0,
            ready: false,
        };
        agent.size_work();
        Ok(agent)
    }

    fn size_work(&mut self) {
        let width = self.weights.max_width();
        self.work = (vec![0.0; width], vec![0.0; width]);
    }

    /// The weights.
    pub fn weights(&self) -> &MlpWeights {
        &self.weights
    }

    /// The features of the last `act`.
    pub fn last_features(&self) -> &Features {
        &self.features
    }

    /// The disturbance the last `act`'s features held.
    pub fn disturbance(&self) -> Disturbance {
        self.extractor.disturbance()
    }

    /// The network's action for `features` (normalised body accelerations, each in [-1, 1]).
    pub fn evaluate(&mut self, features: &Features) -> [f64; 2] {
        let (a, b) = (&mut self.work.0, &mut self.work.1);
        self.weights.action(features, a, b)
    }

    /// Checks the weights, the extractor and the status, naming the field at fault.
    pub fn validate(&self) -> Result<()> {
        self.weights.validate()?;
        self.extractor.validate()?;
        if self.status == MlpStatus::Ok && !self.ready {
            return Err(Error::config("status", "an agent acts only after its reset"));
        }
        if !(self.solve_time.is_finite() && self.solve_time >= 0.0) {
            return Err(Error::config("solve_time", "must be finite and >= 0"));
        }
        Ok(())
    }
}

impl Restore for Mlp {
    fn restore(&mut self) -> Result<()> {
        self.validate()?;
        self.size_work();
        Ok(())
    }
}

impl crate::agents::RegisteredAgent for Mlp {
    type Config = MlpConfig;
    const KIND: &'static str = "mlp";
    const CLASS: &'static str = "MLP";
    const SUMMARY: &'static str =
        "A learned policy: a small tanh MLP on features of the situation, evaluated in Rust";
    const KEYWORDS: &'static [crate::schema::Keyword<MlpConfig>] = KEYWORDS;
    const TAKES_WEIGHTS: bool = true;
    fn build(config: MlpConfig, weights: Option<MlpWeights>) -> Result<Self> {
        let weights = weights.ok_or_else(|| Error::argument("weights", "an MLP needs weights"))?;
        Mlp::new(config, weights)
    }
}

impl Agent for Mlp {
    fn reset(&mut self, situation: &Situation) -> Result<()> {
        situation.checked_state()?;
        self.extractor.reset();
        self.status = MlpStatus::NotRun;
        self.solve_time = 0.0;
        self.ready = true;
        Ok(())
    }

    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        let start = Instant::now();
        if !self.ready {
            return Err(Error::state("call agent.reset(env) before act(env)"));
        }
        let mut features = [0.0f32; FEATURE_DIM];
        self.extractor.features(situation, &mut features)?;
        self.features = features;
        let action = self.evaluate(&features);
        self.extractor.applied(action, situation.limits.max_acceleration);
        self.status = MlpStatus::Ok;
        self.solve_time = start.elapsed().as_secs_f64();
        Ok(action)
    }

    fn details(&self) -> Vec<(&'static str, Detail)> {
        let d = self.disturbance();
        vec![("current_estimate", Detail::Pair(d.current)), ("bias", Detail::Pair(d.bias))]
    }

    fn current_estimate(&self) -> [f64; 2] {
        self.disturbance().current
    }

    fn last_report(&self) -> Report {
        Report {
            status: self.status.into(),
            iterations: usize::from(self.status == MlpStatus::Ok),
            solve_time: self.solve_time,
            fallback: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tanh;

    #[test]
    fn tanh_is_accurate() {
        let mut worst = 0.0f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4;
            let err = (f64::from(tanh(x)) - f64::from(x).tanh()).abs();
            worst = worst.max(err);
        }
        assert!(worst < 5e-7, "{worst}");
        assert_eq!(tanh(100.0), 1.0);
        assert_eq!(tanh(-100.0), -1.0);
        assert_eq!(tanh(0.0), 0.0);
        assert!(tanh(f32::NAN).is_nan());
    }
}
