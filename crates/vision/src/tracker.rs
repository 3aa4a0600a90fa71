//! Velocities from the previous frame (spec 2.1: "in all objects velocity
//! is calculated relative to the movement from the previous frame").
//!
//! Smoothing and buffering belong to the predictor (`world`); this is the
//! raw frame-to-frame difference, with the 2016 predictor's rule that a
//! jump faster than [`Tracker::max_speed_mm_s`] is not a movement (it splits
//! the track: no velocity that frame).

use std::time::Duration;

use crate::detect::angle_diff_deg;
use crate::types::{Detections, Role, Team};

/// Velocity of one robot between the previous frame and this one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotVelocity {
    pub team: Team,
    pub role: Role,
    /// Pitch mm per second.
    pub mm_per_s: [f64; 2],
    /// Raw image pixels per second.
    pub px_per_s: [f64; 2],
    /// Heading change, degrees per second, counter-clockwise positive.
    pub heading_deg_per_s: f64,
}

/// Velocity of the ball between the previous frame and this one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallVelocity {
    pub mm_per_s: [f64; 2],
    pub px_per_s: [f64; 2],
}

/// Velocities of the objects seen in both frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Velocities {
    pub robots: Vec<RobotVelocity>,
    pub ball: Option<BallVelocity>,
}

impl Velocities {
    pub fn robot(&self, team: Team, role: Role) -> Option<&RobotVelocity> {
        self.robots
            .iter()
            .find(|r| r.team == team && r.role == role)
    }
}

/// Frame-to-frame velocity tracker. Time is passed in (any epoch).
#[derive(Clone, Debug)]
pub struct Tracker {
    prev: Option<(Duration, Detections)>,
    /// Frames further apart than this give no velocities. Default 0.5 s.
    pub max_gap: Duration,
    /// Faster apparent movements are jumps, not motion. Default 3000 mm/s.
    pub max_speed_mm_s: f64,
}

impl Default for Tracker {
    fn default() -> Self {
        Tracker {
            prev: None,
            max_gap: Duration::from_millis(500),
            max_speed_mm_s: 3000.0,
        }
    }
}

fn sub_per_s(a: [f64; 2], b: [f64; 2], dt: f64) -> [f64; 2] {
    [(a[0] - b[0]) / dt, (a[1] - b[1]) / dt]
}

fn norm(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

impl Tracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget the previous frame.
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// Feed the detections of the frame taken at `t`; returns the
    /// velocities of the objects also seen in the previous frame. A frame
    /// not later than the previous one, or too long after it, gives none.
    pub fn update(&mut self, d: &Detections, t: Duration) -> Velocities {
        let mut v = Velocities::default();
        if let Some((pt, prev)) = &self.prev {
            if t > *pt && t - *pt <= self.max_gap {
                let dt = (t - *pt).as_secs_f64();
                for r in &d.robots {
                    let Some(p) = prev
                        .robots
                        .iter()
                        .find(|p| p.team == r.team && p.role == r.role)
                    else {
                        continue;
                    };
                    let mm = sub_per_s(r.pitch_mm, p.pitch_mm, dt);
                    let speed = norm(mm);
                    if speed.is_nan() || speed > self.max_speed_mm_s {
                        continue;
                    }
                    let turn = angle_diff_deg(r.heading_deg, p.heading_deg);
                    let ccw = (r.heading_deg - p.heading_deg).rem_euclid(360.0) <= 180.0;
                    v.robots.push(RobotVelocity {
                        team: r.team,
                        role: r.role,
                        mm_per_s: mm,
                        px_per_s: sub_per_s(r.px, p.px, dt),
                        heading_deg_per_s: if ccw { turn } else { -turn } / dt,
                    });
                }
                if let (Some(b), Some(p)) = (&d.ball, &prev.ball) {
                    let mm = sub_per_s(b.pitch_mm, p.pitch_mm, dt);
                    if norm(mm) <= self.max_speed_mm_s {
                        v.ball = Some(BallVelocity {
                            mm_per_s: mm,
                            px_per_s: sub_per_s(b.px, p.px, dt),
                        });
                    }
                }
            }
        }
        self.prev = Some((t, d.clone()));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{BallDetection, RobotDetection};

    fn frame(x: f64, heading: f64, ball_x: f64) -> Detections {
        Detections {
            robots: vec![RobotDetection {
                team: Team::Blue,
                role: Role::Green,
                px: [x / 5.0, 100.0],
                heading_deg: heading,
                pitch_mm: [x, 1000.0],
                confidence: 1.0,
            }],
            ball: Some(BallDetection {
                px: [ball_x / 5.0, 50.0],
                pitch_mm: [ball_x, 500.0],
                confidence: 1.0,
            }),
        }
    }

    #[test]
    fn velocities_are_differences_over_time() {
        let mut t = Tracker::new();
        let v0 = t.update(&frame(1000.0, 350.0, 200.0), Duration::from_millis(1000));
        assert!(v0.robots.is_empty() && v0.ball.is_none());
        let v1 = t.update(&frame(1020.0, 10.0, 180.0), Duration::from_millis(1040));
        let r = v1.robot(Team::Blue, Role::Green).unwrap();
        assert!((r.mm_per_s[0] - 500.0).abs() < 1e-9, "{r:?}");
        assert!(r.mm_per_s[1].abs() < 1e-9);
        assert!((r.px_per_s[0] - 100.0).abs() < 1e-9);
        // 350 -> 10 is +20 degrees through 0, in 40 ms
        assert!((r.heading_deg_per_s - 500.0).abs() < 1e-6, "{r:?}");
        let b = v1.ball.unwrap();
        assert!((b.mm_per_s[0] + 500.0).abs() < 1e-9);
        let v2 = t.update(&frame(1020.0, 350.0, 180.0), Duration::from_millis(1080));
        assert!((v2.robots[0].heading_deg_per_s + 500.0).abs() < 1e-6);
    }

    #[test]
    fn jumps_gaps_and_time_going_back_give_no_velocity() {
        let mut t = Tracker::new();
        t.update(&frame(1000.0, 0.0, 200.0), Duration::from_millis(0));
        // 200 mm in 40 ms = 5 m/s: a jump
        let v = t.update(&frame(1200.0, 0.0, 200.0), Duration::from_millis(40));
        assert!(v.robots.is_empty());
        assert!(v.ball.is_some());
        let v = t.update(&frame(1200.0, 0.0, 200.0), Duration::from_millis(40));
        assert!(v.robots.is_empty() && v.ball.is_none(), "same time");
        let v = t.update(&frame(1200.0, 0.0, 200.0), Duration::from_millis(2000));
        assert!(v.robots.is_empty() && v.ball.is_none(), "gap");
        let v = t.update(&Detections::default(), Duration::from_millis(2040));
        assert!(v.robots.is_empty() && v.ball.is_none());
        t.reset();
        let v = t.update(&frame(1200.0, 0.0, 200.0), Duration::from_millis(2080));
        assert!(v.robots.is_empty());
    }
}
