//! Integration tests of `fishenv_core::path`: presets, splines, projection, random tracks,
//! timing.
//!
//! Measured values of the presets (printed by `preset_summary`, `--nocapture`):
//! S-curve length 13.778 m, max |curvature| 2.658 1/m (samples; 2.659 analytic); cloverleaf
//! length 48.442 m, max |curvature| 1.000 1/m; circle (5,5) r = 3 length 18.850 m (6 pi),
//! curvature 1/3 1/m.

use fishenv_core::path::*;
use fishenv_core::Error;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::OnceLock;

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn field_of(e: &Error) -> &str {
    match e {
        Error::InvalidConfig { field, .. } => field,
        Error::InvalidArgument { argument, .. } => argument,
        Error::InvalidState { .. } | Error::OutOfMemory { .. } => "",
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    if d > PI {
        2.0 * PI - d
    } else {
        d
    }
}

fn presets() -> &'static [(&'static str, Path)] {
    static P: OnceLock<Vec<(&'static str, Path)>> = OnceLock::new();
    P.get_or_init(|| {
        vec![
            ("s_curve", Path::s_curve()),
            ("cloverleaf", Path::cloverleaf()),
            ("circle", Path::circle([5.0, 5.0], 3.0).unwrap()),
            (
                "spline",
                Path::spline(&[[1.0, 1.0], [4.0, 2.0], [6.0, 6.0], [2.0, 8.0]], false).unwrap(),
            ),
            (
                "closed_spline",
                Path::spline(&[[2.0, 2.0], [8.0, 2.0], [8.0, 8.0], [2.0, 8.0]], true).unwrap(),
            ),
        ]
    })
}

fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let e = [b[0] - a[0], b[1] - a[1]];
    let l2 = e[0] * e[0] + e[1] * e[1];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * e[0], a[1] + t * e[1]])
}

