//! The arm's description: a parsed URDF, its meshes found and checked, and the convex hulls its
//! collision meshes become, worked out once for every world built from it.

use std::path::{Path, PathBuf};

use rapier3d::math::Real;
use rapier3d_urdf::urdf_rs::{self, JointType, Robot};

use crate::arm_config::ArmConfig;
use crate::error::PhysicsError;
use crate::hulls::MeshHulls;

/// The shipped arm, built in so that scenes need not name a file.
pub const BUILTIN_URDF: &str = include_str!("../../../urdf/tabletop_arm.urdf");
const BUILTIN_NAME: &str = "urdf/tabletop_arm.urdf (built in)";

/// A parsed URDF and where its meshes are: one `urdf_rs::Robot` feeds the physics, the
/// kinematics and the recordings.
#[derive(Clone, Debug)]
pub struct ArmModel {
    pub robot: Robot,
    /// Folder that mesh paths are relative to.
    pub mesh_dir: PathBuf,
    /// The file, for messages.
    pub source_name: String,
    /// Its collision meshes' convex hulls.
    pub(crate) hulls: MeshHulls,
}

impl ArmModel {
    /// The shipped `urdf/tabletop_arm.urdf`.
    pub fn builtin() -> ArmModel {
        ArmModel::from_str(BUILTIN_URDF, BUILTIN_NAME, Path::new("."))
            .expect("the built-in URDF parses")
    }

    pub fn from_file(path: &Path) -> Result<ArmModel, PhysicsError> {
        let source_name = path.display().to_string();
        let unreadable = |message: String| PhysicsError::Urdf {
            source_name: source_name.clone(),
            message,
        };
        // A scene names the file: a device or a huge file would be read without end.
        let meta =
            std::fs::metadata(path).map_err(|e| unreadable(format!("cannot read it: {e}")))?;
        if !meta.is_file() || meta.len() > MAX_URDF_BYTES {
            return Err(unreadable(format!(
                "it is not a regular file of at most {} MiB",
                MAX_URDF_BYTES >> 20
            )));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| unreadable(format!("cannot read it: {e}")))?;
        let mesh_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let mut model = ArmModel::from_str(&text, &source_name, &mesh_dir)?;
        model.resolve_meshes()?;
        Ok(model)
    }

    /// Points every mesh of the URDF at its file (relative to the URDF's folder, or a
    /// `package://` URI found beside it) and checks that each collision mesh loads: rapier's
    /// loader skips a mesh it cannot read without a word. Collision meshes become convex hulls.
    fn resolve_meshes(&mut self) -> Result<(), PhysicsError> {
        let source_name = self.source_name.clone();
        let mut hulls = MeshHulls::default();
        for link in &mut self.robot.links {
            let geometries = link
                .collision
                .iter_mut()
                .map(|c| ("collision", &mut c.geometry))
                .chain(link.visual.iter_mut().map(|v| ("visual", &mut v.geometry)));
            for (kind, geometry) in geometries {
                let urdf_rs::Geometry::Mesh { filename, scale } = geometry else {
                    continue;
                };
                let bad = |message: String| PhysicsError::Urdf {
                    source_name: source_name.clone(),
                    message: format!("link `{}` ({kind}): mesh `{filename}` {message}", link.name),
                };
                let path = resolve_mesh(&self.mesh_dir, filename)
                    .ok_or_else(|| bad(format!("is not found from {}", self.mesh_dir.display())))?;
                if kind == "collision" {
                    let resolved = path.display().to_string();
                    hulls.add(&resolved, scale).map_err(|e| {
                        bad(format!("cannot be loaded ({e}): STL, OBJ and DAE are read"))
                    })?;
                }
                *filename = path.display().to_string();
            }
        }
        self.hulls = hulls;
        Ok(())
    }

    pub fn from_str(
        text: &str,
        source_name: &str,
        mesh_dir: &Path,
    ) -> Result<ArmModel, PhysicsError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| PhysicsError::Urdf {
            source_name: source_name.to_string(),
            message: format!("not a valid URDF: {e}"),
        })?;
        // rapier3d-urdf looks joints' links up by name and panics on one that is missing.
        for joint in &robot.joints {
            for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
                if !robot.links.iter().any(|l| l.name == *link) {
                    return Err(PhysicsError::Urdf {
                        source_name: source_name.to_string(),
                        message: format!(
                            "joint `{}` names {role} link `{link}`, which it does not describe: its links are {}",
                            joint.name,
                            robot
                                .links
                                .iter()
                                .map(|l| format!("`{}`", l.name))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    });
                }
            }
        }
        // The motors clamp their targets into the limits: an empty or NaN range would panic.
        if let Some(joint) = robot.joints.iter().find(|j| {
            matches!(j.joint_type, JointType::Revolute | JointType::Prismatic)
                && j.limit
                    .lower
                    .partial_cmp(&j.limit.upper)
                    .is_none_or(|o| o.is_gt())
        }) {
            return Err(PhysicsError::Urdf {
                source_name: source_name.to_string(),
                message: format!(
                    "joint `{}` has the limits [{}, {}]: its lower limit must be a number no greater than its upper",
                    joint.name, joint.limit.lower, joint.limit.upper
                ),
            });
        }
        check_tree(&robot).map_err(|message| PhysicsError::Urdf {
            source_name: source_name.to_string(),
            message,
        })?;
        Ok(ArmModel {
            robot,
            mesh_dir: mesh_dir.to_path_buf(),
            source_name: source_name.to_string(),
            hulls: MeshHulls::default(),
        })
    }

    /// The model named by a scene's `[physics.arm]`: its `urdf`, relative to `scene_dir`, or the
    /// built-in arm; a tool with no offset is mounted clear of objects up to `standing` metres.
    pub fn for_config(
        config: &ArmConfig,
        scene_dir: &Path,
        standing: Real,
    ) -> Result<ArmModel, PhysicsError> {
        let mut model = match &config.urdf {
            None => ArmModel::builtin(),
            Some(path) => ArmModel::from_file(&scene_dir.join(path))?,
        };
        if let Some(tool) = &config.tool {
            model.mount_tool(tool, standing)?;
        }
        Ok(model)
    }

    pub(crate) fn check_link(&self, field: &str, link: &str) -> Result<(), PhysicsError> {
        if self.robot.links.iter().any(|l| l.name == link) {
            return Ok(());
        }
        let links: Vec<_> = self.robot.links.iter().map(|l| l.name.as_str()).collect();
        Err(PhysicsError::NoSuchLink {
            source_name: self.source_name.clone(),
            field: field.to_string(),
            link: link.to_string(),
            links: links.join(", "),
        })
    }
}

