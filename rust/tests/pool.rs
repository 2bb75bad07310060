//! The seeded track pool (`num_tracks`, `track_seed`): tracks a pure function of the config,
//! picks a pure function of the reset's seed, tracks shared by every env of the config,
//! obstacles still drawn per reset, snapshots restored onto the shared track (damaged ones:
//! env/restore.rs), errors naming the keyword.

use std::collections::BTreeSet;

use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::error::Error;
use fishenv_core::path::RandomTrackConfig;
use fishenv_core::scenario::{self, PathSpec, ScenarioConfig};
use fishenv_core::schema::Value;
use fishenv_core::vec_env::VecEnv;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `RandomTrack` with a pool of `n` tracks seeded by `seed`.
fn pooled(n: usize, seed: u64) -> ScenarioConfig {
    let overrides = vec![
        ("num_tracks".to_string(), Value::Int(n as i64)),
        ("track_seed".to_string(), Value::Int(seed as i64)),
    ];
    scenario::build("RandomTrack", overrides).unwrap()
}

fn generator(config: &ScenarioConfig) -> &RandomTrackConfig {
    match &config.path {
        PathSpec::Random(track) => track,
        _ => unreachable!("a random track"),
    }
}

/// The field a config error names.
fn field_of<T>(result: Result<T, Error>) -> String {
    match result {
        Err(Error::InvalidConfig { field, .. }) => field,
        Err(other) => panic!("expected a config error, got {other}"),
        Ok(_) => panic!("expected a config error, got Ok"),
    }
}

/// The bits of a track's length: distinct tracks differ in them.
fn length_bits(env: &FishEnv) -> u64 {
    env.scenario().unwrap().path.length().to_bits()
}

#[test]
fn the_preset_is_random_track_with_a_pool_of_200() {
    let pool = ScenarioConfig::preset("RandomTrackPool").unwrap();
    let track = generator(&pool);
    assert_eq!((track.num_tracks, track.track_seed), (Some(200), 0));
    let mut plain = pool.clone();
    plain.name = "RandomTrack".into();
    if let PathSpec::Random(t) = &mut plain.path {
        t.num_tracks = None;
    }
    assert_eq!(plain, ScenarioConfig::random_track(), "nothing else differs");
    assert_eq!(generator(&ScenarioConfig::random_track()).num_tracks, None, "default: no pool");
}

#[test]
fn a_pool_track_is_a_pure_function_of_the_settings_the_seed_and_its_index() {
    let config = pooled(16, 7);
    let track = generator(&config);
    for index in [0, 5, 15] {
        assert_eq!(track.pool_track(index).unwrap(), track.pool_track(index).unwrap());
    }
    assert_ne!(track.pool_track(0).unwrap(), track.pool_track(1).unwrap());
    // A larger pool keeps a smaller one's tracks; another seed gives other tracks.
    let larger = pooled(64, 7);
    assert_eq!(generator(&larger).pool_track(3).unwrap(), track.pool_track(3).unwrap());
    assert_ne!(generator(&pooled(16, 8)).pool_track(3).unwrap(), track.pool_track(3).unwrap());
    // Track 0 is the one RandomTrack draws at reset(seed = track_seed).
    let mut plain = FishEnv::new(ScenarioConfig::random_track()).unwrap();
    plain.reset(Some(7)).unwrap();
    assert_eq!(*plain.scenario().unwrap().path, track.pool_track(0).unwrap());
}

#[test]
fn a_reset_picks_its_track_from_its_seed_and_draws_its_obstacles() {
    let n = 8;
    let mut env = FishEnv::new(pooled(n, 0)).unwrap();
    let mut obstacles_on = std::collections::HashMap::new();
    for seed in 0..64u64 {
        env.reset(Some(seed)).unwrap();
        let scenario = env.scenario().unwrap();
        let track = env.track();
        // The pick is the reset's first draw from the seeded generator.
        let expected = ChaCha8Rng::seed_from_u64(seed).random_range(0..n as u32) as usize;
        assert_eq!(track, Some(expected), "seed {seed}");
        assert_eq!(*scenario.path, generator(env.config()).pool_track(expected).unwrap());
        let centres: Vec<[u64; 2]> = scenario
            .obstacles
            .iter()
            .map(|o| [o.centre[0].to_bits(), o.centre[1].to_bits()])
            .collect();
        obstacles_on.entry(expected).or_insert_with(BTreeSet::new).insert(centres);
    }
    // The obstacles are drawn per reset: one track, several obstacle fields.
    let most = obstacles_on.values().map(BTreeSet::len).max().unwrap();
    assert!(most >= 5, "obstacle fields on the most picked track: {most}");
}

#[test]
fn resets_visit_every_one_of_the_k_distinct_tracks_and_no_other() {
    for (n, resets) in [(1, 20), (8, 200), (50, 1000)] {
        let mut env = FishEnv::new(pooled(n, 3)).unwrap();
        let mut picks = BTreeSet::new();
        let mut lengths = BTreeSet::new();
        env.reset(Some(11)).unwrap();
        for _ in 0..resets {
            env.reset(None).unwrap();
            picks.insert(env.track().unwrap());
            lengths.insert(length_bits(&env));
        }
        assert_eq!(picks, (0..n).collect::<BTreeSet<_>>(), "pool of {n}");
        assert_eq!(lengths.len(), n, "{n} distinct tracks");
        let (tracks, built, bytes) = env.pool_heap_bytes().unwrap();
        assert_eq!((tracks, built), (n, n));
        assert!(bytes > n * 30_000, "{bytes} B for {n} tracks");
    }
}

