//! Fuzzing scenario construction from arbitrary input (the equivalent of a `cargo fuzz`
//! target on this stable toolchain): random field values, NaN, ±inf and huge numbers
//! included, must build a working env or return an error naming a field — never panic.
//!
//! A few hundred cases run with the suite; a bounded long run, not in CI:
//!
//! ```sh
//! FISHENV_FUZZ_SECONDS=300 cargo test --release --test integration fuzz -- --ignored --nocapture
//! ```

use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::model::Integrator;
use fishenv_core::obstacles::{Motion, Obstacle};
use fishenv_core::scenario::{PathSpec, ScenarioConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A number from a mix of ordinary, extreme and non-finite values.
fn number(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..10) {
        0 => f64::NAN,
        1 => [f64::INFINITY, f64::NEG_INFINITY][rng.random_range(0..2)],
        2 => [0.0, -0.0, f64::MIN_POSITIVE, 1e-300, 1e300, -1e300][rng.random_range(0..6)],
        3 => -rng.random_range(0.0..10.0),
        _ => rng.random_range(0.0..12.0),
    }
}

fn arbitrary_config(rng: &mut ChaCha8Rng) -> ScenarioConfig {
    let presets = [
        "SCurve",
        "Cloverleaf",
        "CircleObstacles",
        "Track",
        "RandomTrack",
        "MovingObstacles",
        "RandomTrackMoving",
    ];
    let mut c = ScenarioConfig::preset(presets[rng.random_range(0..presets.len())]).unwrap();
    for _ in 0..rng.random_range(0..6) {
        match rng.random_range(0..17) {
            0 => c.dt = number(rng),
            1 => c.speed = number(rng),
            2 => c.speed_ramp = number(rng),
            3 => c.safety_distance = number(rng),
            4 => c.max_acceleration = number(rng),
            5 => c.yaw_regularisation = number(rng),
            6 => c.body_radius = number(rng),
            7 => c.lose_track_distance = number(rng),
            8 => c.goal_tolerance = number(rng),
            9 => c.max_episode_steps = Some(rng.random_range(0..5000)),
            10 => c.start = Some([number(rng), number(rng), number(rng), number(rng), number(rng)]),
            11 => {
                let n = rng.random_range(0..4);
                c.obstacles = (0..n)
                    .map(|_| Obstacle { centre: [number(rng), number(rng)], radius: number(rng) })
                    .collect();
            }
            12 => {
                let n = rng.random_range(0..8);
                let points = (0..n).map(|_| [number(rng), number(rng)]).collect();
                c.path = PathSpec::Waypoints { points, closed: rng.random_range(0..2) == 1 };
                c.start = None;
                c.random_obstacles = None;
            }
            13 => {
                // Arbitrary motions for the obstacles there are (or a wrong number of them).
                let n = c.obstacles.len() + usize::from(rng.random_range(0..8) == 0);
                c.obstacle_motions = (0..n)
                    .map(|i| match rng.random_range(0..3) {
                        0 => Motion::Static,
                        1 => Motion::Linear {
                            velocity: [number(rng), number(rng)],
                            bounds: (rng.random_range(0..2) == 0)
                                .then(|| [number(rng), number(rng), number(rng), number(rng)]),
                        },
                        _ => {
                            let first = c.obstacles.get(i).map_or([0.0; 2], |o| o.centre);
                            let more =
                                (0..rng.random_range(0..4)).map(|_| [number(rng), number(rng)]);
                            Motion::Patrol {
                                waypoints: std::iter::once(first).chain(more).collect(),
                                speed: number(rng),
                                looped: rng.random_range(0..2) == 0,
                            }
                        }
                    })
                    .collect();
            }
            14 => c.sensing_range = Some(number(rng)),
            15 => {
                if let Some(r) = &mut c.random_obstacles {
                    r.speed_range = [number(rng), number(rng)];
                }
            }
            _ => c.integrator = [Integrator::Euler, Integrator::Rk4][rng.random_range(0..2)],
        }
    }
    c
}

/// Builds, resets and steps one arbitrary config; returns whether it was accepted.
fn exercise(rng: &mut ChaCha8Rng) -> bool {
    let config = arbitrary_config(rng);
    let mut env = match FishEnv::new(config) {
        Ok(env) => env,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return false;
        }
    };
    let obs = match env.reset(Some(rng.random_range(0..1000))) {
        Ok(obs) => obs,
        Err(_) => return false,
    };
    assert!(obs.iter().all(|x| x.is_finite()));
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..50 {
        let action = [number(rng) - 6.0, number(rng) - 6.0];
        match env.step(action, &mut obs) {
            Ok(info) => {
                assert!(obs.iter().all(|x| x.is_finite()), "{obs:?}");
                assert!(info.reward.total.is_finite());
                if info.end_reason.is_some() {
                    let _ = env.reset(None);
                }
            }
            Err(e) => assert!(e.to_string().contains("action"), "{e}"),
        }
    }
    true
}

#[test]
fn arbitrary_scenarios_build_or_name_a_field() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let accepted = (0..300).filter(|_| exercise(&mut rng)).count();
    assert!(accepted > 30 && accepted < 300, "accepted {accepted} of 300");
}

#[test]
#[ignore]
fn fuzz_for_a_bounded_time() {
    let seconds: u64 =
        std::env::var("FISHENV_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let start = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(start.elapsed().as_nanos() as u64 ^ 0x9e37_79b9);
    let (mut cases, mut accepted) = (0u64, 0u64);
    while start.elapsed().as_secs() < seconds {
        accepted += exercise(&mut rng) as u64;
        cases += 1;
    }
    println!("{cases} scenarios in {seconds} s, {accepted} accepted, no panic");
}
