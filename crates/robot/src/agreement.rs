//! Agreement between the physics and the grid rules: every action from sampled states, carried
//! out in physics, compared with the rules' next state and outcome.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;
use tabletop_grid::{Action, Effect, State, Status, Transition};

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
}

/// Carries out `action` from `state` in a freshly built world.
pub fn trial(builder: &WorldBuilder, state: &State, action: Action) -> Trial {
    let grid = builder.grid;
    let expected = grid.transition(state, action);
    let observed = (|| {
        let (mut world, arm) = builder.build(state).map_err(|e| e.to_string())?;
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
            discretize(&world, &grid, builder.robot.cell_tolerance).map_err(|e| e.to_string())?;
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
pub fn trials(builder: &WorldBuilder, states: &[State]) -> Vec<Trial> {
    let actions = builder.grid.actions();
    states
        .par_iter()
        .flat_map_iter(|s| actions.iter().map(move |&a| trial(builder, s, a)))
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
