//! Motion: joint-space trajectories with speed and acceleration limits, and straight tool
//! moves through inverse kinematics, tracked by the joint motors at a control rate.

use std::sync::Arc;

use tabletop_physics::{PhysicsError, Real, Vector, World};
use thiserror::Error;

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::kinematics::IkError;
use crate::line_cache::{Knots, LineCache};

/// Why a motion could not be carried out.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum MotionError {
    #[error("no joint solution for the tool at ({:.3}, {:.3}, {:.3}) m: {error}", .target[0], .target[1], .target[2])]
    Ik { target: [Real; 3], error: IkError },
    #[error(
        "the tool did not reach ({:.3}, {:.3}, {:.3}) m within {seconds:.1} s: it is at ({:.3}, {:.3}, {:.3}) m",
        .target[0], .target[1], .target[2], .reached[0], .reached[1], .reached[2]
    )]
    Timeout {
        target: [Real; 3],
        reached: [Real; 3],
        seconds: f64,
    },
    #[error(transparent)]
    Physics(#[from] PhysicsError),
}

/// How a move ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MoveEnd {
    /// The tool reached its target and settled.
    Arrived,
    /// A guarded move met resistance and stopped where it was.
    Blocked,
    /// The cup broke; the arm stopped.
    Broken,
}

/// Drives the arm of a world for one primitive, within the primitive's time limit.
pub struct Mover<'a> {
    pub world: &'a mut World,
    arm: &'a ArmKinematics,
    config: &'a RobotConfig,
    /// The commanded joints (physics order), and the tool point they put the tool at.
    command: Vec<f64>,
    commanded_tool: Vector,
    /// The tool's yaw the moves solve for (the configured one unless a primitive turns it).
    yaw: f64,
    started: f64,
    steps_per_tick: usize,
}

fn array(v: Vector) -> [Real; 3] {
    [v.x, v.y, v.z]
}

