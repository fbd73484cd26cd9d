//! Frontier exploration: until the goal has been found, try an untried afforded action where
//! the agent stands; where none is left, return along known safe transitions to the deepest
//! known state that still has one, within the steps the episode has left (frontier-based
//! exploration, Yamauchi 1997; "first return, then explore", Ecoffet et al. 2021). Depth is how
//! far along a chain of discoveries a state was first reached, so the agent pushes on from its
//! furthest progress instead of wandering near the start as random exploration does.

use std::collections::VecDeque;

use rand::{Rng, RngExt};
use tabletop_grid::{Action, ActionMask};

use crate::model::{Model, StateIndex};
use crate::planning::Allowed;

/// A route the explorer is following: the states it will pass and the action to take at each.
#[derive(Clone, Debug, Default)]
pub struct Frontier {
    /// Reversed: the next (state, action) is last.
    route: Vec<(StateIndex, Action)>,
    /// The model's size and the steps left when nothing was last found in reach: with no new
    /// pair tried since, and no more steps, nothing is in reach still.
    exhausted: Option<(usize, u32, bool, u64)>,
    /// The breadth-first search's buffers, kept between calls: per state its distance and the
    /// (state, action) it was reached by, and the states it touched.
    dist: Vec<u32>,
    came_from: Vec<Option<(StateIndex, Action)>>,
    touched: Vec<StateIndex>,
}

/// For a state and its candidate actions: the steps through the best of them and those that
/// give them (`None`: no prediction, the state's estimate stands).
pub type Through<'a> = dyn Fn(StateIndex, ActionMask) -> Option<(f64, ActionMask)> + 'a;

/// Which state the explorer heads for.
#[derive(Clone, Copy)]
pub enum Target<'a> {
    /// The deepest with an untried action (before any route to the goal is known).
    Deepest,
    /// The one through which a route looks shortest: steps to get there plus `estimate` of the
    /// steps from there, below `steps_left` (a route no shorter than the known one is no gain).
    /// `key` changes whenever `estimate` or `weight` does.
    Shortest {
        estimate: &'a dyn Fn(StateIndex) -> f64,
        /// The share of the estimate a candidate must leave room for: `distance + weight · h`
        /// below the steps left (the estimate errs both ways; taken whole it cuts routes that
        /// would have been shorter).
        weight: f64,
        /// Where a model predicts what untried actions do: for a state and its candidate
        /// actions, the steps from the state through the best of them (1 + the estimate after
        /// it) and those that give them, in place of the state's own estimate.
        through: Option<&'a Through<'a>>,
        key: u64,
    },
}

impl Target<'_> {
    fn key(&self) -> u64 {
        match self {
            Target::Deepest => u64::MAX,
            Target::Shortest { key, .. } => *key,
        }
    }
}

/// Which untried actions the explorer may try.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reach {
    /// Afforded ones.
    Afforded,
    /// Also those the source forbids: when no afforded one is left in reach, a wrong label may
    /// be what blocks the way.
    Forbidden,
}

impl Frontier {
    pub fn new() -> Frontier {
        Frontier::default()
    }

    /// Forgets the route (at the end of an episode).
    pub fn clear(&mut self) {
        self.route.clear();
        self.exhausted = None;
    }

