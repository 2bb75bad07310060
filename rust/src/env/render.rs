//! A small software rasteriser for `render_mode="rgb_array"`: no display, no extra dependency.

use crate::model::{State, PSI, X, Y};
use crate::overlay::Overlay;
use crate::scenario::Scenario;
use crate::water::Water;

/// An RGB image, row-major, 3 bytes per pixel, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height * width * 3` bytes.
    pub pixels: Vec<u8>,
    // World-to-pixel transform: px = (x - x0) * scale, py = (y1 - y) * scale.
    x0: f64,
    y1: f64,
    pub(crate) scale: f64,
}

pub(crate) const BACKGROUND: [u8; 3] = [250, 250, 252];
pub(crate) const PATH: [u8; 3] = [150, 150, 160];
pub(crate) const TRAIL: [u8; 3] = [30, 110, 220];
pub(crate) const OBSTACLE: [u8; 3] = [60, 60, 60];
pub(crate) const SAFETY: [u8; 3] = [240, 150, 40];
pub(crate) const FISH: [u8; 3] = [220, 40, 40];
pub(crate) const REFERENCE: [u8; 3] = [40, 170, 80];
const CURRENT: [u8; 3] = [150, 195, 235];
const OBSTACLE_TRAIL: [u8; 3] = [170, 170, 175];
pub(crate) const SENSING: [u8; 3] = [215, 200, 235];
/// A moving obstacle's drawn trail: where it was over the last 2 s, every 0.1 s.
const OBSTACLE_TRAIL_STEP: f64 = 0.1;
const OBSTACLE_TRAIL_POINTS: usize = 21;

/// Arrows of the current field across the scene, on a grid of about `ARROWS` per side.
const ARROWS: f64 = 14.0;

impl Canvas {
    pub(crate) fn new(width: usize, height: usize, bounds: [f64; 4]) -> Self {
        let [xmin, xmax, ymin, ymax] = bounds;
        let scale = (width as f64 / (xmax - xmin)).min(height as f64 / (ymax - ymin));
        // Centre the scene in the canvas.
        let x0 = xmin - 0.5 * (width as f64 / scale - (xmax - xmin));
        let y1 = ymax + 0.5 * (height as f64 / scale - (ymax - ymin));
        let mut pixels = vec![0u8; width * height * 3];
        for px in pixels.chunks_exact_mut(3) {
            px.copy_from_slice(&BACKGROUND);
        }
        Canvas { width, height, pixels, x0, y1, scale }
    }

    pub(crate) fn to_pixel(&self, p: [f64; 2]) -> (f64, f64) {
        ((p[0] - self.x0) * self.scale, (self.y1 - p[1]) * self.scale)
    }

    /// Paints every pixel whose centre satisfies `inside(px, py)` in the pixel box given.
    fn fill(
        &mut self,
        bbox: (f64, f64, f64, f64),
        color: [u8; 3],
        inside: impl Fn(f64, f64) -> bool,
    ) {
        let (x_lo, x_hi, y_lo, y_hi) = bbox;
        let clamp = |v: f64, n: usize| v.max(0.0).min(n as f64) as usize;
        for row in clamp(y_lo.floor(), self.height)..clamp(y_hi.ceil() + 1.0, self.height) {
            for col in clamp(x_lo.floor(), self.width)..clamp(x_hi.ceil() + 1.0, self.width) {
                if inside(col as f64 + 0.5, row as f64 + 0.5) {
                    let i = 3 * (row * self.width + col);
                    self.pixels[i..i + 3].copy_from_slice(&color);
                }
            }
        }
    }

    pub(crate) fn disc(&mut self, centre: [f64; 2], radius_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let r = radius_px.max(0.5);
        self.fill((cx - r, cx + r, cy - r, cy + r), color, |x, y| (x - cx).hypot(y - cy) <= r);
    }

    pub(crate) fn ring(&mut self, centre: [f64; 2], radius_px: f64, width_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let (r, w) = (radius_px, 0.5 * width_px);
        self.fill((cx - r - w, cx + r + w, cy - r - w, cy + r + w), color, |x, y| {
            ((x - cx).hypot(y - cy) - r).abs() <= w
        });
    }

