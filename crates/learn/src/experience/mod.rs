//! Learning beyond the paper's SARSA, within its frame (tabular values, its reward, its budget of
//! environment steps, its affordance sources): eligibility traces, planning on a model of the
//! transitions seen so far, frontier exploration, and a shield that experience corrects. All off
//! by default: then the learner is the paper's, on its own fast loop.

use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Action, ActionMask, Affordances, Env, Grid, StateCode, Status};

use crate::episode::{EpisodeRecord, Observer, Outcome};
use crate::frontier::{Frontier, Target, pick};
use crate::heuristic::StepsEstimate;
use crate::model::{Model, StateIndex};
use crate::objects::{ObjectsModel, Prediction};
use crate::planning::Sweeper;
use crate::policy::{Choice, EpsilonGreedy, Mode};
use crate::qtable::QTable;
use crate::traces::Traces;
use crate::vote::VoteCache;

mod deploy;
mod file;
mod shield;
mod techniques;

pub use deploy::Replanner;
pub use shield::{Shielded, shielded};
pub use techniques::{Exploration, Techniques};

pub use file::EXPERIENCE_VERSION;

/// What the agent keeps beyond its Q-table when it uses any technique: the model of what it has
/// seen, the planning queue, its traces and the explorer's route.
#[derive(Clone, Debug)]
pub struct Experience {
    pub techniques: Techniques,
    /// Steps after which an episode is truncated: how far the explorer may go.
    pub max_steps: u32,
    pub model: Model,
    pub sweeper: Sweeper,
    traces: Traces,
    frontier: Frontier,
    /// The steps of the shortest known route from this episode's start, once the goal is known.
    route: Option<u32>,
    /// What the search for a better route is bounded by: the known route's steps, or in a world
    /// where it also fails at times, the steps of a route that never fails worth as much.
    bound: Option<u32>,
    /// The learned steps-to-goal estimate that guides the search for shorter routes, the number
    /// of states with a known route it was fitted on, and how many fits there have been.
    estimate: Option<StepsEstimate>,
    fitted_on: usize,
    fits: u64,
    /// The model of the objects' placement whose counted steps estimate the steps to the
    /// goal, with [`Techniques::objects_model`] (built from `model` at first use, so that a
    /// resumed run rebuilds it).
    objects: Option<ObjectsModel>,
    /// How often the search has found nothing from an episode's start since the route last
    /// got shorter: each time, the pruning weight is relaxed a step.
    relaxed: u32,
    /// The voted labels of known states (kept only while the run lasts: they are worked out
    /// again, the same, after a resume).
    votes: VoteCache,
    /// Episodes begun, and the one in which the known route was found or last got shorter.
    episodes: u64,
    improved_at: u64,
    /// The fewest steps the objects' model has predicted from an episode's start.
    predicted: Option<u32>,
    /// Whether this episode explores; with settling, drawn at its start.
    exploring: bool,
}

/// The fields of a [`crate::Learner`] an episode uses.
pub(crate) struct Agent<'a> {
    pub q: &'a mut QTable,
    pub policy: EpsilonGreedy,
    pub mode: Mode,
    pub alpha: f32,
    pub gamma: f32,
    pub rng: &'a mut Pcg64Mcg,
}

impl Experience {
    pub fn new(techniques: Techniques, max_steps: u32) -> Experience {
        Experience {
            techniques,
            max_steps,
            model: Model::new(),
            sweeper: Sweeper::new(),
            traces: Traces::new(),
            frontier: Frontier::new(),
            route: None,
            bound: None,
            estimate: None,
            fitted_on: 0,
            fits: 0,
            objects: None,
            relaxed: 0,
            votes: VoteCache::default(),
            episodes: 0,
            improved_at: 0,
            predicted: None,
            exploring: true,
        }
    }

