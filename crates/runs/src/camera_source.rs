//! A camera model as a run's affordance source: asked about the state the arm is in, it
//! answers from the frames its cameras see now (one forward pass per step); asked about another
//! state (a planner's search, a neighbour's vote), it answers what it last saw there, and a state
//! it has never seen affords every action, as the paper's shield does for an unknown state.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use anyhow::{Result, bail};
use tabletop_grid::{ActionMask, Affordances, Grid, StateCode};
use tabletop_learn::{AffordanceSource, AffordanceSpec, Method};
use tabletop_models::{AffordanceModel, SeenImages};

use crate::backend::AnyEnv;
use crate::scene_file::LoadedScene;
use crate::sensing::{Eyes, SharedSight};

/// The camera model `method`'s affordances name, read from its file (`None` for any other
/// source).
pub fn camera_model(method: &Method) -> Result<Option<AffordanceModel>> {
    match &method.affordances {
        AffordanceSpec::Model { path, kind, .. } if kind == "cnn" => {
            Ok(Some(crate::model_file::read_model(Path::new(path))?))
        }
        _ => Ok(None),
    }
}

/// The environment a run of `method` steps on `backend`, and its affordance source seeded from
/// the run's seed: with a camera model, the physics sensing with the model's cameras.
pub fn run_environment(
    backend: &str,
    scene: &LoadedScene,
    max_steps: u32,
    method: &Method,
    run_seed: u64,
) -> Result<(AnyEnv, AffordanceSource)> {
    let Some(model) = camera_model(method)? else {
        return Ok((
            AnyEnv::new(backend, scene, max_steps)?,
            method.affordances.build_for_run(scene.scene.grid, run_seed),
        ));
    };
    if backend != "physics" {
        bail!(
            "a camera model ({}) reads what the arm sees: it needs --backend physics",
            method.affordances.label()
        );
    }
    let renderer = scene.renderer(&scene.physics()?)?;
    let eyes = Eyes::from_specs(&renderer, model.cameras())?;
    let (env, sight) = AnyEnv::sensing(scene, max_steps, Some(eyes))?;
    let source = CameraAffordances::new(Arc::new(model), sight);
    Ok((env, AffordanceSource::Other(Box::new(source))))
}

pub struct CameraAffordances {
    model: Arc<AffordanceModel>,
    sight: SharedSight,
    grid: Grid,
    /// The answer for the frames of render `serial`.
    current: Option<(u64, ActionMask)>,
    /// Per state, the answer from the frames last seen there.
    last_seen: HashMap<StateCode, ActionMask>,
}

impl CameraAffordances {
    pub fn new(model: Arc<AffordanceModel>, sight: SharedSight) -> CameraAffordances {
        let grid = model.grid();
        CameraAffordances {
            model,
            sight,
            grid,
            current: None,
            last_seen: HashMap::new(),
        }
    }

    /// The model's afforded set from the frames in sight, if they show `state`.
    fn answer_from_frames(&mut self, state: StateCode) -> Option<ActionMask> {
        let sight = self.sight.lock();
        if sight.state != Some(state) {
            return None;
        }
        if let Some((serial, mask)) = self.current
            && serial == sight.serial
        {
            return Some(mask);
        }
        let seen: Vec<SeenImages<'_>> = sight
            .frames
            .iter()
            .map(|f| SeenImages {
                rgb: &f.rgb,
                depth: &f.depth,
                segmentation: &f.segmentation,
            })
            .collect();
        let held = self.grid.decode_fields(state).held;
        let p = self
            .model
            .frame_failure_probabilities(&seen, held)
            .expect("a camera model answers on the frames of its own cameras");
        let threshold = self.model.info.threshold;
        let mut mask = ActionMask::default();
        for &action in self.grid.actions() {
            if p.get(action.index()).is_none_or(|&p| p < threshold) {
                mask.insert(action);
            }
        }
        self.current = Some((sight.serial, mask));
        drop(sight);
        self.last_seen.insert(state, mask);
        Some(mask)
    }
}

impl Affordances for CameraAffordances {
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        self.answer_from_frames(state)
            .or_else(|| self.last_seen.get(&state).copied())
            .unwrap_or_else(|| self.grid.all_actions())
    }
}
