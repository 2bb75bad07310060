//! Snapshots (pickle): a restored env or agent continues bit-identically; bad bytes are refused
//! with an error naming `state`, and any damaged snapshot either is refused so or restores to
//! an object that passes its validation and steps or acts (fuzzed; a bounded long run, not in
//! CI: `FISHENV_FUZZ_SECONDS=300 cargo test --release --test integration fuzz -- --ignored`).

use std::time::{Duration, Instant};

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::snapshot::Restore;
use fishenv_core::{snapshot, Error};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::{allocations_during, presets};

/// Steps both envs with the same seeded random actions (resetting on ends) and asserts equal
/// outputs and states, bit for bit; returns the number of resets.
fn assert_same_future(a: &mut FishEnv, b: &mut FishEnv, steps: usize, what: &str) -> usize {
    let mut resets = 0;
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let (mut oa, mut ob) = ([0.0f32; OBS_DIM], [0.0f32; OBS_DIM]);
    for k in 0..steps {
        let action = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let (ia, ib) = (a.step(action, &mut oa).unwrap(), b.step(action, &mut ob).unwrap());
        assert_eq!(oa.map(f32::to_bits), ob.map(f32::to_bits), "{what}: obs at step {k}");
        assert_eq!(ia, ib, "{what}: info at step {k}");
        assert_eq!(a.state(), b.state(), "{what}: state at step {k}");
        if ia.end_reason.is_some() {
            let (ra, rb) = (a.reset(None).unwrap(), b.reset(None).unwrap());
            assert_eq!(ra.map(f32::to_bits), rb.map(f32::to_bits), "{what}: reset after {k}");
            resets += 1;
        }
    }
    resets
}

#[test]
fn restored_envs_continue_bit_identically_through_resets() {
    for mut config in presets() {
        // Tight enough that random actions end episodes within the run.
        config.lose_track_distance = 0.5;
        let name = config.name.clone();
        let mut env = FishEnv::new(config).unwrap();
        // Before the first reset too: the copy's first reset equals the original's.
        let mut fresh = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        env.reset(Some(11)).unwrap();
        fresh.reset(Some(11)).unwrap();
        assert_same_future(&mut env, &mut fresh, 50, &name);
        let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        let resets = assert_same_future(&mut env, &mut copy, 600, &name);
        assert!(resets >= 1, "{name}: no episode ended in 600 steps");
    }
}

#[test]
fn a_restored_env_steps_without_allocating() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    env.record_trail(true);
    env.reset(Some(1)).unwrap();
    let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
    // The restored trail holds one point; its capacity must cover the next steps as the
    // original's does.
    let mut obs = [0.0f32; OBS_DIM];
    let count = allocations_during(|| {
        for _ in 0..200 {
            copy.step([0.3, 0.1], &mut obs).unwrap();
        }
    });
    assert_eq!(count, 0);
    // The copy kept its trail: it draws what the original draws after the same steps.
    for _ in 0..200 {
        env.step([0.3, 0.1], &mut obs).unwrap();
    }
    assert_eq!(copy.render(64, 64).unwrap().pixels, env.render(64, 64).unwrap().pixels);
}

#[test]
fn restored_agents_act_bit_identically() {
    let config = ScenarioConfig::circle_obstacles();
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    nmpc.reset(&env.situation().unwrap()).unwrap();
    dwa.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..60 {
        let a = nmpc.act(&env.situation().unwrap()).unwrap();
        dwa.act(&env.situation().unwrap()).unwrap();
        env.step(a, &mut obs).unwrap();
    }
    // The copies rebuild clarabel's solver (NMPC) from the data its equilibration came from.
    let mut nmpc_copy: Nmpc =
        snapshot::from_bytes("Nmpc", &snapshot::to_bytes("Nmpc", &nmpc)).expect("NMPC snapshot");
    let mut dwa_copy: Dwa =
        snapshot::from_bytes("Dwa", &snapshot::to_bytes("Dwa", &dwa)).expect("DWA snapshot");
    let mut env_copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
    for k in 0..150 {
        let (a, b) = (
            nmpc.act(&env.situation().unwrap()).unwrap(),
            nmpc_copy.act(&env_copy.situation().unwrap()).unwrap(),
        );
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "NMPC action at step {k}");
        assert_eq!(nmpc.last_solve().status, nmpc_copy.last_solve().status);
        let (c, d) = (
            dwa.act(&env.situation().unwrap()).unwrap(),
            dwa_copy.act(&env_copy.situation().unwrap()).unwrap(),
        );
        assert_eq!(c.map(f64::to_bits), d.map(f64::to_bits), "DWA action at step {k}");
        env.step(a, &mut obs).unwrap();
        env_copy.step(b, &mut obs).unwrap();
    }
}

