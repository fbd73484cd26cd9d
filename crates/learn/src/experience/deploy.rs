//! The policy a planning agent deploys: its values planned on the model alone, and planned
//! again within an episode when the shield keeps out a pair those values would take.

use rustc_hash::FxHashMap;
use tabletop_grid::{Action, ActionMask, Grid, StateCode};

use super::{Experience, loop_value, route_value};
use crate::model::{Known, StateIndex};
use crate::qtable::QTable;

/// Sweeps at most of the consolidated values in a varied world (they only lower values; a route
/// of k steps settles in about k).
const CONSOLIDATE_SWEEPS: usize = 1000;

impl Experience {
    /// The policy a planning agent deploys: its values planned on the model alone. A known pair
    /// is worth what the known transitions make of it (the shortest known route to the final
    /// state, or the value of never reaching it); a pair it never tried is worth −1, as a
    /// failure, so that the deployed policy takes only what it has seen work.
    pub fn consolidate(&self, q: &mut QTable, gamma: f32) {
        self.consolidate_without(q, gamma, |_, _| false);
    }

    /// [`Experience::consolidate`] on the model less the pairs `kept_out` names, which are
    /// worth what an untried pair is.
    pub fn consolidate_without(
        &self,
        q: &mut QTable,
        gamma: f32,
        kept_out: impl Fn(&Known, Action) -> bool,
    ) {
        let model = &self.model;
        let to_goal = model.steps_to_goal_without(&kept_out);
        // V(k steps from the goal) = γ^(k−1)·1 − 0.01·(1 − γ^(k−1))/(1 − γ), from the rewards
        // the model saw; a state with no known route keeps the value of looping forever.
        let loop_value = loop_value(gamma);
        let value = |k: u32| match k {
            u32::MAX => loop_value,
            k => route_value(k, gamma),
        };
        let mut v: Vec<f32> = to_goal.iter().map(|&k| value(k)).collect();
        let all = ActionMask::first(q.action_count());
        let pair = |v: &[f32], known: &Known, a: Action| {
            let value = match known.outcome(a) {
                None => return -1.0,
                Some(_) if kept_out(known, a) => return -1.0,
                Some((r, _, true)) => r,
                Some((r, next, false)) => r + gamma * v[next as usize],
            };
            match known.failure_risk(a) {
                Some((p, failure)) => (1.0 - p) * value + p * failure,
                None => value,
            }
        };
        // In a varied world some pairs also fail: the shortest route's values are then an upper
        // bound, lowered to the fixed point of V(s) = max(loop, max_a Q(s, a)) by sweeps.
        if model.varies() {
            for _ in 0..CONSOLIDATE_SWEEPS {
                let mut change = 0.0f32;
                for i in 0..model.len() {
                    let known = model.state(i as StateIndex);
                    let best = known
                        .safe()
                        .iter()
                        .map(|a| pair(&v, known, a))
                        .fold(loop_value, f32::max);
                    change = change.max((best - v[i]).abs());
                    v[i] = best;
                }
                if change < 1e-6 {
                    break;
                }
            }
        }
        for i in 0..model.len() as StateIndex {
            let known = model.state(i);
            for a in all.iter() {
                *q.value_mut(known.code, a) = pair(&v, known, a);
            }
        }
    }
}

/// The deployed agent's values through one episode at a time. A shield that sees the moment (a
/// camera's) may keep out a pair the consolidated values take, in a placement of the objects
/// the state's code does not tell apart (a cup near its cell's edge): taking the next best
/// value then walks into loops whose worth assumed the pair. The placement lasts until an
/// object moves, so the pair is kept out of every state of the same objects' cells, whatever
/// the dirt, until the shield affords it there again, and the values are planned again on the
/// model without it.
pub struct Replanner<'a> {
    experience: &'a Experience,
    gamma: f32,
    all: ActionMask,
    /// Codes shifted right by this are the objects' cells (the dirt is the low bits).
    dirt_bits: u32,
    /// Per objects' cells, the actions kept out in this episode.
    kept_out: FxHashMap<u64, ActionMask>,
    replanned: Option<QTable>,
}

impl Experience {
    /// The replanner of an agent that plans (whose deployed values are consolidated on its
    /// model); none for one that does not.
    pub fn replanner(&self, grid: &Grid, gamma: f32) -> Option<Replanner<'_>> {
        (self.techniques.planning > 0).then(|| Replanner::new(self, grid, gamma))
    }
}