    /// The explorer's action in `state`, or `None` when no untried action is in reach (then the
    /// caller's own selection applies). `afforded` gives each state's afforded actions;
    /// `forbidden_too` lets it try the others when no afforded one is left in reach.
    #[allow(clippy::too_many_arguments)]
    pub fn next<A: Allowed + ?Sized, R: Rng + ?Sized>(
        &mut self,
        model: &Model,
        state: StateIndex,
        steps_left: u32,
        all: ActionMask,
        afforded: &mut A,
        forbidden_too: bool,
        target: Target<'_>,
        rng: &mut R,
    ) -> Option<Action> {
        let untried = |model: &Model, s: StateIndex, mask: ActionMask| {
            ActionMask::from_bits(mask.bits() & !model.state(s).tried.bits())
        };
        let here = untried(model, state, afforded.allowed(model, state));
        if !here.is_empty() && matches!(target, Target::Deepest) {
            self.route.clear();
            return pick(here, rng);
        }
        if let Some(&(s, a)) = self.route.last() {
            if s == state {
                self.route.pop();
                return Some(a);
            }
            self.route.clear(); // the world did not do what the model said: plan again
        }
        let pairs = model.pairs();
        if self.exhausted.is_some_and(|(p, left, f, k)| {
            p == pairs && steps_left <= left && f == forbidden_too && k == target.key()
        }) {
            return None;
        }
        let mut reaches = vec![Reach::Afforded];
        if forbidden_too {
            reaches.push(Reach::Forbidden);
        }
        for reach in reaches {
            let candidates = |model: &Model, s: StateIndex, afforded: &mut A| match reach {
                Reach::Afforded => untried(model, s, afforded.allowed(model, s)),
                Reach::Forbidden => untried(model, s, all),
            };
            if reach == Reach::Forbidden {
                let here = candidates(model, state, afforded);
                if !here.is_empty() {
                    return pick(here, rng);
                }
            }
            match self.plan_route(model, state, steps_left, afforded, &candidates, target, rng) {
                // The mask the search saw: a source with per-query noise may answer otherwise now.
                Some((s, mask)) if s == state => {
                    return pick(mask, rng);
                }
                Some(_) => {
                    let (s, a) = self.route.pop().expect("a route of at least one step");
                    debug_assert_eq!(s, state);
                    return Some(a);
                }
                None => {}
            }
        }
        self.exhausted = Some((pairs, steps_left, forbidden_too, target.key()));
        None
    }

    /// Breadth-first over known safe, non-terminal transitions from `start`: among the states
    /// with a candidate action and within `steps_left − 1` steps, the best for `target` (ties
    /// at random); stores the route to it and returns it.
    #[allow(clippy::too_many_arguments)]
    fn plan_route<A: Allowed + ?Sized, R: Rng + ?Sized>(
        &mut self,
        model: &Model,
        start: StateIndex,
        steps_left: u32,
        afforded: &mut A,
        candidates: &dyn Fn(&Model, StateIndex, &mut A) -> ActionMask,
        target: Target<'_>,
        rng: &mut R,
    ) -> Option<(StateIndex, ActionMask)> {
        // Every entry is back at "unreached" after each search: only the touched ones are reset.
        self.dist.resize(model.len(), u32::MAX);
        self.came_from.resize(model.len(), None);
        let (dist, came_from) = (&mut self.dist, &mut self.came_from);
        dist[start as usize] = 0;
        self.touched.push(start);
        let mut queue = VecDeque::from([start]);
        let (mut best_score, mut best, mut ties) = (f64::NEG_INFINITY, None, 0u32);
        while let Some(s) = queue.pop_front() {
            let d = dist[s as usize];
            let score = |mask: ActionMask| match target {
                Target::Deepest => (s != start).then(|| (model.state(s).depth as f64, mask)),
                Target::Shortest {
                    estimate,
                    weight,
                    through,
                    ..
                } => {
                    let (h, mask) = through
                        .and_then(|through| through(s, mask))
                        .unwrap_or_else(|| (estimate(s), mask));
                    (d as f64 + weight * h < steps_left as f64).then_some((-(d as f64 + h), mask))
                }
            };
            let mask = candidates(model, s, afforded);
            if let Some((score, mask)) = (!mask.is_empty()).then(|| score(mask)).flatten() {
                // Reservoir sampling among the best: one draw per tie, in BFS order.
                if best.is_none() || score > best_score {
                    (best_score, best, ties) = (score, Some((s, mask)), 1);
                } else if score == best_score {
                    ties += 1;
                    if rng.random_range(0..ties) == 0 {
                        best = Some((s, mask));
                    }
                }
            }
            // The candidate action itself needs one step more.
            if d + 2 > steps_left {
                continue;
            }
            let known = model.state(s);
            let edges = ActionMask::from_bits(
                known.safe().bits() & !known.terminal.bits() & afforded.allowed(model, s).bits(),
            );
            for a in edges.iter() {
                let (_, next, _) = known.outcome(a).expect("a tried action");
                if dist[next as usize] == u32::MAX {
                    dist[next as usize] = d + 1;
                    came_from[next as usize] = Some((s, a));
                    self.touched.push(next);
                    queue.push_back(next);
                }
            }
        }
        if let Some((mut at, _)) = best {
            self.route.clear();
            while let Some((prev, a)) = came_from[at as usize] {
                self.route.push((prev, a));
                at = prev;
            }
        }
        for &t in &self.touched {
            dist[t as usize] = u32::MAX;
            came_from[t as usize] = None;
        }
        self.touched.clear();
        best
    }
}

