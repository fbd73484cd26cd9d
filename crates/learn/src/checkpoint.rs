//! The Q-table checkpoint file: a versioned header, the table's dimensions, the values and a
//! checksum.
//!
//! Layout, little-endian: magic `TTQTABLE`; `u32` version; `u32` width, height, actions;
//! `u32` storage (0 dense, 1 sparse); `u64` rows; then the rows — dense: every state's values in
//! code order; sparse: for each stored state in increasing code order its `u64` code and values;
//! each value an `f32`; last, the CRC-32 of everything before it.

use tabletop_grid::{Action, Grid, StateCode};
use thiserror::Error;

use crate::qtable::{QTable, Storage};

pub const CHECKPOINT_VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"TTQTABLE";
const HEADER_BYTES: usize = 8 + 4 * 5 + 8;

#[derive(Debug, Error, PartialEq)]
pub enum CheckpointError {
    #[error("not a tabletop Q-table checkpoint: it does not start with `TTQTABLE`")]
    NotACheckpoint,
    #[error(
        "checkpoint format version {found} is not supported: this build reads version {supported}"
    )]
    Version { found: u32, supported: u32 },
    #[error("the checkpoint is truncated or corrupt: {0}")]
    Truncated(String),
    #[error(
        "the checkpoint is corrupt: its checksum is {found:08x}, its contents give {computed:08x}"
    )]
    Checksum { found: u32, computed: u32 },
    #[error("the checkpoint's header is invalid: {0}")]
    Header(String),
}

/// A Q-table together with the table it was learned on.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub grid: Grid,
    pub q: QTable,
}

impl Checkpoint {
    pub fn to_bytes(&self) -> Vec<u8> {
        let rows = self.q.rows();
        let actions = self.q.action_count();
        let sparse = self.q.storage() == Storage::Sparse;
        let row_bytes = actions * 4 + if sparse { 8 } else { 0 };
        let mut out = Vec::with_capacity(HEADER_BYTES + rows.len() * row_bytes + 4);
        out.extend_from_slice(MAGIC);
        for word in [
            CHECKPOINT_VERSION,
            self.grid.width(),
            self.grid.height(),
            actions as u32,
            sparse as u32,
        ] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        out.extend_from_slice(&(rows.len() as u64).to_le_bytes());
        for (code, values) in rows {
            if sparse {
                out.extend_from_slice(&code.0.to_le_bytes());
            }
            for v in values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(CheckpointError::NotACheckpoint);
        }
        if bytes.len() < HEADER_BYTES + 4 {
            return Err(CheckpointError::Truncated(format!(
                "{} bytes, shorter than the {}-byte header",
                bytes.len(),
                HEADER_BYTES + 4
            )));
        }
        let word = |i: usize| u32::from_le_bytes(bytes[8 + 4 * i..12 + 4 * i].try_into().unwrap());
        let version = word(0);
        if version != CHECKPOINT_VERSION {
            return Err(CheckpointError::Version {
                found: version,
                supported: CHECKPOINT_VERSION,
            });
        }
        let grid =
            Grid::new(word(1), word(2)).map_err(|e| CheckpointError::Header(e.to_string()))?;
        let actions = word(3) as usize;
        if actions != grid.action_count() {
            return Err(CheckpointError::Header(format!(
                "{actions} actions, but a {}x{} table has {}",
                grid.width(),
                grid.height(),
                grid.action_count()
            )));
        }
        let sparse = match word(4) {
            0 => false,
            1 => true,
            other => {
                return Err(CheckpointError::Header(format!(
                    "storage {other}: expected 0 (dense) or 1 (sparse)"
                )));
            }
        };
        let rows = u64::from_le_bytes(bytes[28..36].try_into().unwrap());
        let row_bytes = actions as u64 * 4 + if sparse { 8 } else { 0 };
        let expected = rows
            .checked_mul(row_bytes)
            .and_then(|payload| payload.checked_add(HEADER_BYTES as u64 + 4));
        if expected != Some(bytes.len() as u64) {
            return Err(CheckpointError::Truncated(format!(
                "its header promises {rows} rows ({} bytes in all), the file has {} bytes",
                expected.map_or("too many".to_string(), |e| e.to_string()),
                bytes.len()
            )));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 4);
        let found = u32::from_le_bytes(tail.try_into().unwrap());
        let computed = crc32fast::hash(body);
        if found != computed {
            return Err(CheckpointError::Checksum { found, computed });
        }
        let payload = &body[HEADER_BYTES..];
        let floats = |chunk: &[u8]| -> Vec<f32> {
            chunk
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect()
        };
        let q = if sparse {
            let mut q = QTable::with_storage(&grid, Storage::Sparse);
            for row in payload.chunks_exact(row_bytes as usize) {
                let code = StateCode(u64::from_le_bytes(row[..8].try_into().unwrap()));
                if code.0 >= grid.state_count() {
                    return Err(CheckpointError::Header(format!(
                        "state code {code} is beyond the table's {} codes",
                        grid.state_count()
                    )));
                }
                for (a, v) in floats(&row[8..]).into_iter().enumerate() {
                    *q.value_mut(code, Action::ALL[a]) = v;
                }
            }
            q
        } else {
            if rows != grid.state_count() {
                return Err(CheckpointError::Header(format!(
                    "a dense table of {rows} rows, but a {}x{} table has {} states",
                    grid.width(),
                    grid.height(),
                    grid.state_count()
                )));
            }
            QTable::dense_from_values(actions, floats(payload))
        };
        Ok(Checkpoint { grid, q })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(storage: Storage) -> Checkpoint {
        let grid = Grid::new(2, 2).unwrap();
        let mut q = QTable::with_storage(&grid, storage);
        *q.value_mut(StateCode(17), Action::GoUp) = 0.25;
        *q.value_mut(StateCode(3000), Action::PickUp) = -0.5;
        Checkpoint { grid, q }
    }

    #[test]
    fn round_trip_dense_and_sparse() {
        for storage in [Storage::Dense, Storage::Sparse] {
            let c = sample(storage);
            assert_eq!(Checkpoint::from_bytes(&c.to_bytes()).unwrap(), c);
        }
    }

    #[test]
    fn corruption_is_detected() {
        let mut bytes = sample(Storage::Sparse).to_bytes();
        let last = bytes.len() - 6;
        bytes[last] ^= 1;
        assert!(matches!(
            Checkpoint::from_bytes(&bytes),
            Err(CheckpointError::Checksum { .. })
        ));
        assert_eq!(
            Checkpoint::from_bytes(b"hello world, this is not it"),
            Err(CheckpointError::NotACheckpoint)
        );
        let bytes = sample(Storage::Dense).to_bytes();
        assert!(matches!(
            Checkpoint::from_bytes(&bytes[..bytes.len() / 2]),
            Err(CheckpointError::Truncated(_))
        ));
    }
}