#[test]
fn envs_of_one_config_share_each_track_and_none_is_counted_as_their_own() {
    let config = pooled(4, 0);
    let mut a = FishEnv::new(config.clone()).unwrap();
    // Made apart (not a clone): the process-wide registry finds the same pool.
    let mut b = FishEnv::new(config.clone()).unwrap();
    let mut c = a.clone();
    let seed = (0..100).find(|&s| {
        a.reset(Some(0)).unwrap();
        b.reset(Some(s)).unwrap();
        s != 0 && a.track() == b.track()
    });
    assert!(seed.is_some());
    c.reset(Some(0)).unwrap();
    assert!(a.shares_track_with(&b) && a.shares_track_with(&c), "one allocation per track");
    assert!(a.heap_bytes() < 2_000, "own heap {} B: the track is the pool's", a.heap_bytes());
    let mut plain = FishEnv::new(ScenarioConfig::random_track()).unwrap();
    plain.reset(Some(0)).unwrap();
    assert!(plain.heap_bytes() > 30_000, "a fresh track is the env's own");

    // A vector env's sub-envs on one track hold one allocation; the pool is built once.
    let mut v = VecEnv::new(config, 64, 2).unwrap();
    let mut out = v.outputs();
    let seeds: Vec<Option<u64>> = (0..64).map(Some).collect();
    v.reset(&seeds, out.buffers()).unwrap();
    let envs = v.envs();
    for (i, e) in envs.iter().enumerate() {
        let track = e.track();
        for other in &envs[..i] {
            assert_eq!(other.track() == track, e.shares_track_with(other));
        }
    }
    assert_eq!(envs[0].pool_heap_bytes().map(|p| p.1), Some(4));
}

#[test]
fn same_seed_same_rollout_in_fresh_envs_and_after_a_snapshot() {
    let config = pooled(10, 42);
    let run = |env: &mut FishEnv, steps: usize, rng: &mut ChaCha8Rng| {
        let mut trace = Vec::new();
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..steps {
            let a = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let info = env.step(a, &mut obs).unwrap();
            trace.push((obs.map(f32::to_bits), info.reward.total.to_bits()));
            if info.end_reason.is_some() {
                let obs = env.reset(None).unwrap();
                trace.push((obs.map(f32::to_bits), env.track().unwrap() as u64));
            }
        }
        trace
    };
    let mut a = FishEnv::new(config.clone()).unwrap();
    a.reset(Some(5)).unwrap();
    let first = run(&mut a, 1500, &mut ChaCha8Rng::seed_from_u64(1));
    let mut b = FishEnv::new(config).unwrap();
    b.reset(Some(5)).unwrap();
    assert_eq!(first, run(&mut b, 1500, &mut ChaCha8Rng::seed_from_u64(1)));
    let ends = first.iter().filter(|(_, r)| *r < 10).count();
    assert!(ends >= 10, "{ends} resets along the way");

    // Mid-episode snapshot: the copy continues bit-identically, on the pool's own track.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    run(&mut a, 37, &mut rng);
    let mut copy = FishEnv::from_snapshot(&a.snapshot()).unwrap();
    assert!(copy.shares_track_with(&a), "restored onto the shared track");
    let rest = run(&mut a, 800, &mut rng.clone());
    assert_eq!(rest, run(&mut copy, 800, &mut rng));
    // Before any reset too.
    let fresh = FishEnv::new(pooled(10, 42)).unwrap();
    let mut restored = FishEnv::from_snapshot(&fresh.snapshot()).unwrap();
    restored.reset(Some(5)).unwrap();
    assert_eq!(restored.track(), Some(first_track(5, 10)));
}

fn first_track(seed: u64, n: usize) -> usize {
    ChaCha8Rng::seed_from_u64(seed).random_range(0..n as u32) as usize
}

#[test]
fn bad_pool_settings_are_refused_naming_the_keyword_and_its_range() {
    let error = |overrides: Vec<(&str, Value)>| {
        let overrides = overrides.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        let e = scenario::build("RandomTrack", overrides).unwrap_err();
        (e.to_string(), field_of(Err::<(), _>(e)))
    };
    for bad in [0, -1, 10_001, i64::MAX] {
        let (text, field) = error(vec![("num_tracks", Value::Int(bad))]);
        assert_eq!(field, "num_tracks", "{bad}");
        assert!(text.contains("[1, 10000]"), "{text}");
    }
    let (text, field) = error(vec![("num_tracks", Value::Real(2.5))]);
    assert_eq!(field, "num_tracks", "{text}");
    let (text, field) =
        error(vec![("num_tracks", Value::Int(4)), ("track_seed", Value::Int(1 << 33))]);
    assert_eq!(field, "track_seed");
    assert!(text.contains("[0, 4294967295]"), "{text}");
    let (text, field) = error(vec![("track_seed", Value::Int(3))]);
    assert_eq!(field, "track_seed");
    assert!(text.contains("num_tracks"), "{text}");
    let fixed = scenario::build("SCurve", vec![("num_tracks".into(), Value::Int(3))]);
    assert_eq!(field_of(fixed), "num_tracks");
    // A config built in Rust is held to the same range.
    let mut config = ScenarioConfig::random_track();
    if let PathSpec::Random(t) = &mut config.path {
        t.num_tracks = Some(0);
    }
    assert_eq!(field_of(FishEnv::new(config)), "num_tracks");
    // describe() and apply() round trip, with and without a pool.
    for config in [pooled(12, 9), ScenarioConfig::random_track()] {
        let described = scenario::describe(&config);
        let overrides = described.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        assert_eq!(scenario::build("RandomTrack", overrides).unwrap(), config);
    }
}
