//! The tabletop world: the table, the arm, the cup and the sponge in one rapier world that steps.

use std::collections::HashMap;
use std::sync::Mutex;

use rapier3d::math::{Pose, Real, Vector};
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;

use crate::arm::Arm;
use crate::arm_model::ArmModel;
use crate::breakage::{Breakage, BreakageMonitor, CupContacts};
use crate::config::PhysicsConfig;
use crate::dirt::Dirt;
use crate::error::PhysicsError;
use crate::layout::TableLayout;

mod hands;

/// One of the two objects on the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Object {
    Cup,
    Sponge,
}

impl Object {
    pub const ALL: [Object; 2] = [Object::Cup, Object::Sponge];

    pub fn name(self) -> &'static str {
        match self {
            Object::Cup => "cup",
            Object::Sponge => "sponge",
        }
    }
}

/// Collision groups: the arm, the objects, the table (and floor).
const ARM: Group = Group::GROUP_1;
const OBJECTS: Group = Group::GROUP_2;
const TABLE: Group = Group::GROUP_3;

fn object_groups(held: bool) -> InteractionGroups {
    // A held object no longer touches the arm that holds it.
    let filter = if held {
        OBJECTS | TABLE
    } else {
        ARM | OBJECTS | TABLE
    };
    InteractionGroups::new(OBJECTS, filter, InteractionTestMode::And)
}

/// A rigid object: its body, its collider and its shape's half height.
#[derive(Clone, Copy, Debug)]
struct Body {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    half_height: Real,
}

/// The suction's hold on an object.
#[derive(Clone, Copy, Debug)]
struct Grasp {
    object: Object,
    joint: ImpulseJointHandle,
}

/// Called after every step with the world, read-only (to record it, for instance).
pub type StepHook = Box<dyn FnMut(&World) + Send>;

/// The simulated tabletop.
pub struct World {
    physics: PhysicsWorld,
    config: PhysicsConfig,
    layout: TableLayout,
    table: ColliderHandle,
    cup: Body,
    sponge: Body,
    arm: Arm,
    grasp: Option<Grasp>,
    breakage: BreakageMonitor,
    dirt: Dirt,
    contacts: CupContacts,
    names: HashMap<ColliderHandle, String>,
    time: f64,
    /// Where the controller means the tool point to be, if it says (for recordings).
    tool_target: Option<Vector>,
    step_hook: Option<StepHook>,
}

impl World {
    /// A world with a `width × height` grid, every cell dirty, the arm at its zero pose, the cup
    /// and the sponge standing on `cup_cell` and `sponge_cell`.
    pub fn new(
        config: &PhysicsConfig,
        width: usize,
        height: usize,
        arm_model: &ArmModel,
        cup_cell: usize,
        sponge_cell: usize,
    ) -> Result<World, PhysicsError> {
        config.validate().map_err(PhysicsError::Config)?;
        for (i, camera) in config.cameras.iter().enumerate() {
            if let Some(link) = &camera.link {
                arm_model.check_link(&format!("physics.camera[{i}].link"), link)?;
            }
        }
        let layout = TableLayout::new(width, height, &config.table);
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, config.gravity);
        physics.integration_parameters.dt = config.time_step;
        physics.integration_parameters.num_solver_iterations = config.solver_iterations;
        let mut names = HashMap::new();

