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
pub(crate) mod tests {
    use super::*;
    use std::cell::Cell;

    thread_local! {
        /// Pixels whose centre a shape tested, on this thread (the drawing's work).
        pub(crate) static EXAMINED: Cell<u64> = const { Cell::new(0) };
    }

    fn examined() -> u64 {
        EXAMINED.with(|n| n.replace(0))
    }

    /// A 480 × 480 canvas over [0, 48] m², 10 px per metre.
    fn canvas() -> Canvas {
        Canvas::new(480, 480, [0.0, 48.0, 0.0, 48.0])
    }

    /// The old rasteriser: `inside` tested at every pixel of the canvas.
    fn brute(c: &mut Canvas, color: [u8; 3], inside: impl Fn(f64, f64) -> bool) {
        let (w, h) = (c.width, c.height);
        for row in 0..h {
            for col in 0..w {
                if inside(col as f64 + 0.5, row as f64 + 0.5) {
                    let i = 3 * (row * w + col);
                    c.pixels[i..i + 3].copy_from_slice(&color);
                }
            }
        }
    }

    /// A small deterministic generator (xorshift), uniform in [lo, hi).
    struct Draw(u64);
    impl Draw {
        fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn overlay_segments_and_rings_paint_the_pixels_a_full_scan_paints() {
        let mut draw = Draw(0x9E37_79B9_7F4A_7C15);
        for k in 0..400 {
            // Ends on, near and far off the canvas (some beyond it on both sides).
            let spread = [5.0, 60.0, 500.0][k % 3];
            let p = |d: &mut Draw| [d.next(-spread, 48.0 + spread), d.next(-spread, 48.0 + spread)];
            let (a, b) = (p(&mut draw), p(&mut draw));
            let a = if k % 7 == 0 { [b[0], a[1]] } else { a }; // vertical
            let a = if k % 11 == 0 { [a[0], b[1]] } else { a }; // horizontal
            let width = [1.0, 1.5, 2.0, 3.0][k % 4];
            let (mut fast, mut full) = (canvas(), canvas());
            fast.segment(a, b, width, PLAN_COLOUR);
            let ((ax, ay), (bx, by)) = (full.to_pixel(a), full.to_pixel(b));
            let (dx, dy, w) = (bx - ax, by - ay, 0.5 * width);
            let len2 = (dx * dx + dy * dy).max(1e-12);
            brute(&mut full, PLAN_COLOUR, |x, y| {
                let t = (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0);
                (x - ax - t * dx).hypot(y - ay - t * dy) <= w
            });
            assert!(fast.pixels == full.pixels, "segment {a:?} {b:?} width {width}");

            let centre = p(&mut draw);
            let radius = [0.3, 4.0, 30.0, 80.0, 2000.0][k % 5] * draw.next(0.5, 1.5);
            let (mut fast, mut full) = (canvas(), canvas());
            fast.ring(centre, radius * fast.scale, width, PLAN_COLOUR);
            let (cx, cy) = full.to_pixel(centre);
            let r = radius * full.scale;
            brute(&mut full, PLAN_COLOUR, |x, y| ((x - cx).hypot(y - cy) - r).abs() <= w);
            assert!(fast.pixels == full.pixels, "ring {centre:?} {radius} width {width}");

            let (mut fast, mut full) = (canvas(), canvas());
            let r = [0.2, 2.5, 6.0, 40.0][k % 4];
            fast.disc(centre, r, PLAN_COLOUR);
            let r = r.max(0.5);
            brute(&mut full, PLAN_COLOUR, |x, y| (x - cx).hypot(y - cy) <= r);
            assert!(fast.pixels == full.pixels, "disc {centre:?} {r}");
        }
    }

    #[test]
    fn overlay_drawing_work_is_bounded_by_the_pixels_a_shape_covers() {
        let mut c = canvas();
        examined();
        // Corner to corner: a 680 px line, 2 px wide, among 230,400 pixels.
        c.segment([0.0, 0.0], [48.0, 48.0], 2.0, PLAN_COLOUR);
        let n = examined();
        assert!(n < 480 * 10, "{n} pixels examined for one diagonal");
        // Off the canvas, across all its rows; a ring round the whole canvas; one beside it.
        c.segment([-3.0, -100.0], [-2.0, 200.0], 2.0, PLAN_COLOUR);
        c.ring([24.0, 24.0], 1000.0 * c.scale, 2.0, PLAN_COLOUR);
        c.ring([-500.0, 24.0], 400.0 * c.scale, 2.0, PLAN_COLOUR);
        assert_eq!(examined(), 0);
        // 100,000 points at random over the scene: the full-canvas scan per segment examined
        // about a third of the canvas each (~8e9 in all); now about 10 pixels per pixel of
        // length (each row's span plus its margins).
        let mut draw = Draw(7);
        let points: Vec<[f64; 2]> =
            (0..100_000).map(|_| [draw.next(-10.0, 58.0), draw.next(-10.0, 58.0)]).collect();
        let length: f64 = points
            .windows(2)
            .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]) * c.scale + 4.0)
            .sum();
        c.polyline(&points, 2.0, PLAN_COLOUR);
        let n = examined();
        assert!((n as f64) < 10.0 * length, "{n} pixels examined for {length:.0} px of lines");
        let overlay = Overlay {
            plans: vec![points[..50_000].to_vec()],
            candidates: vec![points[50_000..].to_vec()],
            ..Overlay::default()
        };
        canvas().draw_overlay(&overlay);
        let n = examined();
        assert!((n as f64) < 10.0 * length + 100.0 * 100_000.0, "{n} examined for the overlay");
    }
}
