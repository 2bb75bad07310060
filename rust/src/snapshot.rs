//! Snapshots of envs and agents as bytes, for Python's `pickle`, `copy.deepcopy` and
//! `cloudpickle`: serde derives encoded with postcard behind a header that names the format,
//! the crate version and the kind of object. A restored object continues bit-identically; a
//! snapshot of another kind, another fishenv version or format, or with truncated or
//! malformed bytes is refused with an error naming the problem. Decoded bytes are then held
//! to the invariants the object's constructors guarantee ([`Restore`]: its config's
//! validation, sizes and states consistent with that config), so damaged bytes are an error
//! for `state`, never a panic or a hang later. There is no checksum: a flipped bit that leaves
//! every value valid restores a (different) valid object.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// First bytes of every snapshot.
const MAGIC: [u8; 8] = *b"FISHENV\0";
/// Bumped whenever the encoding of any snapshotted type changes (2: `FishEnv::heading_trig`;
/// 3: the heading's sin/cos in every path sample; 4: `StepInfo::time`; 5: the water;
/// 6: the agents' current model, disturbance estimator and speed-bound sizes; 7: moving
/// obstacles; 8: the track pool's `num_tracks`, `track_seed` and `FishEnv::track`; 9: the
/// water's `max_speed` a `Param`).
const FORMAT: u16 = 9;
/// The crate version written into and required of every snapshot.
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Serialize, Deserialize)]
struct Header<'a> {
    magic: [u8; 8],
    format: u16,
    version: &'a str,
    kind: &'a str,
}

/// A snapshotted type: what its decoded value must satisfy before it is used.
pub trait Restore: DeserializeOwned {
    /// Checks the decoded value's invariants (an error names the field at fault) and rebuilds
    /// what the snapshot does not hold (caches).
    fn restore(&mut self) -> Result<()>;
}

/// Encodes `value` as a snapshot of `kind` (e.g. "FishEnv").
pub fn to_bytes<T: Serialize>(kind: &str, value: &T) -> Vec<u8> {
    let header = Header { magic: MAGIC, format: FORMAT, version: VERSION, kind };
    let mut bytes = postcard::to_stdvec(&header).expect("headers always encode");
    bytes.extend(postcard::to_stdvec(value).expect("fishenv types always encode"));
    bytes
}

/// Decodes a snapshot of `kind` written by [`to_bytes`] of this fishenv version and restores
/// it ([`Restore`]); every failure is an error for `state` saying what is wrong inside.
pub fn from_bytes<T: Restore>(kind: &str, bytes: &[u8]) -> Result<T> {
    let bad = |message: String| Error::argument("state", message);
    let (header, body) = postcard::take_from_bytes::<Header>(bytes)
        .ok()
        .filter(|(h, _)| h.magic == MAGIC)
        .ok_or_else(|| bad(format!("not a fishenv {kind} snapshot")))?;
    if header.format != FORMAT || header.version != VERSION {
        return Err(bad(format!(
            "a snapshot written by fishenv {} (format {}) cannot be restored by fishenv {VERSION} \
             (format {FORMAT}); recreate the object instead",
            header.version, header.format
        )));
    }
    if header.kind != kind {
        return Err(bad(format!("a {} snapshot, expected a {kind} snapshot", header.kind)));
    }
    let mut value = match postcard::take_from_bytes::<T>(body) {
        Ok((value, [])) => value,
        Ok(_) => return Err(bad(format!("damaged {kind} snapshot (trailing bytes)"))),
        Err(e) => return Err(bad(format!("damaged {kind} snapshot ({e})"))),
    };
    value.restore().map_err(|e| e.inside("state", &format!("damaged {kind} snapshot")))?;
    Ok(value)
}