impl<'a> Mover<'a> {
    pub fn new(world: &'a mut World, arm: &'a ArmKinematics, config: &'a RobotConfig) -> Mover<'a> {
        let command: Vec<f64> = world.arm().targets().iter().map(|&q| q as f64).collect();
        let steps_per_tick = ((1.0 / config.control_rate) / world.time_step() as f64)
            .round()
            .max(1.0) as usize;
        Mover {
            started: world.time(),
            commanded_tool: arm.tool_position(&command),
            world,
            arm,
            config,
            command,
            yaw: config.tool_yaw,
            steps_per_tick,
        }
    }

    /// Turns the tool to `yaw` where it stands, in joint space, then settles.
    pub fn turn_to(&mut self, yaw: f64) -> Result<MoveEnd, MotionError> {
        self.yaw = yaw;
        let goal = self.solve(self.commanded_tool(), &self.command.clone())?;
        self.move_joints(&goal)
    }

    /// The commanded tool point: where the tool is headed.
    pub fn commanded_tool(&self) -> Vector {
        self.commanded_tool
    }

    /// Commands the joints `q`: the tool point is worked out once per command, not per read.
    fn set_command(&mut self, q: Vec<f64>) {
        self.commanded_tool = self.arm.tool_position(&q);
        self.command = q;
    }

    fn tick(&mut self) -> Result<(), MotionError> {
        let targets: Vec<Real> = self.command.iter().map(|&q| q as Real).collect();
        self.world.set_joint_targets(&targets);
        let target = self.commanded_tool();
        self.world.set_tool_target(Some(target));
        for _ in 0..self.steps_per_tick {
            self.world.step()?;
        }
        Ok(())
    }

    fn out_of_time(&self) -> bool {
        self.world.time() - self.started > self.config.primitive_timeout
    }

    /// Follows `knots` (joints at times from now, seconds), linearly between them at the control
    /// rate. A guarded move stops where it is when the tool lags its command by more than
    /// [`RobotConfig::blocked_lag`].
    fn follow(&mut self, knots: &[(f64, Vec<f64>)], guard: bool) -> Result<MoveEnd, MotionError> {
        let dt = 1.0 / self.config.control_rate;
        let total = knots.last().map_or(0.0, |k| k.0);
        let (mut t, mut segment) = (dt, 0usize);
        let from = self.command.clone();
        while t < total + dt / 2.0 {
            while segment + 1 < knots.len() && knots[segment].0 < t.min(total) {
                segment += 1;
            }
            let (t1, q1) = &knots[segment];
            let (t0, q0) = if segment == 0 {
                (0.0, &from)
            } else {
                (knots[segment - 1].0, &knots[segment - 1].1)
            };
            let s = if t1 > &t0 {
                ((t.min(total) - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            self.set_command(q0.iter().zip(q1).map(|(a, b)| a + (b - a) * s).collect());
            self.tick()?;
            if self.world.breakage().is_some() {
                return Ok(self.stop(MoveEnd::Broken));
            }
            if guard && self.blocked() {
                return Ok(self.stop(MoveEnd::Blocked));
            }
            if self.out_of_time() {
                return Err(self.timeout());
            }
            t += dt;
        }
        Ok(MoveEnd::Arrived)
    }

    /// Whether the arm meets resistance: the tool lags its command by more than
    /// [`RobotConfig::blocked_lag`], or the held object is pressed against something harder
    /// than [`RobotConfig::blocked_force`] (a wrist force sensor's reading).
    fn blocked(&self) -> bool {
        let lag = (self.world.tool_pose().translation - self.commanded_tool()).length();
        let force = self.world.held_contact_force().unwrap_or(0.0);
        lag > self.config.blocked_lag || force > self.config.blocked_force
    }

    /// Holds the arm where it is now.
    fn stop(&mut self, end: MoveEnd) -> MoveEnd {
        self.set_command(
            self.world
                .joint_positions()
                .iter()
                .map(|&q| q as f64)
                .collect(),
        );
        let targets: Vec<Real> = self.command.iter().map(|&q| q as Real).collect();
        self.world.set_joint_targets(&targets);
        end
    }

    fn timeout(&self) -> MotionError {
        MotionError::Timeout {
            target: array(self.commanded_tool()),
            reached: array(self.world.tool_pose().translation),
            seconds: self.config.primitive_timeout,
        }
    }

    /// Waits until the tool is at its commanded point and has come to rest.
    fn settle(&mut self) -> Result<MoveEnd, MotionError> {
        let goal = self.commanded_tool();
        loop {
            let at = self.world.tool_pose().translation;
            let arrived = (at - goal).length() <= self.config.waypoint_tolerance
                && self.world.tool_velocity().length() <= self.config.settle_speed;
            if arrived {
                return Ok(MoveEnd::Arrived);
            }
            if self.world.breakage().is_some() {
                return Ok(self.stop(MoveEnd::Broken));
            }
            if self.out_of_time() {
                return Err(self.timeout());
            }
            self.tick()?;
        }
    }

    /// Moves the joints to `goal` along a synchronised trapezoidal profile (every joint starts
    /// and ends together, the slowest within the speed and acceleration limits), then settles.
    pub fn move_joints(&mut self, goal: &[f64]) -> Result<MoveEnd, MotionError> {
        let (v, a) = (
            self.config.max_joint_speed,
            self.config.max_joint_acceleration,
        );
        let distance = self
            .command
            .iter()
            .zip(goal)
            .map(|(q, g)| (g - q).abs())
            .fold(0.0, f64::max);
        // The slowest joint's trapezoid (a triangle when it cannot reach full speed).
        let duration = if distance < v * v / a {
            2.0 * (distance / a).sqrt()
        } else {
            distance / v + v / a
        };
        let ramp = (v / a).min(duration / 2.0);
        // The profile s(t) in [0, 1], sampled at the control rate as knots.
        let peak = if duration > 0.0 {
            1.0 / (duration - ramp)
        } else {
            0.0
        };
        let s = |t: f64| -> f64 {
            if duration == 0.0 {
                1.0
            } else if t < ramp {
                0.5 * peak / ramp * t * t
            } else if t < duration - ramp {
                peak * (t - ramp / 2.0)
            } else {
                let r = duration - t;
                1.0 - 0.5 * peak / ramp * r * r
            }
        };
        let from = self.command.clone();
        let dt = 1.0 / self.config.control_rate;
        let count = (duration / dt).ceil().max(1.0) as usize;
        let knots: Vec<(f64, Vec<f64>)> = (1..=count)
            .map(|k| {
                let t = (k as f64 * dt).min(duration);
                let s = s(t).clamp(0.0, 1.0);
                (
                    t,
                    from.iter()
                        .zip(goal)
                        .map(|(a, b)| a + (b - a) * s)
                        .collect(),
                )
            })
            .collect();
        match self.follow(&knots, false)? {
            MoveEnd::Arrived => self.settle(),
            other => Ok(other),
        }
    }

    /// Joints that put the tool at `position` pointing down with the mover's yaw, seeded
    /// from `seed`.
    pub fn solve(&self, position: Vector, seed: &[f64]) -> Result<Vec<f64>, MotionError> {
        self.arm
            .solve(position, self.yaw, seed)
            .map_err(|error| MotionError::Ik {
                target: array(position),
                error,
            })
    }

    /// Moves the tool point in a straight line to `position` at `speed` (m/s), pointing down;
    /// a guarded move stops when blocked. Settles at the end unless stopped.
    pub fn move_straight(
        &mut self,
        position: Vector,
        speed: Real,
        guard: bool,
    ) -> Result<MoveEnd, MotionError> {
        match self.pass_straight(position, speed, guard)? {
            MoveEnd::Arrived => self.settle(),
            other => Ok(other),
        }
    }

    /// [`Mover::move_straight`] without settling at the end: for waypoints the tool passes
    /// through, such as the corners of a wipe.
    pub fn pass_straight(
        &mut self,
        position: Vector,
        speed: Real,
        guard: bool,
    ) -> Result<MoveEnd, MotionError> {
        let key = LineCache::key(&self.command, position, speed, self.yaw);
        let knots = match self.arm.lines().get(&key) {
            Some(knots) => knots,
            None => {
                let knots = Arc::new(self.straight_knots(position, speed)?);
                self.arm.lines().insert(key, knots.clone());
                knots
            }
        };
        self.follow(&knots, guard)
    }

    /// The knots of a straight move from the commanded tool point to `position` at `speed`.
    fn straight_knots(&self, position: Vector, speed: Real) -> Result<Knots, MotionError> {
        let start = self.commanded_tool();
        let length = (position - start).length();
        // Inverse kinematics every 5 mm along the line, each seeded from the last.
        let pieces = (length / 0.005).ceil().max(1.0) as usize;
        let piece = length as f64 / pieces as f64;
        // A trapezoidal speed profile along the line, from rest to rest: accelerate, cruise at
        // `speed`, brake, within the tool acceleration limit.
        let accel = self.config.tool_acceleration as f64;
        let profile = |s: f64| -> f64 {
            let ramp = (2.0 * accel * s.min(length as f64 - s).max(0.0)).sqrt();
            ramp.min(speed as f64).max(1e-3)
        };
        let mut seed = self.command.clone();
        let mut knots = Vec::with_capacity(pieces);
        let mut t = 0.0;
        for k in 1..=pieces {
            let point = start + (position - start) * (k as Real / pieces as Real);
            let q = self.solve(point, &seed)?;
            // The profile's time for this piece, longer where a joint would pass its speed limit.
            let joint_step = q
                .iter()
                .zip(&seed)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let midway = (k as f64 - 0.5) * piece;
            t += (piece / profile(midway)).max(joint_step / self.config.max_joint_speed);
            knots.push((t, q.clone()));
            seed = q;
        }
        Ok(knots)
    }

    /// Moves in a straight line at travel speed, then covers the last `approach_distance`
    /// at contact speed.
    pub fn approach(&mut self, position: Vector, guard: bool) -> Result<MoveEnd, MotionError> {
        let start = self.commanded_tool();
        let offset = position - start;
        let slow = self.config.approach_distance.min(offset.length());
        if offset.length() > slow {
            let near = position - offset.normalize() * slow;
            let end = self.move_straight(near, self.config.travel_speed, guard)?;
            if end != MoveEnd::Arrived {
                return Ok(end);
            }
        }
        self.move_straight(position, self.config.contact_speed, guard)
    }
}
