//! The agents' overlays (what each one's last `act` intends) and the renderer drawing them:
//! NMPC's predicted positions and constrained obstacles, DWA's applied and admissible
//! rollouts, Pure Pursuit's lookahead point; frames without one unchanged; bad overlays
//! refused naming the field.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::mlp::{Mlp, MlpConfig, MlpWeights, OutputFrame};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{Canvas, FishEnv, CANDIDATE_COLOUR, OBS_DIM, PLAN_COLOUR};
use fishenv_core::error::Error;
use fishenv_core::model::{X, Y};
use fishenv_core::overlay::{Overlay, MAX_POINTS};
use fishenv_core::scenario::ScenarioConfig;

fn env(preset: &str) -> FishEnv {
    let mut env = FishEnv::new(ScenarioConfig::preset(preset).unwrap()).unwrap();
    env.reset(Some(0)).unwrap();
    env
}

/// Runs `agent` for `steps` steps on `env`, calling `check` after each act (before the step).
fn drive<A: Agent>(
    env: &mut FishEnv,
    agent: &mut A,
    steps: usize,
    mut check: impl FnMut(&FishEnv, &A),
) {
    agent.reset(&env.situation().unwrap()).unwrap();
    assert_eq!(agent.overlay(), Overlay::default(), "nothing to draw before the first act");
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..steps {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        check(env, agent);
        env.step(action, &mut obs).unwrap();
    }
}

fn pixel(canvas: &Canvas, p: [f64; 2]) -> [u8; 3] {
    let [col, row] = canvas.pixel_of(p);
    let i = 3 * (row.floor() as usize * canvas.width + col.floor() as usize);
    [canvas.pixels[i], canvas.pixels[i + 1], canvas.pixels[i + 2]]
}

#[test]
fn nmpc_draws_its_predicted_positions_and_constrained_obstacles() {
    let mut env = env("CircleObstacles");
    let mut nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
    let mut checked = 0;
    drive(&mut env, &mut nmpc, 200, |env, agent| {
        let overlay = agent.overlay();
        let nmpc_points: Vec<[f64; 2]> = overlay.plans[0].clone();
        assert_eq!(overlay.plans.len(), 1);
        assert_eq!(nmpc_points.len(), 11, "p_0 … p_Np with Np = 10 among obstacles");
        assert!(overlay.candidates.is_empty() && overlay.markers.is_empty());
        // p_0 is the measured position the plan starts from (calm water: the true one).
        let state = env.state();
        assert_eq!(nmpc_points[0], [state[X], state[Y]]);
        // The three obstacles are all constrained (constrained_obstacles = 3).
        let mut ringed: Vec<[f64; 3]> = overlay.highlighted.clone();
        ringed.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut obstacles: Vec<[f64; 3]> = env
            .scenario()
            .unwrap()
            .obstacles
            .iter()
            .map(|o| [o.centre[0], o.centre[1], o.radius])
            .collect();
        obstacles.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(ringed, obstacles);
        // Drawn where they project, in the plan colour, beyond the fish's 6 px disc.
        let canvas = env.render_with(1200, 1200, Some(&overlay)).unwrap();
        let fish = canvas.pixel_of([state[X], state[Y]]);
        for &p in &nmpc_points {
            let [col, row] = canvas.pixel_of(p);
            if (col - fish[0]).hypot(row - fish[1]) > 9.0 {
                assert_eq!(pixel(&canvas, p), PLAN_COLOUR);
                checked += 1;
            }
        }
    });
    assert!(checked > 300, "only {checked} predicted points clear of the fish");
    // A reset clears it.
    nmpc.reset(&env.situation().unwrap()).unwrap();
    assert_eq!(nmpc.overlay(), Overlay::default());
}

#[test]
fn dwa_draws_its_applied_rollout_over_the_admissible_ones() {
    for preset in ["CircleObstacles", "SCurve"] {
        let mut env = env(preset);
        let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
        let mut fewer = 0;
        drive(&mut env, &mut dwa, 150, |env, agent| {
            let overlay = agent.overlay();
            let report = *agent.last_solve();
            // Rolled out again, the candidates are exactly the samples the act admitted.
            assert_eq!(overlay.candidates.len(), report.admissible, "{preset}");
            fewer += usize::from(report.admissible < report.samples);
            let plan = &overlay.plans[0];
            assert_eq!(plan.len(), 11, "the start and ten 0.1 s steps");
            let state = env.state();
            assert_eq!(plan[0], [state[X], state[Y]]);
            // The applied sample is admissible, so its rollout is one of the candidates.
            assert!(report.fallback || overlay.candidates.contains(plan));
            let canvas = env.render_with(480, 480, Some(&overlay)).unwrap();
            assert_eq!(pixel(&canvas, plan[10]), PLAN_COLOUR);
            let faded = canvas.pixels.chunks(3).filter(|p| *p == CANDIDATE_COLOUR).count();
            assert!(faded > 100, "{preset}: {faded} candidate pixels");
        });
        if preset == "CircleObstacles" {
            assert!(fewer > 10, "the obstacles must rule samples out ({fewer} steps)");
        }
    }
}

