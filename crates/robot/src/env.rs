//! `PhysicsEnv`: the paper's environment carried out in physics. It implements the same
//! [`Env`] as `GridEnv`: reset builds the world in the scene's initial state; step runs the
//! action's primitive, discretizes the world and returns the paper's reward and termination.

use tabletop_grid::{
    Action, ActionMask, Effect, Env, Failure, Grid, Info, Scene, State, StateCode, Status, Step,
    Truncation,
};
use tabletop_physics::{Breakage, Draw, StepHook, World};

use crate::arm::ArmKinematics;
use crate::build::WorldBuilder;
use crate::discretize::{Verdict, discretize};
use crate::primitives::{PrimitiveReport, execute};
use crate::reach::BuildError;

/// Makes the step hook each new world gets (one per episode).
pub type HookFactory = Box<dyn FnMut() -> StepHook + Send>;

/// The paper's environment on the physics backend.
pub struct PhysicsEnv {
    builder: WorldBuilder,
    hooks: Option<HookFactory>,
    scene: Scene,
    max_steps: u32,
    world: Option<(World, ArmKinematics)>,
    state: State,
    steps: u32,
    last: Option<PrimitiveReport>,
    /// This episode's variation.
    draw: Draw,
    /// What broke the cup on the last step, if it broke.
    breakage: Option<Breakage>,
    /// The straight moves worked out in earlier episodes' worlds.
    lines: std::sync::Arc<crate::line_cache::LineCache>,
}

impl PhysicsEnv {
    /// An environment for `scene` whose worlds `builder` builds; checks that its initial state
    /// builds.
    pub fn new(
        builder: WorldBuilder,
        scene: Scene,
        max_steps: u32,
    ) -> Result<PhysicsEnv, BuildError> {
        let state = scene.initial_state(0);
        builder.build(&state)?;
        Ok(PhysicsEnv {
            builder,
            hooks: None,
            scene,
            max_steps,
            world: None,
            state,
            steps: 0,
            last: None,
            draw: Draw::none(),
            breakage: None,
            lines: Default::default(),
        })
    }

    /// The world of the current episode (after the first reset).
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref().map(|(w, _)| w)
    }

    /// The current grid state, as last discretized.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// This episode's variation (nothing varied when the scene's `[physics.variation]` is off).
    pub fn draw(&self) -> &Draw {
        &self.draw
    }

    /// What physically broke the cup on the last step, if it broke there.
    pub fn breakage(&self) -> Option<&Breakage> {
        self.breakage.as_ref()
    }

    /// How the last primitive went.
    pub fn last_primitive(&self) -> Option<&PrimitiveReport> {
        self.last.as_ref()
    }

    pub fn builder(&self) -> &WorldBuilder {
        &self.builder
    }

    /// Gives every world from the next reset on a step hook made by `hooks` (to record them).
    pub fn set_hooks(&mut self, hooks: Option<HookFactory>) {
        self.hooks = hooks;
    }
}

/// The effect a physics step had, read from the states before and after it. A failure is
/// named by the rule the grid gives for it when there is one, else by what broke the cup.
pub fn observed_effect(
    grid: &Grid,
    before: &State,
    after: &State,
    action: Action,
    broke: Option<&Breakage>,
) -> Effect {
    if let Some(breakage) = broke {
        let failure = grid.failure(before, action).unwrap_or(match breakage {
            Breakage::PressedIntoTable { .. } => Failure::CupPressedIntoTable,
            _ => Failure::WipeKnocksCupOver,
        });
        return Effect::Failed(failure);
    }
    match (before.held, after.held) {
        (None, Some(object)) => Effect::Picked(object),
        (Some(object), None) => Effect::Placed(object),
        _ if after.arm != before.arm => Effect::Moved,
        _ if after.dirty != before.dirty => Effect::Cleaned,
        _ if action == Action::Clean && before.held == Some(tabletop_grid::Object::Sponge) => {
            Effect::Cleaned
        }
        _ => Effect::NoOp,
    }
}

impl PhysicsEnv {
    /// Builds the world of `state` with the draw of `seed`, and starts an episode there.
    fn start(&mut self, seed: u64, state: State) -> Result<StateCode, String> {
        let draw = self.builder.draw(seed, &state);
        let (mut world, mut arm) = self
            .builder
            .build_with(&state, &draw)
            .map_err(|e| format!("the start state does not build physically: {e}"))?;
        arm.share_lines(&self.lines);
        if let Some(hooks) = &mut self.hooks {
            world.set_step_hook(Some(hooks()));
        }
        self.state = state;
        self.draw = draw;
        self.world = Some((world, arm));
        self.steps = 0;
        self.last = None;
        self.breakage = None;
        Ok(self.scene.grid.encode(&self.state))
    }
}

impl Env for PhysicsEnv {
    fn grid(&self) -> &Grid {
        &self.scene.grid
    }

    fn reset(&mut self, seed: u64) -> StateCode {
        let start = self.scene.initial_state(seed);
        self.start(seed, start)
            .expect("the scene's initial states build")
    }

    fn reset_to(&mut self, seed: u64, start: &State) -> Result<StateCode, String> {
        tabletop_grid::check_start(&self.scene.grid, start)?;
        self.start(seed, *start)
    }

    fn step(&mut self, action: Action) -> Step {
        let grid = self.scene.grid;
        let (world, arm) = self.world.as_mut().expect("reset before step");
        self.steps += 1;
        self.breakage = None;
        let before = self.state;
        let truncate = |why: String, state: &State, steps: u32| Step {
            observation: grid.encode(state),
            reward: Status::Running.reward(),
            terminated: false,
            truncated: true,
            info: Info {
                effect: Effect::NoOp,
                status: Status::Running,
                truncation: Some(Truncation::Backend(format!(
                    "step {steps}, {action}: {why}"
                ))),
            },
        };
        let report = match execute(
            world,
            arm,
            &self.builder.robot,
            &grid,
            before.arm as usize,
            action,
        ) {
            Ok(report) => report,
            Err(e) => return truncate(e.to_string(), &before, self.steps),
        };
        self.last = Some(report);
        let snapshot = match discretize(world, &grid, self.builder.cell_tolerance()) {
            Ok(s) => s,
            Err(e) => return truncate(e.to_string(), &before, self.steps),
        };
        let (status, broke) = match &snapshot.verdict {
            Verdict::Broken(b) => (Status::Failed, Some(b)),
            Verdict::OffTable(object) => {
                return truncate(
                    format!("the {} left the table", object.name()),
                    &before,
                    self.steps,
                );
            }
            Verdict::Intact if snapshot.state.dirty == 0 => (Status::Final, None),
            Verdict::Intact => (Status::Running, None),
        };
        // A failed step leaves the grid state as it was, as the rules do.
        let after = if status == Status::Failed {
            before
        } else {
            snapshot.state
        };
        let effect = observed_effect(&grid, &before, &snapshot.state, action, broke);
        self.breakage = broke.cloned();
        self.state = after;
        let terminated = status.is_terminal();
        let truncated = !terminated && self.steps >= self.max_steps;
        Step {
            observation: grid.encode(&after),
            reward: status.reward(),
            terminated,
            truncated,
            info: Info {
                effect,
                status,
                truncation: truncated.then_some(Truncation::StepLimit),
            },
        }
    }

    fn action_mask(&self) -> ActionMask {
        self.scene.grid.safe_actions(&self.state)
    }
}
