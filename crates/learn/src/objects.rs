//! A model of what each action does to the objects' placement (the arm's, the cup's and the
//! sponge's cells and what is held), whatever the dirt, and which dirty cells it cleans: a
//! factored model (Boutilier, Dearden & Goldszmidt 2000) learned from the pairs the agent has
//! tried. Where the tabular model knows one state, this one predicts the step in every state
//! of the same placement, so the steps from any state to a clean table can be counted in it
//! (breadth-first backwards over placement × dirt): the guided search's estimate of how short
//! a route through a state can be.
//!
//! Its assumptions are checked against every step it learns from, and it stands down (the
//! search falls back to its fitted estimate) when one is contradicted: an action's outcome on
//! the placement does not depend on the dirt, dirt is only ever cleaned, an action cleans the
//! same cells of a placement whatever else is dirty, and a step ends the task exactly when no
//! dirt is left.

use std::collections::VecDeque;

use rustc_hash::FxHashMap;
use tabletop_grid::{Action, StateCode};

use crate::model::Model;

/// Placements × dirt masks above which the count is not made (a 4x4 table's 805 M): the
/// search keeps its fitted estimate.
pub const MAX_COUNTED_STATES: usize = 1 << 24;

/// What the model predicts of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    /// Not learned in this placement (or seen to vary).
    Unknown,
    Fails,
    To(StateCode),
}

/// What one action does in one placement, as learned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Effect {
    Untried,
    Fails,
    /// To the placement of index `to`, cleaning the dirty cells of `cleans`; `keeps`, the
    /// dirty cells seen to stay dirty (a cell in both contradicts the model).
    Moves {
        to: u32,
        cleans: u32,
        keeps: u32,
    },
    /// Seen to do two different things: not used.
    Varies,
}

/// The learned factored model, and the steps to a clean table counted in it.
#[derive(Clone, Debug)]
pub struct ObjectsModel {
    dirt_bits: u32,
    /// Placement × dirt states up to which the steps are counted ([`MAX_COUNTED_STATES`]).
    count_bound: usize,
    index: FxHashMap<u64, u32>,
    /// Per placement index, its placement (a code shifted by the dirt's bits).
    codes: Vec<u64>,
    effects: Vec<[Effect; 7]>,
    /// The most dirty cells one learned step has cleaned (at least 1).
    most_cleaned: u32,
    /// An assumption was contradicted: the model stands down for the rest of the run.
    contradicted: bool,
    /// Per placement × dirt, the steps to a clean table (`u16::MAX`: no known way), as last
    /// counted, and whether the model has learned anything since.
    steps: Vec<u16>,
    counted: bool,
    /// Past [`MAX_COUNTED_STATES`], what the tours are made of, as last prepared.
    tours: Tours,
}

/// For a table too large to count: per learned step that cleans, its placement, what it
/// cleans and the placement after it; and per placement, the cleaning steps it has a known way
/// to, nearest first, with the steps to each (breadth-first backwards over the placements).
#[derive(Clone, Debug, Default)]
struct Tours {
    cleaners: Vec<(u32, u32, u32)>,
    /// Placement `p`'s entries are `nearest[starts[p]..starts[p + 1]]`: (steps, cleaner).
    nearest: Vec<(u16, u32)>,
    starts: Vec<usize>,
}

impl ObjectsModel {
    /// An empty model for codes whose low `dirt_bits` bits are the dirt.
    pub fn new(dirt_bits: u32) -> ObjectsModel {
        ObjectsModel {
            dirt_bits,
            count_bound: MAX_COUNTED_STATES,
            index: FxHashMap::default(),
            codes: Vec::new(),
            effects: Vec::new(),
            most_cleaned: 1,
            contradicted: false,
            steps: Vec::new(),
            counted: false,
            tours: Tours::default(),
        }
    }

