//! A physics environment that keeps what the arm sensed: after each reset and step it renders
//! its cameras (when it has any) and notes the episode's variation draw and what broke the cup.
//! A physical dataset reads the frames an action was chosen from; a camera affordance model
//! reads the frames of the state it is asked about. Nothing is rendered once an episode ends.

use std::sync::{Arc, Mutex, MutexGuard};

use anyhow::{Result, anyhow, bail};
use tabletop_camera::{Frame, Images, Renderer};
use tabletop_grid::{Action, ActionMask, Effect, Env, Grid, State, StateCode, Step};
use tabletop_models::CameraSpec;
use tabletop_physics::{CameraConfig, Draw};
use tabletop_robot::PhysicsEnv;

/// What the arm sensed last, shared between the environment and its readers.
#[derive(Clone, Debug, Default)]
pub struct Sight {
    /// Counts renders: a reader that keeps an answer per frame knows when it is stale.
    pub serial: u64,
    /// The state the world is in, and its frames (one per camera); `None` once the episode is
    /// over.
    pub state: Option<StateCode>,
    pub frames: Vec<Frame>,
    /// The frames of the state the last action was taken from: a dataset's row keeps them.
    pub before: Vec<Frame>,
    /// This episode's variation draw.
    pub draw: Option<Draw>,
    /// What broke the cup on the last step, if it broke there (`struck by the sponge`…).
    pub breakage: Option<String>,
    /// Set by a reader that learns from outcomes: each step is then kept in `outcomes` until
    /// the reader takes it.
    pub keep_outcomes: bool,
    pub outcomes: Vec<Outcome>,
}

/// A step as a learner of affordances sees it: the frames its action was chosen from, the
/// state, the action, and whether it failed.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub state: StateCode,
    pub action: Action,
    pub failed: bool,
    pub frames: Vec<Frame>,
}

/// A [`Sight`] several readers hold.
#[derive(Clone, Debug, Default)]
pub struct SharedSight(Arc<Mutex<Sight>>);

impl SharedSight {
    pub fn lock(&self) -> MutexGuard<'_, Sight> {
        // A reader that panicked left nothing half-written that matters here.
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The cameras a run senses with and the images it renders of each.
#[derive(Clone)]
pub struct Eyes {
    pub renderer: Renderer,
    pub images: Images,
}

impl Eyes {
    /// `names` of the scene's cameras (every one when empty), each giving `images`, sized
    /// `size`×`size` pixels when given (the field of view kept).
    pub fn of(
        renderer: &Renderer,
        names: &[String],
        images: Images,
        size: Option<u32>,
    ) -> Result<Eyes> {
        if !images.any() {
            bail!(
                "--images is empty: expected one or more of {}",
                Images::NAMES.join(", ")
            );
        }
        let mut configs: Vec<CameraConfig> = if names.is_empty() {
            renderer
                .cameras()
                .iter()
                .map(|c| c.config().clone())
                .collect()
        } else {
            names
                .iter()
                .map(|n| {
                    renderer
                        .camera(n)
                        .map(|i| renderer.cameras()[i].config().clone())
                        .map_err(|e| anyhow!("--cameras: {e}"))
                })
                .collect::<Result<_>>()?
        };
        if let Some(size) = size {
            for c in &mut configs {
                c.width = size;
                c.height = size;
            }
        }
        let renderer = renderer
            .with_cameras(&configs)
            .map_err(|e| anyhow!("--camera-size: {e}"))?;
        Ok(Eyes { renderer, images })
    }

    /// The cameras with their images, as a dataset and a model file describe them.
    pub fn specs(&self) -> Vec<CameraSpec> {
        let images: Vec<String> = self.images.names().iter().map(|s| s.to_string()).collect();
        self.renderer
            .cameras()
            .iter()
            .map(|c| CameraSpec {
                name: c.name().to_string(),
                width: c.width(),
                height: c.height(),
                images: images.clone(),
                config: serde_json::to_value(c.config()).expect("serializable"),
            })
            .collect()
    }