fn state_error<T: std::fmt::Debug>(result: Result<T, Error>) -> String {
    match result {
        Err(e @ Error::InvalidArgument { .. }) => {
            let text = e.to_string();
            assert!(text.starts_with("invalid `state`: "), "{text}");
            text
        }
        other => panic!("expected an InvalidArgument error, got {other:?}"),
    }
}

#[test]
fn damaged_foreign_and_other_version_snapshots_are_refused() {
    let mut env = FishEnv::new(ScenarioConfig::s_curve()).unwrap();
    env.reset(Some(3)).unwrap();
    let bytes = env.snapshot();
    assert!(state_error(FishEnv::from_snapshot(b"not a snapshot")).contains("not a fishenv"));
    assert!(state_error(FishEnv::from_snapshot(&bytes[..bytes.len() / 2])).contains("damaged"));
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(state_error(FishEnv::from_snapshot(&longer)).contains("trailing"));
    let nmpc = snapshot::to_bytes("Nmpc", &Nmpc::new(NmpcConfig::default()).unwrap());
    assert!(state_error(FishEnv::from_snapshot(&nmpc)).contains("a Nmpc snapshot"));
    // The version string is stored as written; another version's snapshot is refused.
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let at = bytes.windows(version.len()).position(|w| w == version).expect("version stored");
    let mut other = bytes.clone();
    other[at] = b'9';
    assert!(state_error(FishEnv::from_snapshot(&other)).contains("cannot be restored"));
}

/// `bytes` with the one occurrence of `from` replaced by `to`.
fn patched(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let at: Vec<usize> =
        (0..=bytes.len() - from.len()).filter(|&i| &bytes[i..i + from.len()] == from).collect();
    assert_eq!(at.len(), 1, "the patched bytes occur once");
    [&bytes[..at[0]], to, &bytes[at[0] + from.len()..]].concat()
}

#[test]
fn a_dwa_snapshot_with_a_bad_config_is_refused_naming_state_and_the_field() {
    let bytes = snapshot::to_bytes("Dwa", &Dwa::new(DwaConfig::default()).unwrap());
    let (horizon, rollout_dt) = (1.0f64.to_le_bytes(), 0.1f64.to_le_bytes());
    // One flipped exponent bit: 0.1 s becomes 2.3e-11 s, 4e10 rollout steps per sample.
    let flipped = f64::from_bits(0.1f64.to_bits() ^ (1 << 57));
    assert!((flipped - 2.3e-11).abs() < 1e-12, "{flipped}");
    let horizon_then_dt = [horizon, rollout_dt].concat();
    let cases = [
        (patched(&bytes, &rollout_dt, &flipped.to_le_bytes()), "rollout_dt"),
        (patched(&bytes, &rollout_dt, &f64::NAN.to_le_bytes()), "rollout_dt"),
        (
            patched(&bytes, &horizon_then_dt, &[(-1.0f64).to_le_bytes(), rollout_dt].concat()),
            "horizon",
        ),
        // samples_per_axis (21, one varint byte) comes just before the horizon.
        (
            patched(
                &bytes,
                &[&[21u8][..], &horizon_then_dt].concat(),
                &[&[0u8][..], &horizon_then_dt].concat(),
            ),
            "samples_per_axis",
        ),
    ];
    for (damaged, field) in cases {
        let text = state_error(snapshot::from_bytes::<Dwa>("Dwa", &damaged));
        assert!(
            text.contains("damaged Dwa snapshot") && text.contains(&format!("`{field}`")),
            "{text}"
        );
    }
}

#[test]
fn an_env_snapshot_whose_path_has_one_sample_is_refused_at_restore() {
    let mut env = FishEnv::new(ScenarioConfig::track()).unwrap();
    env.reset(Some(0)).unwrap();
    let positions: Vec<[f64; 2]> = env.scenario().unwrap().path.positions().collect();
    let bytes = env.snapshot();
    // The samples: a varint count, then 64 bytes each, the first 16 the position.
    let xy = |p: [f64; 2]| [p[0].to_le_bytes(), p[1].to_le_bytes()].concat();
    let first = (0..bytes.len() - 80)
        .find(|&i| {
            bytes[i..i + 16] == xy(positions[0]) && bytes[i + 64..i + 80] == xy(positions[1])
        })
        .expect("the samples are in the snapshot");
    let count = postcard::to_stdvec(&positions.len()).unwrap();
    assert_eq!(bytes[first - count.len()..first], count[..]);
    let after = first + 64 * positions.len();
    let one = [&bytes[..first - count.len()], &[1u8], &bytes[first..first + 64], &bytes[after..]]
        .concat();
    let text = state_error(FishEnv::from_snapshot(&one));
    assert!(text.contains("`scenario.path.samples` must be 2 to"), "{text}");
}

