//! Straight tool moves kept once worked out: the primitives repeat the same moves between the
//! same cells, and each costs an inverse-kinematics solve every 5 mm.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

use tabletop_physics::{Real, Vector};

/// Joints at times from the start of a move (seconds), followed linearly between them.
pub(crate) type Knots = Vec<(f64, Vec<f64>)>;

/// Straight tool moves worked out before, by where they start (the commanded joints, bit for
/// bit), where they go and how fast: the primitives repeat the same moves between the same cells,
/// and each costs an inverse-kinematics solve every 5 mm. A hit is the very knots the solves
/// would give, so that results do not change; the cache is emptied when it holds
/// [`LineCache::CAPACITY`] moves.
#[derive(Debug, Default)]
pub struct LineCache {
    lines: Mutex<HashMap<Vec<u64>, Arc<Knots>>>,
    hits: std::sync::atomic::AtomicU64,
}

impl LineCache {
    /// Moves kept at most: a few megabytes.
    pub const CAPACITY: usize = 4096;

    pub(crate) fn key(command: &[f64], position: Vector, speed: Real, yaw: f64) -> Vec<u64> {
        let mut key: Vec<u64> = command.iter().map(|q| q.to_bits()).collect();
        key.extend([position.x, position.y, position.z, speed].map(|v| v.to_bits() as u64));
        key.push(yaw.to_bits());
        key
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