/// Brute-force distance from `p` to the polyline through the samples whose arc lengths lie in
/// `[s_lo, s_hi]` (all of them for the full range).
fn brute_distance_window(path: &Path, p: [f64; 2], s_lo: f64, s_hi: f64) -> f64 {
    let pts: Vec<[f64; 2]> = path.positions().collect();
    let ds = path.spacing();
    pts.windows(2)
        .enumerate()
        .filter(|(i, _)| *i as f64 * ds >= s_lo && (*i + 1) as f64 * ds <= s_hi)
        .map(|(_, w)| point_segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Brute-force distance from `p` to the polyline through the samples.
fn brute_distance(path: &Path, p: [f64; 2]) -> f64 {
    brute_distance_window(path, p, f64::NEG_INFINITY, f64::INFINITY)
}

#[test]
fn preset_summary() {
    for (name, p) in presets() {
        println!(
            "{name}: length {:.4} m, spacing {:.5} m, {} segments, max |curvature| {:.4} 1/m, closed {}",
            p.length(),
            p.spacing(),
            p.n_segments(),
            p.max_curvature(),
            p.is_closed()
        );
        assert!(p.spacing() > 0.015 && p.spacing() < 0.025);
        assert_eq!(p.positions().count(), p.n_segments() + 1);
    }
}

#[test]
fn s_curve_preset() {
    let p = Path::s_curve();
    let s = p.start();
    assert!(dist(s.position, [0.0, 5.0]) < 1e-12);
    assert!((s.heading - PI / 2.0).abs() < 1e-9, "heading {}", s.heading);
    let e = p.end();
    assert!(dist(e.position, [10.0, 1.5]) < 1e-12);
    assert!(!p.is_closed());
    for q in p.positions() {
        assert!((0.0..=10.0).contains(&q[0]) && (0.0..=10.0).contains(&q[1]), "{q:?}");
    }
    // Length by an independent fine polyline of the formula.
    let n = 200_000;
    let c = |t: f64| {
        [
            10.0 * t - 10.0 / (2.0 * PI) * (2.0 * PI * t).sin(),
            5.0 - 3.5 * t + 2.0 * (2.0 * PI * t).sin(),
        ]
    };
    let len: f64 = (0..n).map(|k| dist(c(k as f64 / n as f64), c((k + 1) as f64 / n as f64))).sum();
    println!("s_curve length {} m (polyline check {len})", p.length());
    assert!((p.length() - len).abs() < 1e-6);
    // Clamping of open paths.
    assert_eq!(p.at(-3.0), p.start());
    assert_eq!(p.at(1e9), p.end());
    assert_eq!(p.at(f64::NAN), p.start());
    assert_eq!(p.at(f64::INFINITY), p.start());
}

#[test]
fn cloverleaf_preset() {
    let p = Path::cloverleaf();
    assert!(p.is_closed());
    let s = p.start();
    assert!(dist(s.position, [10.0, 5.0]) < 1e-12);
    assert!((s.heading - PI / 2.0).abs() < 1e-9);
    assert!(dist(p.end().position, [10.0, 5.0]) < 1e-12);
    let l = p.length();
    println!("cloverleaf length {l} m, max curvature {}", p.max_curvature());
    assert!((p.max_curvature() - 1.0).abs() < 1e-3);
    // Wrapping.
    for &s in &[0.0, 1.3, 17.0, l - 0.01] {
        let a = p.at(s);
        for b in [p.at(s + l), p.at(s - l), p.at(s + 3.0 * l)] {
            assert!(dist(a.position, b.position) < 1e-9);
            assert!(angle_diff(a.heading, b.heading) < 1e-9);
        }
    }
    assert!(dist(p.at(-1.0).position, p.at(l - 1.0).position) < 1e-9);
    // Centre crossings at L/8, 3L/8, 5L/8, 7L/8.
    for k in [1.0, 3.0, 5.0, 7.0] {
        assert!(dist(p.at(k * l / 8.0).position, [5.0, 5.0]) < 1e-4);
    }
    // Always turning left.
    assert!(p.positions().count() > 0);
    for i in 0..=p.n_segments() {
        assert!(p.at(i as f64 * p.spacing()).curvature > 0.19);
    }
}

#[test]
fn cloverleaf_projection_keeps_branch() {
    let p = Path::cloverleaf();
    let l = p.length();
    let branches: Vec<f64> = [1.0, 3.0, 5.0, 7.0].iter().map(|k| k * l / 8.0).collect();
    let positions = [[5.03, 4.98], [4.96, 5.02], [5.0, 5.05], [5.04, 5.04]];
    for &pos in &positions {
        let global = p.project(pos);
        for (b, &sb) in branches.iter().enumerate() {
            for hint in [sb - 0.3, sb + 0.3] {
                let pr = p.project_near(pos, hint);
                // Stays on branch b: within 0.5 m of the crossing on that branch, far from the others.
                let off = angle_diff(2.0 * PI * pr.s / l, 2.0 * PI * sb / l) * l / (2.0 * PI);
                assert!(off < 0.5, "pos {pos:?} branch {b} hint {hint}: s {}", pr.s);
                // Nearest point of that branch, by brute force over s in [sb - 1, sb + 1].
                let brute = brute_distance_window(&p, pos, sb - 1.0, sb + 1.0);
                assert!((pr.distance - brute).abs() < 1e-12, "{} vs {brute}", pr.distance);
                assert!(global.distance <= pr.distance + 1e-12);
            }
        }
    }
}

#[test]
fn circle_preset() {
    let r = 3.0;
    let p = Path::circle([5.0, 5.0], r).unwrap();
    assert!(p.is_closed());
    assert!((p.length() - 2.0 * PI * r).abs() / (2.0 * PI * r) < 1e-3);
    assert!((p.length() - 2.0 * PI * r).abs() < 1e-9);
    let s = p.start();
    assert!(dist(s.position, [8.0, 5.0]) < 1e-12);
    assert!((s.heading - PI / 2.0).abs() < 1e-9);
    for k in 0..1000 {
        let q = p.at(k as f64 * 0.0377 - 3.0);
        assert!((q.curvature - 1.0 / r).abs() < 1e-3 / r);
        // Polyline sag: r (1 - cos(ds / 2r)) ~ ds^2 / (8 r).
        let rr = dist(q.position, [5.0, 5.0]);
        assert!((rr - r).abs() < 2e-5, "{rr}");
    }
    let out = p.project([9.0, 5.0]);
    assert!((out.distance - 1.0).abs() < 1e-9);
    assert!((out.signed_distance + 1.0).abs() < 1e-9);
    assert!(out.s.abs() < 1e-9 || (out.s - p.length()).abs() < 1e-9);
    let inside = p.project([5.0, 7.0]);
    assert!((inside.distance - 1.0).abs() < 1e-4);
    assert!((inside.signed_distance - 1.0).abs() < 1e-4);
    assert!((inside.s - p.length() / 4.0).abs() < 1e-3);
    let near = p.project_near([9.0, 5.0], 1.0);
    assert!((near.signed_distance + 1.0).abs() < 1e-9);
    assert!(Path::circle([5.0, 5.0], 0.0).is_err_and(|e| field_of(&e) == "radius"));
    assert!(Path::circle([5.0, 5.0], f64::NAN).is_err_and(|e| field_of(&e) == "radius"));
    assert!(Path::circle([f64::INFINITY, 5.0], 1.0).is_err_and(|e| field_of(&e) == "centre"));
    assert_eq!(Path::circle_preset(), p);
}

#[test]
fn position_at_is_the_position_of_at() {
    for (name, path) in presets() {
        for k in -100..=1100 {
            let s = path.length() * k as f64 / 1000.0;
            assert_eq!(path.position_at(s), path.at(s).position, "{name} at {s}");
        }
    }
}

/// The projection's tangent is (cos, sin) of its heading to a few ulps, on every preset, on
/// random tracks, and on a coarse path whose samples turn by more than the series covers.
#[test]
fn projection_tangent_is_the_heading_cos_sin() {
    let coarse = Path::from_parametric(
        |t| ([t.cos(), t.sin()], [-t.sin(), t.cos()], [-t.cos(), -t.sin()]),
        0.0,
        2.0 * PI,
        true,
        0.3,
    )
    .unwrap();
    let mut paths: Vec<Path> = presets().iter().map(|(_, p)| p.clone()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..3 {
        paths.push(Path::random_track(&mut rng, &RandomTrackConfig::default()).unwrap());
    }
    paths.push(coarse);
    let mut worst: f64 = 0.0;
    for path in &paths {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for k in 0..4000 {
            let s = path.length() * k as f64 / 4000.0;
            let p = path.at(s).position;
            let offset = [rand::RngExt::random_range(&mut rng, -0.3..0.3), 0.1];
            let pr = path.project_near([p[0] + offset[0], p[1] + offset[1]], s);
            let (sin, cos) = pr.point.heading.sin_cos();
            worst = worst.max((pr.tangent[0] - cos).abs()).max((pr.tangent[1] - sin).abs());
        }
    }
    assert!(worst <= 1e-15, "tangent off its heading's (cos, sin) by {worst:e}");
}

#[test]
fn spline_through_waypoints() {
    let wps = [[0.0, 0.0], [2.0, 1.0], [3.0, 3.0], [1.0, 4.0], [-1.0, 2.5]];
    for closed in [false, true] {
        let p = Path::spline(&wps, closed).unwrap();
        assert_eq!(p.is_closed(), closed);
        for w in &wps {
            let pr = p.project(*w);
            assert!(pr.distance < 1e-4, "closed {closed}: {w:?} at {}", pr.distance);
        }
        assert!(dist(p.start().position, wps[0]) < 1e-12);
        if closed {
            assert!(dist(p.end().position, wps[0]) < 1e-12);
            // C1 across the seam.
            let a = p.at(p.length() - 1e-3);
            let b = p.at(1e-3);
            assert!(angle_diff(a.heading, b.heading) < 1e-2);
            assert!((a.curvature - b.curvature).abs() < 1e-2);
        } else {
            assert!(dist(p.end().position, wps[4]) < 1e-12);
            // Natural end conditions: zero curvature at the ends.
            assert!(p.start().curvature.abs() < 1e-9);
            assert!(p.end().curvature.abs() < 1e-9);
        }
    }
    // A closed list that repeats its first point is accepted.
    let mut rep = wps.to_vec();
    rep.push(wps[0]);
    assert_eq!(Path::spline(&rep, true).unwrap(), Path::spline(&wps, true).unwrap());
    // Two points: a straight segment.
    let line = Path::spline(&[[0.0, 0.0], [3.0, 4.0]], false).unwrap();
    assert!((line.length() - 5.0).abs() < 1e-9);
    assert!(line.max_curvature() < 1e-9);
}

#[test]
fn spline_errors_name_waypoints() {
    let cases: Vec<(Vec<[f64; 2]>, bool)> = vec![
        (vec![], false),
        (vec![[1.0, 1.0]], false),
        (vec![[0.0, 0.0], [1.0, 0.0]], true),
        (vec![[0.0, 0.0], [f64::NAN, 1.0], [2.0, 0.0]], false),
        (vec![[0.0, 0.0], [1.0, f64::INFINITY]], false),
        (vec![[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [2.0, 0.0]], false),
        (vec![[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [2.0, 0.0]], true),
        (vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]], true),
        (vec![[-1e308, 0.0], [1e308, 0.0]], false),
    ];
    for (w, closed) in cases {
        let e = Path::spline(&w, closed).unwrap_err();
        assert_eq!(field_of(&e), "waypoints", "{w:?}: {e}");
    }
    let e = Path::spline_with_spacing(&[[0.0, 0.0], [1.0, 0.0]], false, 0.0).unwrap_err();
    assert_eq!(field_of(&e), "spacing");
    let e = Path::spline_with_spacing(&[[0.0, 0.0], [1.0, 0.0]], false, 1e-12).unwrap_err();
    assert_eq!(field_of(&e), "spacing");
}

#[test]
fn from_parametric_errors() {
    let circle = |t: f64| ([t.cos(), t.sin()], [-t.sin(), t.cos()], [-t.cos(), -t.sin()]);
    let e = Path::from_parametric(circle, 0.0, PI, true, 0.02).unwrap_err();
    assert_eq!(field_of(&e), "closed");
    let e = Path::from_parametric(circle, 1.0, 1.0, false, 0.02).unwrap_err();
    assert_eq!(field_of(&e), "t1");
    let e = Path::from_parametric(circle, f64::NAN, 1.0, false, 0.02).unwrap_err();
    assert_eq!(field_of(&e), "t0");
    let e = Path::from_parametric(circle, 0.0, 1.0, false, -1.0).unwrap_err();
    assert_eq!(field_of(&e), "spacing");
    let e =
        Path::from_parametric(|_| ([f64::NAN, 0.0], [1.0, 0.0], [0.0, 0.0]), 0.0, 1.0, false, 0.02)
            .unwrap_err();
    assert_eq!(field_of(&e), "curve");
    let e = Path::from_parametric(|_| ([1.0, 0.0], [0.0, 0.0], [0.0, 0.0]), 0.0, 1.0, false, 0.02)
        .unwrap_err();
    assert_eq!(field_of(&e), "curve");
}

/// Stored (analytic) heading and curvature agree with finite differences of the samples.
#[test]
fn analytic_vs_numerical_curvature() {
    for (name, p) in presets() {
        let pts: Vec<[f64; 2]> = p.positions().collect();
        let ds = p.spacing();
        let mut worst_k: f64 = 0.0;
        let mut worst_h: f64 = 0.0;
        for i in 1..pts.len() - 1 {
            let (a, b, c) = (pts[i - 1], pts[i], pts[i + 1]);
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            let menger = 2.0 * cross / (dist(a, b) * dist(b, c) * dist(a, c));
            let q = p.at(i as f64 * ds);
            assert!(dist(q.position, b) < 1e-9);
            worst_k = worst_k.max((menger - q.curvature).abs());
            let h = (c[1] - a[1]).atan2(c[0] - a[0]);
            worst_h = worst_h.max(angle_diff(h, q.heading));
        }
        println!("{name}: worst |menger - curvature| {worst_k:.2e}, worst heading {worst_h:.2e}");
        assert!(worst_k < 5e-3, "{name}: {worst_k}");
        assert!(worst_h < 1e-3, "{name}: {worst_h}");
    }
    // The differences are discretisation error of the finite differences: they shrink as ds^2.
    let w = 2.0 * PI;
    let s_curve = |spacing: f64| {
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
            spacing,
        )
        .unwrap()
    };
    let worst = |p: &Path| {
        let pts: Vec<[f64; 2]> = p.positions().collect();
        (1..pts.len() - 1)
            .map(|i| {
                let (a, b, c) = (pts[i - 1], pts[i], pts[i + 1]);
                let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
                let menger = 2.0 * cross / (dist(a, b) * dist(b, c) * dist(a, c));
                (menger - p.at(i as f64 * p.spacing()).curvature).abs()
            })
            .fold(0.0, f64::max)
    };
    assert_eq!(s_curve(0.02), Path::s_curve());
    let (e1, e2) = (worst(&s_curve(0.02)), worst(&s_curve(0.005)));
    println!("s_curve menger error: ds 0.02 -> {e1:.2e}, ds 0.005 -> {e2:.2e}");
    assert!(e2 < e1 / 10.0);
    // Circle: exactly 1/r.
    let c = Path::circle([0.0, 0.0], 2.0).unwrap();
    for i in 0..=c.n_segments() {
        assert!((c.at(i as f64 * c.spacing()).curvature - 0.5).abs() < 1e-12);
    }
}

#[test]
fn uniform_arc_length_spacing() {
    for (name, p) in presets() {
        let pts: Vec<[f64; 2]> = p.positions().collect();
        for w in pts.windows(2) {
            let chord = dist(w[0], w[1]);
            // chord = ds (1 - kappa^2 ds^2 / 24 + ...)
            let k = p.max_curvature() * p.spacing();
            let tol = p.spacing() * k * k / 12.0 + 1e-9;
            assert!((chord - p.spacing()).abs() < tol, "{name}: chord {chord}");
        }
    }
}

#[test]
fn project_near_matches_global_when_unambiguous() {
    let p = Path::s_curve();
    for k in 0..200 {
        let s = k as f64 * p.length() / 200.0;
        let q = p.at(s);
        let n = [-q.heading.sin(), q.heading.cos()];
        let pos = [q.position[0] + 0.1 * n[0], q.position[1] + 0.1 * n[1]];
        let near = p.project_near(pos, s + 0.2);
        let global = p.project(pos);
        assert!((near.s - global.s).abs() < 1e-9, "{} vs {}", near.s, global.s);
        assert!((near.signed_distance - 0.1).abs() < 1e-4);
    }
    // Non-finite inputs never panic.
    let pr = p.project_near([f64::NAN, 1.0], 3.0);
    assert!(pr.distance.is_nan());
    let pr = p.project_near([1.0, 1.0], f64::NAN);
    assert!(pr.distance.is_finite());
    let _ = p.project([f64::INFINITY, 0.0]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn projection_vs_brute_force(x in -3.0f64..13.0, y in -3.0f64..13.0, which in 0usize..5, hint in -60.0f64..60.0) {
        let (name, path) = &presets()[which];
        let pos = [x, y];
        let pr = path.project(pos);
        let brute = brute_distance(path, pos);
        prop_assert!(pr.distance >= 0.0);
        prop_assert!((pr.distance - brute).abs() < 1e-9, "{}: {} vs {}", name, pr.distance, brute);
        prop_assert!((pr.signed_distance.abs() - pr.distance).abs() < 1e-15);
        prop_assert!(pr.s >= 0.0 && pr.s <= path.length());
        prop_assert!((dist(pos, pr.point.position) - pr.distance).abs() < 1e-9);
        prop_assert!(dist(path.at(pr.s).position, pr.point.position) < 1e-9);
        // The local search never beats the global one and returns a consistent point.
        let near = path.project_near(pos, hint);
        prop_assert!(near.distance >= pr.distance - 1e-12);
        prop_assert!((near.signed_distance.abs() - near.distance).abs() < 1e-15);
        prop_assert!(near.s >= 0.0 && near.s <= path.length());
        prop_assert!(dist(path.at(near.s).position, near.point.position) < 1e-9);
        // Sign: left of travel is positive.
        let q = pr.point;
        let side = -q.heading.sin() * (x - q.position[0]) + q.heading.cos() * (y - q.position[1]);
        if pr.distance > 1e-3 && side.abs() > 0.5 * pr.distance {
            prop_assert_eq!(side > 0.0, pr.signed_distance > 0.0);
        }
    }

    #[test]
    fn at_never_panics(s in proptest::num::f64::ANY, which in 0usize..5) {
        let (_, path) = &presets()[which];
        let q = path.at(s);
        prop_assert!(q.position[0].is_finite() && q.position[1].is_finite());
        prop_assert!(q.heading > -PI && q.heading <= PI);
        prop_assert!(q.curvature.is_finite());
    }
}

#[test]
fn random_track_determinism_and_bounds() {
    for closed in [false, true] {
        let cfg = RandomTrackConfig { closed, ..RandomTrackConfig::default() };
        let a = Path::random_track(&mut ChaCha8Rng::seed_from_u64(7), &cfg).unwrap();
        let b = Path::random_track(&mut ChaCha8Rng::seed_from_u64(7), &cfg).unwrap();
        assert_eq!(a, b);
        let pa: Vec<[f64; 2]> = a.positions().collect();
        let pb: Vec<[f64; 2]> = b.positions().collect();
        assert!(pa
            .iter()
            .zip(&pb)
            .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits()));
        let c = Path::random_track(&mut ChaCha8Rng::seed_from_u64(8), &cfg).unwrap();
        assert_ne!(a, c);
        let mut kmax: f64 = 0.0;
        let mut lengths = Vec::new();
        for seed in 0..50 {
            let p = Path::random_track(&mut ChaCha8Rng::seed_from_u64(seed), &cfg).unwrap();
            assert_eq!(p.is_closed(), closed);
            assert!(p.max_curvature() <= cfg.max_curvature);
            kmax = kmax.max(p.max_curvature());
            for q in p.positions() {
                assert!((0.0..=10.0).contains(&q[0]) && (0.0..=10.0).contains(&q[1]));
            }
            if closed {
                assert!(dist(p.start().position, p.end().position) < 1e-12);
            }
            lengths.push(p.length());
        }
        let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
        println!("random closed={closed}: max curvature over 50 seeds {kmax:.3}, mean length {mean:.2} m");
    }
}

#[test]
fn random_track_config_errors() {
    let d = RandomTrackConfig::default();
    assert!(d.validate().is_ok());
    let cases: Vec<(RandomTrackConfig, &str)> = vec![
        (RandomTrackConfig { n_waypoints: 1, ..d.clone() }, "n_waypoints"),
        (RandomTrackConfig { n_waypoints: 2, closed: true, ..d.clone() }, "n_waypoints"),
        (RandomTrackConfig { extent: 0.0, ..d.clone() }, "extent"),
        (RandomTrackConfig { extent: f64::NAN, ..d.clone() }, "extent"),
        (RandomTrackConfig { centre: [f64::NAN, 0.0], ..d.clone() }, "centre"),
        (RandomTrackConfig { margin: 5.0, ..d.clone() }, "extent"),
        (RandomTrackConfig { margin: -1.0, ..d.clone() }, "margin"),
        (RandomTrackConfig { segment_length: -1.0, ..d.clone() }, "segment_length"),
        (RandomTrackConfig { segment_length: 9.0, ..d.clone() }, "segment_length"),
        (RandomTrackConfig { segment_length_jitter: 1.0, ..d.clone() }, "segment_length_jitter"),
        (RandomTrackConfig { max_turn: 4.0, ..d.clone() }, "max_turn"),
        (RandomTrackConfig { max_turn: f64::NAN, ..d.clone() }, "max_turn"),
        (RandomTrackConfig { radius: 0.0, ..d.clone() }, "radius"),
        (RandomTrackConfig { radius: 4.5, closed: true, ..d.clone() }, "radius"),
        (RandomTrackConfig { n_harmonics: 17, ..d.clone() }, "n_harmonics"),
        (RandomTrackConfig { radius_variation: 0.95, ..d.clone() }, "radius_variation"),
        (RandomTrackConfig { max_curvature: 0.0, ..d.clone() }, "max_curvature"),
        (RandomTrackConfig { max_attempts: 0, ..d.clone() }, "max_attempts"),
        (RandomTrackConfig { spacing: 0.0, ..d.clone() }, "spacing"),
    ];
    for (cfg, field) in cases {
        let e = cfg.validate().unwrap_err();
        assert_eq!(field_of(&e), field, "{e}");
        let e = Path::random_track(&mut ChaCha8Rng::seed_from_u64(0), &cfg).unwrap_err();
        assert_eq!(field_of(&e), field, "{e}");
    }
    // An unsatisfiable curvature bound gives an error, not a hang or a panic.
    let cfg = RandomTrackConfig { max_curvature: 1e-3, max_attempts: 5, ..d };
    let e = Path::random_track(&mut ChaCha8Rng::seed_from_u64(0), &cfg).unwrap_err();
    assert_eq!(field_of(&e), "max_curvature", "{e}");
}

#[test]
fn timing() {
    let t = Timing::new(0.5, 2.0).unwrap();
    let ramp = t.ramp_time();
    assert!((ramp - 0.25).abs() < 1e-15);
    assert!((t.ramp_length() - 0.0625).abs() < 1e-15);
    // Continuity at the end of the ramp.
    let eps = 1e-9;
    assert!((t.arc_length_at(ramp - eps) - t.arc_length_at(ramp + eps)).abs() < 1e-8);
    assert!((t.speed_at(ramp - eps) - t.speed_at(ramp + eps)).abs() < 1e-8);
    // Ramp and cruise speeds.
    assert_eq!(t.speed_at(-1.0), 0.0);
    assert_eq!(t.speed_at(0.0), 0.0);
    assert!((t.speed_at(0.1) - 0.2).abs() < 1e-15);
    assert_eq!(t.speed_at(10.0), 0.5);
    assert_eq!(t.arc_length_at(-1.0), 0.0);
    assert_eq!(t.arc_length_at(f64::NAN), 0.0);
    assert!((t.arc_length_at(0.1) - 0.01).abs() < 1e-15);
    assert!((t.arc_length_at(10.25) - (0.0625 + 5.0)).abs() < 1e-12);
    // Speed is the derivative of s(t).
    for k in 1..100 {
        let tt = k as f64 * 0.01;
        let fd = (t.arc_length_at(tt + 1e-6) - t.arc_length_at(tt - 1e-6)) / 2e-6;
        assert!((fd - t.speed_at(tt)).abs() < 1e-5, "t = {tt}");
    }
    // Inverse.
    for k in 0..200 {
        let tt = k as f64 * 0.013;
        let s = t.arc_length_at(tt);
        assert!((t.time_to_cover(s) - tt).abs() < 1e-9, "t = {tt}");
    }
    assert_eq!(t.time_to_cover(-1.0), 0.0);
    // Errors.
    for (v, a, field) in [
        (0.0, 1.0, "speed"),
        (-1.0, 1.0, "speed"),
        (21.0, 1.0, "speed"),
        (f64::NAN, 1.0, "speed"),
        (0.5, 0.0, "speed_ramp"),
        (0.5, 101.0, "speed_ramp"),
        (0.5, f64::INFINITY, "speed_ramp"),
    ] {
        let e = Timing::new(v, a).unwrap_err();
        assert_eq!(field_of(&e), field);
    }
}

#[test]
fn hot_paths_do_not_allocate() {
    let p = Path::cloverleaf();
    let mut s = 0.0;
    let n = crate::allocations_during(|| {
        for k in 0..1000 {
            let q = p.at(k as f64 * 0.01);
            let pr = p.project_near([q.position[0] + 0.05, q.position[1]], s);
            s = pr.s;
            std::hint::black_box(p.project(q.position));
        }
    });
    assert_eq!(n, 0);
}

/// Timing of the per-step calls; meaningful in release:
/// `cargo test --release --test integration path::bench_at_project_near -- --ignored --nocapture`.
#[test]
#[ignore]
fn bench_at_project_near() {
    use std::hint::black_box;
    use std::time::Instant;
    let p = Path::cloverleaf();
    let n = 2_000_000;
    let step = 0.5 * 0.02; // 0.5 m/s at dt 0.02 s
    let l = p.length();
    // Arc lengths within one lap (the usual case), and unbounded ones (wrapped by `at`).
    let lap = |k: usize| {
        let s = k as f64 * step;
        s - l * (s / l).floor()
    };
    let s_values: Vec<f64> = (0..n).map(lap).collect();
    let t0 = Instant::now();
    let mut acc = 0.0;
    for &s in &s_values {
        acc += black_box(&p).at(black_box(s)).heading;
    }
    let at_ns = t0.elapsed().as_nanos() as f64 / n as f64;
    let t0 = Instant::now();
    for k in 0..n {
        acc += black_box(&p).at(black_box(k as f64 * step)).heading;
    }
    let at_far_ns = t0.elapsed().as_nanos() as f64 / n as f64;
    black_box(acc);
    let positions: Vec<[f64; 2]> = s_values
        .iter()
        .map(|&s| {
            let q = p.at(s);
            [q.position[0] + 0.05, q.position[1] - 0.03]
        })
        .collect();
    let mut s = 0.0;
    let t0 = Instant::now();
    for &pos in &positions {
        s = black_box(&p).project_near(black_box(pos), s).s;
    }
    let near_ns = t0.elapsed().as_nanos() as f64 / n as f64;
    black_box(s);
    let t0 = Instant::now();
    let m = 2000;
    for k in 0..m {
        black_box(black_box(&p).project([5.0 + (k as f64 * 0.01).sin(), 5.0]));
    }
    let global_ns = t0.elapsed().as_nanos() as f64 / m as f64;
    println!(
        "at: {at_ns:.1} ns (s far beyond one lap: {at_far_ns:.1} ns); project_near (previous s as hint, \
         0.01 m/step): {near_ns:.1} ns; project (global, {} segments): {global_ns:.0} ns",
        p.n_segments()
    );
}

#[test]
fn the_fallback_track_meets_the_constraints_and_hard_settings_are_refused() {
    for closed in [false, true] {
        let cfg = RandomTrackConfig { closed, ..RandomTrackConfig::default() };
        let path = cfg.fallback_track().unwrap();
        assert_eq!(path.is_closed(), closed);
        assert!(path.max_curvature() <= cfg.max_curvature, "{}", path.max_curvature());
        assert!(path
            .positions()
            .all(|q| (0.0..=10.0).contains(&q[0]) && (0.0..=10.0).contains(&q[1])));
        let longest = cfg.check_drawable().unwrap();
        assert!(longest > 0.0 && longest.is_finite());
    }
    // Turning back and forth at every waypoint: hardly any draw meets the curvature limit.
    let hard =
        RandomTrackConfig { n_waypoints: 10, max_turn: 0.999 * PI, ..RandomTrackConfig::default() };
    let e = hard.check_drawable().unwrap_err();
    assert_eq!(field_of(&e), "max_curvature", "{e}");
    assert!(e.to_string().contains("probe draws"), "{e}");
    // Yet a draw with the fallback never fails, and is the fixed track where no draw succeeds.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let fallback = hard.fallback_track().unwrap();
    let mut fell_back = 0;
    for _ in 0..20 {
        let path = Path::random_track_or_fallback(&mut rng, &hard).unwrap();
        assert!(path.max_curvature() <= hard.max_curvature);
        fell_back += usize::from(path == fallback);
    }
    assert!(fell_back > 10, "{fell_back} of 20 fell back");
    // A loop bent more than the limit allows has no fallback: refused, naming the limit.
    let tight =
        RandomTrackConfig { closed: true, max_curvature: 0.2, ..RandomTrackConfig::default() };
    assert_eq!(field_of(&tight.fallback_track().unwrap_err()), "max_curvature");
}