    /// The model of every pair `model` has tried, in its order (a model read back from a file
    /// gives the same counts as the one that was saved).
    pub fn from_model(model: &Model, dirt_bits: u32) -> ObjectsModel {
        let mut objects = ObjectsModel::new(dirt_bits);
        for i in 0..model.len() as u32 {
            let known = model.state(i);
            for a in known.tried.iter() {
                let (_, next, terminal) = known.outcome(a).expect("a tried action");
                let failed = known.failed.contains(a);
                let to = model.state(next).code;
                objects.learn(known.code, a, to, failed, terminal && !failed);
            }
        }
        objects
    }

    fn placement(&mut self, code: StateCode) -> u32 {
        let next = self.effects.len() as u32;
        let index = *self.index.entry(code.0 >> self.dirt_bits).or_insert(next);
        if index == next {
            self.codes.push(code.0 >> self.dirt_bits);
            self.effects.push([Effect::Untried; 7]);
        }
        index
    }

    /// Learns from one tried pair: `action` in `from` led to `to`, failing or not, ending the
    /// task (`reached_goal`) or not.
    pub fn learn(
        &mut self,
        from: StateCode,
        action: Action,
        to: StateCode,
        failed: bool,
        reached_goal: bool,
    ) {
        let dirt_mask = (1u64 << self.dirt_bits) - 1;
        let (dirt, dirt_after) = ((from.0 & dirt_mask) as u32, (to.0 & dirt_mask) as u32);
        let placements = self.effects.len();
        let p = self.placement(from);
        let p_after = self.placement(to);
        let effect = &mut self.effects[p as usize][action.index()];
        let before = *effect;
        *effect = match (*effect, failed) {
            (Effect::Untried, true) => Effect::Fails,
            (Effect::Fails, true) => Effect::Fails,
            (Effect::Untried, false) => Effect::Moves {
                to: p_after,
                cleans: dirt & !dirt_after,
                keeps: dirt & dirt_after,
            },
            (Effect::Moves { to, cleans, keeps }, false) if to == p_after => {
                let (cleans, keeps) = (cleans | (dirt & !dirt_after), keeps | (dirt & dirt_after));
                if cleans & keeps == 0 {
                    Effect::Moves { to, cleans, keeps }
                } else {
                    Effect::Varies
                }
            }
            _ => Effect::Varies,
        };
        self.most_cleaned = self.most_cleaned.max((dirt & !dirt_after).count_ones());
        if !failed && (dirt_after & !dirt != 0 || reached_goal != (dirt_after == 0)) {
            self.contradicted = true;
        }
        self.counted &= *effect == before && self.effects.len() == placements;
    }

    /// Whether the model stands: no assumption contradicted.
    pub fn stands(&self) -> bool {
        !self.contradicted
    }

    /// Whether its steps to the goal are counted exactly (placement × dirt within
    /// [`MAX_COUNTED_STATES`]); past it they are a greedy tour's.
    pub fn counts(&self) -> bool {
        self.effects.len() << self.dirt_bits <= self.count_bound
    }

    /// Counts the steps to a clean table again (or prepares the tours) if the model has
    /// learned anything since (read by [`ObjectsModel::steps_to_goal`]).
    pub fn recount(&mut self) {
        if self.stands() && !self.counted {
            match self.counts() {
                true => self.count(),
                false => self.prepare_tours(),
            }
            self.counted = true;
        }
    }

    /// The steps from `code` to a clean table in the model as last counted (at least 1),
    /// `None` where it knows no way, has stood down, or was not counted. Past
    /// [`MAX_COUNTED_STATES`], the steps of a greedy tour instead: from the placement, on to
    /// the nearest step that cleans a cell still dirty, until none is (a way the model knows,
    /// so never fewer than the count's).
    pub fn steps_to_goal(&self, code: StateCode) -> Option<u32> {
        if !self.stands() {
            return None;
        }
        let p = *self.index.get(&(code.0 >> self.dirt_bits))? as usize;
        let dirt = (code.0 & ((1u64 << self.dirt_bits) - 1)) as u32;
        if !self.counts() {
            return self.tour(p, dirt);
        }
        let steps = *self.steps.get((p << self.dirt_bits) + dirt as usize)?;
        (steps != u16::MAX).then_some(steps as u32)
    }

