//! The renderer: one ray per pixel, cast with parry against the shapes that can be under it.
//!
//! Every primary ray of a frame starts at one eye, so culling is done once per frame in the
//! image rather than once per ray in the world: the corners of each shape's own bounding box
//! are projected into the image, and each 8×8 tile of pixels keeps the shapes whose projection
//! covers it, nearest first. A pixel then casts against its tile's few shapes and stops at the first whose box
//! lies behind what it has already hit. Pixels are independent, so a frame is the same bytes
//! on any number of threads.

use std::sync::Arc;

use rapier3d::geometry::BoundingVolume;
use rapier3d::math::{Pose, Real, Vector};
use rapier3d::parry::query::Ray;
use tabletop_physics::{ArmModel, CameraConfig, World};

use crate::CameraError;
use crate::closed_form;
use crate::frame::{Frame, Images, NO_DEPTH};
use crate::look::{BACKGROUND_COLOR, CELL_SQUARE, TABLE_COLOR, cell_color};
use crate::pinhole::{Camera, default_cameras};
use crate::shapes::{BACKGROUND, Closed, Part, Shapes};

/// Side of a culling tile, pixels.
const TILE: usize = 8;
/// How much a shape's bounding box is grown before it is projected, m.
const CULL_MARGIN: Real = 1e-3;
/// Where the light comes from (above, from the front and the arm's left), and how much of a
/// surface's colour it lights against the ambient share.
const LIGHT: [Real; 3] = [0.35, 0.3, 0.887];
const AMBIENT: Real = 0.35;
const DIFFUSE: Real = 0.65;

/// Renders a world's cameras. Built once per arm model and scene; a world rebuilt for the next
/// episode renders with the same renderer.
#[derive(Clone)]
pub struct Renderer {
    shapes: Arc<Shapes>,
    cameras: Vec<Camera>,
    pool: Option<Arc<rayon::ThreadPool>>,
    scratch: Scratch,
}

/// Buffers reused from frame to frame.
#[derive(Clone, Default)]
struct Scratch {
    links: Vec<Pose>,
    poses: Vec<Pose>,
    visible: Vec<Visible>,
    tiles: Vec<Vec<u16>>,
    cells: Vec<[u8; 3]>,
}

/// A shape in view this frame.
#[derive(Clone, Copy, Debug)]
struct Visible {
    part: usize,
    pose: Pose,
    /// The world in the shape's frame: rays are cast there.
    to_local: Pose,
    /// The nearest depth its bounding box reaches.
    near: Real,
    /// Pixels its projection covers: columns `x0..x1`, rows `y0..y1`.
    rect: [usize; 4],
}

impl Renderer {
    /// The cameras of `world`'s scene (its `[[physics.camera]]`, or the default pair when it
    /// declares none), rendering the shapes of `model`, the arm `world` was built with.
    pub fn new(world: &World, model: &ArmModel) -> Result<Renderer, CameraError> {
        let shapes = Shapes::new(world, model)?;
        let declared = &world.config().cameras;
        let (configs, prefix) = if declared.is_empty() {
            (default_cameras(world, model), "the default camera")
        } else {
            (declared.clone(), "physics.camera")
        };
        Ok(Renderer {
            cameras: resolve(&configs, prefix, &shapes.links)?,
            shapes: Arc::new(shapes),
            pool: None,
            scratch: Scratch::default(),
        })
    }

    /// The same shapes seen by other cameras (`cameras` checked as a scene's would be).
    pub fn with_cameras(&self, cameras: &[CameraConfig]) -> Result<Renderer, CameraError> {
        Ok(Renderer {
            cameras: resolve(cameras, "camera", &self.shapes.links)?,
            ..self.clone()
        })
    }

