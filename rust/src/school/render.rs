//! The school drawn: the scene of its first fish (current, obstacles), every fish's slot
//! path, trail, slot point and body, each fish in its own colour.

use super::SchoolEnv;
use crate::env::render::{Canvas, OBSTACLE, PATH, SAFETY};
use crate::error::{Error, Result};
use crate::model::{PSI, X, Y};

/// Fish colours, repeated past the eighth.
const COLOURS: [[u8; 3]; 8] = [
    [220, 40, 40],
    [30, 110, 220],
    [40, 160, 70],
    [150, 60, 190],
    [230, 130, 20],
    [20, 160, 170],
    [200, 60, 140],
    [110, 110, 40],
];

/// `colour` faded towards white by `keep` (0: white, 1: the colour).
fn faded(colour: [u8; 3], keep: f64) -> [u8; 3] {
    colour.map(|c| (255.0 - keep * (255.0 - c as f64)).round() as u8)
}

impl SchoolEnv {
    /// Draws the school into an RGB canvas of `width` × `height` pixels; the view frames
    /// every slot path, the obstacles and the fish. An error before the first reset.
    pub fn render(&self, width: usize, height: usize) -> Result<Canvas> {
        let Some(first) = self.fish[0].scenario() else {
            return Err(Error::state("call reset() before render()"));
        };
        let mut bounds = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        let mut grow = |p: [f64; 2], margin: f64| {
            if p.iter().all(|x| x.is_finite()) {
                bounds[0] = bounds[0].min(p[0] - margin);
                bounds[1] = bounds[1].max(p[0] + margin);
                bounds[2] = bounds[2].min(p[1] - margin);
                bounds[3] = bounds[3].max(p[1] + margin);
            }
        };
        for fish in &self.fish {
            let sc = fish.scenario().expect("every fish resets with the first");
            sc.path.positions().for_each(|p| grow(p, 0.5));
            grow([fish.state()[X], fish.state()[Y]], 0.5);
        }
        let safety = first.config.safety_distance;
        for o in &first.obstacles {
            grow(o.centre, o.radius.max(safety) + 0.2);
        }
        let mut canvas = Canvas::new(width, height, bounds);
        let water = self.fish[0].water();
        if water.has_current() {
            canvas.current_field(water);
        }
        for (i, fish) in self.fish.iter().enumerate() {
            let path: Vec<[f64; 2]> = fish.scenario().expect("reset").path.positions().collect();
            let stride = (path.len() / 1000).max(1);
            let thinned: Vec<[f64; 2]> =
                path.iter().step_by(stride).copied().chain(path.last().copied()).collect();
            let colour = if i == 0 { PATH } else { faded(COLOURS[i % 8], 0.25) };
            canvas.polyline(&thinned, 1.5, colour);
        }
        for o in &first.obstacles {
            canvas.ring(o.centre, safety * canvas.scale, 1.5, SAFETY);
            canvas.disc(o.centre, o.radius * canvas.scale, OBSTACLE);
        }
        let fish_safety = self.school.fish_safety_distance;
        for (i, fish) in self.fish.iter().enumerate() {
            let colour = COLOURS[i % 8];
            let trail: Vec<[f64; 2]> = fish.trail().collect();
            canvas.polyline(&trail, 1.5, faded(colour, 0.55));
            if let Some((slot, _)) = fish.reference_state(fish.time()) {
                canvas.disc(slot, 3.0, faded(colour, 0.6));
            }
            let s = fish.state();
            let p = [s[X], s[Y]];
            if p.iter().all(|x| x.is_finite()) {
                canvas.ring(p, fish_safety * canvas.scale, 1.0, faded(colour, 0.3));
                let (sin, cos) = s[PSI].sin_cos();
                canvas.segment(p, [p[0] + 0.3 * cos, p[1] + 0.3 * sin], 3.0, colour);
                canvas.disc(p, 5.0, colour);
            }
        }
        Ok(canvas)
    }
}
