//! The tabletop as rerun entities: the static scene and each frame.

use rerun::{
    Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, Points3D, Quaternion, RecordingStream,
    Scalars, TextLog, Transform3D, ViewCoordinates,
};
use tabletop_physics::rapier_urdf::urdf_rs::Geometry;
use tabletop_physics::{ArmModel, Object, Pose, World};

use crate::{RecordError, object_path};

use tabletop_camera::look::{self, CELL_SQUARE, CUP_COLOR, SPONGE_COLOR, TABLE_COLOR};
pub use tabletop_camera::look::{CLEAN_COLOR, DIRTY_COLOR, cell_color};

fn color([r, g, b]: [u8; 3]) -> Color {
    Color::from_rgb(r, g, b)
}

pub(crate) fn transform(pose: &Pose) -> Transform3D {
    let t = pose.translation;
    let q = pose.rotation;
    Transform3D::from_translation_rotation(
        [t.x, t.y, t.z],
        Quaternion::from_xyzw([q.x, q.y, q.z, q.w]),
    )
}

/// One URDF shape at `path`, in its element's frame.
fn log_geometry(
    s: &RecordingStream,
    path: &str,
    geometry: &Geometry,
    rgb: [u8; 3],
) -> Result<(), RecordError> {
    let c = color(rgb);
    match geometry {
        Geometry::Box { size } => {
            let [x, y, z] = size.0;
            s.log_static(
                path,
                &Boxes3D::from_half_sizes([[x as f32 / 2.0, y as f32 / 2.0, z as f32 / 2.0]])
                    .with_colors([c])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        Geometry::Cylinder { radius, length } => {
            s.log_static(
                path,
                &Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                    .with_colors([c])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        Geometry::Capsule { radius, length } => {
            // Rerun's capsule runs from 0 to its length along z; the URDF's is centred.
            s.log_static(
                path,
                &Capsules3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                    .with_translations([[0.0, 0.0, -*length as f32 / 2.0]])
                    .with_colors([c])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        Geometry::Sphere { radius } => {
            let r = *radius as f32;
            s.log_static(
                path,
                &Ellipsoids3D::from_half_sizes([[r, r, r]]).with_colors([c]),
            )?;
        }
        Geometry::Mesh { filename, scale } => {
            if let Ok(asset) = rerun::Asset3D::from_file_path(filename) {
                if let Some(scale) = scale {
                    let [x, y, z] = scale.0;
                    s.log_static(
                        format!("{path}/scale"),
                        &Transform3D::from_scale([x as f32, y as f32, z as f32]),
                    )?;
                    s.log_static(format!("{path}/scale/mesh"), &asset)?;
                } else {
                    s.log_static(path, &asset)?;
                }
            }
        }
    }
    Ok(())
}

/// The static scene.
pub fn log_static(s: &RecordingStream, world: &World, model: &ArmModel) -> Result<(), RecordError> {
    s.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let layout = world.layout();
    let names: Vec<String> = (0..layout.cells()).map(|i| format!("cell {i}")).collect();
    s.log_static("dirt/wiped", &rerun::SeriesLines::new().with_names(names))?;
    let config = world.config();
    let [hx, hy] = layout.top_half_extents();
    let frame = layout.frame();
    let table = Pose::from_parts(
        frame.translation - tabletop_physics::Vector::new(0.0, 0.0, config.table.thickness / 2.0),
        frame.rotation,
    );
    s.log_static("world/table", &transform(&table))?;
    s.log_static(
        "world/table/top",
        &Boxes3D::from_half_sizes([[hx, hy, config.table.thickness / 2.0]])
            .with_colors([color(TABLE_COLOR)])
            .with_fill_mode(rerun::FillMode::Solid),
    )?;
    // The arm: each link's shapes as the cameras see them.
    for (name, _) in world.link_poses() {
        let Some(link) = model.robot.links.iter().find(|l| l.name == name) else {
            continue;
        };
        for (k, shape) in look::link_shapes(model, link).into_iter().enumerate() {
            let path = format!("world/arm/{name}/shape_{k}");
            s.log_static(path.as_str(), &transform(&shape.origin))?;
            log_geometry(s, &format!("{path}/geometry"), shape.geometry, shape.color)?;
        }
    }
    let cup = &config.cup;
    s.log_static(
        "world/cup/shape",
        &Cylinders3D::from_lengths_and_radii([cup.height], [cup.radius])
            .with_colors([color(CUP_COLOR)])
            .with_fill_mode(rerun::FillMode::Solid),
    )?;
    let [sx, sy, sz] = config.sponge.size;
    s.log_static(
        "world/sponge/shape",
        &Boxes3D::from_half_sizes([[sx / 2.0, sy / 2.0, sz / 2.0]])
            .with_colors([color(SPONGE_COLOR)])
            .with_fill_mode(rerun::FillMode::Solid),
    )?;
    Ok(())
}

/// One frame: every moving pose, the cells' dirt, the tool's target, the suction.
pub fn log_frame(s: &RecordingStream, world: &World) -> Result<(), RecordError> {
    for (name, pose) in world.link_poses() {
        s.log(format!("world/arm/{name}"), &transform(&pose))?;
    }
    for object in Object::ALL {
        s.log(object_path(object), &transform(&world.object_pose(object)))?;
    }
    let layout = world.layout();
    let dirt = world.dirt();
    let c = layout.cell_size();
    let centers: Vec<[f32; 3]> = (0..layout.cells())
        .map(|i| {
            let p = layout.cell_center(i);
            [p.x, p.y, p.z + 0.0005]
        })
        .collect();
    let colors: Vec<Color> = (0..layout.cells())
        .map(|i| color(cell_color(dirt.wiped_fraction(i), dirt.is_clean(i))))
        .collect();
    s.log(
        "world/cells",
        &Boxes3D::from_centers_and_half_sizes(
            centers,
            vec![[c * CELL_SQUARE, c * CELL_SQUARE, 0.0005]; layout.cells()],
        )
        .with_colors(colors)
        .with_fill_mode(rerun::FillMode::Solid),
    )?;
    s.log(
        "dirt/wiped",
        &Scalars::new((0..layout.cells()).map(|i| dirt.wiped_fraction(i) as f64)),
    )?;
    if let Some(target) = world.tool_target() {
        s.log(
            "world/tool_target",
            &Points3D::new([[target.x, target.y, target.z]])
                .with_radii([0.006])
                .with_colors([Color::from_rgb(40, 200, 80)]),
        )?;
    }
    s.log(
        "robot/suction",
        &Scalars::single(world.held().is_some() as u8 as f64),
    )?;
    Ok(())
}

/// The moment the cup breaks: a red mark where it is, and why.
pub fn log_break(s: &RecordingStream, world: &World, why: &str) -> Result<(), RecordError> {
    let p = world.object_pose(Object::Cup).translation;
    s.log(
        "world/events/broken",
        &Points3D::new([[p.x, p.y, p.z]])
            .with_radii([0.05])
            .with_colors([Color::from_rgb(230, 30, 30)]),
    )?;
    s.log(
        "events",
        &TextLog::new(format!("the cup broke: {why}")).with_level(rerun::TextLogLevel::ERROR),
    )?;
    Ok(())
}