    /// Renders on `threads` threads (1, the default, renders on the caller's).
    pub fn with_threads(mut self, threads: usize) -> Result<Renderer, CameraError> {
        self.pool = if threads <= 1 {
            None
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("tabletop-camera-{i}"))
                .build()
                .map_err(|e| CameraError::Config(format!("cannot start {threads} threads: {e}")))?;
            Some(Arc::new(pool))
        };
        Ok(self)
    }

    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// The camera called `name`.
    pub fn camera(&self, name: &str) -> Result<usize, CameraError> {
        self.cameras
            .iter()
            .position(|c| c.name() == name)
            .ok_or_else(|| CameraError::NoSuchCamera {
                name: name.to_string(),
                cameras: self.camera_names().join(", "),
            })
    }

    pub fn camera_names(&self) -> Vec<&str> {
        self.cameras.iter().map(Camera::name).collect()
    }

    /// Segmentation id → name: `background`, `table`, `cup`, `sponge`, then the arm's links.
    pub fn segments(&self) -> &[String] {
        &self.shapes.segments
    }

    /// Camera `camera`'s view of `world` now.
    pub fn render(&mut self, world: &World, camera: usize, images: Images) -> Frame {
        let mut frame = Frame::default();
        self.render_into(world, camera, images, &mut frame);
        frame
    }

    /// [`Renderer::render`] into `frame`, reusing its buffers.
    pub fn render_into(&mut self, world: &World, camera: usize, images: Images, frame: &mut Frame) {
        self.render_with(world, camera, images, frame, false);
    }

    /// Renders with the culling (`exhaustive`: every pixel casts against every shape in view,
    /// to the end: the reference the culled frame must equal).
    fn render_with(
        &mut self,
        world: &World,
        camera: usize,
        images: Images,
        frame: &mut Frame,
        exhaustive: bool,
    ) {
        let camera = &self.cameras[camera];
        let (width, height) = (camera.width(), camera.height());
        frame.prepare(width, height, images);
        if !images.any() {
            return;
        }
        let scratch = &mut self.scratch;
        self.shapes
            .poses_into(world, &mut scratch.links, &mut scratch.poses);
        let eye = camera.pose_from(&scratch.links);
        cull(&self.shapes, camera, &eye, scratch);
        if exhaustive {
            let all: Vec<u16> = (0..scratch.visible.len() as u16).collect();
            scratch.tiles.iter_mut().for_each(|t| t.clone_from(&all));
        }
        let dirt = world.dirt();
        scratch.cells.clear();
        scratch.cells.extend(
            (0..world.layout().cells())
                .map(|c| cell_color(dirt.wiped_fraction(c), dirt.is_clean(c))),
        );
        let pass = Pass {
            shapes: &self.shapes,
            camera,
            eye,
            visible: &scratch.visible,
            tiles: &scratch.tiles,
            table: TableTop::new(world, &scratch.cells),
            images,
            light: Vector::from(LIGHT).normalize(),
            exhaustive,
        };
        let band_rows = TILE;
        let mut bands: Vec<Band<'_>> = Vec::with_capacity(height.div_ceil(band_rows));
        {
            let mut rgb = frame.rgb.chunks_mut(3 * width * band_rows);
            let mut depth = frame.depth.chunks_mut(width * band_rows);
            let mut segmentation = frame.segmentation.chunks_mut(width * band_rows);
            for index in 0..height.div_ceil(band_rows) {
                bands.push(Band {
                    row: index * band_rows,
                    rgb: rgb.next().unwrap_or_default(),
                    depth: depth.next().unwrap_or_default(),
                    segmentation: segmentation.next().unwrap_or_default(),
                });
            }
        }
        match &self.pool {
            None => bands.into_iter().for_each(|band| pass.band(band)),
            Some(pool) => pool.install(|| {
                use rayon::prelude::*;
                bands.into_par_iter().for_each(|band| pass.band(band));
            }),
        }
    }
}

/// `configs` as cameras on an arm whose links are `links`; `prefix` names them in messages.
fn resolve(
    configs: &[CameraConfig],
    prefix: &str,
    links: &[String],
) -> Result<Vec<Camera>, CameraError> {
    configs
        .iter()
        .enumerate()
        .map(|(i, c)| Camera::new(c, &format!("{prefix}[{i}]"), links))
        .collect()
}