/// A uniform draw from a mask; `None` from an empty one.
pub(crate) fn pick<R: Rng + ?Sized>(mask: ActionMask, rng: &mut R) -> Option<Action> {
    if mask.is_empty() {
        return None;
    }
    mask.nth(rng.random_range(0..mask.len() as u32) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;
    use tabletop_grid::{StateCode, Status};

    fn moved(to: u64) -> tabletop_grid::Step {
        crate::model::test_step(to, -0.01, Status::Running)
    }

    /// A line 0 → 1 → 2 by GoRight, each state's other actions tried (no-ops), except at 2:
    /// standing at 0 the explorer walks to 2, the deepest state with an untried action.
    #[test]
    fn returns_to_the_deepest_untried_state() {
        let all = ActionMask::first(5);
        let mut model = Model::new();
        model.see(StateCode(0), 0);
        for s in 0..3u64 {
            for a in all.iter() {
                let to = if a == Action::GoRight && s < 2 {
                    s + 1
                } else {
                    s
                };
                if s < 2 || a == Action::PickUp {
                    model.observe(StateCode(s), a, &moved(to));
                }
            }
        }
        let mut afforded = |_: &Model, _: StateIndex| all;
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        let mut frontier = Frontier::new();
        let start = model.find(StateCode(0)).unwrap();
        let next = |f: &mut Frontier, s, left, rng: &mut Pcg64Mcg, afforded: &mut _| {
            f.next(&model, s, left, all, afforded, false, Target::Deepest, rng)
        };
        assert_eq!(
            next(&mut frontier, start, 10, &mut rng, &mut afforded),
            Some(Action::GoRight)
        );
        let one = model.find(StateCode(1)).unwrap();
        assert_eq!(
            next(&mut frontier, one, 9, &mut rng, &mut afforded),
            Some(Action::GoRight)
        );
        let two = model.find(StateCode(2)).unwrap();
        let a = next(&mut frontier, two, 8, &mut rng, &mut afforded).unwrap();
        assert_ne!(a, Action::PickUp, "PickUp was tried at 2");
        // Not enough steps left to reach 2 and try something there: nothing in reach.
        frontier.clear();
        assert_eq!(next(&mut frontier, start, 2, &mut rng, &mut afforded), None);
        // With the untried actions at 2 forbidden, nothing is in reach unless forbidden ones
        // may be tried.
        let mut shielded = |m: &Model, s: StateIndex| m.state(s).tried;
        let a = frontier.next(
            &model,
            start,
            10,
            all,
            &mut shielded,
            false,
            Target::Deepest,
            &mut rng,
        );
        assert_eq!(a, None);
        let a = frontier.next(
            &model,
            start,
            10,
            all,
            &mut shielded,
            true,
            Target::Deepest,
            &mut rng,
        );
        assert_eq!(a, Some(Action::GoRight));
    }

    /// A line 0 → 1 → 2 by GoRight, every action but Clean tried in each state.
    fn line_with_clean_untried(all: ActionMask) -> Model {
        let mut model = Model::new();
        model.see(StateCode(0), 0);
        for s in 0..3u64 {
            for a in all.iter().filter(|&a| a != Action::Clean) {
                let to = if a == Action::GoRight && s < 2 {
                    s + 1
                } else {
                    s
                };
                model.observe(StateCode(s), a, &moved(to));
            }
        }
        model
    }

    /// A line 0 → 1 → 2 by GoRight where Clean is untried in each state, and estimates h of
    /// the steps from each: the explorer heads for the least `distance + h`, and gives up where
    /// `distance + 0.8 h` leaves no room within the steps left.
    #[test]
    fn heads_for_the_state_where_a_route_looks_shortest() {
        let all = ActionMask::first(5);
        let model = line_with_clean_untried(all);
        let start = model.find(StateCode(0)).unwrap();
        let mut afforded = |_: &Model, _: StateIndex| all;
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        let mut go = |h: [f64; 3], steps_left: u32| {
            let estimate = |i: StateIndex| h[model.state(i).code.0 as usize];
            let target = Target::Shortest {
                estimate: &estimate,
                weight: 0.8,
                through: None,
                key: 0,
            };
            Frontier::new().next(
                &model,
                start,
                steps_left,
                all,
                &mut afforded,
                false,
                target,
                &mut rng,
            )
        };
        // 0 + 4, 1 + 5, 2 + 1: to state 2.
        assert_eq!(go([4.0, 5.0, 1.0], 10), Some(Action::GoRight));
        // 0 + 4, 1 + 5, 2 + 6: Clean right here.
        assert_eq!(go([4.0, 5.0, 6.0], 10), Some(Action::Clean));
        // 0 + 0.8·4 = 3.2 and more elsewhere: nothing fits in 3 steps.
        assert_eq!(go([4.0, 5.0, 6.0], 3), None);
    }

    /// The same line, with a model that predicts Clean at state 1 leads 2 steps from the goal
    /// and knows nothing of Clean elsewhere (worth the state's own estimate): the candidate is
    /// ranked by the steps through its best action, 1 + 1 + 2 = 4 at state 1 against 0 + 6 and
    /// 2 + 6, so the explorer heads there although state 1's own estimate is the worst.
    #[test]
    fn ranks_a_candidate_by_the_steps_through_its_best_action() {
        let all = ActionMask::first(5);
        let model = line_with_clean_untried(all);
        let start = model.find(StateCode(0)).unwrap();
        let h = [6.0, 9.0, 6.0];
        let estimate = |i: StateIndex| h[model.state(i).code.0 as usize];
        let through = |i: StateIndex, mask: ActionMask| {
            let at_one = model.state(i).code == StateCode(1);
            let steps = if at_one { 1.0 + 2.0 } else { estimate(i) };
            let mut clean = ActionMask::EMPTY;
            clean.insert(Action::Clean);
            Some((steps, mask.intersect(clean)))
        };
        let with_model = Target::Shortest {
            estimate: &estimate,
            weight: 1.0,
            through: Some(&through),
            key: 0,
        };
        // Without the model's prediction, state 1 (1 + 9) loses to Clean at the start (0 + 6).
        let plain = Target::Shortest {
            estimate: &estimate,
            weight: 1.0,
            through: None,
            key: 0,
        };
        let mut afforded = |_: &Model, _: StateIndex| all;
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        let mut next = |frontier: &mut Frontier, state, left, target| {
            frontier.next(
                &model,
                state,
                left,
                all,
                &mut afforded,
                false,
                target,
                &mut rng,
            )
        };
        let mut frontier = Frontier::new();
        assert_eq!(
            next(&mut frontier, start, 20, with_model),
            Some(Action::GoRight)
        );
        let one = model.find(StateCode(1)).unwrap();
        assert_eq!(
            next(&mut frontier, one, 19, with_model),
            Some(Action::Clean)
        );
        let next = next(&mut Frontier::new(), start, 20, plain);
        assert_eq!(next, Some(Action::Clean));
    }
}
