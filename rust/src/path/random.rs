//! Seeded random tracks.
//!
//! * **Open** tracks are a random walk of `n_waypoints` waypoints: the first one uniform in the
//!   square shrunk by `margin`, the first leg's heading uniform in [-pi, pi), every later leg
//!   turning by a uniform angle in [-max_turn, max_turn]; leg lengths are uniform in
//!   `segment_length * [1 - segment_length_jitter, 1 + segment_length_jitter]`. A leg that
//!   would leave the shrunk square is redrawn (up to 32 times, then the whole walk is redrawn).
//!   The waypoints are joined by a natural cubic spline ([`Path::spline`]).
//! * **Closed** tracks are a perturbed loop around the square's centre `c`:
//!   `r(theta) = radius (1 + sum_{k=2}^{n_harmonics+1} a_k cos(k theta + phi_k))`, with
//!   `a_k` uniform in `[-1, 1] * radius_variation / n_harmonics` (so `|r / radius - 1| <=
//!   radius_variation`) and `phi_k` uniform in [0, 2 pi); it is sampled at `n_waypoints`
//!   angles `theta_j = 2 pi j / n_waypoints` into waypoints `c + r(theta_j) (cos, sin)` joined by
//!   a periodic cubic spline. The loop runs counter-clockwise from `theta = 0` (the point right
//!   of the centre), so it starts heading roughly +Y like the circle preset. The harmonics are
//!   resolved when `n_waypoints >= 2 (n_harmonics + 1)`.
//!
//! A drawn track is accepted when every sample lies inside the square of half-width `extent`
//! centred at `centre` (default (5, 5): the paper's 10 m x 10 m plane [0, 10]^2) and its largest
//! |curvature| is at most `max_curvature`; otherwise it is redrawn, at most `max_attempts`
//! times in all. Only the rng passed in is used, so the same rng state gives a bit-identical
//! path.
//!
//! An env must reset whatever its seed, so it draws with [`Path::random_track_or_fallback`]:
//! after `max_attempts` refused draws it takes a fixed track that meets the constraints
//! ([`RandomTrackConfig::fallback_track`]). Settings under which that could happen more than
//! about once in a million resets are refused when the env is made
//! ([`RandomTrackConfig::check_drawable`], from the attempts of 16 probe draws).

use super::spline::CubicSpline;
use super::{Path, DEFAULT_SPACING};
use crate::error::{check_positive, check_range, num, num_to, Error, Range, Result};
use rand::{Rng, RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Mutex;

/// Random track generator settings. Every field has a documented default
/// ([`RandomTrackConfig::default`]); [`RandomTrackConfig::validate`] names the field at fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomTrackConfig {
    /// Closed loop (true) or open random walk (false). Default: false.
    pub closed: bool,
    /// Number of waypoints: open >= 2, closed >= 3, at most 1000. Default: 6.
    pub n_waypoints: usize,
    /// Centre of the square the track stays in (m). Default: (5, 5).
    pub centre: [f64; 2],
    /// Half-width of the square the track stays in (m), (0, 1e4]. Default: 5 (the square
    /// [0, 10]^2 with the default centre).
    pub extent: f64,
    /// Waypoints keep at least this distance from the square's sides (m), [0, extent).
    /// The spline may bulge a little beyond the waypoints; the whole path must stay inside the
    /// square itself. Default: 0.5.
    pub margin: f64,
    /// Open tracks: mean distance between consecutive waypoints (m), [0.1, 1e4], and
    /// `segment_length (1 + segment_length_jitter) <= 2 (extent - margin)`. Default: 2.5.
    pub segment_length: f64,
    /// Open tracks: relative spread of the leg lengths, [0, 0.9]. Default: 0.3.
    pub segment_length_jitter: f64,
    /// Open tracks: largest heading change between consecutive legs (rad), [0, pi].
    /// Default: 1.2.
    pub max_turn: f64,
    /// Closed tracks: mean radius of the loop (m), (0, 1e4], and
    /// `radius (1 + radius_variation) <= extent - margin`. Default: 3.
    pub radius: f64,
    /// Closed tracks: number of random harmonics (orders 2 ..= n_harmonics + 1), [0, 16].
    /// Default: 2.
    pub n_harmonics: usize,
    /// Closed tracks: bound on the relative radius perturbation, [0, 0.9]. Default: 0.25.
    pub radius_variation: f64,
    /// Largest accepted |curvature| of the track (1/m), (0, 1000]. Default: 1.5 (a fish at
    /// about 0.5 m/s then needs a yaw rate of at most 0.75 rad/s).
    pub max_curvature: f64,
    /// How many tracks may be drawn before giving up with an error, [1, 100000]. Default: 200.
    pub max_attempts: usize,
    /// Arc-length spacing of the path's samples (m), (0, 1]. Default: 0.02.
    pub spacing: f64,
    /// A pool of this many tracks, [1, 10000], instead of a new track at every reset (see
    /// [`RandomTrackConfig::pool_track`]): procgen's `num_levels`. Default: None (no pool).
    pub num_tracks: Option<usize>,
    /// Seed of the pool's tracks, [0, 2^32 - 1] (procgen's `start_level`); only with
    /// `num_tracks` (0 otherwise). Default: 0.
    pub track_seed: u64,
}

