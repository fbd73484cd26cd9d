//! Motion: joint-space trajectories with speed and acceleration limits, and straight tool
//! moves through inverse kinematics, tracked by the joint motors at a control rate.

use std::sync::Arc;

use tabletop_physics::{PhysicsError, Real, Vector, World};
use thiserror::Error;

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::kinematics::IkError;
use crate::line_cache::{Knots, LineCache};

mod pace;

use pace::{Pace, corner_speeds};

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
    /// The tool reached its target (and, after a joint-space move, came to rest).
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
    /// rate. A guarded move stops where it is when blocked: from the start by the held object's
    /// contact force, from `lag_from` (seconds) on also by the tool's lag, which a fast move
    /// through free space builds up without touching anything.
    fn follow(
        &mut self,
        knots: &[(f64, Vec<f64>)],
        guard: bool,
        lag_from: f64,
    ) -> Result<MoveEnd, MotionError> {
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
            if guard && self.blocked(t >= lag_from) {
                return Ok(self.stop(MoveEnd::Blocked));
            }
            if self.out_of_time() {
                return Err(self.timeout());
            }
            t += dt;
        }
        Ok(MoveEnd::Arrived)
    }

    /// Whether the arm meets resistance: the held object is pressed against something harder
    /// than [`RobotConfig::blocked_force`] (a wrist force sensor's reading), or, where `lag`
    /// is watched, the tool lags its command by more than [`RobotConfig::blocked_lag`].
    fn blocked(&self, lag: bool) -> bool {
        let force = self.world.held_contact_force().unwrap_or(0.0);
        let lagging = lag
            && (self.world.tool_pose().translation - self.commanded_tool()).length()
                > self.config.blocked_lag;
        force > self.config.blocked_force || lagging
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
        self.wait_until_at(true)
    }

    /// Waits until the tool is at its commanded point and, `at_rest`, has come to rest.
    fn wait_until_at(&mut self, at_rest: bool) -> Result<MoveEnd, MotionError> {
        let goal = self.commanded_tool();
        loop {
            let at = self.world.tool_pose().translation;
            let arrived = (at - goal).length() <= self.config.waypoint_tolerance
                && (!at_rest || self.world.tool_velocity().length() <= self.config.settle_speed);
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
        match self.follow(&knots, false, 0.0)? {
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
    /// a guarded move stops when blocked. Unless stopped, ends once the tool is within
    /// [`RobotConfig::waypoint_tolerance`] of `position` (not waiting for it to rest).
    pub fn move_straight(
        &mut self,
        position: Vector,
        speed: Real,
        guard: bool,
    ) -> Result<MoveEnd, MotionError> {
        match self.pass_straight(position, speed, guard)? {
            MoveEnd::Arrived => self.wait_until_at(false),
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
        self.pass_line(position, Pace::even(speed), guard)
    }

    /// Moves the tool through `points` in straight lines at most at `speed`, from rest to rest,
    /// slowing at each corner only to the speed it can turn at (the wiping loop). Does not wait
    /// at the end.
    pub fn pass_through(&mut self, points: &[Vector], speed: Real) -> Result<MoveEnd, MotionError> {
        let accel = self.config.tool_acceleration;
        let turn = accel * (1.0 / self.config.control_rate) as Real;
        let at = corner_speeds(self.commanded_tool(), points, speed, turn, accel);
        for (i, &point) in points.iter().enumerate() {
            let end = self.pass_line(point, Pace::through(speed, at[i], at[i + 1]), false)?;
            if end != MoveEnd::Arrived {
                return Ok(end);
            }
        }
        Ok(MoveEnd::Arrived)
    }

    /// Follows the straight line to `position` at `pace`, the knots from the cache when this
    /// very move was worked out before.
    fn pass_line(
        &mut self,
        position: Vector,
        pace: Pace,
        guard: bool,
    ) -> Result<MoveEnd, MotionError> {
        let key = LineCache::key(&self.command, position, pace.key(), self.yaw);
        let knots = match self.arm.lines().get(&key) {
            Some(knots) => knots,
            None => {
                let knots = Arc::new(self.straight_knots(position, pace)?);
                self.arm.lines().insert(key, knots.clone());
                knots
            }
        };
        self.follow(&knots.knots, guard, knots.slow_from)
    }

    /// The knots of a straight move from the commanded tool point to `position` at `pace`.
    fn straight_knots(&self, position: Vector, pace: Pace) -> Result<Knots, MotionError> {
        let start = self.commanded_tool();
        let length = (position - start).length();
        // Inverse kinematics every 5 mm along the line, each seeded from the last.
        let pieces = (length / 0.005).ceil().max(1.0) as usize;
        let piece = length as f64 / pieces as f64;
        let profile = pace.profile(length as f64, self.config.tool_acceleration as f64);
        let slow_start = length as f64 - pace.watched_distance(length as f64);
        let mut seed = self.command.clone();
        let mut knots = Vec::with_capacity(pieces);
        let (mut t, mut slow_from) = (0.0, 0.0);
        for k in 1..=pieces {
            if (k as f64 - 1.0) * piece < slow_start {
                slow_from = t;
            }
            let point = start + (position - start) * (k as Real / pieces as Real);
            let mut q = self.solve(point, &seed)?;
            if k == pieces {
                q = self.canonical_end(position, q)?;
            }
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
        Ok(Knots { knots, slow_from })
    }

    /// The joints a move to `position` ends on: `seeded` (solved along the line), or the
    /// solution from the ready pose when it is the same one within a hundredth of a radian per
    /// joint. Every move to a point then ends on the same joints, whatever it started from (a
    /// blocked move stops anywhere), and the moves after it are found in the line cache.
    fn canonical_end(&self, position: Vector, seeded: Vec<f64>) -> Result<Vec<f64>, MotionError> {
        let Some(ready) = self.arm.ready_pose() else {
            return Ok(seeded);
        };
        let canonical = self
            .arm
            .lines()
            .end(position, self.yaw, || self.solve(position, &ready));
        Ok(match canonical {
            Ok(q) if q.iter().zip(&seeded).all(|(a, b)| (a - b).abs() < 0.01) => q,
            _ => seeded,
        })
    }

    /// Moves in a straight line to `position`, covering its last `approach_distance` at contact
    /// speed: one move that brakes from travel speed into the slow stretch without stopping
    /// there, then waits until the tool is within [`RobotConfig::waypoint_tolerance`].
    pub fn approach(&mut self, position: Vector, guard: bool) -> Result<MoveEnd, MotionError> {
        let pace = Pace::finishing(
            self.config.travel_speed,
            self.config.contact_speed,
            self.config.approach_distance,
        );
        match self.pass_line(position, pace, guard)? {
            MoveEnd::Arrived => self.wait_until_at(false),
            other => Ok(other),
        }
    }
}
