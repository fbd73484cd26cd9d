//! Planning on the model: prioritized sweeping (Moore & Atkeson 1993; Sutton & Barto, 2nd ed.,
//! §8.4, for a deterministic environment). Backups cost computation, never environment steps.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rustc_hash::FxHashMap;
use tabletop_grid::{Action, ActionMask};

use crate::model::{Model, StateIndex};
use crate::qtable::QTable;

/// Priorities at or below this are not queued: the pair's value is already consistent.
pub const THETA: f32 = 1e-5;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    priority: f32,
    /// Insertion number: among equal priorities the older entry first, so that the order of
    /// backups never depends on the heap's layout.
    seq: u64,
    state: StateIndex,
    action: Action,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.priority
            .total_cmp(&other.priority)
            .then_with(|| other.seq.cmp(&self.seq))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The queue of pairs whose values are inconsistent with their successors'.
#[derive(Clone, Debug, Default)]
pub struct Sweeper {
    queue: BinaryHeap<Entry>,
    /// The priority and insertion number each queued pair is queued with; a popped entry that
    /// differs is stale.
    queued: FxHashMap<(StateIndex, Action), (f32, u64)>,
    seq: u64,
}

/// What a backup needs to know of the policy: the actions it may take in a state.
pub trait Allowed {
    fn allowed(&mut self, model: &Model, state: StateIndex) -> ActionMask;
}

impl<F: FnMut(&Model, StateIndex) -> ActionMask> Allowed for F {
    fn allowed(&mut self, model: &Model, state: StateIndex) -> ActionMask {
        self(model, state)
    }
}

impl Sweeper {
    pub fn new() -> Sweeper {
        Sweeper::default()
    }

    pub fn len(&self) -> usize {
        self.queued.len()
    }

    pub fn is_empty(&self) -> bool {
        self.queued.is_empty()
    }

    /// Queues `(state, action)` with priority `p` if `p > θ` and above its queued priority.
    pub fn push(&mut self, state: StateIndex, action: Action, p: f32) {
        if p <= THETA {
            return;
        }
        let slot = self.queued.entry((state, action)).or_insert((0.0, 0));
        if p > slot.0 {
            self.seq += 1;
            *slot = (p, self.seq);
            self.queue.push(Entry {
                priority: p,
                seq: self.seq,
                state,
                action,
            });
        }
    }

    /// `|R + γ max_a Q(S', a) − Q(S, A)|` for a modelled pair (the target of a terminal pair is R).
    pub fn priority<P: Allowed + ?Sized>(
        q: &QTable,
        model: &Model,
        allowed: &mut P,
        gamma: f32,
        state: StateIndex,
        action: Action,
    ) -> f32 {
        (target(q, model, allowed, gamma, state, action) - q.get(model.state(state).code, action))
            .abs()
    }

    /// Up to `n` backups, highest priority first:
    /// `Q(S, A) ← Q(S, A) + α [R + γ max_a Q(S', a) − Q(S, A)]`, then every predecessor of `S`
    /// is queued by how much its own value is now off.
    pub fn plan<P: Allowed + ?Sized>(
        &mut self,
        n: u32,
        q: &mut QTable,
        model: &Model,
        allowed: &mut P,
        alpha: f32,
        gamma: f32,
    ) {
        let mut done = 0;
        while done < n {
            let Some(entry) = self.queue.pop() else { break };
            if self.queued.get(&(entry.state, entry.action)) != Some(&(entry.priority, entry.seq)) {
                continue; // superseded by a later push with a higher priority
            }
            self.queued.remove(&(entry.state, entry.action));
            done += 1;
            let (s, a) = (entry.state, entry.action);
            let r_plus_gamma_max = target(q, model, allowed, gamma, s, a);
            let q_sa = q.value_mut(model.state(s).code, a);
            *q_sa += alpha * (r_plus_gamma_max - *q_sa);
            for &(pred, pred_action) in model.state(s).predecessors() {
                let p = Sweeper::priority(q, model, allowed, gamma, pred, pred_action);
                self.push(pred, pred_action, p);
            }
        }
    }

    /// The queue as (state, action, priority) in pop order, to save with a run.
    pub fn entries(&self) -> Vec<(StateIndex, Action, f32)> {
        let mut live: Vec<Entry> = self
            .queue
            .iter()
            .filter(|e| self.queued.get(&(e.state, e.action)) == Some(&(e.priority, e.seq)))
            .copied()
            .collect();
        live.sort_unstable_by(|a, b| b.cmp(a));
        live.iter()
            .map(|e| (e.state, e.action, e.priority))
            .collect()
    }

    /// A queue that pops `entries` in their order, as [`Sweeper::entries`] gave them.
    pub fn from_entries(entries: &[(StateIndex, Action, f32)]) -> Sweeper {
        let mut sweeper = Sweeper::new();
        // Pushed oldest-first by descending priority, then ties keep their order.
        for &(s, a, p) in entries {
            sweeper.push(s, a, p);
        }
        sweeper
    }
}

