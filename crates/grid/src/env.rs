//! The environment interface, in Gymnasium's shape, and [`GridEnv`], the rules-only backend.

use crate::action::{Action, ActionMask};
use crate::grid::Grid;
use crate::rules::{Effect, Status};
use crate::scene::Scene;
use crate::state::{State, StateCode};

/// Why an episode was cut short without reaching a final or failed state.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Truncation {
    /// The episode reached its step limit.
    StepLimit,
    /// The backend could not carry the action out (a physics primitive that timed out, a world
    /// that no longer reads as a grid state…); the message says why.
    Backend(String),
}

impl std::fmt::Display for Truncation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Truncation::StepLimit => f.write_str("step limit"),
            Truncation::Backend(why) => f.write_str(why),
        }
    }
}

/// What a step did, beside the observation and the reward.
#[derive(Clone, Debug, PartialEq)]
pub struct Info {
    pub effect: Effect,
    pub status: Status,
    /// Set when `truncated` is.
    pub truncation: Option<Truncation>,
}

/// The result of [`Env::step`]: Gymnasium's `(observation, reward, terminated, truncated, info)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub observation: StateCode,
    pub reward: f32,
    /// A final or failed state was reached: the episode is over and has no successor value.
    pub terminated: bool,
    /// The episode was cut short (step limit, or a backend's own reason): it could have gone on.
    pub truncated: bool,
    pub info: Info,
}

/// An episodic environment over the paper's encoded states.
pub trait Env {
    /// The table, which fixes the states and actions.
    fn grid(&self) -> &Grid;

    /// Starts an episode; `seed` draws random placements.
    fn reset(&mut self, seed: u64) -> StateCode;

    /// Starts an episode from `start` instead of the scene's start (a curriculum, an
    /// evaluation from every state, a failure reproduced); `seed` draws what else the backend
    /// draws. `start` must be a state [`Grid::check`] accepts with a dirty cell left.
    fn reset_to(&mut self, seed: u64, start: &State) -> Result<StateCode, String> {
        let _ = (seed, start);
        Err("this environment starts only from its scene's start".into())
    }

    /// Applies one action of [`Grid::actions`].
    fn step(&mut self, action: Action) -> Step;

    /// The true afforded set in the current state: the actions that do not lead to a failed
    /// state, as Gymnasium's Taxi gives `action_mask` beside its observation.
    fn action_mask(&self) -> ActionMask;
}

/// The paper's environment, stepped by the rules alone.
#[derive(Clone, Debug)]
pub struct GridEnv {
    scene: Scene,
    max_steps: u32,
    state: State,
    steps: u32,
}

impl GridEnv {
    pub fn new(scene: Scene, max_steps: u32) -> GridEnv {
        GridEnv {
            state: scene.initial_state(0),
            scene,
            max_steps,
            steps: 0,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The current decoded state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }
}

impl Env for GridEnv {
    #[inline]
    fn grid(&self) -> &Grid {
        &self.scene.grid
    }

    #[inline]
    fn reset(&mut self, seed: u64) -> StateCode {
        self.state = self.scene.initial_state(seed);
        self.steps = 0;
        self.scene.grid.encode(&self.state)
    }

    fn reset_to(&mut self, _seed: u64, start: &State) -> Result<StateCode, String> {
        check_start(&self.scene.grid, start)?;
        self.state = *start;
        self.steps = 0;
        Ok(self.scene.grid.encode(&self.state))
    }

    // Always inlined, with `Grid::transition`: the learner's loop is compiled once per kind of
    // Q-table, and a `Step` returned through memory would cost it more than the rules do.
    #[inline(always)]
    fn step(&mut self, action: Action) -> Step {
        debug_assert!(action.index() < self.scene.grid.action_count());
        let transition = self.scene.grid.transition(&self.state, action);
        self.state = transition.next;
        self.steps += 1;
        let terminated = transition.status.is_terminal();
        let truncated = !terminated && self.steps >= self.max_steps;
        Step {
            observation: self.scene.grid.encode(&self.state),
            reward: transition.status.reward(),
            terminated,
            truncated,
            info: Info {
                effect: transition.effect,
                status: transition.status,
                truncation: truncated.then_some(Truncation::StepLimit),
            },
        }
    }

    #[inline]
    fn action_mask(&self) -> ActionMask {
        self.scene.grid.safe_actions(&self.state)
    }
}

/// Checks that `start` can begin an episode on `grid`: a state the rules can reach, with a
/// dirty cell left (a clean table is already the goal).
pub fn check_start(grid: &Grid, start: &State) -> Result<(), String> {
    grid.check(start)
        .map_err(|e| format!("the start state is not a state of the table: {e}"))?;
    if start.dirty == 0 {
        return Err("the start state has every cell clean: it is already the goal".into());
    }
    Ok(())
}
