//! Draws random tracks as a `RandomTrack` reset does, for timings and instruction counts of
//! the per-reset track construction:
//!
//!     cargo run --release --example random_tracks -- [TRACKS]
//!     valgrind --tool=cachegrind --cache-sim=no target/release/examples/random_tracks {0,200}
//!
//! (the difference of the two counts over 200 is the instructions per track).

use fishenv_core::path::{Path, RandomTrackConfig};
use rand::SeedableRng;

fn main() {
    let tracks: u64 = std::env::args().nth(1).map_or(200, |a| a.parse().expect("a count"));
    let config = RandomTrackConfig::default();
    let start = std::time::Instant::now();
    let mut length = 0.0;
    for seed in 0..tracks {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        length += Path::random_track_or_fallback(&mut rng, &config).expect("drawable").length();
    }
    let per = start.elapsed().as_secs_f64() / tracks.max(1) as f64;
    println!("{tracks} tracks, {:.1} µs each, total length {length:.6} m", per * 1e6);
}
