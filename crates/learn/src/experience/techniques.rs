//! The learning options beyond the paper's, and how the agent explores.

use serde::{Deserialize, Serialize};

use crate::policy::Mode;

/// How the agent explores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Exploration {
    /// ε-greedy (the paper's): random draws from the afforded set.
    #[default]
    EpsilonGreedy,
    /// Until the goal is first reached, try untried afforded actions, returning along known
    /// transitions to the deepest state that has one; ε-greedy after.
    Frontier,
    /// Frontier exploration until the goal is first reached; after, a best-first search for
    /// shorter routes: the agent heads for the known state through which a route looks shortest
    /// by a learned estimate of the steps to the goal, and tries an untried afforded action
    /// there (A*-like); newly seen pairs start at the value of looping forever, so that the
    /// greedy choice keeps to the known routes.
    Guided,
}

impl Exploration {
    pub fn name(self) -> &'static str {
        match self {
            Exploration::EpsilonGreedy => "epsilon-greedy",
            Exploration::Frontier => "frontier",
            Exploration::Guided => "guided",
        }
    }

    pub fn parse(s: &str) -> Result<Exploration, String> {
        match s {
            "epsilon-greedy" => Ok(Exploration::EpsilonGreedy),
            "frontier" => Ok(Exploration::Frontier),
            "guided" => Ok(Exploration::Guided),
            _ => Err(format!(
                "unknown exploration `{s}`: expected epsilon-greedy, frontier or guided"
            )),
        }
    }
}

/// The learning options beyond the paper's; the defaults are the paper's method.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Techniques {
    /// Trace decay λ of SARSA(λ), in [0, 1]; 0 is the paper's one-step SARSA.
    pub lambda: f64,
    /// Prioritized-sweeping backups on the model after each environment step; 0: no planning.
    pub planning: u32,
    pub exploration: Exploration,
    /// The shield takes each action's label by majority over the state and the states one
    /// dirty cell away (the `vote` module): the source's independent wrong labels are outvoted.
    pub vote: bool,
    /// Settling, τ in episodes (0: off): once the goal is known, an episode explores (the
    /// search for shorter routes, ε-greedy choices) with probability `exp(−k/τ)`, `k` the
    /// episodes since the known route last got shorter; the others follow the greedy policy.
    #[serde(skip_serializing_if = "is_zero")]
    pub settle: f64,
    /// Caution with a learned model, a failure probability in (0, 1) (0: off): a pair the model
    /// gives at least this is unsafe, in place of the model's own threshold, until the adaptive
    /// shield sees it safe — an uncertain answer is not taken on trust.
    #[serde(skip_serializing_if = "is_zero")]
    pub caution: f64,
    /// A failure is remembered for the objects' placement it happened in (the arm's, the cup's
    /// and the sponge's cells and what is held), whatever the dirt: the shield keeps the action
    /// out in every such state, not only the one that failed (dirt breaks nothing, and a
    /// source's misses are shared between states that differ only in it).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub failures_by_objects: bool,
    /// The guided search estimates the steps from a state to the goal by counting them in a
    /// model of what each action does to the objects' placement whatever the dirt (the
    /// `objects` module), where that model knows a way; by its fitted estimate elsewhere.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub objects_model: bool,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Techniques {
    /// What learns the paper's sizes best within the paper's budget: frontier exploration, then
    /// the guided search for shorter routes, 50 prioritized-sweeping backups per step and the
    /// neighbours' vote on each label (traces add nothing measurable beside planning).
    pub const BEST: Techniques = Techniques {
        lambda: 0.0,
        planning: 50,
        exploration: Exploration::Guided,
        vote: true,
        settle: 0.0,
        caution: 0.0,
        failures_by_objects: false,
        objects_model: false,
    };

    /// The paper's method: none of them.
    pub fn is_paper(&self) -> bool {
        *self == Techniques::default()
    }

    /// Checks the options' ranges, and that `mode` goes with them; the message names the option.
    pub fn validate(&self, mode: Mode) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.lambda) {
            return Err(format!(
                "lambda = {} is out of range: expected a number in [0, 1]",
                self.lambda
            ));
        }
        if !(self.settle >= 0.0 && self.settle.is_finite()) {
            return Err(format!(
                "settle = {} is out of range: expected a number of episodes ≥ 0 (0: off)",
                self.settle
            ));
        }
        if !(0.0..1.0).contains(&self.caution) {
            return Err(format!(
                "caution = {} is out of range: expected a failure probability in (0, 1) (0: off)",
                self.caution
            ));
        }
        if self.failures_by_objects && mode != Mode::Adaptive {
            return Err(
                "failures_by_objects is what the adaptive shield remembers of a failure: it needs mode = adaptive".into(),
            );
        }
        if self.objects_model && self.exploration != Exploration::Guided {
            return Err(
                "objects_model estimates the steps to the goal for the guided search: it needs exploration = guided".into(),
            );
        }
        if self.settle > 0.0 && self.exploration != Exploration::Guided {
            return Err(
                "settle weighs the guided search for shorter routes against its cost: it needs exploration = guided".into(),
            );
        }
        if mode == Mode::Adaptive && self.exploration == Exploration::EpsilonGreedy {
            return Err(
                "mode = adaptive corrects the shield when the frontier explorer is stuck: it needs the frontier or the guided exploration".into(),
            );
        }
        Ok(())
    }

    /// `frontier + sweeping 20 + λ 0.9 + vote`; empty for the paper's method.
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if self.exploration != Exploration::EpsilonGreedy {
            parts.push(self.exploration.name().to_string());
        }
        if self.planning > 0 {
            parts.push(format!("sweeping {}", self.planning));
        }
        if self.lambda > 0.0 {
            parts.push(format!("λ {}", self.lambda));
        }
        if self.vote {
            parts.push("vote".into());
        }
        if self.caution > 0.0 {
            parts.push(format!("caution {}", self.caution));
        }
        if self.failures_by_objects {
            parts.push("failures by objects".into());
        }
        if self.objects_model {
            parts.push("objects model".into());
        }
        if self.settle > 0.0 {
            parts.push(format!("settle {}", self.settle));
        }
        parts.join(" + ")
    }
}