    /// One episode: SARSA(λ) on each step, then planning on the model, the actions chosen by
    /// the frontier explorer until the goal is found and ε-greedily after.
    pub(crate) fn run_episode<E: Env, A: Affordances + ?Sized, O: Observer + ?Sized>(
        &mut self,
        agent: Agent<'_>,
        reset_seed: u64,
        record: &mut EpisodeRecord,
        env: &mut E,
        affordances: &mut A,
        observer: &mut O,
    ) {
        let Agent {
            q,
            policy,
            mode,
            alpha,
            gamma,
            rng,
        } = agent;
        let all = env.grid().all_actions();
        let gamma_lambda = gamma * self.techniques.lambda as f32;
        self.traces.clear();
        self.frontier.clear();
        if self.techniques.failures_by_objects {
            self.model.keep_failures_by_objects(env.grid().cells());
        }
        let mut s = env.reset(reset_seed);
        let known = self.model.len();
        self.model.see(s, 0);
        self.initialise_new(q, known, s, all, gamma);
        if self.guided() && self.model.goal_found() {
            self.refit(env.grid(), s);
        }
        self.bound = self
            .route
            .map(|route| self.worth_in_steps(q, s, route, gamma));
        if self.techniques.objects_model {
            let cells = env.grid().cells();
            let model = &self.model;
            let objects = self
                .objects
                .get_or_insert_with(|| ObjectsModel::from_model(model, cells));
            objects.recount();
        }
        // A shorter route predicted by the objects' model is progress, as a shorter route found
        // is: the settling clock starts again.
        let predicted = self.objects.as_ref().and_then(|o| o.steps_to_goal(s));
        if let Some(steps) = predicted.filter(|&p| self.predicted.is_none_or(|fewest| p < fewest)) {
            let first = self.predicted.is_none();
            self.predicted = Some(steps);
            if !first && self.route.is_some_and(|route| steps < route) {
                self.improved_at = self.episodes;
            }
        }
        // Settling: exploring is worth less the longer it has found nothing shorter; but while
        // the objects' model predicts a shorter route than the known one, and the search has
        // not yet come back empty from the start, that gain is there to walk.
        self.exploring = true;
        if let (true, Some(route)) = (self.techniques.settle > 0.0, self.route) {
            let k = self.episodes.saturating_sub(self.improved_at) as f64;
            let gain_to_walk = self.relaxed < RELAX_MAX && predicted.is_some_and(|p| p < route);
            self.exploring =
                rng.random::<f64>() < (-k / self.techniques.settle).exp() || gain_to_walk;
        }
        self.episodes += 1;
        let grid = *env.grid();
        let mut choice = self.choose(q, policy, mode, s, 0, &grid, gamma, affordances, rng);
        loop {
            let a = choice.action;
            record.explorations += choice.explored as u32;
            record.restricted += choice.restricted as u32;

            let step = env.step(a);
            observer.on_step(s, a, &step);
            let (r, s_next) = (step.reward, step.observation);
            record.ret += r as f64;
            record.steps += 1;
            let known = self.model.len();
            if self.model.observe(s, a, &step)
                && let Some(objects) = &mut self.objects
            {
                let failed = step.info.status == Status::Failed;
                let goal = step.info.status == Status::Final;
                objects.learn(s, a, s_next, failed, goal);
            }
            self.initialise_new(q, known, s_next, all, gamma);

            // δ = r + γ Q(s', a') − Q(s, a), where a terminal s' has no successor value.
            let q_next = if step.terminated {
                0.0
            } else {
                choice = self.choose(
                    q,
                    policy,
                    mode,
                    s_next,
                    record.steps,
                    &grid,
                    gamma,
                    affordances,
                    rng,
                );
                q.get(s_next, choice.action)
            };
            let delta = r + gamma * q_next - q.get(s, a);
            if gamma_lambda > 0.0 {
                self.traces.update(q, s, a, delta, alpha, gamma_lambda);
            } else {
                // Q(s, a) ← Q(s, a) + α δ: the paper's one-step SARSA.
                *q.value_mut(s, a) += alpha * delta;
            }
            if self.techniques.planning > 0 {
                let vote = self.techniques.vote.then_some(grid.cells());
                self.plan(q, mode, s, a, all, vote, affordances, gamma);
            }

            if step.terminated || step.truncated {
                record.outcome = Outcome::of(step.info.status);
                break;
            }
            s = s_next;
        }
    }

    /// The known route's worth from `start` in the steps of a route that never fails: its
    /// steps in a world that does not vary; where it does, the steps k with
    /// V(k) = max_a Q(start, a) over the pairs seen safe there (planning weighs each pair's
    /// failures), at least the route's.
    fn worth_in_steps(&self, q: &QTable, start: StateCode, route: u32, gamma: f32) -> u32 {
        if !self.model.varies() {
            return route;
        }
        let Some(known) = self.model.get(start) else {
            return route;
        };
        let row = q.row(start);
        let value = known
            .safe()
            .iter()
            .map(|a| row[a.index()])
            .fold(f32::NEG_INFINITY, f32::max);
        steps_worth(value, gamma).clamp(route, self.max_steps)
    }

