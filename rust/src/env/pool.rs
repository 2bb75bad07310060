//! A seeded pool of random tracks (`num_tracks`, `track_seed`: procgen's `num_levels` and
//! `start_level`), shared by every env of one config.
//!
//! Track `i` of the pool is [`RandomTrackConfig::pool_track`]`(i)`, a pure function of the
//! config, so where and when it is built cannot change a rollout. Each slot is built the first
//! time a reset picks it (a [`OnceLock`]): the track, its per-step [`ReferenceTable`] (the
//! reference depends on the path and time alone, as on a fixed path) and the global projection
//! of the start, which a reset would otherwise scan the whole path for. Lazily rather than at
//! make: a pool of 10,000 tracks would take about 2 s and 1.5 GB to build up front, most of it
//! for tracks a short run never visits; a make then costs one empty slot per track (32 bytes).
//!
//! Envs made from one config share one pool: the clones of a vector env through the `Arc`, and
//! envs made apart (`gymnasium.make` twice, a `SyncVectorEnv`, an unpickled copy) through a
//! process-wide registry of weak references, keyed by the config, so a pool lives as long as an
//! env uses it.

use std::sync::{Arc, Mutex, OnceLock, Weak};

use super::reference::ReferenceTable;
use crate::error::{Error, Result};
use crate::path::{Path, RandomTrackConfig};
use crate::scenario::{PathSpec, Scenario, ScenarioConfig};

/// One built track of a pool.
#[derive(Debug)]
pub(crate) struct PoolTrack {
    /// The track.
    pub path: Arc<Path>,
    /// Its reference at every step (as a fixed path's).
    pub table: Arc<ReferenceTable>,
    /// Arc length of the start's global projection on it.
    pub start_projection: f64,
}

/// The tracks of one config's pool, each built on first use.
#[derive(Debug)]
pub(crate) struct TrackPool {
    config: Arc<ScenarioConfig>,
    slots: Box<[OnceLock<PoolTrack>]>,
}

/// Pools alive in this process, by config (dead entries are dropped as new ones come).
static POOLS: Mutex<Vec<Weak<TrackPool>>> = Mutex::new(Vec::new());

impl TrackPool {
    /// The pool of `config`, if it has one: the one already alive for an equal config, else a
    /// new one with every slot empty.
    pub(crate) fn of(config: &Arc<ScenarioConfig>) -> Option<Arc<TrackPool>> {
        let n = match &config.path {
            PathSpec::Random(RandomTrackConfig { num_tracks: Some(n), .. }) => *n,
            _ => return None,
        };
        let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
        pools.retain(|p| p.strong_count() > 0);
        if let Some(pool) = pools.iter().filter_map(Weak::upgrade).find(|p| *p.config == **config) {
            return Some(pool);
        }
        let pool = Arc::new(TrackPool {
            config: Arc::clone(config),
            slots: (0..n).map(|_| OnceLock::new()).collect(),
        });
        pools.push(Arc::downgrade(&pool));
        Some(pool)
    }

    /// Tracks in the pool.
    pub(crate) fn len(&self) -> usize {
        self.slots.len()
    }

    /// How many tracks have been built.
    pub(crate) fn built(&self) -> usize {
        self.slots.iter().filter(|s| s.get().is_some()).count()
    }

    /// Track `index`, built now if no env has picked it before. Two threads that pick one new
    /// slot at once may both build it; they build the same track and one copy is kept.
    pub(crate) fn track(&self, index: usize) -> Result<&PoolTrack> {
        let Some(slot) = self.slots.get(index) else {
            return Err(Error::config(
                "track",
                format!("must be below the pool's {} tracks, got {index}", self.slots.len()),
            ));
        };
        if let Some(track) = slot.get() {
            return Ok(track);
        }
        let PathSpec::Random(generator) = &self.config.path else {
            return Err(Error::state("a track pool needs a random track"));
        };
        let path = Arc::new(generator.pool_track(index).map_err(crate::scenario::track_error)?);
        let scenario = Scenario::on_path(&self.config, Arc::clone(&path), Vec::new())?;
        let start = [scenario.start[crate::model::X], scenario.start[crate::model::Y]];
        let built = PoolTrack {
            table: Arc::new(ReferenceTable::new(&scenario)),
            start_projection: path.project(start).s,
            path,
        };
        Ok(slot.get_or_init(|| built))
    }

    /// Heap bytes of the built tracks (samples and tables), shared by every env of the pool.
    pub(crate) fn heap_bytes(&self) -> usize {
        let slots = self.slots.len() * std::mem::size_of::<OnceLock<PoolTrack>>();
        let tracks: usize = self
            .slots
            .iter()
            .filter_map(OnceLock::get)
            .map(|t| t.path.heap_bytes() + t.table.heap_bytes())
            .sum();
        slots + tracks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::FishEnv;

    fn pooled(n: usize, seed: u64) -> ScenarioConfig {
        let mut config = ScenarioConfig::random_track();
        if let PathSpec::Random(track) = &mut config.path {
            (track.num_tracks, track.track_seed) = (Some(n), seed);
        }
        config
    }

    #[test]
    fn an_empty_slot_is_32_bytes() {
        assert_eq!(std::mem::size_of::<OnceLock<PoolTrack>>(), 32);
        let pool = TrackPool::of(&Arc::new(pooled(1000, 77))).unwrap();
        assert_eq!((pool.len(), pool.built(), pool.heap_bytes()), (1000, 0, 32_000));
    }

    #[test]
    fn a_pool_lives_while_an_env_holds_it() {
        let config = pooled(3, 12_345);
        let mut env = FishEnv::new(config.clone()).unwrap();
        env.reset(Some(0)).unwrap();
        let alive = FishEnv::new(config.clone()).unwrap();
        assert_eq!(alive.pool_heap_bytes().unwrap().1, 1, "found alive, built track included");
        drop((env, alive));
        let again = FishEnv::new(config).unwrap();
        assert_eq!(again.pool_heap_bytes().unwrap().1, 0, "a new pool once none held it");
    }

    #[test]
    fn no_pool_without_num_tracks_and_no_track_beyond_it() {
        assert!(TrackPool::of(&Arc::new(ScenarioConfig::random_track())).is_none());
        assert!(TrackPool::of(&Arc::new(ScenarioConfig::s_curve())).is_none());
        let pool = TrackPool::of(&Arc::new(pooled(2, 0))).unwrap();
        assert!(pool.track(1).is_ok());
        let error = pool.track(2).unwrap_err().to_string();
        assert!(error.contains("2 tracks"), "{error}");
    }
}