    pub(crate) fn segment(&mut self, a: [f64; 2], b: [f64; 2], width_px: f64, color: [u8; 3]) {
        let (ax, ay) = self.to_pixel(a);
        let (bx, by) = self.to_pixel(b);
        let w = 0.5 * width_px;
        let (dx, dy) = (bx - ax, by - ay);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        self.fill(
            (ax.min(bx) - w, ax.max(bx) + w, ay.min(by) - w, ay.max(by) + w),
            color,
            |x, y| {
                let t = (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0);
                (x - ax - t * dx).hypot(y - ay - t * dy) <= w
            },
        );
    }

    /// An arrow from `tail` along `vector` (m), with a head of two short strokes.
    fn arrow(&mut self, tail: [f64; 2], vector: [f64; 2], color: [u8; 3]) {
        let tip = [tail[0] + vector[0], tail[1] + vector[1]];
        self.segment(tail, tip, 1.5, color);
        let length = vector[0].hypot(vector[1]);
        if length * self.scale < 3.0 {
            return;
        }
        let head = 0.3 * length;
        let (ux, uy) = (vector[0] / length, vector[1] / length);
        for side in [-1.0, 1.0] {
            // Strokes at ±30° back from the tip.
            let (c, s) = (0.866, 0.5 * side);
            let back = [-(ux * c - uy * s) * head, -(uy * c + ux * s) * head];
            self.segment(tip, [tip[0] + back[0], tip[1] + back[1]], 1.5, color);
        }
    }

    /// The current field on a grid over the canvas: each arrow's length is its speed over
    /// the largest speed on the grid times 0.8 grid spacings, so the field's shape shows at
    /// any strength.
    pub(crate) fn current_field(&mut self, water: &Water) {
        let (w, h) = (self.width as f64 / self.scale, self.height as f64 / self.scale);
        let spacing = w.max(h) / ARROWS;
        let (nx, ny) = ((w / spacing).floor() as usize, (h / spacing).floor() as usize);
        let (x0, y0) = (self.x0, self.y1 - h);
        let at =
            |i: usize, j: usize| [x0 + (i as f64 + 0.5) * spacing, y0 + (j as f64 + 0.5) * spacing];
        let mut fastest = 0.0f64;
        for i in 0..nx {
            for j in 0..ny {
                let c = water.current_at(at(i, j));
                fastest = fastest.max(c[0].hypot(c[1]));
            }
        }
        if !(fastest > 1e-9 && fastest.is_finite()) {
            return;
        }
        let k = 0.8 * spacing / fastest;
        for i in 0..nx {
            for j in 0..ny {
                let p = at(i, j);
                let c = water.current_at(p);
                let v = [k * c[0], k * c[1]];
                self.arrow([p[0] - 0.5 * v[0], p[1] - 0.5 * v[1]], v, CURRENT);
            }
        }
    }

    pub(crate) fn polyline(&mut self, points: &[[f64; 2]], width_px: f64, color: [u8; 3]) {
        for pair in points.windows(2) {
            self.segment(pair[0], pair[1], width_px, color);
        }
    }
}