/// Finds the shapes in view, nearest first, and the tiles each covers.
fn cull(shapes: &Shapes, camera: &Camera, eye: &Pose, scratch: &mut Scratch) {
    let (width, height) = (camera.width(), camera.height());
    let (near, far) = (camera.config().near, camera.config().far);
    let to_camera = eye.inverse();
    let f = camera.focal_length();
    let (cx, cy) = (width as Real / 2.0, height as Real / 2.0);
    scratch.visible.clear();
    for (part, (shape, pose)) in shapes.parts.iter().zip(&scratch.poses).enumerate() {
        // The corners of the shape's own bounding box, in the camera's frame (tighter than an
        // axis-aligned box around them for a tilted link). Loosened: parry's support-map casts
        // (meshes' hulls and the like) stop within a tolerance of the surface.
        let to_view = to_camera * *pose;
        let corners = shape
            .shape
            .compute_local_aabb()
            .loosened(CULL_MARGIN)
            .vertices()
            .map(|c| to_view.transform_point(c));
        let (mut lo_z, mut hi_z) = (Real::INFINITY, Real::NEG_INFINITY);
        for c in &corners {
            (lo_z, hi_z) = (lo_z.min(c.z), hi_z.max(c.z));
        }
        if hi_z < near || lo_z > far {
            continue;
        }
        let rect = if lo_z <= near {
            // Reaching behind the image plane: it may cover any pixel.
            [0, width, 0, height]
        } else {
            let (mut x0, mut x1, mut y0, mut y1) = (
                Real::INFINITY,
                Real::NEG_INFINITY,
                Real::INFINITY,
                Real::NEG_INFINITY,
            );
            for c in &corners {
                let (x, y) = (f * c.x / c.z + cx, f * c.y / c.z + cy);
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
            let clamp = |p: Real, size: usize| p.clamp(0.0, size as Real) as usize;
            [
                clamp(x0.floor() - 1.0, width),
                clamp(x1.ceil() + 1.0, width),
                clamp(y0.floor() - 1.0, height),
                clamp(y1.ceil() + 1.0, height),
            ]
        };
        if rect[0] < rect[1] && rect[2] < rect[3] {
            scratch.visible.push(Visible {
                part,
                pose: *pose,
                to_local: pose.inverse(),
                near: lo_z,
                rect,
            });
        }
    }
    // Nearest first; ties by part, so the order never depends on anything else.
    scratch
        .visible
        .sort_by(|a, b| a.near.total_cmp(&b.near).then(a.part.cmp(&b.part)));
    let (tiles_x, tiles_y) = (width.div_ceil(TILE), height.div_ceil(TILE));
    scratch.tiles.resize_with(tiles_x * tiles_y, Vec::new);
    scratch.tiles.truncate(tiles_x * tiles_y);
    scratch.tiles.iter_mut().for_each(Vec::clear);
    for (index, v) in scratch.visible.iter().enumerate() {
        let [x0, x1, y0, y1] = v.rect;
        for ty in y0 / TILE..y1.div_ceil(TILE) {
            for tx in x0 / TILE..x1.div_ceil(TILE) {
                scratch.tiles[ty * tiles_x + tx].push(index as u16);
            }
        }
    }
}

/// The table top's cells, to colour a hit on it by its dirt.
struct TableTop<'a> {
    to_grid: Pose,
    width: usize,
    height: usize,
    cell: Real,
    colors: &'a [[u8; 3]],
}

