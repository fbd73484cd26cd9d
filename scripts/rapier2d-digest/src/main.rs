//! A 2-D multibody arm (three motor-driven revolute joints) sweeping over a box and a ball:
//! a digest of every body's pose and velocity after every step.
use rapier2d::prelude::*;

fn main() {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();
    let mut multibody_joints = MultibodyJointSet::new();
    let ground = bodies.insert(RigidBodyBuilder::fixed());
    colliders.insert_with_parent(ColliderBuilder::cuboid(3.0, 0.1), ground, &mut bodies);
    let ball = bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.9, 0.4))
            .ccd_enabled(true),
    );
    colliders.insert_with_parent(ColliderBuilder::ball(0.1), ball, &mut bodies);
    let crate_ = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(-0.8, 0.3)));
    colliders.insert_with_parent(ColliderBuilder::cuboid(0.1, 0.1), crate_, &mut bodies);
    let base = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.2)));
    let mut parent = base;
    let mut joints = Vec::new();
    for i in 0..3 {
        let link = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 0.2 + 0.4 * (i + 1) as f32))
                .can_sleep(false),
        );
        colliders.insert_with_parent(ColliderBuilder::capsule_y(0.15, 0.04), link, &mut bodies);
        let joint = RevoluteJointBuilder::new()
            .local_anchor1(Vector::new(0.0, if i == 0 { 0.0 } else { 0.2 }))
            .local_anchor2(Vector::new(0.0, -0.2))
            .motor_position(0.0, 400.0, 30.0)
            .limits([-2.5, 2.5]);
        joints.push(multibody_joints.insert(parent, link, joint, true).unwrap());
        parent = link;
    }
    let mut pipeline = PhysicsPipeline::new();
    let mut islands = IslandManager::new();
    let mut broad_phase = DefaultBroadPhase::new();
    let mut narrow_phase = NarrowPhase::new();
    let mut ccd = CCDSolver::new();
    let mut soft = SoftBodySet::new();
    let mut params = IntegrationParameters::default();
    params.dt = 1.0 / 180.0;
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |x: f32| {
        for b in x.to_bits().to_le_bytes() {
            hash = (hash ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    for step in 0..3000 {
        let t = step as f32 * params.dt;
        for (i, handle) in joints.iter().enumerate() {
            let (mb, link) = multibody_joints.get_mut(*handle).unwrap();
            let target = 1.2 * (t * (1.0 + i as f32 * 0.7)).sin();
            mb.link_mut(link).unwrap().joint.data.set_motor_position(
                JointAxis::AngX,
                target,
                400.0,
                30.0,
            );
        }
        pipeline.step(
            Vector::new(0.0, -9.81),
            &params,
            &mut islands,
            &mut broad_phase,
            &mut narrow_phase,
            &mut bodies,
            &mut colliders,
            &mut impulse_joints,
            &mut multibody_joints,
            &mut soft,
            &mut ccd,
            &(),
            &(),
        );
        for (_, rb) in bodies.iter() {
            let p = rb.position();
            for x in [
                p.translation.x,
                p.translation.y,
                p.rotation.re,
                p.rotation.im,
                rb.linvel().x,
                rb.linvel().y,
                rb.angvel(),
            ] {
                mix(x);
            }
        }
    }
    let b = &bodies[ball];
    println!(
        "{hash:016x} ball at ({:.4}, {:.4})",
        b.translation().x,
        b.translation().y
    );
}
