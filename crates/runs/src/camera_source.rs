//! A camera model as a run's affordance source: asked about the state the arm is in, it
//! answers from the frames its cameras see now (one forward pass per step); asked about another
//! state (a planner's search, a neighbour's vote), it answers what it last saw there, and a state
//! it has never seen affords every action, as the paper's shield does for an unknown state.
//! Online, the model also learns from each step's outcome before it answers again.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use anyhow::{Result, bail};
use tabletop_grid::{ActionMask, Affordances, Grid, StateCode};
use tabletop_learn::{AffordanceSource, AffordanceSpec, Method};
use tabletop_models::{
    AffordanceModel, ModelKind, MomentCnn, OnlineConfig, OnlineModel, SeenImages,
};

use tabletop_camera::Images;
use tabletop_learn::stream_seed;
use tabletop_models::CnnConfig;

use crate::backend::AnyEnv;
use crate::scene_file::LoadedScene;
use crate::sensing::{Eyes, SharedSight};

/// The camera model `method`'s affordances name, read from its file with the method's caution
/// (`None` for any other source, and for an online one that starts fresh).
pub fn camera_model(method: &Method) -> Result<Option<AffordanceModel>> {
    match &method.affordances {
        AffordanceSpec::Model { path, kind, .. } if kind == "cnn" && !path.is_empty() => {
            let caution = method.techniques.caution;
            Ok(Some(crate::model_file::read_method_model(
                Path::new(path),
                caution,
            )?))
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
    let online = matches!(
        method.affordances,
        AffordanceSpec::Model { online: true, .. }
    );
    let (model, online_config) = match camera_model(method)? {
        Some(model) => (model, OnlineConfig::fine_tuning()),
        None if !online => {
            return Ok((
                AnyEnv::new(backend, scene, max_steps)?,
                method.affordances.build_for_run(scene.scene.grid, run_seed),
            ));
        }
        None => (
            fresh_camera_model(scene, run_seed)?,
            OnlineConfig::default(),
        ),
    };
    if backend != "physics" {
        bail!(
            "a camera model ({}) reads what the arm sees: it needs --backend physics",
            method.affordances.label()
        );
    }
    let renderer = scene.renderer(&scene.physics()?)?;
    let eyes = Eyes::for_model(&renderer, model.cameras(), &method.affordances.label())?;
    let (env, sight) = AnyEnv::sensing(scene, max_steps, Some(eyes))?;
    let grid = scene.scene.grid;
    let source = if online {
        let mut online_config = online_config;
        if let AffordanceSpec::Model { online_every, .. } = method.affordances
            && online_every != 0
        {
            online_config.every = online_every as usize;
        }
        let seed = stream_seed(run_seed, ONLINE_STREAM);
        CameraAffordances::online(OnlineModel::new(model, online_config, seed)?, sight, grid)
    } else {
        CameraAffordances::new(Arc::new(model), sight, grid)
    };
    Ok((env, AffordanceSource::Other(Box::new(source))))
}

/// The online learner's own stream, apart from the run's others.
const ONLINE_STREAM: u64 = 0x0711_11E0;

/// The camera model an online source starts from when given none: untrained, on the scene's
/// first camera at 32 pixels a side, reading depth and segmentation.
fn fresh_camera_model(scene: &LoadedScene, run_seed: u64) -> Result<AffordanceModel> {
    let renderer = scene.renderer(&scene.physics()?)?;
    let first = renderer.cameras()[0].name().to_string();
    let eyes = Eyes::of(
        &renderer,
        &[first],
        Images {
            depth: true,
            segmentation: true,
            rgb: false,
        },
        Some(32),
    )?;
    let network = CnnConfig::new(eyes.specs(), vec!["depth".into(), "segmentation".into()]);
    Ok(AffordanceModel::fresh(
        ModelKind::Cnn,
        scene.scene.grid,
        serde_json::to_value(network)?,
        stream_seed(run_seed, ONLINE_STREAM ^ 1),
    )?)
}

/// The model a camera source answers with.
enum Brain {
    Fixed(Arc<AffordanceModel>),
    /// Learning from each step's outcome as the run goes.
    Online(Box<OnlineModel>),
}

impl Brain {
    fn model(&self) -> &AffordanceModel {
        match self {
            Brain::Fixed(m) => m,
            Brain::Online(o) => o.model(),
        }
    }
}

pub struct CameraAffordances {
    brain: Brain,
    /// The brain's network for one moment at a time, made again after it learns.
    moment: MomentCnn,
    sight: SharedSight,
    grid: Grid,
    /// The answer for the frames of render `serial`.
    current: Option<(u64, ActionMask)>,
    /// Per state, the answer from the frames last seen there.
    last_seen: HashMap<StateCode, ActionMask>,
}

impl CameraAffordances {
    /// A source on `grid`'s table (a camera model may have been trained on others).
    pub fn new(model: Arc<AffordanceModel>, sight: SharedSight, grid: Grid) -> CameraAffordances {
        Self::with(Brain::Fixed(model), sight, grid)
    }

    /// A source whose model learns from every step's outcome (see [`OnlineModel`]).
    pub fn online(model: OnlineModel, sight: SharedSight, grid: Grid) -> CameraAffordances {
        sight.lock().keep_outcomes = true;
        Self::with(Brain::Online(Box::new(model)), sight, grid)
    }

    fn with(brain: Brain, sight: SharedSight, grid: Grid) -> CameraAffordances {
        let moment = brain
            .model()
            .moment_network()
            .expect("a camera source is made of a camera model");
        CameraAffordances {
            brain,
            moment,
            sight,
            grid,
            current: None,
            last_seen: HashMap::new(),
        }
    }

    /// An online model learns from the steps taken since it was last asked.
    fn learn(&mut self) {
        let Brain::Online(online) = &mut self.brain else {
            return;
        };
        let outcomes = std::mem::take(&mut self.sight.lock().outcomes);
        for outcome in outcomes {
            let seen: Vec<SeenImages<'_>> = outcome.frames.iter().map(seen_images).collect();
            let held = self.grid.decode_fields(outcome.state).held;
            let updated = online
                .add(&seen, held, outcome.action.index(), outcome.failed)
                .expect("a camera model learns from the frames of its own cameras");
            if updated {
                // The frames in sight are judged anew by the updated network.
                self.current = None;
                self.moment = online
                    .model()
                    .moment_network()
                    .expect("an online model stays a camera model");
            }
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
        let seen: Vec<SeenImages<'_>> = sight.frames.iter().map(seen_images).collect();
        let held = self.grid.decode_fields(state).held;
        let p = self.moment.failure_probabilities(&seen, held);
        let threshold = self.brain.model().info.threshold;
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

fn seen_images(f: &tabletop_camera::Frame) -> SeenImages<'_> {
    SeenImages {
        rgb: &f.rgb,
        depth: &f.depth,
        segmentation: &f.segmentation,
    }
}

impl Affordances for CameraAffordances {
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        self.known(state).unwrap_or_else(|| self.grid.all_actions())
    }

    /// From the frames in sight, or what it last saw there; nothing for a state never seen.
    fn known(&mut self, state: StateCode) -> Option<ActionMask> {
        self.learn();
        self.answer_from_frames(state)
            .or_else(|| self.last_seen.get(&state).copied())
    }

    /// What it saw (its last answer per state) and, online, the whole learner: a JSON length,
    /// the JSON of the answers, then the online model's state.
    fn learned(&mut self) -> Option<Vec<u8>> {
        // The steps since the last query are learned now, as a run never resumed learns them.
        self.learn();
        let mut seen: Vec<(u64, u8)> = self
            .last_seen
            .iter()
            .map(|(s, m)| (s.0, m.bits()))
            .collect();
        seen.sort_unstable();
        let json = serde_json::to_vec(&seen).expect("serializable");
        let mut bytes = (json.len() as u64).to_le_bytes().to_vec();
        bytes.extend(json);
        if let Brain::Online(online) = &self.brain {
            bytes.extend(online.to_bytes().expect("an online model serializes"));
        }
        Some(bytes)
    }

    fn restore_learned(&mut self, bytes: &[u8]) -> Result<(), String> {
        let bad = || "not what a camera source saved".to_string();
        let len = u64::from_le_bytes(
            bytes
                .get(..8)
                .ok_or_else(bad)?
                .try_into()
                .map_err(|_| bad())?,
        ) as usize;
        let json = bytes.get(8..8 + len).ok_or_else(bad)?;
        let seen: Vec<(u64, u8)> = serde_json::from_slice(json).map_err(|e| e.to_string())?;
        self.last_seen = seen
            .into_iter()
            .map(|(s, m)| (StateCode(s), ActionMask::from_bits(m)))
            .collect();
        self.current = None;
        if let Brain::Online(online) = &mut self.brain {
            **online = OnlineModel::from_bytes(&bytes[8 + len..]).map_err(|e| e.to_string())?;
            self.moment = online.model().moment_network().map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--caution` sets the failure probability from which a camera model calls a pair unsafe,
    /// as it does for a state model: the run's source reads the model with it.
    #[test]
    fn a_camera_model_is_read_with_the_methods_caution() {
        let dir = tempfile::tempdir().unwrap();
        let scene = crate::scene_file::load(Path::new("../../scenes/3x1-varied.toml")).unwrap();
        let file = dir.path().join("cnn.safetensors");
        let bytes = fresh_camera_model(&scene, 7).unwrap().to_bytes().unwrap();
        std::fs::write(&file, bytes).unwrap();
        let mut method = Method::classic();
        method.affordances = AffordanceSpec::Model {
            path: file.display().to_string(),
            kind: "cnn".into(),
            online: false,
            online_every: 0,
            table: None,
        };
        let threshold = |method: &Method| camera_model(method).unwrap().unwrap().info.threshold;
        let own = threshold(&method);
        method.techniques.caution = 0.37;
        assert_eq!(threshold(&method), 0.37);
        assert_ne!(own, 0.37);
    }
}
