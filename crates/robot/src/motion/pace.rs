//! How fast a straight tool move goes along its line: a speed limit at each distance, within
//! the tool acceleration limit, and the speeds a polyline's corners can be turned at.

use tabletop_physics::{Real, Vector};

/// How fast a straight move goes along its line, within the tool acceleration limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Pace {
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
    pub(super) fn even(speed: Real) -> Pace {
        Pace::through(speed, 0.0, 0.0)
    }

    /// At most `speed`, entering at `from` and leaving at `to`.
    pub(super) fn through(speed: Real, from: Real, to: Real) -> Pace {
        Pace {
            speed,
            from,
            to,
            slow: speed,
            stretch: 0.0,
        }
    }

    /// From rest to rest at most `speed`, and at most `slow` over the last `stretch`.
    pub(super) fn finishing(speed: Real, slow: Real, stretch: Real) -> Pace {
        Pace {
            slow,
            stretch,
            ..Pace::even(speed)
        }
    }

    /// What tells one pace from another in the line cache.
    pub(super) fn key(self) -> [Real; 5] {
        [self.speed, self.from, self.to, self.slow, self.stretch]
    }

    /// How long the stretch is where a guarded move watches the tool's lag on a line of
    /// `length`, m: the slow stretch, or the whole line when the pace has none.
    pub(super) fn watched_distance(self, length: f64) -> f64 {
        if self.stretch > 0.0 {
            (self.stretch as f64).min(length)
        } else {
            length
        }
    }

    /// The speed limit at each distance `s` along a line of `length` (m/s; never quite zero, so
    /// that every piece takes a finite time).
    pub(super) fn profile(self, length: f64, accel: f64) -> impl Fn(f64) -> f64 {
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
pub(super) fn corner_speeds(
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