/// Longest a step or act of a restored object may take: a guard against hangs only.
const DEADLINE: Duration = Duration::from_secs(10);

/// A snapshot to damage, with the offsets of 8 bytes that read as a plausible f64 (a
/// magnitude in [1e-6, 1e6]): mostly its real numbers, where one flipped bit does the most harm.
struct Target {
    bytes: Vec<u8>,
    numbers: Vec<usize>,
}

impl Target {
    fn new(bytes: Vec<u8>) -> Self {
        let numbers = (0..bytes.len().saturating_sub(7))
            .filter(|&i| {
                let x = f64::from_le_bytes(bytes[i..i + 8].try_into().unwrap()).abs();
                (1e-6..=1e6).contains(&x)
            })
            .collect();
        Target { bytes, numbers }
    }

    /// A damaged copy: bit flips, overwritten bytes, a truncation, inserted bytes, a flipped
    /// bit or a special value in a number, or a small integer over a byte; mostly near the
    /// ends, where every field but the path's samples lies.
    fn damaged(&self, rng: &mut ChaCha8Rng) -> Vec<u8> {
        let mut b = self.bytes.clone();
        let len = b.len();
        let near = |i: usize| i < 1024 || i + 1024 >= len;
        let at = |rng: &mut ChaCha8Rng| match rng.random_range(0..3) {
            0 => rng.random_range(0..len.min(1024)),
            1 => rng.random_range(len.saturating_sub(1024)..len),
            _ => rng.random_range(0..len),
        };
        let number = |rng: &mut ChaCha8Rng| {
            let near: Vec<usize> = self.numbers.iter().copied().filter(|&i| near(i)).collect();
            let pool =
                if !near.is_empty() && rng.random_range(0..3) > 0 { &near } else { &self.numbers };
            pool.get(rng.random_range(0..pool.len().max(1))).copied()
        };
        match rng.random_range(0..7) {
            0 => {
                for _ in 0..rng.random_range(1..4) {
                    let i = at(rng);
                    b[i] ^= 1 << rng.random_range(0..8);
                }
            }
            1 => {
                let i = at(rng);
                for byte in b.iter_mut().skip(i).take(rng.random_range(1..9)) {
                    *byte = rng.random();
                }
            }
            2 => b.truncate(at(rng)),
            3 => {
                let i = at(rng);
                let extra: Vec<u8> = (0..rng.random_range(1..9)).map(|_| rng.random()).collect();
                b.splice(i..i, extra);
            }
            4 => {
                if let Some(i) = number(rng) {
                    b[i + rng.random_range(0..8)] ^= 1 << rng.random_range(0..8);
                }
            }
            5 => {
                let specials = [f64::NAN, f64::INFINITY, -1.0, 0.0, 1e300, 1e-300, 2.4e-11, 1e9];
                if let Some(i) = number(rng) {
                    let special = specials[rng.random_range(0..specials.len())];
                    b[i..i + 8].copy_from_slice(&special.to_le_bytes());
                }
            }
            _ => {
                let i = at(rng);
                b[i] = [0, 1, 2, 0x7f, 0x80, 0xff][rng.random_range(0..6)];
            }
        }
        b
    }
}

/// Restores `bytes` (an error must name `state`) and steps the env; it must keep passing
/// its validation.
fn exercise_env(bytes: &[u8], rng: &mut ChaCha8Rng) {
    let mut env = match FishEnv::from_snapshot(bytes) {
        Ok(env) => env,
        Err(e) => return drop(state_error(Err::<(), _>(e))),
    };
    env.validate().expect("a restored env passes its validation");
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..20 {
        let started = Instant::now();
        let action = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let ended = match env.step(action, &mut obs) {
            Ok(info) => info.end_reason.is_some(),
            Err(Error::InvalidState { .. }) => true,
            Err(e) => panic!("a finite action is refused: {e}"),
        };
        if ended && env.reset(Some(rng.random())).is_err() {
            return; // Settings no track satisfies with this seed: an error, as from `new`.
        }
        assert!(started.elapsed() < DEADLINE, "a step took {:?}", started.elapsed());
    }
    env.validate().expect("a stepped env passes its validation");
    let situation = env.situation().unwrap();
    situation.reference.state_at(env.time() + 1.0);
    env.render(32, 32).unwrap();
}