impl Default for RandomTrackConfig {
    fn default() -> Self {
        RandomTrackConfig {
            closed: false,
            n_waypoints: 6,
            centre: [5.0, 5.0],
            extent: 5.0,
            margin: 0.5,
            segment_length: 2.5,
            segment_length_jitter: 0.3,
            max_turn: 1.2,
            radius: 3.0,
            n_harmonics: 2,
            radius_variation: 0.25,
            max_curvature: 1.5,
            max_attempts: 200,
            spacing: DEFAULT_SPACING,
            num_tracks: None,
            track_seed: 0,
        }
    }
}

impl RandomTrackConfig {
    /// Allowed `n_waypoints` of an open track (a closed one needs at least 3).
    pub const N_WAYPOINTS: Range = Range::closed(2.0, 1000.0);
    /// Allowed `extent` (m).
    pub const EXTENT: Range = Range::open_closed(0.0, 1e4);
    /// Allowed `segment_length` (m): the shortest legs still span several path samples.
    pub const SEGMENT_LENGTH: Range = Range::closed(0.1, 1e4);
    /// Allowed `max_turn` (rad).
    pub const MAX_TURN: Range = Range::closed(0.0, PI);
    /// Allowed `max_curvature` (1/m).
    pub const MAX_CURVATURE: Range = Range::open_closed(0.0, 1e3);
    /// Allowed `num_tracks`: a pool of every track visited holds about 150 kB per track (its
    /// samples and its per-step reference table, `FishEnv`'s), 1.5 GB at the most.
    pub const NUM_TRACKS: Range = Range::closed(1.0, 10_000.0);
    /// Allowed `track_seed`.
    pub const TRACK_SEED: Range = Range::closed(0.0, 4_294_967_295.0);

