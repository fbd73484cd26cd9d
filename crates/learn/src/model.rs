//! What the agent has seen of its environment: a deterministic model of every (state, action)
//! pair it has tried (the grid is deterministic, and the physics backend agrees with it), with
//! each known state's depth and predecessors. Planning, frontier exploration and the adaptive
//! shield all read it; it costs memory and computation, never environment steps.

use rustc_hash::FxHashMap;
use tabletop_grid::{Action, ActionMask, StateCode, Status, Step};

/// Index of a known state in a [`Model`].
pub type StateIndex = u32;

/// One known state and what each of its tried actions did.
#[derive(Clone, Debug, PartialEq)]
pub struct Known {
    pub code: StateCode,
    /// Steps from an episode's start along the path by which the state was first reached.
    pub depth: u32,
    /// Actions tried here.
    pub tried: ActionMask,
    /// Tried actions that led to a failed state.
    pub failed: ActionMask,
    /// Tried actions whose step ended the episode (failed or final).
    pub terminal: ActionMask,
    /// Tried actions that failed on one try and not on another: a world that varies (the
    /// physics' draws) decides them, not the state. The outcome kept is the first.
    pub varied: ActionMask,
    /// Per action: the times it was tried here and the times it failed (saturating).
    tries: [u16; 7],
    fails: [u16; 7],
    /// Per action: the reward of its last failure here (what a varied pair risks).
    fail_reward: [f32; 7],
    /// Per tried action: the successor and the reward.
    next: [StateIndex; 7],
    reward: [f32; 7],
    /// The (state, action) pairs seen to lead here, for planning backwards.
    predecessors: Vec<(StateIndex, Action)>,
}

impl Known {
    /// Tried here and seen not to fail.
    pub fn safe(&self) -> ActionMask {
        ActionMask::from_bits(self.tried.bits() & !self.failed.bits())
    }

    /// For a pair whose outcome kept is safe but that has also failed here: the share of its
    /// tries that failed and the reward of a failure, what planning weighs its value with.
    pub fn failure_risk(&self, action: Action) -> Option<(f32, f32)> {
        let i = action.index();
        (self.varied.contains(action) && !self.failed.contains(action)).then(|| {
            (
                self.fails[i] as f32 / self.tries[i] as f32,
                self.fail_reward[i],
            )
        })
    }

    /// What `action` did here: (reward, successor, terminal), if it was tried.
    pub fn outcome(&self, action: Action) -> Option<(f32, StateIndex, bool)> {
        let i = action.index();
        self.tried
            .contains(action)
            .then(|| (self.reward[i], self.next[i], self.terminal.contains(action)))
    }

    pub fn predecessors(&self) -> &[(StateIndex, Action)] {
        &self.predecessors
    }
}

/// The agent's model of the transitions it has seen.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model {
    index: FxHashMap<u64, StateIndex>,
    states: Vec<Known>,
    /// A step has reached a final state.
    goal_found: bool,
    /// Tried pairs, counted as they are added.
    pairs: usize,
    /// Some pair has both failed and not.
    varies: bool,
    /// Per action: the states where it was tried, and those where it failed.
    tried_by_action: [u32; 7],
    failed_by_action: [u32; 7],
    /// With failures kept by the objects' placement: the dirt's bits in a code (a code shifted
    /// by them is the placement), and per placement the actions that failed there.
    objects_shift: u32,
    failed_by_objects: FxHashMap<u64, ActionMask>,
}

impl Model {
    pub fn new() -> Model {
        Model::default()
    }

    /// Known states.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// Tried (state, action) pairs.
    pub fn pairs(&self) -> usize {
        self.pairs
    }

    /// How often `action` has failed where it was tried, as `(failed + 1)/(tried + 2)`: the
    /// rule of succession, so that an action never tried counts as a coin toss.
    pub fn failure_rate(&self, action: Action) -> f64 {
        let i = action.index();
        (self.failed_by_action[i] as f64 + 1.0) / (self.tried_by_action[i] as f64 + 2.0)
    }

