//! The rasteriser against a full scan of the canvas, and its work counted.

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
fn overlay_capsules_and_dots_paint_what_segments_and_discs_do_but_at_the_edge() {
    let mut draw = Draw(12345);
    for k in 0..400 {
        let spread = [5.0, 60.0, 500.0][k % 3];
        let p = |d: &mut Draw| [d.next(-spread, 48.0 + spread), d.next(-spread, 48.0 + spread)];
        let (a, b) = (p(&mut draw), p(&mut draw));
        let a = if k % 7 == 0 { [b[0], a[1]] } else { a };
        let a = if k % 11 == 0 { [a[0], b[1]] } else { a };
        let b = if k % 13 == 0 { a } else { b }; // a point
        let width = [1.0, 2.0, 3.0][k % 3];
        let (mut fast, mut exact) = (canvas(), canvas());
        fast.capsule(a, b, width, PLAN_COLOUR);
        exact.segment(a, b, width, PLAN_COLOUR);
        let ((ax, ay), (bx, by)) = (exact.to_pixel(a), exact.to_pixel(b));
        let (dx, dy) = (bx - ax, by - ay);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        for (i, (f, e)) in fast.pixels.chunks(3).zip(exact.pixels.chunks(3)).enumerate() {
            if f != e {
                let (x, y) = ((i % 480) as f64 + 0.5, (i / 480) as f64 + 0.5);
                let t = (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0);
                let d = (x - ax - t * dx).hypot(y - ay - t * dy);
                assert!((d - 0.5 * width).abs() < 1e-9, "{a:?} {b:?} {width}: {x} {y} {d}");
            }
        }
        let r = [2.0, 2.5, 7.3][k % 3];
        let (mut fast, mut exact) = (canvas(), canvas());
        fast.dot(a, r, PLAN_COLOUR);
        exact.disc(a, r, PLAN_COLOUR);
        assert!(fast.pixels == exact.pixels, "dot {a:?} {r}");
        let (mut fast, mut exact) = (canvas(), canvas());
        fast.band(a, r, width, PLAN_COLOUR);
        exact.ring(a, r, width, PLAN_COLOUR);
        assert!(fast.pixels == exact.pixels, "band {a:?} {r} {width}");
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
