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
    /// a guarded move stops when blocked. Settles at the end unless stopped.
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
    /// slowing at each corner only to the speed it can turn at (the wiping loop). Does not settle.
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
    /// there, then settles.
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

/// How fast a straight move goes along its line, within the tool acceleration limit.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pace {
    /// The top speed, m/s.
    speed: Real,
    /// The speeds at the line's start and end, m/s (0: from rest, to rest).
    from: Real,
    to: Real,
    /// At most `slow` over the last `stretch` m: braked into the slow stretch, not stopped
    /// before it.
    slow: Real,
    stretch: Real,
}

impl Pace {
    /// At most `speed` the whole way, from rest to rest.
    fn even(speed: Real) -> Pace {
        Pace::through(speed, 0.0, 0.0)
    }

    /// At most `speed`, entering at `from` and leaving at `to`.
    fn through(speed: Real, from: Real, to: Real) -> Pace {
        Pace {
            speed,
            from,
            to,
            slow: speed,
            stretch: 0.0,
        }
    }

    /// From rest to rest at most `speed`, and at most `slow` over the last `stretch`.
    fn finishing(speed: Real, slow: Real, stretch: Real) -> Pace {
        Pace {
            slow,
            stretch,
            ..Pace::even(speed)
        }
    }

    /// What tells one pace from another in the line cache.
    fn key(self) -> [Real; 5] {
        [self.speed, self.from, self.to, self.slow, self.stretch]
    }

    /// How long the stretch is where a guarded move watches the tool's lag on a line of
    /// `length`, m: the slow stretch, or the whole line when the pace has none.
    fn watched_distance(self, length: f64) -> f64 {
        if self.stretch > 0.0 {
            (self.stretch as f64).min(length)
        } else {
            length
        }
    }

    /// The speed limit at each distance `s` along a line of `length` (m/s; never quite zero, so
    /// that every piece takes a finite time).
    fn profile(self, length: f64, accel: f64) -> impl Fn(f64) -> f64 {
        let (speed, from, to, slow) = (
            self.speed as f64,
            self.from as f64,
            self.to as f64,
            self.slow as f64,
        );
        let stretch = (self.stretch as f64).min(length);
        move |s: f64| -> f64 {
            // Up from the start's speed, down to the end's.
            let ramp = (from * from + 2.0 * accel * s.max(0.0))
                .sqrt()
                .min((to * to + 2.0 * accel * (length - s).max(0.0)).sqrt());
            // Down to `slow` where the slow stretch begins, and within it.
            let into_slow = (slow * slow + 2.0 * accel * (length - stretch - s).max(0.0)).sqrt();
            ramp.min(speed).min(into_slow).max(1e-3)
        }
    }
}

/// The speeds at the points of a polyline `start, points…` travelled at most at `speed` from
/// rest to rest: at each corner, the speed whose change of direction fits one control tick
/// (`turn`, m/s, the tool acceleration times the control period), and no more than the
/// acceleration limit lets the tool reach or brake from over each line.
fn corner_speeds(
    start: Vector,
    points: &[Vector],
    speed: Real,
    turn: Real,
    accel: Real,
) -> Vec<Real> {
    let mut at = Vec::with_capacity(points.len() + 1);
    at.push(0.0);
    let lines: Vec<Vector> = std::iter::once(start)
        .chain(points.iter().copied())
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| w[1] - w[0])
        .collect();
    for pair in lines.windows(2) {
        let change = (pair[1].normalize_or_zero() - pair[0].normalize_or_zero()).length();
        at.push(if change > 0.0 {
            (turn / change).min(speed)
        } else {
            speed
        });
    }
    at.push(0.0);
    // What the acceleration limit allows over each line, forwards then backwards.
    for i in 0..lines.len() {
        let reach = (at[i] * at[i] + 2.0 * accel * lines[i].length()).sqrt();
        at[i + 1] = at[i + 1].min(reach);
    }
    for i in (0..lines.len()).rev() {
        let reach = (at[i + 1] * at[i + 1] + 2.0 * accel * lines[i].length()).sqrt();
        at[i] = at[i].min(reach);
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finishing_pace_brakes_into_its_slow_stretch() {
        // (The pace is in f32, so within 1e-6.) 0.2 m at up to 1 m/s and 10 m/s², the last 0.01 m at 0.2 m/s.
        let profile = Pace::finishing(1.0, 0.2, 0.01).profile(0.2, 10.0);
        // From rest: √(2·10·0.002) = 0.2 m/s after 2 mm.
        assert!((profile(0.002) - 0.2).abs() < 1e-6);
        // Cruising in the middle.
        assert_eq!(profile(0.1), 1.0);
        // 4 mm before the slow stretch: √(0.2² + 2·10·0.004) = √0.12.
        assert!((profile(0.186) - 0.12f64.sqrt()).abs() < 1e-6);
        // Within the stretch, the contact speed, down to rest at the end.
        assert!((profile(0.195) - 0.2).abs() < 1e-6);
        assert!((profile(0.1995) - (2.0f64 * 10.0 * 0.0005).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn an_even_pace_goes_from_rest_to_rest() {
        let profile = Pace::even(1.0).profile(0.1, 10.0);
        assert!((profile(0.01) - 0.2f64.sqrt()).abs() < 1e-9);
        assert_eq!(profile(0.05), 1.0);
        assert!((profile(0.09) - 0.2f64.sqrt()).abs() < 1e-9);
        // Never quite zero, so a piece takes a finite time.
        assert_eq!(profile(0.1), 1e-3);
    }

    #[test]
    fn a_polyline_turns_its_corners_at_the_speed_one_tick_allows() {
        // Right angles: |u₁ − u₀| = √2, so 0.2/√2; then a reversal, |u₁ − u₀| = 2; rest at
        // both ends.
        let start = Vector::ZERO;
        let points = [
            Vector::new(0.1, 0.0, 0.0),
            Vector::new(0.1, 0.1, 0.0),
            Vector::new(0.1, 0.0, 0.0),
        ];
        let at = corner_speeds(start, &points, 0.8, 0.2, 25.0);
        assert_eq!(at.len(), 4);
        assert_eq!((at[0], at[3]), (0.0, 0.0));
        assert!((at[1] - 0.2 / 2f32.sqrt()).abs() < 1e-6);
        assert!((at[2] - 0.1).abs() < 1e-6);
        // A line too short to brake from the corner speed to rest caps the corner: 1 mm at
        // 25 m/s² allows √(2·25·0.001) ≈ 0.224 m/s, under the top speed of a straight pass.
        let short = corner_speeds(
            start,
            &[
                Vector::new(0.1, 0.0, 0.0),
                Vector::new(0.2, 0.0, 0.0),
                Vector::new(0.201, 0.0, 0.0),
            ],
            0.8,
            0.2,
            25.0,
        );
        assert!((short[2] - (2.0f32 * 25.0 * 0.001).sqrt()).abs() < 1e-6);
    }
}