    /// Checks every field, naming the first one at fault.
    pub fn validate(&self) -> Result<()> {
        let waypoints = if self.closed { Range::closed(3.0, 1000.0) } else { Self::N_WAYPOINTS };
        waypoints.check_integer("n_waypoints", self.n_waypoints)?;
        if !(self.centre[0].is_finite()
            && self.centre[1].is_finite()
            && self.centre[0].abs() <= 1e6
            && self.centre[1].abs() <= 1e6)
        {
            return Err(Error::config(
                "centre",
                format!("must be finite, within 1e6 m of the origin, got {:?}", self.centre),
            ));
        }
        Self::EXTENT.check("extent", self.extent, "m")?;
        if self.margin >= self.extent {
            // Waypoints keep `margin` from the square's sides: the square must be wider.
            return Err(Error::config_with(
                "extent",
                format!(
                    "must exceed the margin of {} m that waypoints keep from the square's sides, \
                     got {}",
                    num(self.margin),
                    num(self.extent)
                ),
                &["margin"],
            ));
        }
        check_range("margin", self.margin, 0.0, self.extent, "m")?;
        Self::SEGMENT_LENGTH.check("segment_length", self.segment_length, "m")?;
        check_range("segment_length_jitter", self.segment_length_jitter, 0.0, 0.9, "")?;
        Self::MAX_TURN.check("max_turn", self.max_turn, "rad")?;
        check_positive("radius", self.radius, 1e4, "m")?;
        Range::closed(0.0, 16.0).check_integer("n_harmonics", self.n_harmonics)?;
        check_range("radius_variation", self.radius_variation, 0.0, 0.9, "")?;
        Self::MAX_CURVATURE.check("max_curvature", self.max_curvature, "1/m")?;
        Range::closed(1.0, 100_000.0).check_integer("max_attempts", self.max_attempts)?;
        check_positive("spacing", self.spacing, 1.0, "m")?;
        if let Some(n) = self.num_tracks {
            Self::NUM_TRACKS.check_integer("num_tracks", n)?;
        }
        if !Self::TRACK_SEED.contains(self.track_seed as f64) {
            return Err(Error::config(
                "track_seed",
                format!("must be an integer in {}, got {}", Self::TRACK_SEED, self.track_seed),
            ));
        }
        if self.track_seed != 0 && self.num_tracks.is_none() {
            return Err(Error::config_with(
                "track_seed",
                format!(
                    "seeds a pool of tracks, and there is none: set `num_tracks` too (got \
                     track_seed = {} without it)",
                    self.track_seed
                ),
                &["num_tracks"],
            ));
        }
        let room = self.extent - self.margin;
        if self.closed {
            if self.radius * (1.0 + self.radius_variation) > room {
                return Err(Error::config_with(
                    "radius",
                    format!(
                        "radius * (1 + radius_variation) = {} m must fit in extent - margin = {} m",
                        num(self.radius * (1.0 + self.radius_variation)),
                        num(room)
                    ),
                    &["extent"],
                ));
            }
        } else if self.segment_length * (1.0 + self.segment_length_jitter) > 2.0 * room {
            return Err(Error::config_with(
                "segment_length",
                format!(
                    "the longest leg {} m must fit in the square's inner width 2 (extent - margin) = {} m",
                    num(self.segment_length * (1.0 + self.segment_length_jitter)),
                    num(2.0 * room)
                ),
                &["extent"],
            ));
        }
        Ok(())
    }
}

/// Uniform draw in [lo, hi) (lo == hi allowed), from one `f64` of the rng.
#[inline]
fn uniform<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Waypoints of an open random walk, or None when a leg could not be placed.
fn walk_waypoints<R: Rng + ?Sized>(rng: &mut R, c: &RandomTrackConfig) -> Option<Vec<[f64; 2]>> {
    let lo = [c.centre[0] - c.extent + c.margin, c.centre[1] - c.extent + c.margin];
    let hi = [c.centre[0] + c.extent - c.margin, c.centre[1] + c.extent - c.margin];
    let inside = |p: [f64; 2]| p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1];
    let mut p = [uniform(rng, lo[0], hi[0]), uniform(rng, lo[1], hi[1])];
    let mut pts = Vec::with_capacity(c.n_waypoints);
    pts.push(p);
    let mut heading = 0.0;
    for leg in 0..c.n_waypoints - 1 {
        let mut placed = false;
        for _ in 0..32 {
            let h = if leg == 0 {
                uniform(rng, -PI, PI)
            } else {
                heading + uniform(rng, -c.max_turn, c.max_turn)
            };
            let len = c.segment_length
                * (1.0 + uniform(rng, -c.segment_length_jitter, c.segment_length_jitter));
            let q = [p[0] + len * h.cos(), p[1] + len * h.sin()];
            if inside(q) {
                heading = h;
                p = q;
                pts.push(q);
                placed = true;
                break;
            }
        }
        if !placed {
            return None;
        }
    }
    Some(pts)
}