    fn tour(&self, from: usize, dirt: u32) -> Option<u32> {
        let tours = &self.tours;
        let (mut at, mut left, mut steps) = (from, dirt, 0u32);
        while left != 0 {
            let entries = &tours.nearest[*tours.starts.get(at)?..*tours.starts.get(at + 1)?];
            let (to, k) = *entries
                .iter()
                .find(|&&(_, k)| tours.cleaners[k as usize].1 & left != 0)?;
            let (_, cleans, after) = tours.cleaners[k as usize];
            steps += to as u32 + 1;
            left &= !cleans;
            at = after as usize;
        }
        Some(steps.max(1))
    }

    fn prepare_tours(&mut self) {
        let n = self.effects.len();
        let mut into: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut cleaners = Vec::new();
        for (p, effects) in self.effects.iter().enumerate() {
            for effect in effects {
                if let Effect::Moves { to, cleans, .. } = *effect {
                    into[to as usize].push(p as u32);
                    if cleans != 0 {
                        cleaners.push((p as u32, cleans, to));
                    }
                }
            }
        }
        let mut reach: Vec<Vec<(u16, u32)>> = vec![Vec::new(); n];
        let (mut dist, mut queue) = (vec![u16::MAX; n], VecDeque::new());
        for (k, &(p, _, _)) in cleaners.iter().enumerate() {
            dist.fill(u16::MAX);
            dist[p as usize] = 0;
            queue.push_back(p);
            while let Some(q) = queue.pop_front() {
                reach[q as usize].push((dist[q as usize], k as u32));
                for &before in &into[q as usize] {
                    if dist[before as usize] == u16::MAX {
                        dist[before as usize] = dist[q as usize] + 1;
                        queue.push_back(before);
                    }
                }
            }
        }
        let (mut nearest, mut starts) = (Vec::new(), vec![0]);
        for mut entries in reach {
            entries.sort_unstable();
            nearest.extend(entries);
            starts.push(nearest.len());
        }
        self.tours = Tours {
            cleaners,
            nearest,
            starts,
        };
    }

    /// The fewest steps from `code` to a clean table by what the model has seen of cleaning
    /// (each step cleans at most the most cells one step has), at least 1: a bound below the
    /// steps through an action it has not learned.
    pub fn fewest_steps(&self, code: StateCode) -> u32 {
        let dirt = (code.0 & ((1u64 << self.dirt_bits) - 1)).count_ones();
        dirt.div_ceil(self.most_cleaned).max(1)
    }

    /// What `action` does from `code` by the model.
    pub fn predict(&self, code: StateCode, action: Action) -> Prediction {
        let Some(&p) = self.index.get(&(code.0 >> self.dirt_bits)) else {
            return Prediction::Unknown;
        };
        match self.effects[p as usize][action.index()] {
            _ if !self.stands() => Prediction::Unknown,
            Effect::Moves { to, cleans, .. } => {
                let placement = self.codes[to as usize];
                let dirt = code.0 & ((1u64 << self.dirt_bits) - 1) & !(cleans as u64);
                Prediction::To(StateCode(placement << self.dirt_bits | dirt))
            }
            Effect::Fails => Prediction::Fails,
            Effect::Untried | Effect::Varies => Prediction::Unknown,
        }
    }