impl<'a> TableTop<'a> {
    fn new(world: &World, colors: &'a [[u8; 3]]) -> TableTop<'a> {
        let layout = world.layout();
        TableTop {
            to_grid: layout.frame().inverse(),
            width: layout.width(),
            height: layout.height(),
            cell: layout.cell_size(),
            colors,
        }
    }

    /// The colour of the table top at world `point`: its cell's dirt inside the cell's square,
    /// the table's between squares and beyond the grid.
    fn color(&self, point: Vector) -> [u8; 3] {
        let local = self.to_grid.transform_point(point);
        let gx = local.x / self.cell + self.width as Real / 2.0;
        let gy = local.y / self.cell + self.height as Real / 2.0;
        if !(gx >= 0.0 && gy >= 0.0) {
            return TABLE_COLOR;
        }
        let (x, y) = (gx as usize, gy as usize);
        if x >= self.width || y >= self.height {
            return TABLE_COLOR;
        }
        let inside = |g: Real, i: usize| (g - i as Real - 0.5).abs() <= CELL_SQUARE;
        if inside(gx, x) && inside(gy, y) {
            self.colors[y * self.width + x]
        } else {
            TABLE_COLOR
        }
    }
}

/// Where `ray` (in the world) enters `part`, no farther than `max`: closed forms for cylinders
/// and boxes, parry's casts for the rest (meshes, capsules, balls). The normal is the world's.
fn cast(part: &Part, v: &Visible, ray: &Ray, max: Real) -> Option<(Real, Vector)> {
    let local = || {
        Ray::new(
            v.to_local.transform_point(ray.origin),
            v.to_local.rotation * ray.dir,
        )
    };
    let hit = match &part.closed {
        Some(Closed::Cylinder(c)) => closed_form::cylinder(c, &local(), max),
        Some(Closed::Cuboid(c)) => closed_form::cuboid(c, &local(), max),
        None => {
            return part
                .shape
                .cast_ray_and_get_normal(&v.pose, ray, max, true)
                .map(|hit| (hit.time_of_impact, hit.normal));
        }
    };
    hit.map(|(t, n)| (t, v.pose.rotation * n))
}

/// Rows `row..row + TILE` of each image asked for.
struct Band<'a> {
    row: usize,
    rgb: &'a mut [u8],
    depth: &'a mut [f32],
    segmentation: &'a mut [u16],
}

/// One frame's fixed inputs, shared by the bands.
struct Pass<'a> {
    shapes: &'a Shapes,
    camera: &'a Camera,
    eye: Pose,
    visible: &'a [Visible],
    tiles: &'a [Vec<u16>],
    table: TableTop<'a>,
    images: Images,
    light: Vector,
    exhaustive: bool,
}