/// `R + γ max_{a ∈ allowed(S')} Q(S', a)`, or `R` when the pair ends the episode; for a pair
/// that has also failed, on a share p of its tries, `(1 − p)` of that and `p` of the failure's
/// reward: the outcomes a varied world gives, weighed as seen.
#[inline]
fn target<P: Allowed + ?Sized>(
    q: &QTable,
    model: &Model,
    allowed: &mut P,
    gamma: f32,
    state: StateIndex,
    action: Action,
) -> f32 {
    let known = model.state(state);
    let (r, next, terminal) = known.outcome(action).expect("only tried pairs are planned");
    let value = if terminal {
        r
    } else {
        let row = q.row(model.state(next).code);
        let max = allowed
            .allowed(model, next)
            .iter()
            .map(|a| row[a.index()])
            .fold(f32::NEG_INFINITY, f32::max);
        r + gamma * if max.is_finite() { max } else { 0.0 }
    };
    match known.failure_risk(action) {
        Some((p, failure)) => (1.0 - p) * value + p * failure,
        None => value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::test_step as step;
    use tabletop_grid::{Grid, StateCode, Status};

    fn all(_: &Model, _: StateIndex) -> ActionMask {
        ActionMask::first(5)
    }
    /// Two states: from s0, GoRight reaches s1 (−0.01); from s1, Clean reaches the goal (+1).
    /// With α = 0.5, γ = 0.9, by hand:
    /// backup 1, Q(s1, Clean) = 0 + 0.5 (1 − 0) = 0.5; it queues Q(s0, GoRight) with priority
    /// |−0.01 + 0.9·0.5 − 0| = 0.44;
    /// backup 2, Q(s0, GoRight) = 0 + 0.5 (−0.01 + 0.9·0.5 − 0) = 0.22.
    #[test]
    fn sweeping_backs_the_goal_up_to_its_predecessor_by_hand() {
        let grid = Grid::new(3, 1).unwrap();
        let mut q = QTable::new(&grid, u64::MAX);
        let mut model = Model::new();
        let (s0, s1) = (StateCode(3), StateCode(4));
        model.see(s0, 0);
        model.observe(s0, Action::GoRight, &step(4, -0.01, Status::Running));
        model.observe(s1, Action::Clean, &step(9, 1.0, Status::Final));
        let mut sweeper = Sweeper::new();
        let i1 = model.find(s1).unwrap();
        let p = Sweeper::priority(&q, &model, &mut all, 0.9, i1, Action::Clean);
        assert_eq!(p, 1.0);
        sweeper.push(i1, Action::Clean, p);
        sweeper.plan(1, &mut q, &model, &mut all, 0.5, 0.9);
        assert_eq!(q.get(s1, Action::Clean), 0.5);
        assert_eq!(sweeper.entries(), vec![(0, Action::GoRight, 0.44)]);
        sweeper.plan(1, &mut q, &model, &mut all, 0.5, 0.9);
        assert!((q.get(s0, Action::GoRight) - 0.22).abs() < 1e-7);
        assert!(sweeper.is_empty());
    }

    /// The same two states, GoRight having also failed once in three tries (reward −1): with
    /// Q(s1, Clean) = 0.5, γ = 0.9, by hand its target is
    /// (2/3)·(−0.01 + 0.9·0.5) + (1/3)·(−1) = 0.29333 − 0.33333 = −0.04.
    #[test]
    fn a_pair_that_also_fails_backs_up_both_outcomes_by_hand() {
        let grid = Grid::new(3, 1).unwrap();
        let mut q = QTable::new(&grid, u64::MAX);
        let mut model = Model::new();
        let (s0, s1) = (StateCode(3), StateCode(4));
        model.see(s0, 0);
        let safe = step(4, -0.01, Status::Running);
        model.observe(s0, Action::GoRight, &safe);
        model.observe(s0, Action::GoRight, &safe);
        model.observe(s0, Action::GoRight, &step(4, -1.0, Status::Failed));
        model.observe(s1, Action::Clean, &step(9, 1.0, Status::Final));
        *q.value_mut(s1, Action::Clean) = 0.5;
        let i0 = model.find(s0).unwrap();
        let t = target(&q, &model, &mut all, 0.9, i0, Action::GoRight);
        assert!((t - -0.04).abs() < 1e-6, "{t}");
    }

    #[test]
    fn the_queue_round_trips_in_pop_order() {
        let mut s = Sweeper::new();
        s.push(3, Action::PickUp, 0.5);
        s.push(1, Action::Clean, 0.9);
        s.push(2, Action::GoLeft, 0.5);
        s.push(3, Action::PickUp, 0.7);
        let entries = s.entries();
        assert_eq!(
            entries,
            vec![
                (1, Action::Clean, 0.9),
                (3, Action::PickUp, 0.7),
                (2, Action::GoLeft, 0.5)
            ]
        );
        assert_eq!(Sweeper::from_entries(&entries).entries(), entries);
    }
}