    /// Some pair has both failed and not: the world varies between tries.
    pub fn varies(&self) -> bool {
        self.varies
    }

    /// Some step has reached a final state.
    pub fn goal_found(&self) -> bool {
        self.goal_found
    }

    pub fn find(&self, code: StateCode) -> Option<StateIndex> {
        self.index.get(&code.0).copied()
    }

    pub fn get(&self, code: StateCode) -> Option<&Known> {
        self.find(code).map(|i| &self.states[i as usize])
    }

    pub fn state(&self, index: StateIndex) -> &Known {
        &self.states[index as usize]
    }

    /// The index of `code`, adding it at `depth` if it is new.
    pub fn see(&mut self, code: StateCode, depth: u32) -> StateIndex {
        let next = self.states.len() as StateIndex;
        let index = *self.index.entry(code.0).or_insert(next);
        if index == next {
            self.states.push(Known {
                code,
                depth,
                tried: ActionMask::EMPTY,
                failed: ActionMask::EMPTY,
                terminal: ActionMask::EMPTY,
                varied: ActionMask::EMPTY,
                tries: [0; 7],
                fails: [0; 7],
                fail_reward: [0.0; 7],
                next: [0; 7],
                reward: [0.0; 7],
                predecessors: Vec::new(),
            });
        }
        index
    }

    /// Keeps the failures by the objects' placement from now on, codes having `dirt_bits` bits
    /// of dirt: the failures known so far are placed at once.
    pub fn keep_failures_by_objects(&mut self, dirt_bits: u32) {
        if self.objects_shift == dirt_bits {
            return;
        }
        self.objects_shift = dirt_bits;
        self.failed_by_objects.clear();
        for k in &self.states {
            if !k.failed.is_empty() {
                let placed = self
                    .failed_by_objects
                    .entry(k.code.0 >> dirt_bits)
                    .or_default();
                *placed = ActionMask::from_bits(placed.bits() | k.failed.bits());
            }
        }
    }

    /// The actions that failed in a state of `code`'s objects' placement, whatever its dirt;
    /// none unless failures are kept by placement.
    pub fn failed_by_objects(&self, code: StateCode) -> ActionMask {
        match self.objects_shift {
            0 => ActionMask::EMPTY,
            shift => self
                .failed_by_objects
                .get(&(code.0 >> shift))
                .copied()
                .unwrap_or_default(),
        }
    }

    /// Records that `action` in `state` gave `step`; returns whether the pair was new. A step
    /// that the backend cut short for its own reasons says nothing about the rules and is not
    /// recorded.
    pub fn observe(&mut self, state: StateCode, action: Action, step: &Step) -> bool {
        if step.truncated
            && !matches!(
                step.info.truncation,
                Some(tabletop_grid::Truncation::StepLimit)
            )
        {
            return false;
        }
        let from = self.see(state, 0);
        let depth = self.states[from as usize].depth + 1;
        let to = self.see(step.observation, depth);
        let known = &mut self.states[from as usize];
        let failed = step.info.status == Status::Failed;
        let i = action.index();
        known.tries[i] = known.tries[i].saturating_add(1);
        known.fails[i] = known.fails[i].saturating_add(failed as u16);
        if failed {
            known.fail_reward[i] = step.reward;
        }
        if known.tried.contains(action) {
            if known.failed.contains(action) != failed {
                known.varied.insert(action);
                self.varies = true;
            }
            return false;
        }
        self.pairs += 1;
        self.tried_by_action[i] += 1;
        self.failed_by_action[i] += failed as u32;
        let known = &mut self.states[from as usize];
        known.tried.insert(action);
        known.next[i] = to;
        known.reward[i] = step.reward;
        if step.terminated {
            known.terminal.insert(action);
        }
        if failed {
            known.failed.insert(action);
            if self.objects_shift > 0 {
                let placed = self.failed_by_objects.entry(state.0 >> self.objects_shift);
                placed.or_default().insert(action);
            }
        }
        self.goal_found |= step.info.status == Status::Final;
        if !step.terminated {
            // Kept sorted, so that a model read back from a file plans in the same order.
            let preds = &mut self.states[to as usize].predecessors;
            let at = preds.binary_search(&(from, action)).unwrap_or_else(|at| at);
            preds.insert(at, (from, action));
        }
        true
    }

