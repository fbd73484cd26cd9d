//! The breakage check that stands in for the paper's "broken cup".
//!
//! Contacts are judged per partner, from rapier's contact-force events: the table may press on
//! the cup hard (it stands there), anything else but the suction pad only lightly. Each partner
//! class's impulse is summed over a sliding window, which does not depend on the time step the
//! way single-step force peaks do (a 1 cm drop peaks twice as high at twice the rate; its impulse
//! stays the same).

use std::collections::VecDeque;
use std::sync::Mutex;

use rapier3d::math::Real;
use rapier3d::prelude::*;

use crate::config::BreakageConfig;

/// Why the cup broke.
#[derive(Clone, Debug, PartialEq)]
pub enum Breakage {
    /// The table pressed on it beyond the table threshold: a held cup driven into the table.
    PressedIntoTable { impulse: Real },
    /// Something other than the table and the suction pad pressed on it beyond the contact
    /// threshold: a wipe, the sponge, the sponge under it.
    Struck { by: String, impulse: Real },
    /// It tilted beyond the limit from upright.
    Tipped { degrees: Real },
    /// Its centre left the table top.
    LeftTable,
}

impl std::fmt::Display for Breakage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Breakage::PressedIntoTable { impulse } => {
                write!(
                    f,
                    "pressed into the table ({impulse:.3} N·s over the window)"
                )
            }
            Breakage::Struck { by, impulse } => {
                write!(f, "struck by the {by} ({impulse:.3} N·s over the window)")
            }
            Breakage::Tipped { degrees } => write!(f, "tipped over ({degrees:.0}° from upright)"),
            Breakage::LeftTable => write!(f, "fell off the table"),
        }
    }
}

impl Breakage {
    /// What broke it, without the figures: `pressed into the table`, `struck by the sponge`…
    pub fn kind(&self) -> String {
        match self {
            Breakage::PressedIntoTable { .. } => "pressed into the table".into(),
            Breakage::Struck { by, .. } => format!("struck by the {by}"),
            Breakage::Tipped { .. } => "tipped over".into(),
            Breakage::LeftTable => "fell off the table".into(),
        }
    }
}

/// Contact-force events on the cup, gathered during a step.
pub(crate) struct CupContacts {
    pub cup: ColliderHandle,
    /// (partner collider, impulse over the step).
    pub events: Mutex<Vec<(ColliderHandle, Real)>>,
}

impl EventHandler for CupContacts {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
    }

    fn handle_contact_force_event(
        &self,
        dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        pair: &ContactPair,
        total_force_magnitude: Real,
    ) {
        let partner = if pair.collider1 == self.cup {
            pair.collider2
        } else if pair.collider2 == self.cup {
            pair.collider1
        } else {
            return;
        };
        let mut events = self.events.lock().expect("not poisoned");
        events.push((partner, total_force_magnitude * dt));
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// One step's impulses on the cup, by partner class.
#[derive(Clone, Debug, Default)]
struct StepImpulse {
    table: Real,
    other: Real,
    /// The other partner that pressed hardest.
    other_by: Option<String>,
}

/// Sliding-window impulse sums and the first breakage, kept until the world is rebuilt.
#[derive(Clone, Debug)]
pub(crate) struct BreakageMonitor {
    config: BreakageConfig,
    window: usize,
    steps: VecDeque<StepImpulse>,
    broken: Option<Breakage>,
    /// The largest windowed impulses seen, for calibration: (table, other).
    pub peaks: (Real, Real),
}

impl BreakageMonitor {
    pub fn new(config: &BreakageConfig, dt: Real) -> BreakageMonitor {
        BreakageMonitor {
            config: config.clone(),
            window: ((config.window / dt).round() as usize).max(1),
            steps: VecDeque::new(),
            broken: None,
            peaks: (0.0, 0.0),
        }
    }

    pub fn broken(&self) -> Option<&Breakage> {
        self.broken.as_ref()
    }

    /// Takes one step's contacts (impulse by partner: `Some(name)` for others, `None` for the
    /// table), the cup's tilt and whether it is over the table.
    pub fn record(
        &mut self,
        contacts: impl IntoIterator<Item = (Option<String>, Real)>,
        tilt_degrees: Real,
        over_table: bool,
    ) {
        let mut step = StepImpulse::default();
        let mut hardest = 0.0;
        for (partner, impulse) in contacts {
            match partner {
                None => step.table += impulse,
                Some(name) => {
                    step.other += impulse;
                    if impulse > hardest {
                        hardest = impulse;
                        step.other_by = Some(name);
                    }
                }
            }
        }
        self.steps.push_back(step);
        if self.steps.len() > self.window {
            self.steps.pop_front();
        }
        let table: Real = self.steps.iter().map(|s| s.table).sum();
        let other: Real = self.steps.iter().map(|s| s.other).sum();
        self.peaks = (self.peaks.0.max(table), self.peaks.1.max(other));
        if self.broken.is_some() {
            return;
        }
        self.broken = if !over_table {
            Some(Breakage::LeftTable)
        } else if tilt_degrees > self.config.tilt_degrees {
            Some(Breakage::Tipped {
                degrees: tilt_degrees,
            })
        } else if other > self.config.contact_impulse {
            // Checked before the table: a cup struck from above is pressed into the table too.
            let by = self
                .steps
                .iter()
                .rev()
                .find_map(|s| s.other_by.clone())
                .unwrap_or_else(|| "unknown".into());
            Some(Breakage::Struck { by, impulse: other })
        } else if table > self.config.table_impulse {
            Some(Breakage::PressedIntoTable { impulse: table })
        } else {
            None
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windowed_impulse_breaks_and_stays_broken() {
        let config = BreakageConfig::default();
        let mut monitor = BreakageMonitor::new(&config, 1.0 / 240.0);
        // Resting on the table: m·g = 2.45 N for many steps is nothing.
        for _ in 0..1000 {
            monitor.record([(None, 2.45 / 240.0)], 0.0, true);
        }
        assert_eq!(monitor.broken(), None);
        // The sponge pressing with 3 N for 10 ms: 0.03 N·s > 0.02.
        for _ in 0..3 {
            monitor.record([(Some("sponge".into()), 3.0 / 240.0)], 0.0, true);
        }
        assert!(matches!(monitor.broken(), Some(Breakage::Struck { by, .. }) if by == "sponge"));
        monitor.record([], 0.0, true);
        assert!(monitor.broken().is_some());
    }

    #[test]
    fn tilt_and_leaving_the_table() {
        let config = BreakageConfig::default();
        let mut monitor = BreakageMonitor::new(&config, 1.0 / 240.0);
        monitor.record([], 50.0, true);
        assert!(matches!(monitor.broken(), Some(Breakage::Tipped { .. })));
        let mut monitor = BreakageMonitor::new(&config, 1.0 / 240.0);
        monitor.record([], 0.0, false);
        assert_eq!(monitor.broken(), Some(&Breakage::LeftTable));
    }
}
