//! A trained policy played greedily: a Q-table checkpoint and the method its run's
//! `config.toml` gives (so that a shielded policy keeps its shield), as `record` and `render`
//! play it.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Action, ActionMask, Affordances, StateCode};
use tabletop_learn::{
    AffordanceSource, Checkpoint, EpsilonGreedy, Experience, Method, Mode, Model, Shielded,
};

use crate::config::RunConfig;
use crate::scene_file::LoadedScene;

/// A checkpoint's greedy policy on a scene of its table size.
pub struct GreedyPolicy {
    /// The checkpoint's path, for messages.
    pub source: String,
    pub checkpoint: Checkpoint,
    pub method: Method,
    affordances: AffordanceSource,
    /// The run's experience: an adaptive shield's corrections.
    experience: Option<Experience>,
    choice: EpsilonGreedy,
    rng: Pcg64Mcg,
}

/// The experience a run's greedy policy needs, read from beside its checkpoint `policy`: an
/// adaptive shield's corrections, a planning agent's model to plan again on; none for a run
/// that needs neither or a checkpoint without its run's `config.toml`.
pub fn run_experience(
    policy: &Path,
    config: Option<&RunConfig>,
    method: &Method,
    scene: &LoadedScene,
) -> Result<Option<Experience>> {
    let needed = method.mode == Mode::Adaptive || method.techniques.planning > 0;
    match config {
        Some(config) if needed => {
            let spec = config.spec(scene);
            let dir = policy.parent().unwrap_or(Path::new("."));
            Ok(Some(crate::train::read_experience(dir, &spec)?))
        }
        _ => Ok(None),
    }
}

/// The corrections an adaptive shield keeps to, of a run's `experience`.
pub fn shield_model<'a>(method: &Method, experience: Option<&'a Experience>) -> Option<&'a Model> {
    experience
        .filter(|_| method.mode == Mode::Adaptive)
        .map(|e| &e.model)
}

/// What the policy chose in a state, and what it saw there.
pub struct Decision {
    pub action: Action,
    /// The Q-table's row of the state.
    pub q: Vec<f32>,
    /// The afforded set of the state.
    pub afforded: ActionMask,
}

impl GreedyPolicy {
    /// The checkpoint at `path`, for `scene` (of the same size); `seed` breaks ties.
    pub fn load(path: &Path, scene: &LoadedScene, seed: u64) -> Result<GreedyPolicy> {
        let source = path.display().to_string();
        let bytes =
            std::fs::read(path).with_context(|| format!("policy {source}: cannot read it"))?;
        let checkpoint =
            Checkpoint::from_bytes(&bytes).map_err(|e| anyhow!("policy {source}: {e}"))?;
        let grid = scene.scene.grid;
        if checkpoint.grid != grid {
            bail!(
                "policy {source} is for a {}x{} table, but scene {} is {}: pass a scene of the same size",
                checkpoint.grid.width(),
                checkpoint.grid.height(),
                scene.source,
                scene.size()
            );
        }
        let config_path = path.with_file_name("config.toml");
        let config = config_path
            .exists()
            .then(|| RunConfig::read(&config_path))
            .transpose()?;
        let method = config
            .as_ref()
            .map_or_else(Method::classic, |c| c.method.clone());
        let run_seed = config.as_ref().map_or(0, |c| c.seed);
        if crate::camera_source::camera_model(&method)?.is_some() {
            anyhow::bail!(
                "{}: its run's affordances are a camera model, which sees the arm's world as it steps: play it with `tabletop eval --backend physics`",
                path.display()
            );
        }
        let experience = run_experience(path, config.as_ref(), &method, scene)?;
        Ok(GreedyPolicy {
            source,
            affordances: method.affordances.build_for_run(grid, run_seed),
            experience,
            choice: EpsilonGreedy::new(0.0, method.mode, grid.all_actions()),
            checkpoint,
            method,
            rng: Pcg64Mcg::seed_from_u64(seed),
        })
    }

    /// The greedy action in `state`, kept to the shield as the run's evaluation keeps to it:
    /// its experience's corrections in adaptive mode, the neighbours' vote with the vote.
    pub fn decide(&mut self, state: StateCode) -> Decision {
        let q = self.checkpoint.q.row(state).to_vec();
        let grid = self.checkpoint.grid;
        let mut shielded = Shielded {
            source: &mut self.affordances,
            model: shield_model(&self.method, self.experience.as_ref()),
            all: grid.all_actions(),
            vote: self.method.techniques.vote.then_some(grid.cells()),
            votes: None,
        };
        let afforded = shielded.afforded(state);
        let action = self
            .choice
            .select(&q, state, &mut shielded, &mut self.rng)
            .action;
        Decision {
            action,
            q,
            afforded,
        }
    }
}