/// Waypoints of a perturbed closed loop.
fn loop_waypoints<R: Rng + ?Sized>(rng: &mut R, c: &RandomTrackConfig) -> Vec<[f64; 2]> {
    let amp = if c.n_harmonics > 0 { c.radius_variation / c.n_harmonics as f64 } else { 0.0 };
    let harmonics: Vec<(f64, f64, f64)> = (0..c.n_harmonics)
        .map(|k| {
            let a = amp * uniform(rng, -1.0, 1.0);
            let phi = uniform(rng, 0.0, 2.0 * PI);
            ((k + 2) as f64, a, phi)
        })
        .collect();
    (0..c.n_waypoints)
        .map(|j| {
            let th = 2.0 * PI * j as f64 / c.n_waypoints as f64;
            let pert: f64 = harmonics.iter().map(|&(k, a, phi)| a * (k * th + phi).cos()).sum();
            let r = c.radius * (1.0 + pert);
            [c.centre[0] + r * th.cos(), c.centre[1] + r * th.sin()]
        })
        .collect()
}

/// How one draw of at most `max_attempts` tracks ended.
#[derive(Default)]
struct Draw {
    /// The first track that met the constraints, if any did.
    path: Option<Path>,
    /// Tracks drawn (the accepted one included).
    attempts: usize,
    /// Tracks refused for their curvature.
    curvature_failures: usize,
    /// Tracks refused for leaving the square.
    extent_failures: usize,
    /// Tracks too long to sample.
    length_failures: usize,
}

impl Draw {
    /// Draws until a track meets `c`'s constraints, at most `max_attempts` times.
    fn run<R: Rng + ?Sized>(rng: &mut R, c: &RandomTrackConfig) -> Result<Self> {
        let (xmin, ymin) = (c.centre[0] - c.extent, c.centre[1] - c.extent);
        let (xmax, ymax) = (c.centre[0] + c.extent, c.centre[1] + c.extent);
        let mut draw = Draw::default();
        while draw.attempts < c.max_attempts {
            draw.attempts += 1;
            let waypoints = if c.closed {
                loop_waypoints(rng, c)
            } else {
                match walk_waypoints(rng, c) {
                    Some(w) => w,
                    None => {
                        draw.extent_failures += 1;
                        continue;
                    }
                }
            };
            let Ok(spline) = CubicSpline::new(&waypoints, c.closed) else {
                draw.extent_failures += 1;
                continue;
            };
            // Cheap pre-check on the spline itself before the arc-length resampling.
            let (kmax, bb) = spline.scan(24);
            if kmax > c.max_curvature {
                draw.curvature_failures += 1;
                continue;
            }
            if bb[0] < xmin || bb[1] < ymin || bb[2] > xmax || bb[3] > ymax {
                draw.extent_failures += 1;
                continue;
            }
            // Too long to sample at `spacing` (the path's limit on samples): a failed draw.
            let Ok(path) = spline.to_path(c.closed, c.spacing) else {
                draw.length_failures += 1;
                continue;
            };
            if path.max_curvature() > c.max_curvature {
                draw.curvature_failures += 1;
                continue;
            }
            if !path
                .positions()
                .all(|p| p[0] >= xmin && p[0] <= xmax && p[1] >= ymin && p[1] <= ymax)
            {
                draw.extent_failures += 1;
                continue;
            }
            draw.path = Some(path);
            break;
        }
        Ok(draw)
    }

    /// The settings that make tracks hard to draw, the likelier culprit first.
    fn culprits(&self, closed: bool) -> (&'static str, [&'static str; 5]) {
        if self.length_failures > self.curvature_failures.max(self.extent_failures) {
            let size = if closed { "radius" } else { "segment_length" };
            (size, ["n_waypoints", "extent", "max_turn", "closed", "max_curvature"])
        } else if self.curvature_failures >= self.extent_failures {
            ("max_curvature", ["max_turn", "n_waypoints", "extent", "segment_length", "closed"])
        } else {
            ("extent", ["n_waypoints", "segment_length", "max_turn", "closed", "max_curvature"])
        }
    }
}

/// Seeds of the draws [`RandomTrackConfig::check_drawable`] makes.
const PROBES: u64 = 16;
/// Largest accepted estimate of the chance that a reset finds no track and takes the fallback.
const MAX_FALLBACK_RATE: f64 = 1e-6;

