//! The experience file beside a run's `q.bin`: what the agent keeps beyond its Q-table.

use tabletop_grid::{Action, Grid};

use super::{Experience, Techniques};
use crate::heuristic::StepsEstimate;
use crate::model::{Model, Reader};
use crate::planning::Sweeper;

/// The experience file (`experience.bin` beside a run's `q.bin`), little-endian: magic
/// `TTEXPERI`; `u32` version; `u32` width, height; the model (see [`Model::write_to`]); `u64`
/// queued pairs, each `u32` state index, `u8` action, `f32` priority in pop order; (version 2)
/// `u64` states the steps estimate was fitted on, `u64` fits, `u32` weights (0: none) and each
/// `f64` weight; (version 3) `u32` times the search's pruning was relaxed; (version 4) `u32`
/// steps of the shortest known route from the last episode's start (`u32::MAX`: none yet);
/// (version 5) `u64` episodes begun, `u64` the episode the route was found or last got shorter
/// in (what settling weighs); (version 6) `u32` the fewest steps the objects' model has
/// predicted from an episode's start (`u32::MAX`: none); last, the CRC-32 of everything before
/// it. Version 7 adds the model's varied pairs. Version 1 (no estimate), 2 (no relaxing), 3 (no
/// route: a resumed run then missed the first route that got shorter), 4 (no episode counts: a
/// resumed settling run counts from the resume), 5 (no prediction: a resumed run takes its first
/// one as new) and 6 (no varied pairs: a resumed run on a varied world forgets which pairs its
/// draws decide) are read.
pub const EXPERIENCE_VERSION: u32 = 7;
const EXPERIENCE_MAGIC: &[u8; 8] = b"TTEXPERI";

impl Experience {
    pub fn to_bytes(&self, grid: &Grid) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(EXPERIENCE_MAGIC);
        for word in [EXPERIENCE_VERSION, grid.width(), grid.height()] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        self.model.write_to(&mut out);
        let entries = self.sweeper.entries();
        out.extend_from_slice(&(entries.len() as u64).to_le_bytes());
        for (state, action, priority) in entries {
            out.extend_from_slice(&state.to_le_bytes());
            out.push(action.index() as u8);
            out.extend_from_slice(&priority.to_le_bytes());
        }
        out.extend_from_slice(&(self.fitted_on as u64).to_le_bytes());
        out.extend_from_slice(&self.fits.to_le_bytes());
        let weights = self.estimate.as_ref().map_or(&[][..], |e| &e.weights[..]);
        out.extend_from_slice(&(weights.len() as u32).to_le_bytes());
        for w in weights {
            out.extend_from_slice(&w.to_le_bytes());
        }
        out.extend_from_slice(&self.relaxed.to_le_bytes());
        out.extend_from_slice(&self.route.unwrap_or(u32::MAX).to_le_bytes());
        out.extend_from_slice(&self.episodes.to_le_bytes());
        out.extend_from_slice(&self.improved_at.to_le_bytes());
        out.extend_from_slice(&self.predicted.unwrap_or(u32::MAX).to_le_bytes());
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Reads an experience file written for `grid`; the message says what is wrong.
    pub fn from_bytes(
        bytes: &[u8],
        grid: &Grid,
        techniques: Techniques,
        max_steps: u32,
    ) -> Result<Experience, String> {
        if bytes.len() < 8 || &bytes[..8] != EXPERIENCE_MAGIC {
            return Err("not a tabletop experience file: it does not start with `TTEXPERI`".into());
        }
        if bytes.len() < 24 {
            return Err("the file is truncated".into());
        }
        let (body, tail) = bytes.split_at(bytes.len() - 4);
        let found = u32::from_le_bytes(tail.try_into().unwrap());
        let computed = crc32fast::hash(body);
        if found != computed {
            return Err(format!(
                "the file is corrupt: its checksum is {found:08x}, its contents give {computed:08x}"
            ));
        }
        let mut r = Reader(&body[8..]);
        let version = r.u32()?;
        if !(1..=EXPERIENCE_VERSION).contains(&version) {
            return Err(format!(
                "format version {version} is not supported: this build reads version {EXPERIENCE_VERSION}"
            ));
        }
        let (w, h) = (r.u32()?, r.u32()?);
        if (w, h) != (grid.width(), grid.height()) {
            return Err(format!(
                "it is for a {w}x{h} table, not {}x{}",
                grid.width(),
                grid.height()
            ));
        }
        let (model, rest) =
            Model::read_from(r.0, grid.action_count(), grid.state_count(), version >= 7)
                .map_err(|e| format!("the model is corrupt: {e}"))?;
        let mut r = Reader(rest);
        let count = r.u64()?;
        // Version 1 ends with the queue; version 2 adds the steps estimate after it.
        let queue_ends = if version == 1 {
            count.saturating_mul(9) != r.0.len() as u64
        } else {
            count.saturating_mul(9) > r.0.len() as u64
        };
        if queue_ends {
            return Err(format!(
                "it claims {count} queued pairs in {} bytes",
                r.0.len()
            ));
        }
        let mut entries = Vec::with_capacity(count as usize);
        for _ in 0..count {
            let state = r.u32()?;
            let action = Action::from_index(r.take(1)?[0] as usize)
                .filter(|a| a.index() < grid.action_count())
                .ok_or("a queued pair has an unknown action")?;
            let priority = f32::from_bits(r.u32()?);
            if state as usize >= model.len()
                || model.state(state).outcome(action).is_none()
                || !(priority > 0.0 && priority.is_finite())
            {
                return Err("a queued pair is not in the model".into());
            }
            entries.push((state, action, priority));
        }
        let mut experience = Experience::new(techniques, max_steps);
        if version >= 2 {
            experience.fitted_on = r.u64()? as usize;
            experience.fits = r.u64()?;
            let n = r.u32()? as usize;
            let after = match version {
                2 => 0,
                3 => 4,
                4 => 8,
                5 => 24,
                _ => 28,
            };
            if n != 0 && n != crate::heuristic::feature_count(grid) || n * 8 + after != r.0.len() {
                return Err(format!(
                    "it claims a steps estimate of {n} weights in {} bytes",
                    r.0.len()
                ));
            }
            let weights: Vec<f64> = (0..n)
                .map(|_| r.take(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())))
                .collect::<Result<_, _>>()?;
            if weights.iter().any(|w| !w.is_finite()) {
                return Err("the steps estimate has a non-finite weight".into());
            }
            experience.estimate = (n > 0).then_some(StepsEstimate { weights });
        }
        if version >= 3 {
            experience.relaxed = r.u32()?;
            if experience.relaxed > super::RELAX_MAX {
                return Err(format!(
                    "it claims the search was relaxed {} times: at most {} are",
                    experience.relaxed,
                    super::RELAX_MAX
                ));
            }
        }
        if version >= 4 {
            experience.route = Some(r.u32()?).filter(|&steps| steps != u32::MAX);
        }
        if version >= 5 {
            experience.episodes = r.u64()?;
            experience.improved_at = r.u64()?;
            if experience.improved_at > experience.episodes {
                return Err(format!(
                    "it claims the route got shorter in episode {} of {}",
                    experience.improved_at, experience.episodes
                ));
            }
        }
        if version >= 6 {
            experience.predicted = Some(r.u32()?).filter(|&steps| steps != u32::MAX);
        }
        experience.model = model;
        if techniques.failures_by_objects {
            experience.model.keep_failures_by_objects(grid.cells());
        }
        experience.sweeper = Sweeper::from_entries(&entries);
        Ok(experience)
    }
}
