//! Agreement between the physics and the grid rules: every action from sampled states, carried
//! out in physics, compared with the rules' next state and outcome.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;
use tabletop_grid::{Action, Effect, State, Status, Transition};
use tabletop_physics::{Breakage, Draw};

use crate::build::WorldBuilder;
use crate::discretize::{Verdict, discretize};
use crate::env::observed_effect;
use crate::primitives::execute;

/// What physics made of one (state, action).
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    pub state: State,
    pub status: Status,
    pub effect: Effect,
    /// What broke the cup, if it broke.
    pub breakage: Option<Breakage>,
    /// Simulated seconds the primitive took.
    pub seconds: f64,
}

/// One action from one state, in both backends.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    pub state: State,
    pub action: Action,
    pub expected: Transition,
    /// The physics' result, or why it could not give one.
    pub observed: Result<Observed, String>,
}

impl Trial {
    /// The physics agrees with the rules: same outcome, and the same next state unless failed.
    pub fn agrees(&self) -> bool {
        match &self.observed {
            Ok(o) => {
                o.status == self.expected.status
                    && (o.status == Status::Failed || o.state == self.expected.next)
            }
            Err(_) => false,
        }
    }

    /// What decided a disagreement physically, in a few words (None when the two agree): what
    /// broke the cup, that it stood where the rules break it, a pick that missed, an object
    /// left in another cell, dirt left or wiped, or why the physics gave no result.
    pub fn reason(&self) -> Option<String> {
        if self.agrees() {
            return None;
        }
        let observed = match &self.observed {
            Err(e) if e.contains("between cells") => return Some("an object between cells".into()),
            Err(e) if e.contains("left the table") => {
                return Some("an object off the table".into());
            }
            Err(_) => return Some("the primitive did not finish".into()),
            Ok(o) => o,
        };
        let (expected, next) = (&self.expected, &self.expected.next);
        if let Some(breakage) = &observed.breakage
            && expected.status != Status::Failed
        {
            return Some(format!("the cup broke: {}", breakage.kind()));
        }
        if expected.status == Status::Failed {
            return Some("the cup stood where the rules break it".into());
        }
        let state = &observed.state;
        if state.held != next.held {
            return Some(match (next.held, state.held) {
                (Some(o), None) => format!("a pick of the {} that missed", o.name()),
                (Some(_), Some(got)) => format!("the {} picked instead", got.name()),
                (None, Some(o)) => format!("the {} not released", o.name()),
                (None, None) => unreachable!("they differ"),
            });
        }
        for (what, got, want) in [
            ("cup", state.cup, next.cup),
            ("sponge", state.sponge, next.sponge),
        ] {
            if got != want {
                return Some(format!("the {what} left in another cell"));
            }
        }
        if state.arm != next.arm {
            return Some("the arm in another cell".into());
        }
        if state.dirty != next.dirty {
            return Some(if state.dirty & !next.dirty != 0 {
                "dirt left where the rules clean it".into()
            } else {
                "dirt wiped where the rules leave it".into()
            });
        }
        Some("another outcome".into())
    }
}

/// Carries out `action` from `state` in a freshly built world.
pub fn trial(builder: &WorldBuilder, state: &State, action: Action) -> Trial {
    trial_with(builder, state, action, &Draw::none())
}

/// [`trial`] in a world built with `draw`'s variation.
pub fn trial_with(builder: &WorldBuilder, state: &State, action: Action, draw: &Draw) -> Trial {
    let grid = builder.grid;
    let expected = grid.transition(state, action);
    let observed = (|| {
        let (mut world, arm) = builder.build_with(state, draw).map_err(|e| e.to_string())?;
        let report = execute(
            &mut world,
            &arm,
            &builder.robot,
            &grid,
            state.arm as usize,
            action,
        )
        .map_err(|e| e.to_string())?;
        let snapshot =
            discretize(&world, &grid, builder.cell_tolerance()).map_err(|e| e.to_string())?;
        let broke = match &snapshot.verdict {
            Verdict::Broken(b) => Some(b.clone()),
            Verdict::OffTable(o) => return Err(format!("the {} left the table", o.name())),
            Verdict::Intact => None,
        };
        let status = if broke.is_some() {
            Status::Failed
        } else if snapshot.state.dirty == 0 {
            Status::Final
        } else {
            Status::Running
        };
        Ok(Observed {
            state: snapshot.state,
            status,
            effect: observed_effect(&grid, state, &snapshot.state, action, broke.as_ref()),
            breakage: broke,
            seconds: report.seconds,
        })
    })();
    Trial {
        state: *state,
        action,
        expected,
        observed,
    }
}

/// Every action of the grid from every state in `states`, on rayon's pool; in input order.
/// Under variation each trial has its own draw, from `seed`, the state's place in `states` and
/// the action.
pub fn trials(builder: &WorldBuilder, states: &[State], seed: u64) -> Vec<Trial> {
    let actions = builder.grid.actions();
    states
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, s)| {
            actions.iter().map(move |&a| {
                let trial_seed = seed
                    .wrapping_mul(0x9e37_79b9_7f4a_7c15)
                    .wrapping_add((i as u64) << 3 | a.index() as u64);
                trial_with(builder, s, a, &builder.draw(trial_seed, s))
            })
        })
        .collect()
}

/// What a sweep varies, the rest of the scene's variation kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knob {
    /// `[physics.variation] placement`, m.
    Placement,
    /// `[physics.variation] fragility`.
    Fragility,
}

/// The agreement of `trials(states, seed)` with `knob` set to each of `values` in turn.
pub fn sweep(
    builder: &WorldBuilder,
    states: &[State],
    seed: u64,
    knob: Knob,
    values: &[f32],
) -> Vec<(f32, Agreement)> {
    values
        .iter()
        .map(|&value| {
            let mut varied = builder.clone();
            match knob {
                Knob::Placement => varied.physics.variation.placement = value,
                Knob::Fragility => varied.physics.variation.fragility = value,
            }
            (value, Agreement::of(&trials(&varied, states, seed)))
        })
        .collect()
}

/// Agreement counts.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tally {
    pub trials: usize,
    pub agree: usize,
}

impl Tally {
    pub fn rate(&self) -> f64 {
        self.agree as f64 / self.trials.max(1) as f64
    }
}

/// Agreement by action and by the rules' outcome (moved, no-op, picked, placed, cleaned, each
/// failure rule).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Agreement {
    pub total: Tally,
    pub by_action: BTreeMap<String, Tally>,
    pub by_outcome: BTreeMap<String, Tally>,
}

impl Agreement {
    pub fn of(trials: &[Trial]) -> Agreement {
        let mut agreement = Agreement::default();
        for t in trials {
            let agrees = t.agrees() as usize;
            for tally in [
                &mut agreement.total,
                agreement
                    .by_action
                    .entry(t.action.name().to_string())
                    .or_default(),
                agreement
                    .by_outcome
                    .entry(t.expected.effect.name())
                    .or_default(),
            ] {
                tally.trials += 1;
                tally.agree += agrees;
            }
        }
        agreement
    }
}