        // The table: a fixed box whose top is at the layout's height; a floor below catches
        // anything that falls off.
        let [hx, hy] = layout.top_half_extents();
        let frame = *layout.frame();
        let table_body = physics.insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(
            frame.translation - Vector::new(0.0, 0.0, config.table.thickness / 2.0),
            frame.rotation,
        )));
        let table = physics.insert_collider(
            ColliderBuilder::cuboid(hx, hy, config.table.thickness / 2.0)
                .friction(config.table.friction)
                .collision_groups(InteractionGroups::new(
                    TABLE,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            Some(table_body),
        );
        names.insert(table, "table".to_string());
        let floor_top = layout.top_height() - 0.75;
        let floor_body = physics
            .insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, floor_top)));
        let floor = physics.insert_collider(
            ColliderBuilder::cuboid(5.0, 5.0, 0.05)
                .translation(Vector::new(0.0, 0.0, -0.05))
                .collision_groups(InteractionGroups::new(
                    TABLE,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            Some(floor_body),
        );
        names.insert(floor, "floor".to_string());

        // The arm.
        let arm_colliders = ColliderBuilder::default()
            .density(0.0)
            .friction(0.8)
            // The arm's links never touch each other (the multibody's self-contacts are off):
            // leaving them out by group drops their pairs before any contact is looked at.
            .collision_groups(InteractionGroups::new(
                ARM,
                OBJECTS | TABLE,
                InteractionTestMode::And,
            ));
        let arm = Arm::insert(
            arm_model,
            &config.arm,
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            arm_colliders,
        )?;
        arm.set_coriolis(&mut physics.multibody_joints, config.coriolis);
        for (collider, name) in &arm.collider_links {
            names.insert(*collider, name.clone());
        }

        // The cup: an upright cylinder (rapier's lies along y: turned to z). Its contact forces
        // are reported for the breakage check.
        let cup_shape = ColliderBuilder::cylinder(config.cup.height / 2.0, config.cup.radius)
            .rotation(Vector::X * std::f32::consts::FRAC_PI_2)
            .mass(config.cup.mass)
            .friction(config.cup.friction)
            .restitution(config.cup.restitution)
            .collision_groups(object_groups(false))
            .active_events(ActiveEvents::CONTACT_FORCE_EVENTS)
            .contact_force_event_threshold(0.0);
        let cup = Self::insert_object(&mut physics, cup_shape, config.cup.height / 2.0);
        names.insert(cup.collider, "cup".to_string());
        let [sx, sy, sz] = config.sponge.size;
        let sponge_shape = ColliderBuilder::cuboid(sx / 2.0, sy / 2.0, sz / 2.0)
            .mass(config.sponge.mass)
            .friction(config.sponge.friction)
            .restitution(config.sponge.restitution)
            .collision_groups(object_groups(false));
        let sponge = Self::insert_object(&mut physics, sponge_shape, sz / 2.0);
        names.insert(sponge.collider, "sponge".to_string());

        let dirt = Dirt::new(
            layout.cells(),
            config.dirt.patches_per_side,
            config.dirt.clean_fraction,
        );
        let mut world = World {
            breakage: BreakageMonitor::new(&config.breakage, config.time_step),
            contacts: CupContacts {
                cup: cup.collider,
                events: Mutex::new(Vec::new()),
            },
            physics,
            config: config.clone(),
            layout,
            table,
            cup,
            sponge,
            arm,
            grasp: None,
            dirt,
            names,
            time: 0.0,
            tool_target: None,
            step_hook: None,
        };
        let ready: Vec<Real> = config.arm.ready_pose.iter().map(|&q| q as Real).collect();
        if !ready.is_empty() {
            world.set_arm_positions(&ready);
        }
        world.place_on_cell(Object::Cup, cup_cell);
        world.place_on_cell(Object::Sponge, sponge_cell);
        world.remove_untouchable_colliders(arm_model, floor_top);
        Ok(world)
    }

    /// Leaves out the arm's colliders that can never touch anything ([`crate::clearance`]);
    /// the suction pad's always stays.
    fn remove_untouchable_colliders(&mut self, arm_model: &ArmModel, floor_top: Real) {
        let links = crate::clearance::untouchable_links(
            &arm_model.robot,
            crate::arm::base_pose(&self.config.arm),
            &self.layout,
            &self.config,
            floor_top,
        );
        let suction = self.arm.suction_collider;
        let (physics, names) = (&mut self.physics, &mut self.names);
        self.arm.collider_links.retain(|(collider, link)| {
            let keep = *collider == suction || !links.contains(link);
            if !keep {
                physics.remove_collider(*collider);
                names.remove(collider);
            }
            keep
        });
    }

    fn insert_object(
        physics: &mut PhysicsWorld,
        shape: ColliderBuilder,
        half_height: Real,
    ) -> Body {
        // Objects may come to rest and sleep; the arm wakes what it touches.
        let body = physics.insert_body(RigidBodyBuilder::dynamic().ccd_enabled(true));
        let collider = physics.insert_collider(shape, Some(body));
        Body {
            body,
            collider,
            half_height,
        }
    }

    fn body(&self, object: Object) -> &Body {
        match object {
            Object::Cup => &self.cup,
            Object::Sponge => &self.sponge,
        }
    }

    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    pub fn layout(&self) -> &TableLayout {
        &self.layout
    }

    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Rapier's state, for reading (recordings, tests).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// Rapier's state, for experiments that push the world by hand (tests, calibration).
    pub fn physics_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.physics
    }

    /// The rigid body of `object`.
    pub fn object_body(&self, object: Object) -> RigidBodyHandle {
        self.body(object).body
    }

    /// Simulated seconds since the world was built.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn time_step(&self) -> Real {
        self.config.time_step
    }

    /// The collider's name: `table`, `cup`, `sponge`, or the arm link it belongs to.
    pub fn collider_name(&self, collider: ColliderHandle) -> &str {
        self.names.get(&collider).map_or("unknown", String::as_str)
    }

    // --- Objects, dirt, breakage ------------------------------------------------------------

    /// The pose of `object`'s centre.
    pub fn object_pose(&self, object: Object) -> Pose {
        *self.physics.bodies[self.body(object).body].position()
    }

    pub fn object_velocity(&self, object: Object) -> Vector {
        self.physics.bodies[self.body(object).body].linvel()
    }

    /// Whether `object`'s centre is over the table top.
    pub fn over_table(&self, object: Object) -> bool {
        self.layout.over_table(self.object_pose(object).translation)
    }

    /// Angle of the cup's axis from upright, degrees.
    pub fn cup_tilt_degrees(&self) -> Real {
        let up = self.object_pose(Object::Cup).rotation * Vector::Z;
        up.z.clamp(-1.0, 1.0).acos().to_degrees()
    }

    pub fn dirt(&self) -> &Dirt {
        &self.dirt
    }

    /// Why the cup broke, if it did (reported until the world is rebuilt).
    pub fn breakage(&self) -> Option<&Breakage> {
        self.breakage.broken()
    }

    /// The largest windowed impulses on the cup so far, N·s: (from the table, from others).
    pub fn peak_impulses(&self) -> (Real, Real) {
        self.breakage.peaks
    }

    // --- Stepping ---------------------------------------------------------------------------

    /// Advances the world by one time step, then checks for breakage, wipes dirt and calls the
    /// step hook.
    pub fn step(&mut self) -> Result<(), PhysicsError> {
        self.physics.step_with_events(&(), &self.contacts);
        self.time += self.config.time_step as f64;
        self.check_finite()?;
        self.judge_cup();
        self.wipe();
        if let Some(mut hook) = self.step_hook.take() {
            hook(self);
            self.step_hook = Some(hook);
        }
        Ok(())
    }

    /// Sets (or clears) the function called after every step. It only reads the world, so a
    /// recording cannot change what the simulation does.
    pub fn set_step_hook(&mut self, hook: Option<StepHook>) {
        self.step_hook = hook;
    }

    /// Where the controller means the tool point to be.
    pub fn tool_target(&self) -> Option<Vector> {
        self.tool_target
    }

    /// Notes where the controller means the tool point to be (it does not move the arm).
    pub fn set_tool_target(&mut self, target: Option<Vector>) {
        self.tool_target = target;
    }

    /// Each arm link with a body, or folded into one: its URDF name and its pose in the world.
    pub fn link_poses(&self) -> impl Iterator<Item = (&str, Pose)> + '_ {
        let bodies = &self.physics.bodies;
        let kept = self
            .arm
            .links
            .iter()
            .map(|(name, body)| (name.as_str(), *bodies[*body].position()));
        let folded = self
            .arm
            .folded_links
            .iter()
            .map(|(name, body, offset)| (name.as_str(), *bodies[*body].position() * *offset));
        kept.chain(folded)
    }

    /// Steps for `seconds` of simulated time.
    pub fn run_for(&mut self, seconds: f64) -> Result<(), PhysicsError> {
        let steps = (seconds / self.config.time_step as f64).round() as usize;
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    /// Bodies with a name: the objects and the arm's links.
    fn named_bodies(&self) -> impl Iterator<Item = (&str, RigidBodyHandle)> {
        [("cup", self.cup.body), ("sponge", self.sponge.body)]
            .into_iter()
            .chain(self.arm.links.iter().map(|(n, b)| (n.as_str(), *b)))
    }

    /// Rapier quarantines a body whose pose or velocity goes non-finite (it stops moving); we
    /// stop the episode instead and name the body.
    fn check_finite(&self) -> Result<(), PhysicsError> {
        let quarantined = self.physics.quarantine().bodies();
        for (name, handle) in self.named_bodies() {
            let body = &self.physics.bodies[handle];
            let what = if quarantined.contains(&handle) {
                "position or velocity (quarantined by rapier)"
            } else if !body.position().is_finite() {
                "position"
            } else if !body.linvel().is_finite() || !body.angvel().is_finite() {
                "velocity"
            } else {
                continue;
            };
            return Err(PhysicsError::NonFinite {
                body: name.to_string(),
                what,
                time: self.time,
            });
        }
        Ok(())
    }

    fn judge_cup(&mut self) {
        let events = std::mem::take(&mut *self.contacts.events.lock().expect("not poisoned"));
        let held_cup = self.held() == Some(Object::Cup);
        let contacts = events.into_iter().filter_map(|(partner, impulse)| {
            if partner == self.arm.suction_collider && held_cup {
                None
            } else if partner == self.table {
                Some((None, impulse))
            } else {
                Some((Some(self.collider_name(partner).to_string()), impulse))
            }
        });
        let contacts: Vec<_> = contacts.collect();
        let tilt = self.cup_tilt_degrees();
        let over = self.over_table(Object::Cup);
        self.breakage.record(contacts, tilt, over);
    }

    /// Wipes the patches under the sponge while its underside slides on the table.
    fn wipe(&mut self) {
        let sponge = self.sponge;
        let Some(pair) = self
            .physics
            .narrow_phase
            .contact_pair(sponge.collider, self.table)
        else {
            return;
        };
        if !pair.has_any_active_contact() {
            return;
        }
        let body = &self.physics.bodies[sponge.body];
        let pose = *body.position();
        let facing_down = (pose.rotation * Vector::NEG_Z).z < -0.9;
        // Touching: the underside within a millimetre of the table top, not merely within
        // rapier's contact prediction distance.
        let underside = pose.translation.z - sponge.half_height;
        let touching = underside <= self.layout.top_height() + 0.001;
        let speed = body.linvel().truncate().length();
        if !facing_down || !touching || speed < self.config.dirt.min_wipe_speed {
            return;
        }
        let [sx, sy, sz] = self.config.sponge.size;
        // The underside's footprint, deep enough to reach the table top under the centre.
        let footprint = Cuboid::new(Vector::new(sx / 2.0, sy / 2.0, sz / 2.0 + 0.01));
        self.dirt.wipe_under(&self.layout, &footprint, &pose);
    }
}