/// The file a URDF mesh name refers to: relative to `dir`, absolute, `file://`, or
/// `package://PACKAGE/PATH` (looked for as PATH or PACKAGE/PATH in `dir` and its parents).
/// A URDF's joints must make its links a tree: each link the child of one joint at most, and
/// none its own ancestor (k builds its chain of reference-counted nodes, which a loop leaks,
/// and rapier3d-urdf orders joints from the roots).
fn check_tree(robot: &urdf_rs::Robot) -> Result<(), String> {
    let mut parent_of = std::collections::HashMap::new();
    for joint in &robot.joints {
        if let Some(first) = parent_of.insert(joint.child.link.as_str(), joint) {
            return Err(format!(
                "link `{}` is the child of two joints, `{}` and `{}`: a URDF's joints form a tree",
                joint.child.link, first.name, joint.name
            ));
        }
    }
    for joint in &robot.joints {
        // Walk up from the joint's parent: reaching its child again closes a loop.
        let mut at = joint.parent.link.as_str();
        for _ in 0..=robot.joints.len() {
            if at == joint.child.link {
                return Err(format!(
                    "joint `{}` makes link `{}` its own ancestor: a URDF's joints form a tree",
                    joint.name, joint.child.link
                ));
            }
            match parent_of.get(at) {
                Some(up) => at = up.parent.link.as_str(),
                None => break,
            }
        }
    }
    Ok(())
}

/// The largest URDF read: descriptions with meshes apart are kilobytes to a few megabytes.
const MAX_URDF_BYTES: u64 = 64 << 20;

fn resolve_mesh(dir: &Path, name: &str) -> Option<PathBuf> {
    // Absolute: rapier3d-urdf joins the name to the URDF's folder again, which a relative
    // name would then miss (and it skips a mesh it cannot read without a word).
    let existing = |p: PathBuf| p.is_file().then(|| std::path::absolute(&p).unwrap_or(p));
    if let Some(rest) = name.strip_prefix("package://") {
        let (package, path) = rest.split_once('/')?;
        return dir.ancestors().take(4).find_map(|base| {
            existing(base.join(path)).or_else(|| existing(base.join(package).join(path)))
        });
    }
    let name = name.strip_prefix("file://").unwrap_or(name);
    existing(dir.join(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn urdf(joints: &str) -> String {
        format!(
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>{joints}</robot>"#
        )
    }

    fn joint(name: &str, parent: &str, child: &str) -> String {
        format!(
            r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>"#
        )
    }

    fn refused(text: &str) -> String {
        match ArmModel::from_str(text, "r.urdf", Path::new(".")) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted: {text}"),
        }
    }

    /// The inputs the urdf fuzz target found (rapier3d-urdf panicked on the first, k leaked on
    /// the second) and their kin are refused with the joint and the link at fault.
    #[test]
    fn joints_that_do_not_make_a_tree_are_refused() {
        let ok = urdf(&(joint("j1", "a", "b") + &joint("j2", "b", "c")));
        assert!(ArmModel::from_str(&ok, "r.urdf", Path::new(".")).is_ok());
        let missing = refused(&urdf(&joint("j1", "a", "z")));
        assert!(
            missing.contains("joint `j1` names child link `z`"),
            "{missing}"
        );
        let own_parent = refused(&urdf(&joint("j1", "b", "b")));
        assert!(
            own_parent.contains("joint `j1` makes link `b` its own ancestor"),
            "{own_parent}"
        );
        let looped = refused(&urdf(&(joint("j1", "a", "b") + &joint("j2", "b", "a"))));
        assert!(looped.contains("its own ancestor"), "{looped}");
        let two_parents = refused(&urdf(&(joint("j1", "a", "c") + &joint("j2", "b", "c"))));
        assert!(
            two_parents.contains("link `c` is the child of two joints"),
            "{two_parents}"
        );
    }
}