    /// Per known state, the steps of the shortest known route from it to a final state
    /// (breadth-first backwards from the pairs seen to reach one), `u32::MAX` where none is known.
    pub fn steps_to_goal(&self) -> Vec<u32> {
        self.steps_to_goal_without(|_, _| false)
    }

    /// [`Model::steps_to_goal`] on the routes that take no pair `kept_out` names.
    pub fn steps_to_goal_without(&self, kept_out: impl Fn(&Known, Action) -> bool) -> Vec<u32> {
        let mut to_goal = vec![u32::MAX; self.states.len()];
        let mut queue = std::collections::VecDeque::new();
        for (i, k) in self.states.iter().enumerate() {
            if k.terminal
                .iter()
                .any(|a| !k.failed.contains(a) && !kept_out(k, a))
            {
                to_goal[i] = 1;
                queue.push_back(i as StateIndex);
            }
        }
        while let Some(i) = queue.pop_front() {
            for &(pred, action) in self.states[i as usize].predecessors() {
                if to_goal[pred as usize] == u32::MAX
                    && !kept_out(&self.states[pred as usize], action)
                {
                    to_goal[pred as usize] = to_goal[i as usize] + 1;
                    queue.push_back(pred);
                }
            }
        }
        to_goal
    }

    /// `afforded` corrected by experience: a pair seen safe is afforded, one seen to fail is not;
    /// one seen both ways (the world varies) is left to `afforded`, a source that may see the
    /// moment.
    #[inline]
    pub fn correct(&self, code: StateCode, afforded: ActionMask) -> ActionMask {
        match self.get(code) {
            Some(k) => Model::correct_known(k, afforded),
            None => afforded,
        }
    }

    /// [`Model::correct`] for a known state.
    #[inline]
    pub fn correct_known(k: &Known, afforded: ActionMask) -> ActionMask {
        let settled = k.tried.bits() & !k.varied.bits();
        let safe = settled & !k.failed.bits();
        ActionMask::from_bits((afforded.bits() | safe) & !(settled & k.failed.bits()))
    }