impl<'a> Replanner<'a> {
    pub fn new(experience: &'a Experience, grid: &Grid, gamma: f32) -> Replanner<'a> {
        Replanner {
            experience,
            gamma,
            all: grid.all_actions(),
            dirt_bits: grid.cells(),
            kept_out: FxHashMap::default(),
            replanned: None,
        }
    }

    /// A new episode: a new placement, nothing kept out.
    pub fn start_episode(&mut self) {
        self.kept_out.clear();
        self.replanned = None;
    }

    /// The values to act on in `state`, where the shield affords `afforded`: `consolidated`
    /// until the shield keeps out the best of them, then those planned without what it kept
    /// out.
    pub fn values<'q>(
        &'q mut self,
        consolidated: &'q QTable,
        state: StateCode,
        afforded: ActionMask,
    ) -> &'q QTable {
        let afforded = afforded.intersect(self.all);
        if afforded.is_empty() {
            return self.replanned.as_ref().unwrap_or(consolidated);
        }
        let cut = {
            let row = self.replanned.as_ref().unwrap_or(consolidated).row(state);
            let best = |mask: ActionMask| {
                mask.iter()
                    .map(|a| row[a.index()])
                    .fold(f32::NEG_INFINITY, f32::max)
            };
            best(afforded) < best(self.all)
        };
        let placement = state.0 >> self.dirt_bits;
        let kept = self.kept_out.get(&placement).copied().unwrap_or_default();
        // A pair the shield affords again here comes back (a source that learns changes its
        // mind); one it keeps out now is kept out where it cuts the values' choice.
        let forbidden = ActionMask::from_bits(self.all.bits() & !afforded.bits());
        let mut now = kept.intersect(forbidden);
        if cut {
            now = ActionMask::from_bits(now.bits() | forbidden.bits());
        }
        if now != kept {
            if now.is_empty() {
                self.kept_out.remove(&placement);
            } else {
                self.kept_out.insert(placement, now);
            }
            self.replanned = (!self.kept_out.is_empty()).then(|| {
                let mut q = consolidated.clone();
                let (kept_out, shift) = (&self.kept_out, self.dirt_bits);
                self.experience
                    .consolidate_without(&mut q, self.gamma, |known, a| {
                        kept_out
                            .get(&(known.code.0 >> shift))
                            .is_some_and(|m| m.contains(a))
                    });
                q
            });
        }
        self.replanned.as_ref().unwrap_or(consolidated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::Techniques;
    use crate::model::test_step as step;
    use tabletop_grid::Status;

    /// On 3x1 (3 dirt bits), s0 cleans straight to the goal, or goes the long way round through
    /// s1 and s2 (other cells of the objects); PutDown leaves s0 as it is. With Clean kept out at
    /// s0, the next best consolidated value is that self-loop (−0.01 + 0.9·1 = 0.89, above the
    /// long way's −0.01 + 0.9·0.89 = 0.791): planned again without Clean, s0 is worth the long
    /// way (0.791) and the loop less (−0.01 + 0.9·0.791).
    #[test]
    fn a_kept_out_pair_is_planned_around_not_looped_on() {
        let grid = Grid::new(3, 1).unwrap();
        let (s0, s1, s2) = (
            StateCode(1 << 3 | 1),
            StateCode(2 << 3 | 1),
            StateCode(3 << 3 | 1),
        );
        let mut e = Experience::new(Techniques::BEST, 100);
        e.model.see(s0, 0);
        let running = |to: StateCode| step(to.0, -0.01, Status::Running);
        e.model
            .observe(s0, Action::Clean, &step(0, 1.0, Status::Final));
        e.model.observe(s0, Action::PutDown, &running(s0));
        e.model.observe(s0, Action::GoRight, &running(s1));
        e.model.observe(s1, Action::GoRight, &running(s2));
        e.model
            .observe(s2, Action::Clean, &step(0, 1.0, Status::Final));
        let mut q = QTable::new(&grid, u64::MAX);
        e.consolidate(&mut q, 0.9);
        let close = |x: f32, y: f32| (x - y).abs() < 1e-6;
        assert_eq!(q.get(s0, Action::Clean), 1.0);
        assert!(close(q.get(s0, Action::PutDown), 0.89));
        assert!(close(q.get(s0, Action::GoRight), 0.791));

        let mut replanner = Replanner::new(&e, &grid, 0.9);
        let all = grid.all_actions();
        // Nothing kept out of what the values take: the consolidated values themselves.
        assert!(std::ptr::eq(replanner.values(&q, s0, all), &q));
        let mut without_clean = all;
        without_clean.remove(Action::Clean);
        let planned = replanner.values(&q, s0, without_clean).clone();
        assert_eq!(planned.get(s0, Action::Clean), -1.0);
        assert!(close(planned.get(s0, Action::GoRight), 0.791));
        assert!(close(planned.get(s0, Action::PutDown), -0.01 + 0.9 * 0.791));
        // The other placements keep their values.
        assert_eq!(planned.get(s2, Action::Clean), 1.0);
        // While the shield keeps it out the pair stays out; afforded again (a source that
        // learned), it comes back; a new episode starts from the consolidated values.
        assert!(!std::ptr::eq(replanner.values(&q, s0, without_clean), &q));
        assert!(std::ptr::eq(replanner.values(&q, s0, all), &q));
        assert!(!std::ptr::eq(replanner.values(&q, s0, without_clean), &q));
        replanner.start_episode();
        assert!(std::ptr::eq(replanner.values(&q, s0, all), &q));
    }
}