    /// The eyes a model was trained with: the same cameras, rendering what it reads.
    pub fn from_specs(renderer: &Renderer, specs: &[CameraSpec]) -> Result<Eyes> {
        let configs = specs
            .iter()
            .map(|s| {
                serde_json::from_value::<CameraConfig>(s.config.clone()).map_err(|e| {
                    anyhow!("camera `{}`: its configuration is not valid: {e}", s.name)
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Eyes::rendering(renderer, specs, &configs).map_err(|e| anyhow!("{e}"))
    }

    /// `configs` on `renderer`'s world, giving the images `specs` keep.
    fn rendering(
        renderer: &Renderer,
        specs: &[CameraSpec],
        configs: &[CameraConfig],
    ) -> Result<Eyes, String> {
        let names: Vec<&str> = specs
            .iter()
            .flat_map(|s| s.images.iter().map(String::as_str))
            .collect();
        let images = Images::parse(names)?;
        let renderer = renderer.with_cameras(configs).map_err(|e| e.to_string())?;
        Ok(Eyes { renderer, images })
    }
}

impl Eyes {
    /// The eyes the camera model `model` (a file's name, for errors) reads on this scene: the
    /// scene's cameras of the names it was trained on, rendered at its size with the images it
    /// reads. Their optics (field of view, near, far, the link they ride on) must be the model's;
    /// where they stand may differ, as another table frames its front camera anew.
    pub fn for_model(renderer: &Renderer, specs: &[CameraSpec], model: &str) -> Result<Eyes> {
        let mut configs = Vec::with_capacity(specs.len());
        for spec in specs {
            let trained: CameraConfig =
                serde_json::from_value(spec.config.clone()).map_err(|e| {
                    anyhow!(
                        "model {model}: camera `{}`: its configuration is not valid: {e}",
                        spec.name
                    )
                })?;
            let i = renderer.camera(&spec.name).map_err(|e| {
                anyhow!(
                    "model {model} reads camera `{}`, but the scene has none of that name: {e}",
                    spec.name
                )
            })?;
            let mut config = renderer.cameras()[i].config().clone();
            let optics = |c: &CameraConfig| {
                format!(
                    "{}° field of view, near {} m, far {} m, {}, {}:{} aspect",
                    c.fov_degrees,
                    c.near,
                    c.far,
                    c.link
                        .as_deref()
                        .map_or("fixed in the world".to_string(), |l| format!("on link {l}")),
                    c.width / gcd(c.width, c.height),
                    c.height / gcd(c.width, c.height)
                )
            };
            if optics(&config) != optics(&trained) {
                bail!(
                    "model {model} was trained on camera `{}` with {}, but the scene's has {}: collect a dataset with this scene's cameras and train on it",
                    spec.name,
                    optics(&trained),
                    optics(&config)
                );
            }
            (config.width, config.height) = (trained.width, trained.height);
            configs.push(config);
        }
        Eyes::rendering(renderer, specs, &configs).map_err(|e| anyhow!("model {model}: {e}"))
    }
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a.max(1) } else { gcd(b, a % b) }
}

/// A physics environment that senses: see the module's note.
pub struct Sensing {
    env: Box<PhysicsEnv>,
    eyes: Option<Eyes>,
    sight: SharedSight,
}

impl Sensing {
    pub fn new(env: Box<PhysicsEnv>, eyes: Option<Eyes>) -> Sensing {
        Sensing {
            env,
            eyes,
            sight: SharedSight::default(),
        }
    }

    pub fn sight(&self) -> SharedSight {
        self.sight.clone()
    }

    pub fn eyes(&self) -> Option<&Eyes> {
        self.eyes.as_ref()
    }

    pub fn physics(&self) -> &PhysicsEnv {
        &self.env
    }

    pub fn physics_mut(&mut self) -> &mut PhysicsEnv {
        &mut self.env
    }

    /// An episode begun in `state`: its draw kept and its first frames rendered.
    fn started(&mut self, state: StateCode) -> StateCode {
        {
            let mut sight = self.sight.lock();
            sight.draw = Some(self.env.draw().clone());
            sight.breakage = None;
        }
        self.look(state);
        state
    }

    /// Renders the world now as the current frames; the former current ones become `before`.
    fn look(&mut self, state: StateCode) {
        let mut sight = self.sight.lock();
        let sight = &mut *sight;
        std::mem::swap(&mut sight.before, &mut sight.frames);
        sight.state = Some(state);
        sight.serial += 1;
        if let (Some(eyes), Some(world)) = (&mut self.eyes, self.env.world()) {
            let cameras = eyes.renderer.cameras().len();
            sight.frames.resize_with(cameras, Frame::default);
            for (camera, frame) in sight.frames.iter_mut().enumerate() {
                eyes.renderer.render_into(world, camera, eyes.images, frame);
            }
        }
    }
}

impl Env for Sensing {
    fn grid(&self) -> &Grid {
        self.env.grid()
    }

    fn reset(&mut self, seed: u64) -> StateCode {
        let state = self.env.reset(seed);
        self.started(state)
    }

    fn reset_to(&mut self, seed: u64, start: &State) -> Result<StateCode, String> {
        let state = self.env.reset_to(seed, start)?;
        Ok(self.started(state))
    }

    fn step(&mut self, action: Action) -> Step {
        let from = self.sight.lock().state;
        let step = self.env.step(action);
        let mut sight = self.sight.lock();
        sight.breakage = self.env.breakage().map(|b| b.kind());
        if step.terminated || step.truncated {
            // No action is chosen from here: its frames are never read.
            let sight = &mut *sight;
            std::mem::swap(&mut sight.before, &mut sight.frames);
            sight.state = None;
            sight.serial += 1;
        } else {
            drop(sight);
            self.look(step.observation);
            sight = self.sight.lock();
        }
        if let (true, Some(state)) = (sight.keep_outcomes, from) {
            let outcome = Outcome {
                state,
                action,
                failed: matches!(step.info.effect, Effect::Failed(_)),
                frames: sight.before.clone(),
            };
            sight.outcomes.push(outcome);
        }
        step
    }

    fn action_mask(&self) -> ActionMask {
        self.env.action_mask()
    }
}
