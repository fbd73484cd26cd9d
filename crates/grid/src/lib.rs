//! The paper's discrete table-cleaning domain (Ye et al., "Contextual Affordances for Safe
//! Exploration in Robotic Scenarios", HARL@ICRA 2024).
//!
//! A table of `width × height` cells, each clean or dirty, holds a cup and a sponge; a robotic
//! arm moves over the cells and picks up, puts down and cleans. This crate has the state and its
//! single-integer encoding, the actions, the transition rules with their failed states, the
//! paper's reward, the Gymnasium-shaped [`Env`] trait and [`GridEnv`], which implements it from
//! the rules alone. It has no physics and does no I/O.
//!
//! ```
//! use tabletop_grid::{Action, Env, GridEnv, Scene, Status};
//!
//! // The paper's 3x1 table: the arm and the sponge on cell 0, the cup on cell 1, all dirty.
//! let mut env = GridEnv::new(Scene::paper(3, 1).unwrap(), 100);
//! env.reset(0);
//! let step = env.step(Action::PickUp); // picks the sponge up
//! assert_eq!(step.info.status, Status::Running);
//! assert!((step.reward - -0.01).abs() < 1e-6);
//! ```

mod action;
mod affordance;
mod env;
mod error;
mod features;
mod grid;
mod optimum;
mod rules;
mod scene;
mod state;

pub use action::{Action, ActionMask};
pub use affordance::{AffordanceTable, Affordances, NoAffordances};
pub use env::{Env, GridEnv, Info, Step, Truncation, check_start};
pub use error::GridError;
pub use grid::{Grid, MAX_CELLS, MAX_SIDE};
pub use optimum::{route_return, shortest_route};
pub use rules::{Effect, Failure, REWARD_FAILED, REWARD_FINAL, REWARD_STEP, Status, Transition};
pub use scene::{Placement, PlacementKind, Scene, StartSpec, TableSpec};
pub use state::{Cell, Object, State, StateCode};