    fn guided(&self) -> bool {
        self.techniques.exploration == Exploration::Guided
    }

    /// With the guided search, a state seen for the first time (the model grew past `known`
    /// states) gets `Q(s, ·) = r/(1 − γ)`, the value of looping forever: the greedy choice then
    /// keeps to known routes, and exploring is the search's job.
    fn initialise_new(
        &self,
        q: &mut QTable,
        known: usize,
        s: StateCode,
        all: ActionMask,
        gamma: f32,
    ) {
        if self.guided() && self.model.len() > known {
            for a in all.iter() {
                *q.value_mut(s, a) = loop_value(gamma);
            }
        }
    }

    /// At an episode's start, once the goal is known: the shortest known route from `start`, and
    /// the steps-to-goal estimate fitted again when the states with a known route have grown by a
    /// tenth since the last fit.
    fn refit(&mut self, grid: &Grid, start: StateCode) {
        let to_goal = self.model.steps_to_goal();
        let route = self
            .model
            .find(start)
            .map(|i| to_goal[i as usize])
            .filter(|&k| k != u32::MAX);
        if matches!((route, self.route), (Some(new), Some(old)) if new < old) {
            self.relaxed = 0;
        }
        if route.is_some_and(|new| self.route.is_none_or(|old| new < old)) {
            self.improved_at = self.episodes;
        }
        self.route = route;
        let with_route = to_goal.iter().filter(|&&k| k != u32::MAX).count();
        if self.estimate.is_none() || with_route * 10 >= self.fitted_on * 11 {
            self.estimate = StepsEstimate::fit(&self.model, grid, &to_goal);
            self.fitted_on = with_route;
            self.fits += 1;
        }
    }