#[test]
fn pure_pursuit_marks_its_lookahead_point_and_the_mlp_draws_nothing() {
    let mut env = env("SCurve");
    let mut pp = PurePursuit::new(PurePursuitConfig::default()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    pp.reset(&env.situation().unwrap()).unwrap();
    for _ in 0..50 {
        let action = pp.act(&env.situation().unwrap()).unwrap();
        let overlay = pp.overlay();
        assert_eq!(overlay.markers, vec![pp.last_arc().1]);
        assert!(overlay.plans.is_empty() && overlay.highlighted.is_empty());
        let canvas = env.render_with(480, 480, Some(&overlay)).unwrap();
        assert_eq!(pixel(&canvas, overlay.markers[0]), PLAN_COLOUR);
        env.step(action, &mut obs).unwrap();
    }
    let weights = MlpWeights {
        output_frame: OutputFrame::Body,
        layers: vec![fishenv_core::agents::mlp::DenseLayer {
            inputs: fishenv_core::agents::mlp::FEATURE_DIM,
            outputs: 2,
            weight: vec![0.0; 2 * fishenv_core::agents::mlp::FEATURE_DIM],
            bias: vec![0.0; 2],
        }],
        feature_mean: vec![0.0; fishenv_core::agents::mlp::FEATURE_DIM],
        feature_scale: vec![1.0; fishenv_core::agents::mlp::FEATURE_DIM],
    };
    let mut mlp = Mlp::new(MlpConfig::default(), weights).unwrap();
    drive(&mut env, &mut mlp, 5, |_, agent| assert!(agent.overlay().is_empty()));
}

#[test]
fn frames_without_an_overlay_are_the_scene_alone() {
    let mut env = env("CircleObstacles");
    env.record_trail(true);
    let mut nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
    let mut overlay = Overlay::default();
    drive(&mut env, &mut nmpc, 40, |_, agent| overlay = agent.overlay());
    let plain = env.render(480, 480).unwrap();
    assert_eq!(env.render_with(480, 480, None).unwrap(), plain);
    assert_eq!(env.render_with(480, 480, Some(&Overlay::default())).unwrap(), plain);
    let empty_lines =
        Overlay { plans: vec![vec![]], candidates: vec![vec![]], ..Overlay::default() };
    assert_eq!(env.render_with(480, 480, Some(&empty_lines)).unwrap(), plain);
    let drawn = env.render_with(480, 480, Some(&overlay)).unwrap();
    let changed = plain.pixels.chunks(3).zip(drawn.pixels.chunks(3)).filter(|(a, b)| a != b);
    assert!(changed.count() > 50);
}

#[test]
fn bad_overlays_are_refused_naming_the_field() {
    let env = env("SCurve");
    let refused = |overlay: Overlay| match env.render_with(64, 64, Some(&overlay)) {
        Err(Error::InvalidArgument { argument, .. }) => argument,
        other => panic!("expected an argument error, got {other:?}"),
    };
    let nan = Overlay { plans: vec![vec![[0.0, 0.0], [f64::NAN, 1.0]]], ..Overlay::default() };
    assert_eq!(refused(nan), "overlay[\"plans\"][0]");
    let inf =
        Overlay { candidates: vec![vec![], vec![[f64::INFINITY, 0.0]]], ..Overlay::default() };
    assert_eq!(refused(inf), "overlay[\"candidates\"][1]");
    let marker = Overlay { markers: vec![[0.0, f64::NAN]], ..Overlay::default() };
    assert_eq!(refused(marker), "overlay[\"markers\"]");
    let radius =
        Overlay { highlighted: vec![[0.0, 0.0, 0.1], [1.0, 1.0, -0.1]], ..Overlay::default() };
    assert_eq!(refused(radius), "overlay[\"highlighted\"][1]");
    let many = Overlay { markers: vec![[0.0, 0.0]; MAX_POINTS + 1], ..Overlay::default() };
    assert_eq!(refused(many), "overlay");
    let at_most = Overlay { markers: vec![[0.0, 0.0]; MAX_POINTS], ..Overlay::default() };
    assert!(env.render_with(64, 64, Some(&at_most)).is_ok());
    let fresh = FishEnv::new(ScenarioConfig::preset("SCurve").unwrap()).unwrap();
    assert!(matches!(
        fresh.render_with(64, 64, Some(&Overlay::default())),
        Err(Error::InvalidState { .. })
    ));
}
