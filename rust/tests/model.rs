//! The model: Eq. 21 written out by hand, analytic Jacobians against finite differences,
//! the regularisation at rest, angle wrapping.

use approx::assert_relative_eq;
use fishenv_core::model::{
    step, step_with_jacobians, wrap_angle, Control, Dynamics, FishModel, Integrator, State,
};
use proptest::prelude::*;

#[test]
fn euler_step_is_eq_21_by_hand() {
    let model = FishModel { yaw_regularisation: 1e-9 };
    let (u, v, psi, x, y) = (0.7, -0.3, 0.4, 2.0, -1.0);
    let (ax, ay) = (1.5, -2.0);
    let t = 0.02;
    let next =
        step(&model, Integrator::Euler, &State::new(u, v, psi, x, y), &Control::new(ax, ay), t);
    // Eq. 21, with u(i-1), v(i-1) in the divisions (ε tiny so a·b/(b²+ε²) = a/b here).
    let expected = [
        u + t * ax,
        v + t * ay,
        psi + t * (ay / u) - t * (ax / v),
        x + t * (u * psi.cos() - v * psi.sin()),
        y + t * (u * psi.sin() + v * psi.cos()),
    ];
    for i in 0..5 {
        assert_relative_eq!(next[i], expected[i], max_relative = 1e-12);
    }
}

#[test]
fn regularised_yaw_is_finite_and_zero_at_rest() {
    let model = FishModel::default();
    let rest = State::new(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 5.0);
    let a = Control::new(5.0, -5.0);
    let f = model.derivative(&rest, &a);
    assert!(f.iter().all(|x| x.is_finite()));
    assert_eq!(f[2], 0.0, "no yaw rate at u = v = 0");
    let (_, fx, fu) = model.derivative_with_jacobians(&rest, &a);
    assert!(fx.iter().chain(fu.iter()).all(|x| x.is_finite()));
    // Bounded by |a| / (2ε) for any speeds.
    let eps = model.yaw_regularisation;
    for &b in &[1e-12, 1e-3, eps, 0.3, 10.0] {
        let r = model.yaw_rate(b, b, 1.0, 1.0).abs();
        assert!(r <= 2.0 * 1.0 / (2.0 * eps) + 1e-12, "b={b}: {r}");
    }
    // Far from zero it is the paper's a/b.
    assert_relative_eq!(model.yaw_rate(2.0, 1e6, 0.0, 1.0), 0.5 * 4.0 / (4.0 + eps * eps));
}

fn finite_difference_check(integrator: Integrator, x: State, a: Control, dt: f64) {
    let model = FishModel::default();
    let (next, ax, bu) = step_with_jacobians(&model, integrator, &x, &a, dt);
    assert_eq!(next, step(&model, integrator, &x, &a, dt));
    let h = 1e-6;
    for j in 0..5 {
        let mut xp = x;
        let mut xm = x;
        xp[j] += h;
        xm[j] -= h;
        let d = (step(&model, integrator, &xp, &a, dt) - step(&model, integrator, &xm, &a, dt))
            / (2.0 * h);
        for i in 0..5 {
            assert!(
                (ax[(i, j)] - d[i]).abs() <= 1e-6 * (1.0 + d[i].abs()),
                "{integrator:?} A[{i},{j}] {} vs {}",
                ax[(i, j)],
                d[i]
            );
        }
    }
    for j in 0..2 {
        let mut ap = a;
        let mut am = a;
        ap[j] += h;
        am[j] -= h;
        let d = (step(&model, integrator, &x, &ap, dt) - step(&model, integrator, &x, &am, dt))
            / (2.0 * h);
        for i in 0..5 {
            assert!(
                (bu[(i, j)] - d[i]).abs() <= 1e-6 * (1.0 + d[i].abs()),
                "{integrator:?} B[{i},{j}] {} vs {}",
                bu[(i, j)],
                d[i]
            );
        }
    }
}

#[test]
fn jacobians_match_finite_differences_at_rest_and_moving() {
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        finite_difference_check(
            integrator,
            State::new(0.0, 0.0, 1.57, 0.0, 5.0),
            Control::new(3.0, -1.0),
            0.02,
        );
        finite_difference_check(
            integrator,
            State::new(0.6, 0.05, -2.0, 3.0, 1.0),
            Control::new(-4.0, 2.5),
            0.05,
        );
    }
}

#[test]
fn rk4_converges_to_euler_for_small_steps_and_is_more_accurate() {
    let model = FishModel::default();
    let x0 = State::new(0.5, 0.2, 0.3, 0.0, 0.0);
    let a = Control::new(0.5, 0.8);
    // Reference: RK4 with a tiny step over 1 s.
    let mut fine = x0;
    for _ in 0..10_000 {
        fine = step(&model, Integrator::Rk4, &fine, &a, 1e-4);
    }
    let (mut euler, mut rk4) = (x0, x0);
    for _ in 0..20 {
        euler = step(&model, Integrator::Euler, &euler, &a, 0.05);
        rk4 = step(&model, Integrator::Rk4, &rk4, &a, 0.05);
    }
    let e_euler = (euler - fine).norm();
    let e_rk4 = (rk4 - fine).norm();
    assert!(e_rk4 < 1e-3 * e_euler.max(1e-12) + 1e-9, "rk4 {e_rk4} euler {e_euler}");
    assert!(e_euler > 1e-4);
}

#[test]
fn integrator_names_parse() {
    assert_eq!(Integrator::parse("RK4").unwrap(), Integrator::Rk4);
    assert_eq!(Integrator::parse("euler").unwrap(), Integrator::Euler);
    let err = Integrator::parse("midpoint").unwrap_err().to_string();
    assert!(err.contains("integrator"), "{err}");
}

proptest! {
    #[test]
    fn wrapped_angles_lie_in_half_open_interval(angle in -1e6f64..1e6) {
        let w = wrap_angle(angle);
        prop_assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
        prop_assert!(((angle - w) / (2.0 * std::f64::consts::PI)).fract().abs() < 1e-6
            || (1.0 - ((angle - w) / (2.0 * std::f64::consts::PI)).fract().abs()) < 1e-6);
    }

    #[test]
    fn step_output_is_finite_for_bounded_inputs(
        u in -20.0f64..20.0, v in -20.0f64..20.0, psi in -10.0f64..10.0,
        x in -1e3f64..1e3, y in -1e3f64..1e3, ax in -5.0f64..5.0, ay in -5.0f64..5.0,
        rk4 in any::<bool>(),
    ) {
        let integrator = if rk4 { Integrator::Rk4 } else { Integrator::Euler };
        let next = step(&FishModel::default(), integrator, &State::new(u, v, psi, x, y), &Control::new(ax, ay), 0.05);
        prop_assert!(next.iter().all(|c| c.is_finite()));
    }
}
