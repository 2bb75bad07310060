//! A small software rasteriser for `render_mode="rgb_array"`: no display, no extra dependency.

use std::cmp::Ordering;
use std::ops::Range;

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

    /// The rows and columns of the pixel box given, clamped to the canvas: the pixels a
    /// shape in that box may paint.
    fn clamped(&self, bbox: (f64, f64, f64, f64)) -> (Range<usize>, Range<usize>) {
        let (x_lo, x_hi, y_lo, y_hi) = bbox;
        let clamp = |v: f64, n: usize| v.max(0.0).min(n as f64) as usize;
        let rows = clamp(y_lo.floor(), self.height)..clamp(y_hi.ceil() + 1.0, self.height);
        let cols = clamp(x_lo.floor(), self.width)..clamp(x_hi.ceil() + 1.0, self.width);
        (rows, cols)
    }

    /// Paints the pixels of `cols` in `row` whose centre satisfies `inside(px, py)`.
    fn paint_run(
        &mut self,
        row: usize,
        cols: Range<usize>,
        color: [u8; 3],
        inside: &impl Fn(f64, f64) -> bool,
    ) {
        #[cfg(test)]
        tests::EXAMINED.with(|n| n.set(n.get() + cols.len() as u64));
        let y = row as f64 + 0.5;
        for col in cols {
            if inside(col as f64 + 0.5, y) {
                let i = 3 * (row * self.width + col);
                self.pixels[i..i + 3].copy_from_slice(&color);
            }
        }
    }

    /// Paints every pixel whose centre satisfies `inside(px, py)` in the pixel box given
    /// (for a shape that fills most of its box: a disc).
    fn fill(
        &mut self,
        bbox: (f64, f64, f64, f64),
        color: [u8; 3],
        inside: impl Fn(f64, f64) -> bool,
    ) {
        let (rows, cols) = self.clamped(bbox);
        for row in rows {
            self.paint_run(row, cols.clone(), color, &inside);
        }
    }

    /// [`Canvas::fill`] for a thin shape: in each row of the box only the columns of the
    /// (at most two) x-intervals `spans(row centre)` gives, which must hold every pixel
    /// centre of that row satisfying `inside`; the same pixels painted, the work
    /// proportional to the pixels in the spans, not the box.
    fn fill_spans(
        &mut self,
        bbox: (f64, f64, f64, f64),
        rows: Range<usize>,
        color: [u8; 3],
        spans: impl Fn(f64) -> [(f64, f64); 2],
        inside: impl Fn(f64, f64) -> bool,
    ) {
        let (box_rows, box_cols) = self.clamped(bbox);
        let rows = rows.start.max(box_rows.start)..rows.end.min(box_rows.end);
        let clamp = |v: f64| v.max(box_cols.start as f64).min(box_cols.end as f64) as usize;
        for row in rows {
            for (lo, hi) in spans(row as f64 + 0.5) {
                // The columns whose centre (col + 0.5) lies in [lo, hi].
                let cols = clamp((lo - 0.5).ceil())..clamp((hi - 0.5).floor() + 1.0);
                self.paint_run(row, cols, color, &inside);
            }
        }
    }

    pub(crate) fn disc(&mut self, centre: [f64; 2], radius_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let r = radius_px.max(0.5);
        self.fill((cx - r, cx + r, cy - r, cy + r), color, |x, y| {
            within(x - cx, y - cy, |d| d <= r)
        });
    }

    pub(crate) fn ring(&mut self, centre: [f64; 2], radius_px: f64, width_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let (r, w) = (radius_px, 0.5 * width_px);
        // Nothing to paint where the band misses the canvas, or the canvas lies in its hole.
        let (w_px, h_px) = (self.width as f64, self.height as f64);
        let nearest = (cx - cx.clamp(0.0, w_px)).hypot(cy - cy.clamp(0.0, h_px));
        let farthest = cx.abs().max((cx - w_px).abs()).hypot(cy.abs().max((cy - h_px).abs()));
        if !(nearest <= r + w + 2.0 && farthest >= r - w - 2.0) {
            return;
        }
        // Each row's pixels of the band, with a quarter pixel of margin (for rounding):
        // |x - cx| within [sqrt(inner² - dy²), sqrt(outer² - dy²)].
        let (outer, inner) = (r + w + 0.25, r - w - 0.25);
        let spans = |y: f64| {
            let dy = y - cy;
            let reach = outer * outer - dy * dy;
            if empty(0.0, reach) {
                return [(1.0, 0.0); 2];
            }
            let xo = reach.sqrt();
            let hole = inner * inner - dy * dy;
            if inner > 0.0 && hole > 0.0 {
                let xi = hole.sqrt();
                [(cx - xo, cx - xi), (cx + xi, cx + xo)]
            } else {
                [(cx - xo, cx + xo), (1.0, 0.0)]
            }
        };
        self.fill_spans(
            (cx - r - w, cx + r + w, cy - r - w, cy + r + w),
            0..self.height,
            color,
            spans,
            |x, y| within(x - cx, y - cy, |d| (d - r).abs() <= w),
        );
    }

    pub(crate) fn segment(&mut self, a: [f64; 2], b: [f64; 2], width_px: f64, color: [u8; 3]) {
        let (ax, ay) = self.to_pixel(a);
        let (bx, by) = self.to_pixel(b);
        let w = 0.5 * width_px;
        let (dx, dy) = (bx - ax, by - ay);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        // A pixel within w of the segment is within w of a point a + t (b - a) in x and in
        // y; `m` adds a quarter pixel of margin (for rounding). First the t where that point
        // can reach the canvas in x (its rows), then, per row, the t where it can in y (its
        // columns).
        let m = w + 0.25;
        let ts = |lo: f64, hi: f64, a: f64, d: f64| -> (f64, f64) {
            if d == 0.0 {
                return if a >= lo && a <= hi { (0.0, 1.0) } else { (1.0, 0.0) };
            }
            let (t1, t2) = ((lo - a) / d, (hi - a) / d);
            (t1.min(t2).max(0.0), t1.max(t2).min(1.0))
        };
        let (t0, t1) = ts(-m - 1.0, self.width as f64 + m + 1.0, ax, dx);
        if empty(t0, t1) {
            return;
        }
        let (y0, y1) = (ay + t0 * dy, ay + t1 * dy);
        let rows = self.clamped((0.0, 0.0, y0.min(y1) - m - 1.0, y0.max(y1) + m + 1.0)).0;
        let spans = |y: f64| {
            let (s0, s1) = ts(y - m, y + m, ay, dy);
            let (s0, s1) = (s0.max(t0), s1.min(t1));
            if empty(s0, s1) {
                return [(1.0, 0.0); 2];
            }
            let (x0, x1) = (ax + s0 * dx, ax + s1 * dx);
            [(x0.min(x1) - m, x0.max(x1) + m), (1.0, 0.0)]
        };
        self.fill_spans(
            (ax.min(bx) - w, ax.max(bx) + w, ay.min(by) - w, ay.max(by) + w),
            rows,
            color,
            spans,
            |x, y| {
                let t = (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0);
                within(x - ax - t * dx, y - ay - t * dy, |d| d <= w)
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

    /// Paints, in each of `rows`, the pixels whose centre lies in one of the (at most two)
    /// x-intervals `spans(row centre)` (none where one is empty), testing no pixel.
    fn fill_exact_spans(
        &mut self,
        rows: Range<usize>,
        color: [u8; 3],
        spans: impl Fn(f64) -> [(f64, f64); 2],
    ) {
        let clamp = |v: f64| v.max(0.0).min(self.width as f64) as usize;
        for row in rows {
            for (lo, hi) in spans(row as f64 + 0.5) {
                let cols = clamp((lo - 0.5).ceil())..clamp((hi - 0.5).floor() + 1.0);
                if cols.is_empty() {
                    continue;
                }
                #[cfg(test)]
                tests::EXAMINED.with(|n| n.set(n.get() + cols.len() as u64));
                let start = 3 * (row * self.width);
                let run = &mut self.pixels[start + 3 * cols.start..start + 3 * cols.end];
                for px in run.chunks_exact_mut(3) {
                    px.copy_from_slice(&color);
                }
            }
        }
    }

    /// An overlay's line: the pixels whose centre lies within `width_px / 2` of the segment
    /// (as [`Canvas::segment`] paints, up to rounding at the edge), each row's span computed,
    /// not searched: work proportional to the rows and pixels it covers on the canvas.
    pub(crate) fn capsule(&mut self, a: [f64; 2], b: [f64; 2], width_px: f64, color: [u8; 3]) {
        let (ax, ay) = self.to_pixel(a);
        let (bx, by) = self.to_pixel(b);
        let w = 0.5 * width_px;
        let (dx, dy) = (bx - ax, by - ay);
        // The rows the segment can reach within the canvas's columns (as `segment`).
        let (t0, t1) = interval_of(-w - 1.0, self.width as f64 + w + 1.0, ax, dx);
        let (t0, t1) = (t0.max(0.0), t1.min(1.0));
        if empty(t0, t1) {
            return;
        }
        let (y0, y1) = (ay + t0 * dy, ay + t1 * dy);
        let rows = self.clamped((0.0, 0.0, y0.min(y1) - w - 1.0, y0.max(y1) + w + 1.0)).0;
        let len = dx.hypot(dy);
        // The capsule is the union of the discs of radius w at both ends and the rectangle
        // between them; on one row each is an interval, and their union (convex) is one.
        // The rectangle's, with e = y - ay: along, (x - ax) dx in [-e dy, len² - e dy], so
        // x - ax in e (-dy / dx) + [0, len² / dx] (sorted); across, (x - ax) dy in
        // e dx ± w len, so x - ax in e (dx / dy) ± w len / |dy|; where dx or dy is 0, a
        // condition on e alone.
        let disc = |cx: f64, cy: f64, y: f64| {
            let h2 = w * w - (y - cy) * (y - cy);
            if h2 >= 0.0 {
                let h = h2.sqrt();
                (cx - h, cx + h)
            } else {
                (f64::INFINITY, f64::NEG_INFINITY)
            }
        };
        const ALL: (f64, f64) = (f64::NEG_INFINITY, f64::INFINITY);
        const NONE: (f64, f64) = (1.0, 0.0);
        let (k_along, c_along) = (-dy / dx, len * len / dx);
        let along = |e: f64| match dx == 0.0 {
            true if -e * dy <= 0.0 && 0.0 <= len * len - e * dy => ALL,
            true => NONE,
            false => (e * k_along + c_along.min(0.0), e * k_along + c_along.max(0.0)),
        };
        let (k_across, c_across) = (dx / dy, w * len / dy.abs());
        let across = |e: f64| match dy == 0.0 {
            true if (e * dx).abs() <= w * len => ALL,
            true => NONE,
            false => (e * k_across - c_across, e * k_across + c_across),
        };
        let spans = |y: f64| {
            let (a_lo, a_hi) = disc(ax, ay, y);
            let (b_lo, b_hi) = disc(bx, by, y);
            let (mut lo, mut hi) = (a_lo.min(b_lo), a_hi.max(b_hi));
            if len > 1e-9 {
                let ((p0, p1), (q0, q1)) = (along(y - ay), across(y - ay));
                let (r0, r1) = (p0.max(q0), p1.min(q1));
                if !empty(r0, r1) {
                    (lo, hi) = (lo.min(ax + r0), hi.max(ax + r1));
                }
            }
            [(lo, hi), NONE]
        };
        self.fill_exact_spans(rows, color, spans);
    }

    /// An overlay's dot: the pixels whose centre lies within `radius_px` of `centre`, each
    /// row's span computed.
    pub(crate) fn dot(&mut self, centre: [f64; 2], radius_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let r = radius_px;
        let rows = self.clamped((0.0, 0.0, cy - r, cy + r)).0;
        self.fill_exact_spans(rows, color, |y| {
            let h2 = r * r - (y - cy) * (y - cy);
            let h = if h2 >= 0.0 { h2.sqrt() } else { f64::NEG_INFINITY };
            [(cx - h, cx + h), (1.0, 0.0)]
        });
    }

    /// An overlay's ring (a marker's): the pixels whose centre lies within `width_px / 2` of
    /// the circle of radius `radius_px` round `centre`, each row's spans computed.
    pub(crate) fn band(&mut self, centre: [f64; 2], radius_px: f64, width_px: f64, color: [u8; 3]) {
        let (cx, cy) = self.to_pixel(centre);
        let (outer, inner) = (radius_px + 0.5 * width_px, radius_px - 0.5 * width_px);
        let rows = self.clamped((0.0, 0.0, cy - outer, cy + outer)).0;
        self.fill_exact_spans(rows, color, |y| {
            let e2 = (y - cy) * (y - cy);
            let (o2, i2) = (outer * outer - e2, inner * inner - e2);
            if o2 < 0.0 {
                return [(1.0, 0.0); 2];
            }
            let xo = o2.sqrt();
            if inner > 0.0 && i2 > 0.0 {
                let xi = i2.sqrt();
                [(cx - xo, cx - xi), (cx + xi, cx + xo)]
            } else {
                [(cx - xo, cx + xo), (1.0, 0.0)]
            }
        });
    }
}

/// The x (not clamped to [0, 1]) where `a + x d` lies in [lo, hi]: all (-inf, inf) where
/// d = 0 and a does, none (an empty interval) where it does not.
fn interval_of(lo: f64, hi: f64, a: f64, d: f64) -> (f64, f64) {
    if d == 0.0 {
        return if a >= lo && a <= hi { (f64::NEG_INFINITY, f64::INFINITY) } else { (1.0, 0.0) };
    }
    let (t1, t2) = ((lo - a) / d, (hi - a) / d);
    (t1.min(t2), t1.max(t2))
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
    /// 6 px around a dot of radius 2 px), all but the candidates in [`PLAN_COLOUR`]. Each
    /// line, dot and ring is filled row by row over its span ([`Canvas::capsule`],
    /// [`Canvas::dot`], [`Canvas::band`]), clipped to the canvas: the work is proportional
    /// to the rows and pixels the overlay covers, at most the canvas's rows per shape plus
    /// the pixels it paints.
    pub(crate) fn draw_overlay(&mut self, overlay: &Overlay) {
        for line in &overlay.candidates {
            self.overlay_line(line, 1.0, CANDIDATE_COLOUR);
        }
        for &[x, y, radius] in &overlay.highlighted {
            self.ring([x, y], radius * self.scale + 3.0, 2.0, PLAN_COLOUR);
        }
        for line in &overlay.plans {
            self.overlay_line(line, 2.0, PLAN_COLOUR);
            for &p in line {
                self.dot(p, 2.5, PLAN_COLOUR);
            }
        }
        for &p in &overlay.markers {
            self.band(p, 6.0, 2.0, PLAN_COLOUR);
            self.dot(p, 2.0, PLAN_COLOUR);
        }
    }

    /// An overlay's polyline: [`Canvas::capsule`] per segment.
    fn overlay_line(&mut self, points: &[[f64; 2]], width_px: f64, color: [u8; 3]) {
        for pair in points.windows(2) {
            self.capsule(pair[0], pair[1], width_px, color);
        }
    }
}

/// Whether [lo, hi] holds nothing (NaN included).
fn empty(lo: f64, hi: f64) -> bool {
    !matches!(lo.partial_cmp(&hi), Some(Ordering::Less | Ordering::Equal))
}

/// `test(ex.hypot(ey))`, for a test that holds on one interval of distances at least 0.5 px
/// wide (a disc's, a ring's, a line's): the same answer, without `hypot` where the distance is
/// clearly on one side. Below 1e9 px, `sqrt(ex² + ey²)` is within a few ulps (< 1e-6 px) of
/// `hypot`, so where the test agrees `tol` either side of it (at most 0.1 px) it agrees at
/// `hypot` too.
#[inline]
fn within(ex: f64, ey: f64, test: impl Fn(f64) -> bool) -> bool {
    let s = ex * ex + ey * ey;
    if s < 1e18 {
        let d = s.sqrt();
        let tol = 1e-10 * (1.0 + d);
        let (near, far) = (test(d - tol), test(d + tol));
        if near == far {
            return near;
        }
    }
    test(ex.hypot(ey))
}

#[cfg(test)]
pub(crate) mod tests;
