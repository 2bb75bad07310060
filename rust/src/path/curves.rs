//! The paper's reference paths (Wang et al., Biomimetics 2023, section 4) and circles.
//!
//! The paper gives the shapes and start states but not the equations; the equations below are
//! this crate's choice and are fixed (changing one changes the environment's version). All
//! three presets leave their start point heading +Y (pi/2), matching the paper's start states
//! `[0 0 pi/2 X0 Y0]`, and are sampled every [`DEFAULT_SPACING`] = 0.02 m.

use super::{Path, DEFAULT_SPACING};
use crate::error::{check_positive, Error, Result};
use std::f64::consts::PI;

/// Largest accepted circle radius (m).
const MAX_RADIUS: f64 = 1.0e6;

impl Path {
    /// The S-curve preset (paper section 4.1.1): open, from (0, 5) to (10, 1.5) in the
    /// 10 m x 10 m plane,
    ///
    /// ```text
    /// X(t) = 10 t - (10 / (2 pi)) sin(2 pi t)
    /// Y(t) = 5 - 3.5 t + 2 sin(2 pi t),          t in [0, 1].
    /// ```
    ///
    /// `X'(t) = 10 (1 - cos 2 pi t) >= 0`, so X increases monotonically from 0 to 10, and
    /// `X'(0) = 0`, `Y'(0) = 4 pi - 3.5 > 0`: the path leaves (0, 5) heading +Y (pi/2), rises to
    /// Y = 6.20 (t = 0.205), swings down to Y = 0.30 (t = 0.795) and ends at (10, 1.5), again
    /// heading +Y. It stays inside [0, 10]^2 with the amplitude 2 unchanged. The curve is
    /// point-symmetric about (5, 3.25). Length 13.778 m; curvature 0 at both ends; largest
    /// |curvature| 2.66 1/m, in the first bend (a right turn from +Y to +X near (0.26, 6.13),
    /// t = 0.161) and mirrored in the last one (left turn near (9.74, 0.37), t = 0.839).
    pub fn s_curve() -> Path {
        let w = 2.0 * PI;
        Path::from_parametric(
            |t| {
                let (s, c) = (w * t).sin_cos();
                (
                    [10.0 * t - (10.0 / w) * s, 5.0 - 3.5 * t + 2.0 * s],
                    [10.0 - 10.0 * c, -3.5 + 2.0 * w * c],
                    [10.0 * w * s, -2.0 * w * w * s],
                )
            },
            0.0,
            1.0,
            false,
            DEFAULT_SPACING,
        )
        .expect("the S-curve preset is a valid curve")
    }

    /// The cloverleaf preset (paper section 4.1.2): closed four-leaf rose about (5, 5),
    ///
    /// ```text
    /// r(theta) = 5 cos(2 theta)
    /// X = 5 + r cos(theta),  Y = 5 + r sin(theta),   theta in [0, 2 pi].
    /// ```
    ///
    /// It starts at (10, 5) heading +Y (pi/2) and always turns left (curvature
    /// `(5 r^2 + 2 r'^2) / (r^2 + r'^2)^(3/2) > 0`): 1 1/m at the four leaf tips (distance 5
    /// from the centre), 0.2 1/m where it passes through the centre (5, 5). It passes the
    /// centre four times, at theta = pi/4, 3pi/4, 5pi/4, 7pi/4, i.e. at arc lengths L/8, 3L/8,
    /// 5L/8 and 7L/8, along the two diagonals; use [`Path::project_near`] to stay on the
    /// branch being followed there. Length about 48.4 m.
    pub fn cloverleaf() -> Path {
        Path::from_parametric(
            |th| {
                let (s, c) = th.sin_cos();
                let (s2, c2) = (2.0 * th).sin_cos();
                let r = 5.0 * c2;
                let dr = -10.0 * s2;
                let ddr = -20.0 * c2;
                (
                    [5.0 + r * c, 5.0 + r * s],
                    [dr * c - r * s, dr * s + r * c],
                    [ddr * c - 2.0 * dr * s - r * c, ddr * s + 2.0 * dr * c - r * s],
                )
            },
            0.0,
            2.0 * PI,
            true,
            DEFAULT_SPACING,
        )
        .expect("the cloverleaf preset is a valid curve")
    }

    /// A closed counter-clockwise circle `centre + radius (cos t, sin t)`, `t` in [0, 2 pi],
    /// starting at `centre + (radius, 0)` heading +Y; curvature `1 / radius`. The paper's
    /// obstacle scenario (section 4.2) uses `Path::circle([5.0, 5.0], 3.0)` (length 6 pi m);
    /// see also [`Path::circle_preset`].
    ///
    /// Errors: "centre" non-finite, "radius" not in (0, 1e6] m.
    pub fn circle(centre: [f64; 2], radius: f64) -> Result<Path> {
        if !(centre[0].is_finite() && centre[1].is_finite()) {
            return Err(Error::config("centre", format!("must be finite, got {centre:?}")));
        }
        check_positive("radius", radius, MAX_RADIUS, "m")?;
        Path::from_parametric(
            |t| {
                let (s, c) = t.sin_cos();
                (
                    [centre[0] + radius * c, centre[1] + radius * s],
                    [-radius * s, radius * c],
                    [-radius * c, -radius * s],
                )
            },
            0.0,
            2.0 * PI,
            true,
            DEFAULT_SPACING,
        )
    }

    /// The paper's circle: centre (5, 5), radius 3 m, counter-clockwise from (8, 5).
    pub fn circle_preset() -> Path {
        Path::circle([5.0, 5.0], 3.0).expect("the circle preset is valid")
    }
}
