//! What a controller intends, for the renderer to draw over a frame: an [`Overlay`].
//!
//! An agent hands one out through [`crate::agents::Agent::overlay`], built from its last
//! `act` (none by default): NMPC its predicted positions over the horizon (a plan) and the
//! obstacles it constrained (highlighted); DWA its best rollout (a plan) and the admissible
//! ones (candidates, drawn faded); Pure Pursuit its lookahead point (a marker).
//! [`crate::env::FishEnv::render_with`] draws it on top of the scene; without one, or with
//! an empty one, the frame is the plain scene, byte for byte. Everything is in world
//! coordinates (m), so a controller outside the simulator can build its own.

use crate::error::{Error, Result};

/// The most points (polyline vertices, markers and highlighted obstacles together) one
/// overlay may hold.
pub const MAX_POINTS: usize = 100_000;

/// What a controller intends, in world coordinates (m).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlay {
    /// Polylines drawn bold, with a dot at each point: NMPC's predicted positions
    /// p_0 … p_Np, DWA's best rollout.
    pub plans: Vec<Vec<[f64; 2]>>,
    /// Polylines drawn thin and faded, under the plans: DWA's admissible rollouts.
    pub candidates: Vec<Vec<[f64; 2]>>,
    /// Points marked with a ring: Pure Pursuit's lookahead point.
    pub markers: Vec<[f64; 2]>,
    /// Obstacles ringed, as (centre x, centre y, radius), where the agent saw them: NMPC's
    /// constrained obstacles.
    pub highlighted: Vec<[f64; 3]>,
}

impl Overlay {
    /// Whether it draws nothing.
    pub fn is_empty(&self) -> bool {
        self.plans.iter().chain(&self.candidates).all(|p| p.is_empty())
            && self.markers.is_empty()
            && self.highlighted.is_empty()
    }

    /// Every point it holds (vertices, markers, highlighted obstacles).
    pub fn points(&self) -> usize {
        let lines: usize = self.plans.iter().chain(&self.candidates).map(Vec::len).sum();
        lines + self.markers.len() + self.highlighted.len()
    }

    /// Checks what the renderer relies on, naming the field: finite coordinates, radii
    /// ≥ 0, at most [`MAX_POINTS`] points in all.
    pub fn validate(&self) -> Result<()> {
        let points = self.points();
        if points > MAX_POINTS {
            return Err(Error::argument(
                "overlay",
                format!("must hold at most {MAX_POINTS} points in all, got {points}"),
            ));
        }
        for (name, lines) in [("plans", &self.plans), ("candidates", &self.candidates)] {
            for (i, line) in lines.iter().enumerate() {
                if !line.iter().flatten().all(|v| v.is_finite()) {
                    return Err(Error::argument(
                        format!("overlay[\"{name}\"][{i}]"),
                        "must hold finite coordinates (m)",
                    ));
                }
            }
        }
        if !self.markers.iter().flatten().all(|v| v.is_finite()) {
            return Err(Error::argument(
                "overlay[\"markers\"]",
                "must hold finite coordinates (m)",
            ));
        }
        for (i, [x, y, r]) in self.highlighted.iter().enumerate() {
            if !(x.is_finite() && y.is_finite() && r.is_finite() && *r >= 0.0) {
                return Err(Error::argument(
                    format!("overlay[\"highlighted\"][{i}]"),
                    format!(
                        "must be (x, y, radius) with finite x, y (m) and radius in [0, inf) m, \
                         got ({x}, {y}, {r})"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The finite points of `points`, up to the first that is not (a plan cut where it breaks).
pub(crate) fn finite_prefix(points: impl IntoIterator<Item = [f64; 2]>) -> Vec<[f64; 2]> {
    points.into_iter().take_while(|p| p.iter().all(|v| v.is_finite())).collect()
}