/// Restores an agent of `kind` from `bytes` (an error must name `state`) and lets it act on
/// a copy of `env` (the env it was snapshotted beside), resetting it where it must be.
fn exercise_agent<A: Agent + Restore + std::fmt::Debug>(kind: &str, bytes: &[u8], env: &[u8]) {
    let mut agent: A = match snapshot::from_bytes(kind, bytes) {
        Ok(agent) => agent,
        Err(e) => return drop(state_error(Err::<(), _>(e))),
    };
    let mut env = FishEnv::from_snapshot(env).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..5 {
        let started = Instant::now();
        let situation = env.situation().unwrap();
        let action = match agent.act(&situation) {
            Ok(action) => action,
            Err(Error::InvalidState { .. }) => match agent.reset(&situation) {
                Ok(()) => continue,
                Err(_) => return, // Settings this env cannot take (e.g. Nc beyond its Np).
            },
            Err(e) => panic!("{kind}: a valid situation is refused: {e}"),
        };
        assert!(started.elapsed() < DEADLINE, "{kind}: an act took {:?}", started.elapsed());
        assert!(action.iter().all(|a| (-1.0..=1.0).contains(a)), "{kind}: {action:?}");
        if env.step(action, &mut obs).unwrap().end_reason.is_some() {
            break;
        }
    }
}

/// The snapshots fuzzed: every preset's env before its first reset and mid-episode, and
/// each agent before its reset, after it and after acting, with the env beside it.
struct Targets {
    envs: Vec<Target>,
    agents: Vec<(&'static str, Target, Vec<u8>)>,
}

fn agent_snapshots<A: Agent + Serialize>(kind: &'static str, mut agent: A, out: &mut Targets) {
    let configs = [
        ScenarioConfig::circle_obstacles(),
        ScenarioConfig::random_track(),
        ScenarioConfig::random_track_moving(),
    ];
    for config in configs {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(4)).unwrap();
        out.agents.push((kind, Target::new(snapshot::to_bytes(kind, &agent)), env.snapshot()));
        agent.reset(&env.situation().unwrap()).unwrap();
        out.agents.push((kind, Target::new(snapshot::to_bytes(kind, &agent)), env.snapshot()));
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..10 {
            let action = agent.act(&env.situation().unwrap()).unwrap();
            env.step(action, &mut obs).unwrap();
        }
        out.agents.push((kind, Target::new(snapshot::to_bytes(kind, &agent)), env.snapshot()));
    }
}

fn targets() -> Targets {
    let mut out = Targets { envs: Vec::new(), agents: Vec::new() };
    let mut obs = [0.0f32; OBS_DIM];
    let moving = [ScenarioConfig::moving_obstacles(), ScenarioConfig::random_track_moving()];
    for config in presets().into_iter().chain(moving) {
        let mut env = FishEnv::new(config).unwrap();
        env.record_trail(true);
        out.envs.push(Target::new(env.snapshot()));
        env.reset(Some(2)).unwrap();
        for _ in 0..30 {
            env.step([0.5, -0.3], &mut obs).unwrap();
        }
        out.envs.push(Target::new(env.snapshot()));
    }
    agent_snapshots("Nmpc", Nmpc::new(NmpcConfig::default()).unwrap(), &mut out);
    agent_snapshots("Dwa", Dwa::new(DwaConfig::default()).unwrap(), &mut out);
    agent_snapshots(
        "PurePursuit",
        PurePursuit::new(PurePursuitConfig::default()).unwrap(),
        &mut out,
    );
    out
}

/// One damaged snapshot of a random target, restored and exercised.
fn fuzz_one(targets: &Targets, rng: &mut ChaCha8Rng) {
    let n = targets.envs.len() + targets.agents.len();
    match rng.random_range(0..n).checked_sub(targets.envs.len()) {
        None => {
            let bytes = targets.envs[rng.random_range(0..targets.envs.len())].damaged(rng);
            exercise_env(&bytes, rng);
        }
        Some(i) => {
            let (kind, target, env) = &targets.agents[i];
            let bytes = target.damaged(rng);
            match *kind {
                "Nmpc" => exercise_agent::<Nmpc>(kind, &bytes, env),
                "Dwa" => exercise_agent::<Dwa>(kind, &bytes, env),
                _ => exercise_agent::<PurePursuit>(kind, &bytes, env),
            }
        }
    }
}

#[test]
fn damaged_snapshots_are_refused_naming_state_or_restore_valid_objects() {
    let targets = targets();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for _ in 0..200 {
        fuzz_one(&targets, &mut rng);
    }
}

#[test]
#[ignore]
fn fuzz_snapshots_for_a_bounded_time() {
    let seconds: u64 =
        std::env::var("FISHENV_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let targets = targets();
    let since_epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    let seed = since_epoch.map_or(0, |d| d.as_nanos() as u64);
    let start = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cases = 0u64;
    while start.elapsed().as_secs() < seconds {
        fuzz_one(&targets, &mut rng);
        cases += 1;
    }
    println!("{cases} damaged snapshots in {seconds} s (seed {seed}), no panic");
}
