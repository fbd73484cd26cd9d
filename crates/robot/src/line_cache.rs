//! Straight tool moves kept once worked out: the primitives repeat the same moves between the
//! same cells, and each costs an inverse-kinematics solve every 5 mm.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

use tabletop_physics::{Real, Vector};

/// A straight move worked out: joints at times from its start (seconds), followed linearly
/// between them.
#[derive(Debug)]
pub(crate) struct Knots {
    pub(crate) knots: Vec<(f64, Vec<f64>)>,
    /// When the move's slow stretch begins (0 for a move at an even pace): a guarded move
    /// watches the tool's lag from then on, where contact is expected.
    pub(crate) slow_from: f64,
}

/// Straight tool moves worked out before, by where they start (the commanded joints, bit for
/// bit), where they go and how fast: the primitives repeat the same moves between the same cells,
/// and each costs an inverse-kinematics solve every 5 mm. A hit is the very knots the solves
/// would give, so that results do not change; the cache is emptied when it holds
/// [`LineCache::CAPACITY`] moves.
#[derive(Debug, Default)]
pub struct LineCache {
    lines: Mutex<HashMap<Vec<u64>, Arc<Knots>>>,
    /// The joints a move to a point ends on, by the point and the tool's yaw: solved from the
    /// ready pose, so the same whatever move came first.
    ends: Mutex<HashMap<[u64; 4], Vec<f64>>>,
    hits: std::sync::atomic::AtomicU64,
}

impl LineCache {
    /// Moves kept at most: a few megabytes.
    pub const CAPACITY: usize = 4096;

    pub(crate) fn key(command: &[f64], position: Vector, pace: [Real; 5], yaw: f64) -> Vec<u64> {
        let mut key: Vec<u64> = command.iter().map(|q| q.to_bits()).collect();
        key.extend([position.x, position.y, position.z].map(|v| v.to_bits() as u64));
        key.extend(pace.map(|v| v.to_bits() as u64));
        key.push(yaw.to_bits());
        key
    }

    /// The joints solved from the ready pose for the tool at `position` with `yaw`, worked out
    /// by `solve` the first time.
    pub(crate) fn end<E>(
        &self,
        position: Vector,
        yaw: f64,
        solve: impl FnOnce() -> Result<Vec<f64>, E>,
    ) -> Result<Vec<f64>, E> {
        let key = [
            position.x.to_bits() as u64,
            position.y.to_bits() as u64,
            position.z.to_bits() as u64,
            yaw.to_bits(),
        ];
        if let Some(q) = self
            .ends
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(&key)
        {
            return Ok(q.clone());
        }
        let q = solve()?;
        let mut ends = self.ends.lock().unwrap_or_else(PoisonError::into_inner);
        if ends.len() >= Self::CAPACITY {
            ends.clear();
        }
        ends.insert(key, q.clone());
        Ok(q)
    }

    /// Moves kept.
    pub fn len(&self) -> usize {
        self.lines
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    /// Moves served from the cache so far.
    pub fn hits(&self) -> u64 {
        self.hits.load(std::sync::atomic::Ordering::Relaxed)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub(crate) fn get(&self, key: &[u64]) -> Option<Arc<Knots>> {
        let lines = self.lines.lock().unwrap_or_else(PoisonError::into_inner);
        let hit = lines.get(key).cloned();
        if hit.is_some() {
            self.hits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        hit
    }

    pub(crate) fn insert(&self, key: Vec<u64>, knots: Arc<Knots>) {
        let mut lines = self.lines.lock().unwrap_or_else(PoisonError::into_inner);
        if lines.len() >= Self::CAPACITY {
            lines.clear();
        }
        lines.insert(key, knots);
    }
}