impl RandomTrackConfig {
    /// The track a draw falls back to when none of `max_attempts` met the constraints, made
    /// without randomness: an open track is the straight line through the centre along +x,
    /// its waypoints evenly spaced (as long as the legs allow and the square holds); a closed
    /// one is the unperturbed loop, the circle of `radius`. Errors if even it breaks the
    /// constraints (a closed loop bent more than `max_curvature` allows).
    pub fn fallback_track(&self) -> Result<Path> {
        self.validate()?;
        let n = self.n_waypoints;
        let waypoints: Vec<[f64; 2]> = if self.closed {
            (0..n)
                .map(|j| {
                    let th = 2.0 * PI * j as f64 / n as f64;
                    [
                        self.centre[0] + self.radius * th.cos(),
                        self.centre[1] + self.radius * th.sin(),
                    ]
                })
                .collect()
        } else {
            let half = (0.5 * (n - 1) as f64 * self.segment_length).min(self.extent - self.margin);
            let leg = 2.0 * half / (n - 1) as f64;
            (0..n).map(|j| [self.centre[0] - half + leg * j as f64, self.centre[1]]).collect()
        };
        let path = CubicSpline::new(&waypoints, self.closed)
            .and_then(|spline| spline.to_path(self.closed, self.spacing))
            .map_err(|e| self.too_long(e))?;
        if path.max_curvature() > self.max_curvature {
            return Err(Error::config_with(
                "max_curvature",
                format!(
                    "a closed random track cannot be bent less than its unperturbed loop, whose \
                     curvature reaches {} 1/m, above the limit of {} 1/m",
                    num_to(path.max_curvature(), 4),
                    num(self.max_curvature)
                ),
                &["radius", "n_waypoints", "closed"],
            ));
        }
        Ok(path)
    }

    /// A path error of a drawn track (too long to sample, or degenerate) as the error of the
    /// settings that size the track: the path's own would name its `spacing` or `waypoints`,
    /// which the caller did not set.
    fn too_long(&self, error: Error) -> Error {
        let (size, related) = if self.closed {
            ("radius", ["extent", "n_waypoints"])
        } else {
            ("segment_length", ["n_waypoints", "extent"])
        };
        let message = match error {
            Error::InvalidConfig { message, .. } => message,
            other => other.to_string(),
        };
        Error::config_with(
            size,
            format!("cannot sample a track of these settings: {message}"),
            &related,
        )
    }

    /// Checks that these settings draw tracks reliably, so a reset never fails: the fallback
    /// track meets the constraints, and draws from [`PROBES`] fixed seeds all succeed with so
    /// few attempts that a reset taking the fallback is estimated rarer than one in a
    /// million. Returns the probe tracks' largest length (m).
    pub fn check_drawable(&self) -> Result<f64> {
        // Envs are made many times over with one config (vector envs, wrappers, tests): the
        // last verdicts are kept, as the probes cost about as much as 16 resets.
        static VERDICTS: Mutex<Vec<(RandomTrackConfig, Result<f64>)>> = Mutex::new(Vec::new());
        const KEPT: usize = 8;
        // A pool's settings do not change how tracks are drawn: one verdict for every pool.
        let key = RandomTrackConfig { num_tracks: None, track_seed: 0, ..self.clone() };
        let known = |v: &Vec<(RandomTrackConfig, Result<f64>)>| {
            v.iter().find(|(c, _)| *c == key).map(|(_, r)| r.clone())
        };
        if let Some(verdict) = VERDICTS.lock().ok().and_then(|v| known(&v)) {
            return verdict;
        }
        let verdict = self.probe();
        if let Ok(mut v) = VERDICTS.lock() {
            if v.len() == KEPT {
                drop(v.remove(0));
            }
            v.push((key, verdict.clone()));
        }
        verdict
    }

