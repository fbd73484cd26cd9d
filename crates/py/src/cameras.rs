//! Cameras under the Python environments: the frames of a `cameras` observation and of
//! `render_mode="rgb_array"`, rendered with the GIL released and handed over as numpy arrays.

use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tabletop_camera::{Frame, Images, Renderer};
use tabletop_physics::World;
use tabletop_robot::WorldBuilder;
use tabletop_runs::LoadedScene;

use crate::scenes::load_scene;

use crate::errors::to_py;

/// The renderer of `scene`'s cameras ([`LoadedScene::renderer`]), set up without the GIL.
pub fn scene_renderer(
    py: Python<'_>,
    scene: &LoadedScene,
    builder: &WorldBuilder,
) -> PyResult<Renderer> {
    py.detach(|| scene.renderer(builder)).map_err(to_py)
}

/// `(name, width, height, far, segments)` of an observed camera: what its spaces are built
/// from.
pub type CameraSpec = (String, usize, usize, f32, Vec<String>);

/// The renderer, which cameras an observation holds and which one `render()` shows, and the
/// frames last rendered.
#[derive(Clone)]
pub struct CameraRig {
    renderer: Renderer,
    observed: Vec<usize>,
    images: Images,
    shown: usize,
    /// One per observed camera, then the shown one's RGB.
    frames: Vec<Frame>,
    shown_frame: Frame,
}

impl CameraRig {
    /// `cameras`: the observed cameras by name (all of the scene's when None); `images`: the
    /// images each gives; `render_camera`: the one `render()` shows (the first observed).
    pub fn new(
        renderer: Renderer,
        cameras: Option<Vec<String>>,
        images: &[String],
        render_camera: Option<&str>,
        threads: usize,
    ) -> PyResult<CameraRig> {
        let renderer = renderer
            .with_threads(threads)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let images = Images::parse(images.iter().map(String::as_str))
            .map_err(|e| PyValueError::new_err(format!("images: {e}")))?;
        if !images.any() {
            return Err(PyValueError::new_err(format!(
                "images is empty: expected one or more of {}",
                Images::NAMES.join(", ")
            )));
        }
        let by_name = |name: &str, option: &str| {
            renderer
                .camera(name)
                .map_err(|e| PyValueError::new_err(format!("{option}: {e}")))
        };
        let observed: Vec<usize> = match cameras {
            None => (0..renderer.cameras().len()).collect(),
            Some(names) if names.is_empty() => {
                return Err(PyValueError::new_err(format!(
                    "cameras is empty: expected names among {}",
                    renderer.camera_names().join(", ")
                )));
            }
            Some(names) => names
                .iter()
                .map(|n| by_name(n, "cameras"))
                .collect::<PyResult<_>>()?,
        };
        let shown = match render_camera {
            Some(name) => by_name(name, "render_camera")?,
            None => observed[0],
        };
        Ok(CameraRig {
            frames: vec![Frame::default(); observed.len()],
            renderer,
            observed,
            images,
            shown,
            shown_frame: Frame::default(),
        })
    }

    pub fn specs(&self) -> Vec<CameraSpec> {
        self.observed
            .iter()
            .map(|&c| {
                let camera = &self.renderer.cameras()[c];
                (
                    camera.name().to_string(),
                    camera.width(),
                    camera.height(),
                    camera.config().far,
                    self.renderer.segments().to_vec(),
                )
            })
            .collect()
    }

    pub fn image_names(&self) -> Vec<&'static str> {
        self.images.names()
    }

    /// Renders the observed cameras' frames of `world` (call without the GIL).
    pub fn render_observed(&mut self, world: &World) {
        for (frame, &camera) in self.frames.iter_mut().zip(&self.observed) {
            self.renderer.render_into(world, camera, self.images, frame);
        }
    }

    /// Renders the shown camera's RGB of `world` (call without the GIL).
    pub fn render_shown(&mut self, world: &World) {
        self.renderer
            .render_into(world, self.shown, Images::RGB, &mut self.shown_frame);
    }

    /// The shown camera's RGB, last rendered, as an H×W×3 array.
    pub fn shown_rgb<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        rgb_array(py, &self.shown_frame)
    }

    /// Puts each observed camera's images into `obs` as `CAMERA_rgb` (uint8 H×W×3),
    /// `CAMERA_depth` (float32 H×W, metres) and `CAMERA_segmentation` (uint16 H×W).
    /// The observed cameras' frames, last rendered.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    pub fn add_observation(&self, py: Python<'_>, obs: &Bound<'_, PyDict>) -> PyResult<()> {
        for (frame, &camera) in self.frames.iter().zip(&self.observed) {
            let name = self.renderer.cameras()[camera].name();
            if self.images.rgb {
                obs.set_item(format!("{name}_rgb"), rgb_array(py, frame))?;
            }
            if self.images.depth {
                let a = Array2::from_shape_vec((frame.height, frame.width), frame.depth.clone())
                    .expect("an image of its size");
                obs.set_item(format!("{name}_depth"), a.into_pyarray(py))?;
            }
            if self.images.segmentation {
                let a =
                    Array2::from_shape_vec((frame.height, frame.width), frame.segmentation.clone())
                        .expect("an image of its size");
                obs.set_item(format!("{name}_segmentation"), a.into_pyarray(py))?;
            }
        }
        Ok(())
    }
}

pub fn rgb_array<'py>(py: Python<'py>, frame: &Frame) -> Bound<'py, PyAny> {
    Array3::from_shape_vec((frame.height, frame.width, 3), frame.rgb.clone())
        .expect("an image of its size")
        .into_pyarray(py)
        .into_any()
}

/// The cameras a scene's physics backend has (its `[[physics.camera]]`, or the default pair),
/// each as the fields of a `[[physics.camera]]` table: to copy into a scene file and change.
#[pyfunction]
pub fn camera_configs<'py>(py: Python<'py>, scene: &str) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let loaded = load_scene(scene).map_err(to_py)?;
    let builder = loaded.physics().map_err(to_py)?;
    let renderer = scene_renderer(py, &loaded, &builder)?;
    renderer
        .cameras()
        .iter()
        .map(|camera| {
            let c = camera.config();
            let d = PyDict::new(py);
            d.set_item("name", &c.name)?;
            d.set_item("width", c.width)?;
            d.set_item("height", c.height)?;
            d.set_item("fov_degrees", c.fov_degrees)?;
            d.set_item("near", c.near)?;
            d.set_item("far", c.far)?;
            if let Some(link) = &c.link {
                d.set_item("link", link)?;
            }
            d.set_item("eye", c.eye.to_vec())?;
            d.set_item("target", c.target.to_vec())?;
            d.set_item("up", c.up.to_vec())?;
            Ok(d)
        })
        .collect()
}