/// Draws the current field (arrows, when the water has a current), the path, obstacles with
/// their safety circles (a moving one with its last 2 s as a trail), the trail, the
/// reference point, the fish and its sensing range (if limited), at time `time`. The view
/// frames the path, the obstacles at rest and the fish, so it stays put while obstacles move.
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw(
    scenario: &Scenario,
    water: &Water,
    state: &State,
    time: f64,
    reference: [f64; 2],
    trail: &[[f64; 2]],
    width: usize,
    height: usize,
) -> Canvas {
    let mut bounds = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    let mut grow = |p: [f64; 2], margin: f64| {
        bounds[0] = bounds[0].min(p[0] - margin);
        bounds[1] = bounds[1].max(p[0] + margin);
        bounds[2] = bounds[2].min(p[1] - margin);
        bounds[3] = bounds[3].max(p[1] + margin);
    };
    let path: Vec<[f64; 2]> = scenario.path.positions().collect();
    for &p in &path {
        grow(p, 0.5);
    }
    let safety = scenario.config.safety_distance;
    let moves = |i: usize| scenario.moving.iter().any(|m| m.index == i);
    for (i, o) in scenario.obstacles.iter().enumerate() {
        if !moves(i) {
            grow(o.centre, o.radius.max(safety) + 0.2);
        }
    }
    let fish = [state[X], state[Y]];
    if fish.iter().all(|x| x.is_finite()) {
        grow(fish, 0.5);
    }
    let mut canvas = Canvas::new(width, height, bounds);
    if water.has_current() {
        canvas.current_field(water);
    }
    let stride = (path.len() / 2000).max(1);
    let thinned: Vec<[f64; 2]> =
        path.iter().step_by(stride).copied().chain(path.last().copied()).collect();
    canvas.polyline(&thinned, 2.0, PATH);
    for m in &scenario.moving {
        let past = (0..OBSTACLE_TRAIL_POINTS)
            .map(|j| time - j as f64 * OBSTACLE_TRAIL_STEP)
            .take_while(|t| *t >= 0.0)
            .map(|t| m.motion.at(m.start, t).0);
        canvas.polyline(&past.collect::<Vec<_>>(), 2.0, OBSTACLE_TRAIL);
    }
    if let (Some(range), true) = (scenario.config.sensing_range, fish.iter().all(|x| x.is_finite()))
    {
        canvas.ring(fish, range * canvas.scale, 1.0, SENSING);
    }
    for o in &scenario.obstacles {
        canvas.ring(o.centre, safety * canvas.scale, 1.5, SAFETY);
        canvas.disc(o.centre, o.radius * canvas.scale, OBSTACLE);
    }
    canvas.polyline(trail, 2.0, TRAIL);
    canvas.fish(state, reference, true);
    canvas
}

/// An agent's plan: bold, with a dot at each point; its ringed obstacles and markers alike.
pub const PLAN_COLOUR: [u8; 3] = [150, 20, 200];
/// The candidates under a plan, thin and faded.
pub const CANDIDATE_COLOUR: [u8; 3] = [234, 216, 244];

impl Canvas {
    /// The reference point and the fish (its heading as a nose; `nose` false: the body
    /// alone, as drawn again over an overlay), on top.
    pub(crate) fn fish(&mut self, state: &State, reference: [f64; 2], nose: bool) {
        self.disc(reference, 4.0, REFERENCE);
        let fish = [state[X], state[Y]];
        if fish.iter().all(|x| x.is_finite()) {
            if nose {
                let (s, c) = state[PSI].sin_cos();
                let tip = [fish[0] + 0.35 * c, fish[1] + 0.35 * s];
                self.segment(fish, tip, 3.0, FISH);
            }
            self.disc(fish, 6.0, FISH);
        }
    }

    /// The pixel coordinates (column, row; fractional, the pixel centre at + 0.5) of the
    /// world point `p` (m) in this frame.
    pub fn pixel_of(&self, p: [f64; 2]) -> [f64; 2] {
        let (x, y) = self.to_pixel(p);
        [x, y]
    }

    /// Draws `overlay` over the scene (the fish's nose included), under the reference point
    /// and the fish's body (drawn again on top): the candidates (1 px, [`CANDIDATE_COLOUR`]), the
    /// highlighted obstacles (a 2 px ring 3 px outside each circle), the plans (2 px lines
    /// with a dot of radius 2.5 px at each point) and the markers (a 2 px ring of radius
    /// 6 px around a dot of radius 2 px), all but the candidates in [`PLAN_COLOUR`].
    pub(crate) fn draw_overlay(&mut self, overlay: &Overlay) {
        for line in &overlay.candidates {
            self.polyline(line, 1.0, CANDIDATE_COLOUR);
        }
        for &[x, y, radius] in &overlay.highlighted {
            self.ring([x, y], radius * self.scale + 3.0, 2.0, PLAN_COLOUR);
        }
        for line in &overlay.plans {
            self.polyline(line, 2.0, PLAN_COLOUR);
            for &p in line {
                self.disc(p, 2.5, PLAN_COLOUR);
            }
        }
        for &p in &overlay.markers {
            self.ring(p, 6.0, 2.0, PLAN_COLOUR);
            self.disc(p, 2.0, PLAN_COLOUR);
        }
    }
}