    /// Track `index` of the pool seeded by `track_seed`: the track [`Path::random_track_or_fallback`]
    /// draws from a `ChaCha8Rng` seeded with `seed_from_u64(track_seed)` on stream `index`
    /// (`set_stream`). A pure function of the generator settings, `track_seed` and `index`
    /// (not of `num_tracks`: a larger pool keeps the smaller one's tracks); track 0 is the
    /// one `RandomTrack` draws at `reset(seed = track_seed)`. Errors only for settings
    /// [`RandomTrackConfig::check_drawable`] refuses.
    pub fn pool_track(&self, index: usize) -> Result<Path> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.track_seed);
        rng.set_stream(index as u64);
        Path::random_track_or_fallback(&mut rng, self)
    }

    /// [`RandomTrackConfig::check_drawable`] without the kept verdicts.
    fn probe(&self) -> Result<f64> {
        self.fallback_track()?;
        let mut attempts = 0;
        let mut longest: f64 = 0.0;
        let mut failures = Draw::default();
        let mut found = 0;
        for seed in 0..PROBES {
            let draw = Draw::run(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed), self)?;
            attempts += draw.attempts;
            failures.curvature_failures += draw.curvature_failures;
            failures.extent_failures += draw.extent_failures;
            failures.length_failures += draw.length_failures;
            if let Some(path) = &draw.path {
                found += 1;
                longest = longest.max(path.length());
            }
        }
        // Attempts until success are geometric: a reset falls back with (1 - p)^max_attempts.
        let p = found as f64 / attempts as f64;
        let fallback_rate = (1.0 - p).powf(self.max_attempts as f64);
        if found == PROBES && fallback_rate <= MAX_FALLBACK_RATE {
            return Ok(longest);
        }
        let (field, related) = failures.culprits(self.closed);
        Err(Error::config_with(
            field,
            format!(
                "random tracks with these settings are too hard to draw: {PROBES} probe draws \
                 found {found} tracks in {attempts} attempts ({} exceeded the curvature limit of \
                 {} 1/m, {} left the square of half-width {} m, {} were too long to sample), \
                 so about one reset in {} would find no track in {} attempts; turn less, use \
                 fewer or shorter legs, or enlarge the square",
                failures.curvature_failures,
                num(self.max_curvature),
                failures.extent_failures,
                num(self.extent),
                failures.length_failures,
                num_to((1.0 / fallback_rate.max(f64::MIN_POSITIVE)).round(), 3),
                self.max_attempts
            ),
            &related,
        ))
    }
}

impl Path {
    /// A seeded random track (see [`RandomTrackConfig`] and this module's docs for the
    /// construction). Same rng state gives a bit-identical path; only `rng` is used.
    ///
    /// Errors: any invalid config field (named); "max_curvature" (or "extent") when no track
    /// meeting the curvature bound (or staying inside the square) was found in `max_attempts`
    /// draws.
    pub fn random_track<R: Rng + ?Sized>(rng: &mut R, config: &RandomTrackConfig) -> Result<Path> {
        config.validate()?;
        let draw = Draw::run(rng, config)?;
        if let Some(path) = draw.path {
            return Ok(path);
        }
        // Every drawing setting can make the constraints unreachable: name them all.
        let (field, related) = draw.culprits(config.closed);
        Err(Error::config_with(
            field,
            format!(
                "no random track met the constraints in {} attempts ({} exceeded \
                 the curvature limit of {} 1/m, {} left the square of half-width \
                 {} m, {} were too long to sample): turn less, use fewer or shorter legs, or \
                 enlarge the square",
                config.max_attempts,
                draw.curvature_failures,
                num(config.max_curvature),
                draw.extent_failures,
                num(config.extent),
                draw.length_failures
            ),
            &related,
        ))
    }

    /// [`Path::random_track`] that never fails for settings that passed
    /// [`RandomTrackConfig::check_drawable`]: when no draw meets the constraints it returns
    /// [`RandomTrackConfig::fallback_track`] (estimated rarer than once in a million resets).
    pub fn random_track_or_fallback<R: Rng + ?Sized>(
        rng: &mut R,
        config: &RandomTrackConfig,
    ) -> Result<Path> {
        match Draw::run(rng, config)?.path {
            Some(path) => Ok(path),
            None => config.fallback_track(),
        }
    }
}