    /// Breadth-first backwards from the steps that clean the last dirt: a step that cleans
    /// `m` in placement `p` to `p'` leads from (p, d) to (p', d ∖ m), so the predecessors of
    /// (p', d') by it are (p, d' ∪ x) for every x ⊆ m, where d' has no cell of m.
    fn count(&mut self) {
        let size = 1usize << self.dirt_bits;
        let slot = |p: u32, d: u32| ((p as usize) << self.dirt_bits) + d as usize;
        self.steps.clear();
        self.steps.resize(self.effects.len() * size, u16::MAX);
        let mut into: Vec<Vec<(u32, u32)>> = vec![Vec::new(); self.effects.len()];
        let mut queue = VecDeque::new();
        for (p, effects) in self.effects.iter().enumerate() {
            for effect in effects {
                if let Effect::Moves { to, cleans, .. } = *effect {
                    into[to as usize].push((p as u32, cleans));
                    // Every non-empty dirt within what the step cleans: one step from clean.
                    for_subsets(cleans, |d| {
                        if d != 0 && self.steps[slot(p as u32, d)] == u16::MAX {
                            self.steps[slot(p as u32, d)] = 1;
                            queue.push_back((p as u32, d));
                        }
                    });
                }
            }
        }
        while let Some((p_after, dirt_after)) = queue.pop_front() {
            let steps = self.steps[slot(p_after, dirt_after)];
            for &(p, cleans) in &into[p_after as usize] {
                if dirt_after & cleans != 0 {
                    continue;
                }
                for_subsets(cleans, |x| {
                    let s = slot(p, dirt_after | x);
                    if self.steps[s] == u16::MAX {
                        self.steps[s] = steps + 1;
                        queue.push_back((p, dirt_after | x));
                    }
                });
            }
        }
    }
}