    /// The action in `s` after `steps` steps of the episode.
    #[allow(clippy::too_many_arguments)]
    fn choose<A: Affordances + ?Sized>(
        &mut self,
        q: &QTable,
        policy: EpsilonGreedy,
        mode: Mode,
        s: StateCode,
        steps: u32,
        grid: &Grid,
        gamma: f32,
        affordances: &mut A,
        rng: &mut Pcg64Mcg,
    ) -> Choice {
        let vote = self.techniques.vote.then_some(grid.cells());
        // A state the model does not know (after a step the backend cut short, which it does not
        // record) has no frontier to explore from: the ε-greedy choice applies.
        let here = self.model.find(s);
        let here = here.filter(|_| self.techniques.exploration != Exploration::EpsilonGreedy);
        if let Some(here) = here {
            let model = &self.model;
            let objects = self.objects.as_ref().filter(|o| o.stands());
            let steps_from = |code: StateCode| {
                let counted = objects.and_then(|o| o.steps_to_goal(code));
                match (counted, &self.estimate) {
                    (Some(steps), _) => steps as f64,
                    (None, Some(e)) => e.steps(grid, code),
                    (None, None) => f64::INFINITY,
                }
            };
            let estimate = |i: StateIndex| steps_from(model.state(i).code);
            // An action whose step the objects' model predicts is worth 1 + the steps after
            // it (none after the last dirt, never one predicted to fail); one it has not
            // learned, the fewest steps the dirt could take (optimism: R-max's, on the
            // factored model), so that what it does not know is tried where it could pay.
            let through = |i: StateIndex, mask: ActionMask| {
                let objects = objects?;
                let code = model.state(i).code;
                let dirt_mask = (1u64 << grid.cells()) - 1;
                let mut best = (f64::INFINITY, ActionMask::EMPTY);
                for a in mask.iter() {
                    let steps = match objects.predict(code, a) {
                        Prediction::Unknown => objects.fewest_steps(code) as f64,
                        Prediction::Fails => continue,
                        Prediction::To(next) if next.0 & dirt_mask == 0 => 1.0,
                        Prediction::To(next) => 1.0 + steps_from(next),
                    };
                    if steps < best.0 {
                        best = (steps, ActionMask::EMPTY);
                    }
                    if steps == best.0 {
                        best.1.insert(a);
                    }
                }
                Some(best)
            };
            let shortest = |bound: u32, forbidden_too: bool| {
                let target = Target::Shortest {
                    estimate: &estimate,
                    weight: match objects.is_some_and(ObjectsModel::counts) {
                        true => COUNTED_PRUNE_WEIGHT,
                        false => PRUNE_WEIGHT,
                    } - RELAX_STEP * self.relaxed as f64,
                    through: objects.map(|_| &through as _),
                    key: self.fits << 8 | self.relaxed as u64,
                };
                Some((target, bound, forbidden_too))
            };
            // Before the goal is known, with the objects' model: where a route looks shortest
            // by it, and failing that the deepest state with an untried action.
            let searches = match (model.goal_found(), self.route) {
                (false, _) if objects.is_some() => [
                    shortest(self.max_steps, false),
                    Some((Target::Deepest, self.max_steps, mode == Mode::Adaptive)),
                ],
                (false, _) => [
                    Some((Target::Deepest, self.max_steps, mode == Mode::Adaptive)),
                    None,
                ],
                (true, Some(_)) if self.guided() && self.estimate.is_some() && self.exploring => {
                    let bound = self.bound.unwrap_or(self.max_steps);
                    [shortest(bound.min(self.max_steps), false), None]
                }
                _ => [None, None],
            };
            let last = searches
                .iter()
                .flatten()
                .last()
                .map(|(target, _, _)| *target);
            if let Some(target) = last {
                let all = grid.all_actions();
                let mut afforded = |m: &Model, i: StateIndex| {
                    let votes = Some(&mut self.votes);
                    shielded(affordances, m, mode, all, vote, votes).afforded_at(m, i)
                };
                let explored =
                    searches
                        .into_iter()
                        .flatten()
                        .find_map(|(target, bound, forbidden_too)| {
                            self.frontier.next(
                                model,
                                here,
                                bound.saturating_sub(steps),
                                all,
                                &mut afforded,
                                forbidden_too,
                                target,
                                rng,
                            )
                        });
                let shortest = matches!(target, Target::Shortest { .. });
                if explored.is_none() && steps == 0 && shortest {
                    // Nothing fits from the start: the estimate cuts too much.
                    self.relaxed = (self.relaxed + 1).min(RELAX_MAX);
                }
                if let Some(action) = explored {
                    return Choice {
                        action,
                        explored: true,
                        restricted: false,
                    };
                }
                // Off every known route (each value at the loop value's, as a new state starts),
                // the greedy choice is a blind draw: draw among the actions that fail least.
                let stranded = shortest
                    && q.row(s)
                        .iter()
                        .all(|&v| v <= loop_value(gamma) + ON_ROUTE_MARGIN);
                if stranded {
                    let afforded = afforded(model, here);
                    if let Some(action) = pick(least_failing(model, afforded), rng) {
                        return Choice {
                            action,
                            explored: false,
                            restricted: false,
                        };
                    }
                }
            }
        }
        let all = grid.all_actions();
        // A settled episode follows the greedy policy.
        let policy = if self.exploring {
            policy
        } else {
            policy.greedy()
        };
        policy.select(
            q.row(s),
            s,
            &mut shielded(affordances, &self.model, mode, all, vote, None),
            rng,
        )
    }

    /// Queues the pair just updated, then runs the planning backups; the max of each backup is
    /// over the actions the greedy choice may take.
    #[allow(clippy::too_many_arguments)]
    fn plan<A: Affordances + ?Sized>(
        &mut self,
        q: &mut QTable,
        mode: Mode,
        s: StateCode,
        a: Action,
        all: ActionMask,
        vote: Option<u32>,
        affordances: &mut A,
        gamma: f32,
    ) {
        let model = &self.model;
        let mut greedy_set = |m: &Model, i: StateIndex| match mode {
            Mode::Explore => all,
            Mode::Shield | Mode::Adaptive => {
                let votes = Some(&mut self.votes);
                shielded(affordances, m, mode, all, vote, votes).afforded_at(m, i)
            }
        };
        let i = model.find(s).expect("the state was just seen");
        if model.state(i).outcome(a).is_some() {
            let p = Sweeper::priority(q, model, &mut greedy_set, gamma, i, a);
            self.sweeper.push(i, a, p);
        }
        // The model is deterministic: a backup takes its target whole (step size 1), so that
        // a handful of backups make a route's values exact.
        self.sweeper.plan(
            self.techniques.planning,
            q,
            model,
            &mut greedy_set,
            1.0,
            gamma,
        );
    }
}