    /// The model as bytes (little-endian): per known state in index order its code, depth,
    /// tried, failed and terminal masks, then per tried action its successor's index, its reward,
    /// `u16` tries and failures, and for a safe pair that has also failed, the `f32` reward of a
    /// failure; last, whether the goal was found. Predecessors are rebuilt on
    /// reading.
    pub fn write_to(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&(self.states.len() as u64).to_le_bytes());
        for k in &self.states {
            out.extend_from_slice(&k.code.0.to_le_bytes());
            out.extend_from_slice(&k.depth.to_le_bytes());
            out.extend_from_slice(&[k.tried.bits(), k.failed.bits(), k.terminal.bits()]);
            for a in k.tried.iter() {
                let i = a.index();
                out.extend_from_slice(&k.next[i].to_le_bytes());
                out.extend_from_slice(&k.reward[i].to_le_bytes());
                out.extend_from_slice(&k.tries[i].to_le_bytes());
                out.extend_from_slice(&k.fails[i].to_le_bytes());
                if k.failure_risk(a).is_some() {
                    out.extend_from_slice(&k.fail_reward[i].to_le_bytes());
                }
            }
        }
        out.push(self.goal_found as u8);
    }

    /// Reads what [`Model::write_to`] wrote, from the front of `bytes`; returns the model and the
    /// bytes after it. `actions` is the table's action count, `state_count` its number of codes;
    /// without `counts`, bytes written before tries were counted (each pair then counts once).
    pub fn read_from(
        bytes: &[u8],
        actions: usize,
        state_count: u64,
        counts: bool,
    ) -> Result<(Model, &[u8]), String> {
        let mut r = Reader(bytes);
        let count = r.u64()?;
        // Each state takes at least 15 bytes: a count beyond what is left is corrupt.
        if count > state_count || count.saturating_mul(15) > r.0.len() as u64 {
            return Err(format!("it claims {count} known states"));
        }
        let all = ActionMask::first(actions);
        let mut model = Model::new();
        let mut successors = Vec::new();
        for i in 0..count as StateIndex {
            let code = StateCode(r.u64()?);
            if code.0 >= state_count {
                return Err(format!(
                    "state code {code} is beyond the table's {state_count} codes"
                ));
            }
            let depth = r.u32()?;
            let masks = r.take(3)?;
            let (tried, failed, terminal) = (
                ActionMask::from_bits(masks[0]),
                ActionMask::from_bits(masks[1]),
                ActionMask::from_bits(masks[2]),
            );
            if tried.intersect(all) != tried
                || failed.intersect(tried) != failed
                || terminal.intersect(tried) != terminal
                || failed.intersect(terminal) != failed
            {
                return Err(format!("state {code} has inconsistent action masks"));
            }
            if model.see(code, depth) != i {
                return Err(format!("state {code} appears twice"));
            }
            model.pairs += tried.len();
            for a in tried.iter() {
                model.tried_by_action[a.index()] += 1;
                model.failed_by_action[a.index()] += failed.contains(a) as u32;
            }
            let known = &mut model.states[i as usize];
            known.tried = tried;
            known.failed = failed;
            known.terminal = terminal;
            for a in tried.iter() {
                let to = r.u32()?;
                let reward = f32::from_bits(r.u32()?);
                if !reward.is_finite() {
                    return Err(format!("state {code} has a non-finite reward"));
                }
                let (tries, fails) = match counts {
                    true => (r.u16()?, r.u16()?),
                    false => (1, failed.contains(a) as u16),
                };
                if tries == 0 || fails > tries || (failed.contains(a) && fails == 0) {
                    return Err(format!("state {code} has counts that contradict its masks"));
                }
                if fails != 0 && fails != tries {
                    known.varied.insert(a);
                    model.varies = true;
                }
                (known.tries[a.index()], known.fails[a.index()]) = (tries, fails);
                if failed.contains(a) {
                    known.fail_reward[a.index()] = reward;
                } else if known.failure_risk(a).is_some() {
                    known.fail_reward[a.index()] = f32::from_bits(r.u32()?);
                    if !known.fail_reward[a.index()].is_finite() {
                        return Err(format!("state {code} has a non-finite reward"));
                    }
                }
                known.next[a.index()] = to;
                known.reward[a.index()] = reward;
                successors.push((i, a, to));
            }
        }
        model.goal_found = match r.take(1)?[0] {
            0 => false,
            1 => true,
            other => return Err(format!("goal flag {other}: expected 0 or 1")),
        };
        for (from, action, to) in successors {
            if to as u64 >= count {
                return Err(format!("a successor index {to} beyond its {count} states"));
            }
            if !model.states[from as usize].terminal.contains(action) {
                model.states[to as usize].predecessors.push((from, action));
            }
        }
        // In (state, action) order, as `observe` keeps them.
        for known in &mut model.states {
            known.predecessors.sort_unstable();
        }
        Ok((model, r.0))
    }
}

/// Little-endian fields from the front of a byte slice.
pub(crate) struct Reader<'a>(pub &'a [u8]);

impl<'a> Reader<'a> {
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.0.len() < n {
            return Err("it ends early".into());
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    pub fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().unwrap()))
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
}

