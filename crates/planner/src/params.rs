//! Planner tuning.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Planner parameters. Defaults in each field's doc.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlannerParams {
    /// "Is facing" tolerance, radians. Default 0.15 (about 8.6 degrees).
    pub facing_tolerance: f64,
    /// "Is at a position" tolerance, mm. Default 60.
    pub position_tolerance: f64,
    /// The spec's DEFAULT_DELAY: run again after this when an action has
    /// no better estimate, and the shortest delay any action returns.
    /// Default 100 ms.
    pub default_delay: Duration,
    /// The longest delay any action returns. Default 1 s.
    pub max_delay: Duration,
    /// Expected turning rate, for turn delays, degrees per second.
    /// Default 180.
    pub spin_rate_deg_s: f64,
    /// Added to a turn's expected time before re-planning: the robot ramps
    /// up and down. Default 150 ms.
    pub turn_settle: Duration,
    /// Expected driving speed, for move delays, mm/s. Default 600.
    pub drive_speed_mm_s: f64,
    /// While driving, re-plan at least this often. Default 300 ms.
    pub max_move_delay: Duration,
    /// Longest single move, mm (longer ones are re-planned on the way).
    /// Default 1000.
    pub max_move_mm: f64,
    /// GoToBallOpeningDistance stops this far (centre to centre) from the
    /// ball, mm; must be inside the world's grab range (300 by default).
    /// Default 250.
    pub opening_distance: f64,
    /// Time the grabbers take to open or close, ms. Default 400.
    pub grabber_ms: u64,
    /// Kick duration = `kick_base_ms` + `kick_ms_per_mm` * distance, capped
    /// at `kick_max_ms` (2016: 170 + 9 * d / 250, cap 350). Default 170.
    pub kick_base_ms: f64,
    /// Default 9 / 250 = 0.036.
    pub kick_ms_per_mm: f64,
    /// Default 350.
    pub kick_max_ms: f64,
    /// Shoot kicks as if the goal line were this much further away, mm, so
    /// that the ball crosses it with pace instead of dying on it; passes
    /// use the exact distance. Default 500.
    pub shot_overshoot_mm: f64,
    /// After a kick, wait the kick plus this, ms. Default 200.
    pub kick_settle_ms: u64,
    /// "Facing away from our goal": heading within this of the attacking
    /// direction, radians. Default 1.4 (about 80 degrees).
    pub upfield_tolerance: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            facing_tolerance: 0.15,
            position_tolerance: 60.0,
            default_delay: Duration::from_millis(100),
            max_delay: Duration::from_secs(1),
            spin_rate_deg_s: 180.0,
            turn_settle: Duration::from_millis(150),
            drive_speed_mm_s: 600.0,
            max_move_delay: Duration::from_millis(300),
            max_move_mm: 1000.0,
            opening_distance: 250.0,
            grabber_ms: 400,
            kick_base_ms: 170.0,
            kick_ms_per_mm: 9.0 / 250.0,
            kick_max_ms: 350.0,
            shot_overshoot_mm: 500.0,
            kick_settle_ms: 200,
            upfield_tolerance: 1.4,
        }
    }
}

impl PlannerParams {
    /// Kick duration for a ball to travel `distance_mm`, ms.
    pub fn kick_ms(&self, distance_mm: f64) -> u16 {
        let d = if distance_mm.is_finite() {
            distance_mm.max(0.0)
        } else {
            0.0
        };
        let ms = (self.kick_base_ms + self.kick_ms_per_mm * d).min(self.kick_max_ms);
        ms.round().clamp(0.0, f64::from(u16::MAX)) as u16
    }

    /// `d` clamped into [default_delay, max_delay].
    pub fn clamp_delay(&self, d: Duration) -> Duration {
        d.clamp(self.default_delay, self.max_delay.max(self.default_delay))
    }
}
