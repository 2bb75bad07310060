//! Bit-for-bit regression of every reference agent: the f64 bits of each action over the first
//! steps of an episode on each preset, folded into one FNV-1a hash. The hashes were recorded on
//! the code before agents acted on a `Situation`; a refactor that changes any operation's order
//! changes them.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};

use crate::presets;

/// Steps per episode hashed (or fewer where the episode ends first: Pure Pursuit, blind to
/// obstacles, collides on CircleObstacles after 191).
const STEPS: usize = 300;

/// FNV-1a over the 64-bit words of every action, and the steps taken.
fn action_hash(
    agent: &mut dyn Agent,
    config: fishenv_core::scenario::ScenarioConfig,
) -> (u64, usize) {
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(7)).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut steps = 0;
    for _ in 0..STEPS {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        for word in action.map(f64::to_bits) {
            for byte in word.to_le_bytes() {
                hash ^= u64::from(byte);
                hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        steps += 1;
        if env.step(action, &mut obs).unwrap().end_reason.is_some() {
            break;
        }
    }
    (hash, steps)
}

fn hashes(make: impl Fn() -> Box<dyn Agent>) -> Vec<(String, u64, usize)> {
    presets()
        .into_iter()
        .map(|config| {
            let name = config.name.clone();
            let (hash, steps) = action_hash(make().as_mut(), config);
            println!("(\"{name}\", 0x{hash:016x}, {steps}),");
            (name, hash, steps)
        })
        .collect()
}

/// (agent, preset, FNV-1a hash of the action bits, steps), recorded on the code before the
/// Situation refactor.
const HASHES: &[(&str, &str, u64, usize)] = &[
    ("PurePursuit", "SCurve", 0x0a96720d3cc4dde3, 300),
    ("PurePursuit", "Cloverleaf", 0xb59ae7813140764f, 300),
    ("PurePursuit", "CircleObstacles", 0xe0668002c135e316, 191),
    ("PurePursuit", "Track", 0xe0b2b158be4587b6, 300),
    ("PurePursuit", "RandomTrack", 0xe9f66868a89f1e0f, 300),
    ("DWA", "SCurve", 0x48a7e0edd40459ea, 300),
    ("DWA", "Cloverleaf", 0x1a4bb5848b8574fc, 300),
    ("DWA", "CircleObstacles", 0x89a480a4554fab29, 300),
    ("DWA", "Track", 0x3f36e1ea4de5f2f0, 300),
    ("DWA", "RandomTrack", 0x2a8892a8cb206509, 300),
    ("NMPC", "SCurve", 0xcbeb5bdb1ff72e17, 300),
    ("NMPC", "Cloverleaf", 0xb1655e676d231c6c, 300),
    ("NMPC", "CircleObstacles", 0xb8d1838b42ab045e, 300),
    ("NMPC", "Track", 0x8c47ee3430218e62, 300),
    ("NMPC", "RandomTrack", 0xbb7eca26b5492705, 300),
];

fn agent(name: &str) -> Box<dyn Agent> {
    match name {
        "PurePursuit" => Box::new(PurePursuit::new(PurePursuitConfig::default()).unwrap()),
        "DWA" => Box::new(Dwa::new(DwaConfig::default()).unwrap()),
        _ => Box::new(Nmpc::new(NmpcConfig::default()).unwrap()),
    }
}

#[test]
fn every_agents_actions_are_bit_identical() {
    for name in ["PurePursuit", "DWA", "NMPC"] {
        let got = hashes(|| agent(name));
        let got: Vec<(&str, &str, u64, usize)> =
            got.iter().map(|(preset, h, s)| (name, preset.as_str(), *h, *s)).collect();
        let want: Vec<_> = HASHES.iter().filter(|row| row.0 == name).copied().collect();
        assert_eq!(got, want, "{name}");
    }
}