/// A step to `to` with `reward` and `status`, as the unit tests of the model's users write them.
#[cfg(test)]
pub(crate) fn test_step(to: u64, reward: f32, status: Status) -> Step {
    use tabletop_grid::{Effect, Info};
    Step {
        observation: StateCode(to),
        reward,
        terminated: status != Status::Running,
        truncated: false,
        info: Info {
            effect: Effect::NoOp,
            status,
            truncation: None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(to: u64, reward: f32, status: Status) -> Step {
        test_step(to, reward, status)
    }

    #[test]
    fn records_outcomes_depths_and_predecessors() {
        let mut m = Model::new();
        m.see(StateCode(10), 0);
        assert!(m.observe(
            StateCode(10),
            Action::GoRight,
            &step(11, -0.01, Status::Running)
        ));
        assert!(!m.observe(
            StateCode(10),
            Action::GoRight,
            &step(11, -0.01, Status::Running)
        ));
        assert!(m.observe(
            StateCode(11),
            Action::Clean,
            &step(11, -1.0, Status::Failed)
        ));
        assert!(m.observe(StateCode(11), Action::PickUp, &step(12, 1.0, Status::Final)));
        let k = m.get(StateCode(11)).unwrap();
        assert_eq!(k.depth, 1);
        assert_eq!(k.predecessors(), &[(0, Action::GoRight)]);
        assert_eq!(k.safe(), [Action::PickUp].into_iter().collect());
        assert!(m.goal_found());
        assert_eq!(m.get(StateCode(12)).unwrap().depth, 2);
        // Experience overrides the labels: PickUp was seen safe, Clean seen to fail.
        let afforded: ActionMask = [Action::Clean, Action::GoLeft].into_iter().collect();
        let corrected = m.correct(StateCode(11), afforded);
        assert_eq!(
            corrected,
            [Action::PickUp, Action::GoLeft].into_iter().collect()
        );

        // Clean in 11 failed first; seen safe once, it is varied: the label decides it now.
        let safe_clean = step(13, -0.01, Status::Running);
        assert!(!m.observe(StateCode(11), Action::Clean, &safe_clean));
        let k = m.get(StateCode(11)).unwrap();
        assert_eq!(k.varied, [Action::Clean].into_iter().collect());
        assert_eq!(k.failure_risk(Action::Clean), None);
        assert!(m.correct(StateCode(11), afforded).contains(Action::Clean));
        assert!(
            !m.correct(StateCode(11), ActionMask::EMPTY)
                .contains(Action::Clean)
        );
        // GoRight in 10, safe twice, fails once: planning weighs its 1 failure in 3 tries.
        assert!(!m.observe(
            StateCode(10),
            Action::GoRight,
            &step(10, -1.0, Status::Failed)
        ));
        let k = m.get(StateCode(10)).unwrap();
        assert_eq!(k.failure_risk(Action::GoRight), Some((1.0 / 3.0, -1.0)));
        assert_eq!(k.safe(), [Action::GoRight].into_iter().collect());
        // The same outcome again varies nothing.
        assert!(!m.observe(StateCode(11), Action::PickUp, &step(12, 1.0, Status::Final)));
        assert!(
            !m.get(StateCode(11))
                .unwrap()
                .varied
                .contains(Action::PickUp)
        );

        let mut bytes = Vec::new();
        m.write_to(&mut bytes);
        bytes.push(42);
        let (back, rest) = Model::read_from(&bytes, 5, 1536, true).unwrap();
        assert_eq!(back, m);
        assert_eq!(rest, &[42]);
        assert!(Model::read_from(&bytes[..bytes.len() - 3], 5, 1536, true).is_err());
        assert!(Model::read_from(&bytes, 5, 11, true).is_err());
        let risk = back
            .get(StateCode(10))
            .unwrap()
            .failure_risk(Action::GoRight);
        assert_eq!(risk, Some((1.0 / 3.0, -1.0)));
    }
}