impl Pass<'_> {
    fn band(&self, band: Band<'_>) {
        let width = self.camera.width();
        let rows = (self.camera.height() - band.row).min(TILE);
        let tiles_x = width.div_ceil(TILE);
        let (near, far) = (self.camera.config().near, self.camera.config().far);
        let ty = band.row / TILE;
        // A pixel's ray direction is linear in its column and row (its depth is 1).
        let f = self.camera.focal_length();
        let (w, h) = (width as Real, self.camera.height() as Real);
        let rotation = self.eye.rotation;
        let first = rotation * Vector::new((0.5 - w / 2.0) / f, (0.5 - h / 2.0) / f, 1.0);
        let (across, down) = (
            rotation * Vector::new(1.0 / f, 0.0, 0.0),
            rotation * Vector::new(0.0, 1.0 / f, 0.0),
        );
        for dy in 0..rows {
            let row = band.row + dy;
            let row_start = first + down * row as Real;
            for column in 0..width {
                let candidates = &self.tiles[ty * tiles_x + column / TILE];
                let ray = Ray::new(self.eye.translation, row_start + across * column as Real);
                // The direction has unit depth, so a time of impact is the depth itself.
                let mut best: Option<(Real, Vector, usize)> = None;
                let mut reach = far;
                for &index in candidates {
                    let v = &self.visible[index as usize];
                    if v.near >= reach && !self.exhaustive {
                        break;
                    }
                    let part = &self.shapes.parts[v.part];
                    // Nearer than `near` (the eye inside the shape, or in front of the image
                    // plane) is clipped, as a rasterizer clips it.
                    if let Some((t, normal)) = cast(part, v, &ray, reach)
                        && t >= near
                        && t < reach
                    {
                        reach = t;
                        best = Some((t, normal, v.part));
                    }
                }
                let i = dy * width + column;
                if self.images.depth {
                    band.depth[i] = best.map_or(NO_DEPTH, |(t, _, _)| t);
                }
                if self.images.segmentation {
                    band.segmentation[i] =
                        best.map_or(BACKGROUND, |(_, _, part)| self.shapes.parts[part].segment);
                }
                if self.images.rgb {
                    let rgb = match best {
                        None => BACKGROUND_COLOR,
                        Some((t, normal, part)) => self.shade(&ray, t, normal, part),
                    };
                    band.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
                }
            }
        }
    }

    /// Diffuse shading of a hit: the surface's colour lit by the fixed light, two-sided.
    fn shade(&self, ray: &Ray, t: Real, normal: Vector, part: usize) -> [u8; 3] {
        let part = &self.shapes.parts[part];
        let normal = if normal.dot(ray.dir) > 0.0 {
            -normal
        } else {
            normal
        };
        let albedo = if part.table_top && normal.z > 0.9 {
            self.table.color(ray.point_at(t))
        } else {
            part.color
        };
        let light = AMBIENT + DIFFUSE * normal.dot(self.light).max(0.0);
        albedo.map(|c| (c as Real * light + 0.5).min(255.0) as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tabletop_physics::{PhysicsConfig, ToolConfig};

    /// Every camera's frame of `world` equals the one cast against every shape in view, and
    /// sees several things.
    fn culling_changes_nothing(world: &World, model: &ArmModel) {
        let mut renderer = Renderer::new(world, model).unwrap();
        for camera in 0..renderer.cameras().len() {
            let mut culled = Frame::default();
            let mut reference = Frame::default();
            renderer.render_with(world, camera, Images::ALL, &mut culled, false);
            renderer.render_with(world, camera, Images::ALL, &mut reference, true);
            let differ = (0..culled.depth.len())
                .filter(|&p| {
                    culled.depth[p] != reference.depth[p]
                        || culled.segmentation[p] != reference.segmentation[p]
                })
                .count();
            assert_eq!(differ, 0, "camera {camera}: {differ} pixels differ");
            assert!(culled == reference, "camera {camera}");
            let seen: std::collections::BTreeSet<u16> =
                culled.segmentation.iter().copied().collect();
            assert!(seen.len() >= 4, "camera {camera} sees only {seen:?}");
        }
    }

    #[test]
    fn culled_frames_equal_exhaustive_ones() {
        let model = ArmModel::builtin();
        let mut world = World::new(&PhysicsConfig::default(), 3, 2, &model, 4, 0).unwrap();
        world.attach(tabletop_physics::Object::Sponge);
        culling_changes_nothing(&world, &model);
    }

    /// The same with the Panda's meshes, which parry casts through their trees.
    #[test]
    fn culled_frames_equal_exhaustive_ones_with_meshes() {
        let mut physics = PhysicsConfig::default();
        physics.arm.urdf = Some("../../urdf/franka_panda/panda.urdf".into());
        // Worked out for the Panda, as its scenes have them.
        physics.arm.ready_pose.clear();
        physics.arm.posture.clear();
        physics.arm.tool = Some(ToolConfig {
            flange: "panda_hand".into(),
            ..ToolConfig::default()
        });
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let grid = tabletop_grid::Grid::new(3, 1).unwrap();
        let builder =
            tabletop_robot::WorldBuilder::new(dir, &physics, &Default::default(), grid).unwrap();
        let state = tabletop_grid::Scene::paper(3, 1).unwrap().initial_state(0);
        let (world, _) = builder.build(&state).unwrap();
        culling_changes_nothing(&world, &builder.model);
        let renderer = Renderer::new(&world, &builder.model).unwrap();
        let wrist = renderer.camera("wrist").unwrap();
        assert_eq!(renderer.cameras()[wrist].link(), Some("panda_hand"));
    }
}