/// Calls `f` on every subset of `mask`, the empty one included.
fn for_subsets(mask: u32, mut f: impl FnMut(u32)) {
    let mut x = mask;
    loop {
        f(x);
        if x == 0 {
            break;
        }
        x = (x - 1) & mask;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tabletop_grid::{Env, Grid, GridEnv, Object, Scene, State, Status};

    #[test]
    fn subsets_of_a_mask_are_each_visited_once() {
        let mut seen = Vec::new();
        for_subsets(0b101, |x| seen.push(x));
        assert_eq!(seen, [0b101, 0b100, 0b001, 0]);
    }

    /// 2x1 by hand, the arm holding the sponge at cell 0, the cup standing at cell 1: with
    /// Clean learned at cell 0 (from both cells dirty) and Go Right and Clean at cell 1 (from
    /// cell 1 alone dirty), the model counts states it never saw: cell 0 alone dirty is one
    /// step from clean, both dirty at cell 0 three (Clean, Go Right, Clean).
    #[test]
    fn counts_the_steps_of_states_it_never_saw() {
        let grid = Grid::new(2, 1).unwrap();
        let state = |dirty, arm| {
            grid.encode(&State {
                dirty,
                arm,
                cup: 1,
                sponge: arm,
                held: Some(Object::Sponge),
            })
        };
        let mut objects = ObjectsModel::new(grid.cells());
        objects.learn(state(0b11, 0), Action::Clean, state(0b10, 0), false, false);
        objects.learn(
            state(0b10, 0),
            Action::GoRight,
            state(0b10, 1),
            false,
            false,
        );
        // Wiping under the cup fails, whatever the dirt.
        objects.learn(state(0b10, 1), Action::Clean, state(0b10, 1), true, false);
        objects.recount();
        assert_eq!(objects.steps_to_goal(state(0b01, 0)), Some(1));
        assert_eq!(
            objects.steps_to_goal(state(0b11, 0)),
            None,
            "cell 1 is never cleaned"
        );
        // Cleaning at cell 1 with the cup there failed: only a cup moved away would do.
        assert_eq!(objects.steps_to_goal(state(0b10, 1)), None);
    }

    /// What the model predicts, by hand on 3x1 with the sponge held at cell 0: Clean learned
    /// from cells 0 and 2 dirty predicts cell 0 cleaned from any dirt of that placement, an
    /// action never tried there is unknown, one that failed fails; the fewest steps are the
    /// dirty cells (a step has cleaned one at most).
    #[test]
    fn predicts_a_step_in_every_dirt_of_a_placement() {
        let grid = Grid::new(3, 1).unwrap();
        let state = |dirty| {
            grid.encode(&State {
                dirty,
                arm: 0,
                cup: 2,
                sponge: 0,
                held: Some(Object::Sponge),
            })
        };
        let mut objects = ObjectsModel::new(grid.cells());
        objects.learn(state(0b101), Action::Clean, state(0b100), false, false);
        objects.learn(state(0b101), Action::PickUp, state(0b101), true, false);
        assert_eq!(
            objects.predict(state(0b011), Action::Clean),
            Prediction::To(state(0b010))
        );
        assert_eq!(
            objects.predict(state(0b110), Action::Clean),
            Prediction::To(state(0b110))
        );
        assert_eq!(
            objects.predict(state(0b011), Action::PickUp),
            Prediction::Fails
        );
        assert_eq!(
            objects.predict(state(0b011), Action::GoRight),
            Prediction::Unknown
        );
        assert_eq!(objects.fewest_steps(state(0b111)), 3);
        assert_eq!(objects.fewest_steps(state(0)), 1);
    }

    /// Teaches `objects` every pair of every reachable state of `grid`; the states.
    fn learn_every_pair(grid: &Grid, objects: &mut ObjectsModel) -> Vec<State> {
        let states: Vec<State> = grid.reachable_states().collect();
        for s in &states {
            for &a in grid.actions() {
                let t = grid.transition(s, a);
                let (from, to) = (grid.encode(s), grid.encode(&t.next));
                let (failed, goal) = (t.status == Status::Failed, t.status == Status::Final);
                objects.learn(from, a, to, failed, goal);
            }
        }
        states
    }

    /// On 3x1, the model of every pair of every reachable state counts the rules' own shortest
    /// route from each state (A*, `shortest_route`).
    #[test]
    fn learned_from_every_pair_it_counts_the_shortest_routes() {
        let grid = Grid::new(3, 1).unwrap();
        let mut objects = ObjectsModel::new(grid.cells());
        let states = learn_every_pair(&grid, &mut objects);
        objects.recount();
        for s in states.iter().filter(|s| s.dirty != 0) {
            let by_rules = tabletop_grid::shortest_route(&grid, s, 1 << 20);
            assert_eq!(objects.steps_to_goal(grid.encode(s)), by_rules, "{s:?}");
        }
    }

    /// With the count's bound set below 3x1's states, the same model of every pair gives tours
    /// instead: never fewer steps than the shortest route, the same from every state with one
    /// dirty cell (nearest cleaning step, then done), and more from some (a greedy order).
    #[test]
    fn past_the_bound_a_greedy_tour_is_at_least_the_shortest_route() {
        let grid = Grid::new(3, 1).unwrap();
        let mut objects = ObjectsModel::new(grid.cells());
        objects.count_bound = 8;
        let states = learn_every_pair(&grid, &mut objects);
        assert!(!objects.counts());
        objects.recount();
        let mut longer = 0;
        for s in states.iter().filter(|s| s.dirty != 0) {
            let shortest = tabletop_grid::shortest_route(&grid, s, 1 << 20).unwrap();
            let tour = objects.steps_to_goal(grid.encode(s)).unwrap();
            assert!(tour >= shortest, "{s:?}: tour {tour}, shortest {shortest}");
            if s.dirty.count_ones() == 1 {
                assert_eq!(tour, shortest, "{s:?}");
            }
            longer += (tour > shortest) as u32;
        }
        assert!(longer > 0);
    }

    /// A step that ends the task with dirt left contradicts the model: it stands down.
    #[test]
    fn a_contradicted_model_stands_down() {
        let mut env = GridEnv::new(Scene::paper(3, 1).unwrap(), 100);
        let s = env.reset(0);
        let mut objects = ObjectsModel::new(3);
        let step = env.step(Action::GoRight);
        objects.learn(s, Action::GoRight, step.observation, false, false);
        assert!(objects.stands());
        objects.learn(s, Action::GoLeft, s, false, true);
        assert!(!objects.stands());
        objects.recount();
        assert_eq!(objects.steps_to_goal(s), None);
    }
}