/// The share of the estimated steps a candidate must leave room for at first, and how much a
/// search that finds nothing from the start relaxes it, at most twice (measured on 6x1 and 7x1,
/// 30 seeds each: further relaxing adds failures and solves no more).
const PRUNE_WEIGHT: f64 = 0.8;
/// The same with the objects' model: its counts are exact where it knows the steps and its
/// bound is below them elsewhere, so a candidate needs no slack (measured on the paper's sizes
/// and 3x3, 10 seeds: 0.8 and 0.9 collect a little less reward, and 0.8 solves 3x3 on 8 seeds
/// against 9).
const COUNTED_PRUNE_WEIGHT: f64 = 1.0;
const RELAX_STEP: f64 = 0.1;
const RELAX_MAX: u32 = 2;

/// A value this far above the loop value's has a known route behind it.
const ON_ROUTE_MARGIN: f32 = 1e-4;

/// How much more often than the least failing action an action may have failed and still be
/// drawn off the routes: the rates of actions that never fail differ by about this much early.
const FAILURE_RATE_SLACK: f64 = 0.05;

/// The actions of `mask` whose failure rate so far is within [`FAILURE_RATE_SLACK`] of the
/// least.
fn least_failing(model: &Model, mask: ActionMask) -> ActionMask {
    let least = mask
        .iter()
        .map(|a| model.failure_rate(a))
        .fold(f64::INFINITY, f64::min);
    let mut out = ActionMask::EMPTY;
    for a in mask.iter() {
        if model.failure_rate(a) <= least + FAILURE_RATE_SLACK {
            out.insert(a);
        }
    }
    out
}

/// The value of a route of `k` steps that never fails: γ^(k−1)·1 − 0.01·(1 − γ^(k−1))/(1 − γ),
/// the paper's rewards (the loop value plus what the goal adds).
fn route_value(k: u32, gamma: f32) -> f32 {
    let loop_value = loop_value(gamma);
    gamma.powi(k as i32 - 1) * (1.0 - loop_value) + loop_value
}

/// The inverse of [`route_value`], rounded down: the steps of a route that never fails worth
/// `value` (`u32::MAX` at or below the loop value).
fn steps_worth(value: f32, gamma: f32) -> u32 {
    let loop_value = loop_value(gamma);
    // NaN included: no value at all is worth no route.
    if value.partial_cmp(&loop_value) != Some(std::cmp::Ordering::Greater) {
        return u32::MAX;
    }
    // A thousandth of a step's tolerance: V(k) read back gives k, not k − 1, in f32.
    let k = 1.0 + (((value - loop_value) / (1.0 - loop_value)).ln() / gamma.ln()).max(0.0);
    (k + 1e-3).min(u32::MAX as f32) as u32
}

/// The value of taking the paper's step reward (−0.01) forever: `r/(1 − γ)`.
fn loop_value(gamma: f32) -> f32 {
    -0.01 / (1.0 - gamma)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::test_step as step;

    #[test]
    fn a_routes_worth_in_steps_inverts_its_value() {
        for k in 1..60 {
            assert_eq!(steps_worth(route_value(k, 0.9), 0.9), k);
        }
        assert_eq!(steps_worth(loop_value(0.9), 0.9), u32::MAX);
        assert_eq!(steps_worth(-1.0, 0.9), u32::MAX);
    }

    /// A 2-step known route whose start's best value is 0.791, where the world varies: it is
    /// worth a route of more steps that never fails (V(k) read back); where it does not vary,
    /// its own 2.
    #[test]
    fn a_risky_routes_worth_is_counted_in_the_steps_of_a_safe_one() {
        let grid = Grid::new(3, 1).unwrap();
        let mut e = Experience::new(Techniques::BEST, 100);
        let s0 = StateCode(3);
        e.model.see(s0, 0);
        e.model
            .observe(s0, Action::GoRight, &step(4, -0.01, Status::Running));
        let mut q = QTable::new(&grid, u64::MAX);
        *q.value_mut(s0, Action::GoRight) = 0.791;
        assert_eq!(e.worth_in_steps(&q, s0, 2, 0.9), 2);
        e.model
            .observe(s0, Action::GoRight, &step(4, -1.0, Status::Failed));
        let worth = e.worth_in_steps(&q, s0, 2, 0.9);
        assert_eq!(worth, steps_worth(0.791, 0.9));
        assert_eq!(worth, 3);
    }
}
