//! The predictor: one constant-velocity Kalman filter per object on pitch
//! positions (and robot headings), a buffer for missing frames, jump
//! rejection and vision-delay compensation.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tracing::debug;

use crate::geometry::{Vec2, wrap_angle};
use crate::kalman::Kalman1;
use crate::state::RobotId;

/// Predictor tuning. Defaults in each field's doc.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PredictorParams {
    /// Frames an object may be missing (or rejected) while it is kept at its
    /// predicted position; one more and it is lost. Default 10 (0.4 s at
    /// 25 frames per second).
    pub max_missing_frames: u32,
    /// Vision delay: estimates are extrapolated this far past the frame
    /// time. Default 100 ms (the 2016 value).
    pub latency: Duration,
    /// A robot measurement implying more than this speed since the last
    /// accepted one is rejected as impossible, mm/s. Default 3000.
    pub robot_max_speed: f64,
    /// The same for the ball, mm/s. Default 8000 (a kicked ball is fast).
    pub ball_max_speed: f64,
    /// Distance always allowed between consecutive accepted measurements
    /// on top of the speed limit, for measurement noise, mm. Default 60.
    pub jump_slack: f64,
    /// An object seen again after missing frames farther than this from its
    /// prediction starts a new track there (velocity unknown) instead of
    /// being fused, mm. Default 150.
    pub reacquire_distance: f64,
    /// Standard deviation of a robot position measurement, mm. Default 5
    /// (about one pixel).
    pub robot_position_sigma: f64,
    /// Standard deviation of a ball position measurement, mm. Default 6.
    pub ball_position_sigma: f64,
    /// Standard deviation of a heading measurement, radians. Default 0.03
    /// (about 2 degrees; with 0.09 the turn-rate estimate lagged so much
    /// that extrapolated headings overshot after every turn).
    pub heading_sigma: f64,
    /// Robot acceleration noise spectral density, mm^2/s^3. Default 1.0e5
    /// (chosen on the synthetic circle track of the tests: lower lags
    /// behind turns and starts, higher passes more noise through).
    pub robot_accel_noise: f64,
    /// Ball acceleration noise spectral density, mm^2/s^3. Default 1.0e6
    /// (a rolling ball barely accelerates, but kicks and bounces are
    /// sudden; not tuned on real data).
    pub ball_accel_noise: f64,
    /// Heading acceleration noise spectral density, rad^2/s^3. Default 200
    /// (robots start and stop turning within a frame or two).
    pub heading_accel_noise: f64,
}

impl Default for PredictorParams {
    fn default() -> Self {
        PredictorParams {
            max_missing_frames: 10,
            latency: Duration::from_millis(100),
            robot_max_speed: 3000.0,
            ball_max_speed: 8000.0,
            jump_slack: 60.0,
            reacquire_distance: 150.0,
            robot_position_sigma: 5.0,
            ball_position_sigma: 6.0,
            heading_sigma: 0.03,
            robot_accel_noise: 1.0e5,
            ball_accel_noise: 1.0e6,
            heading_accel_noise: 200.0,
        }
    }
}

/// How an estimate was obtained in the latest frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum TrackStatus {
    /// Measured in the latest frame.
    Seen,
    /// Not measured (or rejected) for `frames` frames: predicted.
    Missing { frames: u32 },
}

/// One object's smoothed state, extrapolated by the latency.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub pos: Vec2,
    pub vel: Vec2,
    /// Radians CCW from +x (robots only).
    pub heading: Option<f64>,
    /// Radians per second CCW (robots only).
    pub angular_vel: Option<f64>,
    pub status: TrackStatus,
}

/// A measurement of one object in one frame, in pitch coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    pub pos: Vec2,
    /// Radians CCW from +x; `None` if unknown.
    pub heading: Option<f64>,
}

#[derive(Clone, Debug)]
struct Track {
    x: Kalman1,
    y: Kalman1,
    heading: Option<Kalman1>,
    /// Filter time.
    time: Duration,
    last_accepted: Vec2,
    last_accepted_time: Duration,
    missing: u32,
}

#[derive(Clone, Copy)]
struct Noise {
    sigma: f64,
    accel: f64,
    max_speed: f64,
}

impl Track {
    fn start(m: Measurement, time: Duration, n: Noise, p: &PredictorParams) -> Self {
        let var = n.sigma * n.sigma;
        // Unknown velocity: of the order of the maximum speed.
        let var_v = n.max_speed * n.max_speed;
        Track {
            x: Kalman1::new(m.pos.x, var, var_v),
            y: Kalman1::new(m.pos.y, var, var_v),
            heading: m
                .heading
                .map(|h| Kalman1::new(wrap_angle(h), p.heading_sigma.powi(2), 100.0)),
            time,
            last_accepted: m.pos,
            last_accepted_time: time,
            missing: 0,
        }
    }

    fn predict_to(&mut self, time: Duration, n: Noise, p: &PredictorParams) {
        let dt = time.saturating_sub(self.time).as_secs_f64();
        self.x.predict(dt, n.accel);
        self.y.predict(dt, n.accel);
        if let Some(h) = &mut self.heading {
            h.predict(dt, p.heading_accel_noise);
            h.x = wrap_angle(h.x);
        }
        self.time = self.time.max(time);
    }

    fn plausible(&self, m: &Measurement, time: Duration, n: Noise, p: &PredictorParams) -> bool {
        let dt = time.saturating_sub(self.last_accepted_time).as_secs_f64();
        m.pos.distance(self.last_accepted) <= n.max_speed * dt + p.jump_slack
    }

    fn correct(&mut self, m: Measurement, time: Duration, n: Noise, p: &PredictorParams) {
        let r = n.sigma * n.sigma;
        self.x.update(m.pos.x, r);
        self.y.update(m.pos.y, r);
        match (&mut self.heading, m.heading) {
            (Some(k), Some(h)) => k.update_angle(h, p.heading_sigma.powi(2)),
            (None, Some(h)) => {
                self.heading = Some(Kalman1::new(wrap_angle(h), p.heading_sigma.powi(2), 100.0))
            }
            _ => {}
        }
        self.last_accepted = m.pos;
        self.last_accepted_time = time;
        self.missing = 0;
    }

    fn estimate(&self, ahead: f64) -> Estimate {
        Estimate {
            pos: Vec2::new(self.x.extrapolate(ahead), self.y.extrapolate(ahead)),
            vel: Vec2::new(self.x.v, self.y.v),
            heading: self.heading.map(|h| wrap_angle(h.extrapolate(ahead))),
            angular_vel: self.heading.map(|h| h.v),
            status: if self.missing == 0 {
                TrackStatus::Seen
            } else {
                TrackStatus::Missing {
                    frames: self.missing,
                }
            },
        }
    }
}

/// Which object a track follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectId {
    Robot(RobotId),
    Ball,
}

/// Counters, for the match summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PredictorStats {
    pub frames: u64,
    pub accepted: u64,
    /// Measurements rejected as impossible jumps.
    pub rejected: u64,
    /// Tracks dropped after too many missing frames.
    pub lost: u64,
}

/// Tracks every object over frames.
#[derive(Clone, Debug, Default)]
pub struct Predictor {
    pub params: PredictorParams,
    tracks: BTreeMap<ObjectId, Track>,
    stats: PredictorStats,
    time: Option<Duration>,
}

impl Predictor {
    pub fn new(params: PredictorParams) -> Self {
        Predictor {
            params,
            ..Predictor::default()
        }
    }

    fn noise(&self, id: ObjectId) -> Noise {
        let p = &self.params;
        match id {
            ObjectId::Robot(_) => Noise {
                sigma: p.robot_position_sigma,
                accel: p.robot_accel_noise,
                max_speed: p.robot_max_speed,
            },
            ObjectId::Ball => Noise {
                sigma: p.ball_position_sigma,
                accel: p.ball_accel_noise,
                max_speed: p.ball_max_speed,
            },
        }
    }

    /// Fuse one frame taken at `time`. Objects not in `measurements` count
    /// a missing frame. A frame older than the previous one is ignored.
    /// Non-finite measurements are ignored (count as missing).
    pub fn observe(&mut self, measurements: &[(ObjectId, Measurement)], time: Duration) {
        if self.time.is_some_and(|t| time < t) {
            debug!(?time, "predictor: frame older than the last one, ignored");
            return;
        }
        self.time = Some(time);
        self.stats.frames += 1;
        let params = self.params.clone();
        let mut measured: Vec<ObjectId> = Vec::new();
        for &(id, m) in measurements {
            if !m.pos.is_finite() || measured.contains(&id) {
                continue;
            }
            let m = Measurement {
                pos: m.pos,
                heading: m.heading.filter(|h| h.is_finite()),
            };
            let n = self.noise(id);
            match self.tracks.get_mut(&id) {
                None => {
                    self.tracks.insert(id, Track::start(m, time, n, &params));
                    measured.push(id);
                    self.stats.accepted += 1;
                }
                Some(t) => {
                    t.predict_to(time, n, &params);
                    if t.plausible(&m, time, n, &params) {
                        let predicted = Vec2::new(t.x.x, t.y.x);
                        if t.missing > 0 && m.pos.distance(predicted) > params.reacquire_distance {
                            // Back after a gap, far from where it was
                            // predicted: fusing would turn the gap into a
                            // huge velocity. Start afresh here.
                            *t = Track::start(m, time, n, &params);
                        } else {
                            t.correct(m, time, n, &params);
                        }
                        measured.push(id);
                        self.stats.accepted += 1;
                    } else {
                        debug!(?id, "predictor: impossible jump rejected");
                        self.stats.rejected += 1;
                    }
                }
            }
        }
        let ids: Vec<ObjectId> = self.tracks.keys().copied().collect();
        for id in ids {
            if measured.contains(&id) {
                continue;
            }
            let n = self.noise(id);
            let Some(t) = self.tracks.get_mut(&id) else {
                continue;
            };
            t.predict_to(time, n, &params);
            t.missing += 1;
            if t.missing > params.max_missing_frames {
                debug!(?id, "predictor: track lost");
                self.tracks.remove(&id);
                self.stats.lost += 1;
            }
        }
    }

    /// The estimate of `id` at the latest frame time plus the latency, or
    /// `None` if it is not tracked (never seen, or lost).
    pub fn estimate(&self, id: ObjectId) -> Option<Estimate> {
        let ahead = self.params.latency.as_secs_f64();
        self.tracks.get(&id).map(|t| t.estimate(ahead))
    }

    /// The estimate of `id` at the latest frame time (no latency added).
    pub fn estimate_now(&self, id: ObjectId) -> Option<Estimate> {
        self.tracks.get(&id).map(|t| t.estimate(0.0))
    }

    /// Hold the ball at `pos` moving with `vel` (the ball is in a robot's
    /// grabbers, hidden by it): its track is kept alive and pinned to the
    /// holder, so it is not lost, and when it is seen again the jump check
    /// allows for the whole time it was hidden (the holder may have kicked
    /// it anywhere meanwhile). `pos` and `vel` are at the latest frame time.
    pub fn hold_ball(&mut self, pos: Vec2, vel: Vec2) {
        let Some(time) = self.time else { return };
        if !pos.is_finite() || !vel.is_finite() {
            return;
        }
        let last_seen = self
            .tracks
            .get(&ObjectId::Ball)
            .map_or(time, |t| t.last_accepted_time);
        let n = self.noise(ObjectId::Ball);
        let m = Measurement { pos, heading: None };
        let mut t = Track::start(m, time, n, &self.params);
        t.x.v = vel.x;
        t.y.v = vel.y;
        // Hidden: this is a belief, not a measurement.
        t.missing = 1;
        t.last_accepted_time = last_seen;
        self.tracks.insert(ObjectId::Ball, t);
    }

    /// Forget everything (e.g. after the ball was put back by hand).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.time = None;
    }

    pub fn stats(&self) -> PredictorStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};
    use vision::types::{Role, Team};

    const FRAME: Duration = Duration::from_millis(40);
    const ROBOT: ObjectId = ObjectId::Robot(RobotId {
        team: Team::Yellow,
        role: Role::Pink,
    });

    fn gaussian(rng: &mut SmallRng) -> f64 {
        // Box-Muller; keeps the test free of extra dependencies.
        let u1: f64 = rng.random_range(1e-12..1.0);
        let u2: f64 = rng.random_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A robot driving a circle of 600 mm radius at 500 mm/s.
    fn truth(t: f64) -> (Vec2, f64) {
        let w = 500.0 / 600.0;
        let a = w * t;
        (
            Vec2::new(1500.0 + 600.0 * a.cos(), 1100.0 + 600.0 * a.sin()),
            wrap_angle(a + std::f64::consts::FRAC_PI_2),
        )
    }

    fn params(latency_ms: u64) -> PredictorParams {
        PredictorParams {
            latency: Duration::from_millis(latency_ms),
            ..PredictorParams::default()
        }
    }

    /// Runs 10 s of frames with 8 mm noise and gaps where frame index i has
    /// `gap(i)`; returns (raw rms error, smoothed rms error) over frames
    /// with a measurement, smoothed compared at the frame time + latency.
    fn run(latency_ms: u64, gap: impl Fn(u32) -> bool) -> (f64, f64, Predictor) {
        run_with(params(latency_ms), latency_ms, gap)
    }

    fn run_with(
        pp: PredictorParams,
        latency_ms: u64,
        gap: impl Fn(u32) -> bool,
    ) -> (f64, f64, Predictor) {
        let mut rng = SmallRng::seed_from_u64(7);
        let mut p = Predictor::new(pp);
        let (mut raw, mut smooth, mut n) = (0.0, 0.0, 0.0);
        for i in 0..250u32 {
            let time = FRAME * i;
            let t = time.as_secs_f64();
            let (pos, heading) = truth(t);
            if gap(i) {
                p.observe(&[], time);
                continue;
            }
            let z = pos + Vec2::new(gaussian(&mut rng), gaussian(&mut rng)) * 8.0;
            let m = Measurement {
                pos: z,
                heading: Some(heading + 0.08 * gaussian(&mut rng)),
            };
            p.observe(&[(ROBOT, m)], time);
            if i >= 25 {
                let (ahead, _) = truth(t + latency_ms as f64 / 1000.0);
                let e = p.estimate(ROBOT).unwrap();
                raw += z.distance(ahead).powi(2);
                smooth += e.pos.distance(ahead).powi(2);
                n += 1.0;
            }
        }
        ((raw / n).sqrt(), (smooth / n).sqrt(), p)
    }

    #[test]
    fn smoothed_error_is_below_raw_error() {
        let (raw, smooth, _) = run(0, |_| false);
        assert!(
            smooth < 0.8 * raw,
            "raw {raw:.2} mm, smoothed {smooth:.2} mm"
        );
    }

    #[test]
    fn latency_compensation_beats_the_stale_measurement() {
        // Against the truth 100 ms later, the raw measurement is 50 mm
        // behind; the extrapolated estimate must be much closer.
        let (raw, smooth, _) = run(100, |_| false);
        assert!(raw > 40.0, "raw {raw:.2}");
        assert!(
            smooth < 0.4 * raw,
            "raw {raw:.2} mm, smoothed {smooth:.2} mm"
        );
    }

    #[test]
    fn tracks_are_kept_through_gaps_and_stay_accurate() {
        // 8-frame gaps every 40 frames (N = 10 by default), after a first
        // second to learn the velocity.
        let gap = |i: u32| i >= 40 && i % 40 >= 32;
        let mut rng = SmallRng::seed_from_u64(3);
        let mut p = Predictor::new(params(0));
        let mut worst_in_gap: f64 = 0.0;
        for i in 0..200u32 {
            let time = FRAME * i;
            let (pos, heading) = truth(time.as_secs_f64());
            if gap(i) {
                p.observe(&[], time);
                let e = p.estimate(ROBOT).expect("kept through the gap");
                assert_eq!(
                    e.status,
                    TrackStatus::Missing {
                        frames: i % 40 - 31
                    }
                );
                worst_in_gap = worst_in_gap.max(e.pos.distance(pos));
            } else {
                let z = pos + Vec2::new(gaussian(&mut rng), gaussian(&mut rng)) * 8.0;
                p.observe(
                    &[(
                        ROBOT,
                        Measurement {
                            pos: z,
                            heading: Some(heading),
                        },
                    )],
                    time,
                );
                assert_eq!(p.estimate(ROBOT).unwrap().status, TrackStatus::Seen);
            }
        }
        // 8 frames = 0.32 s on a curve: a straight-line prediction leaves
        // the circle by about 21 mm from the curvature alone; the rest is
        // velocity error. Well within a plate's size.
        assert!(worst_in_gap < 60.0, "worst {worst_in_gap:.1} mm");
    }

    #[test]
    fn lost_after_n_missing_frames() {
        let mut p = Predictor::new(params(0));
        let m = Measurement {
            pos: Vec2::new(100.0, 100.0),
            heading: None,
        };
        p.observe(&[(ROBOT, m)], Duration::ZERO);
        for i in 1..=10 {
            p.observe(&[], FRAME * i);
            assert!(p.estimate(ROBOT).is_some(), "frame {i}");
        }
        p.observe(&[], FRAME * 11);
        assert!(p.estimate(ROBOT).is_none());
        assert_eq!(p.stats().lost, 1);
        // Seen again: a new track.
        p.observe(&[(ROBOT, m)], FRAME * 12);
        assert_eq!(p.estimate(ROBOT).unwrap().status, TrackStatus::Seen);
    }

    #[test]
    fn impossible_jumps_are_rejected() {
        let mut p = Predictor::new(params(0));
        let at = |x: f64| Measurement {
            pos: Vec2::new(x, 500.0),
            heading: None,
        };
        p.observe(&[(ROBOT, at(500.0))], Duration::ZERO);
        p.observe(&[(ROBOT, at(510.0))], FRAME);
        // 1 m in 40 ms = 25 m/s.
        p.observe(&[(ROBOT, at(1510.0))], FRAME * 2);
        let e = p.estimate(ROBOT).unwrap();
        assert_eq!(e.status, TrackStatus::Missing { frames: 1 });
        assert!(e.pos.x < 600.0, "{e:?}");
        assert_eq!(p.stats().rejected, 1);
        // The ball may go faster: 4 m/s is fine for it.
        p.observe(&[(ObjectId::Ball, at(500.0))], FRAME * 3);
        p.observe(&[(ObjectId::Ball, at(660.0))], FRAME * 4);
        assert_eq!(
            p.estimate(ObjectId::Ball).unwrap().status,
            TrackStatus::Seen
        );
    }

    #[test]
    fn held_ball_is_kept_and_follows() {
        let mut p = Predictor::new(params(0));
        let ball = Measurement {
            pos: Vec2::new(1000.0, 1000.0),
            heading: None,
        };
        p.observe(&[(ObjectId::Ball, ball)], Duration::ZERO);
        for i in 1..40u32 {
            p.observe(&[], FRAME * i);
            p.hold_ball(Vec2::new(1000.0 + 10.0 * i as f64, 1000.0), Vec2::ZERO);
        }
        let e = p.estimate(ObjectId::Ball).expect("held, not lost");
        assert!((e.pos.x - 1390.0).abs() < 1e-9);
        // Reappearing where the holder put it is not a jump.
        p.observe(
            &[(
                ObjectId::Ball,
                Measurement {
                    pos: Vec2::new(1395.0, 1000.0),
                    heading: None,
                },
            )],
            FRAME * 40,
        );
        assert_eq!(
            p.estimate(ObjectId::Ball).unwrap().status,
            TrackStatus::Seen
        );
    }

    /// Regression (seed 2 match, 150 s): a ball believed held reappeared
    /// 590 mm from the hold point and was rejected as a jump every frame,
    /// because pinning the track to the holder restarted the jump clock.
    #[test]
    fn held_ball_reappearing_far_away_is_accepted() {
        let mut p = Predictor::new(params(0));
        let at = |x: f64, y: f64| Measurement {
            pos: Vec2::new(x, y),
            heading: None,
        };
        p.observe(&[(ObjectId::Ball, at(2600.0, 260.0))], Duration::ZERO);
        for i in 1..=5u32 {
            p.observe(&[], FRAME * i);
            p.hold_ball(Vec2::new(2622.0, 263.0), Vec2::ZERO);
        }
        // Hidden for 200 ms: 590 mm away is possible for a kicked ball.
        p.observe(&[(ObjectId::Ball, at(2234.0, 709.0))], FRAME * 6);
        let e = p.estimate(ObjectId::Ball).unwrap();
        assert_eq!(e.status, TrackStatus::Seen);
        assert!(e.pos.distance(Vec2::new(2234.0, 709.0)) < 1.0, "{e:?}");
        // Regression (seed 1 match, 10 s): fusing the reappearance made a
        // 29 m/s ball; a fresh track knows no velocity yet.
        assert!(e.vel.length() < 1.0, "{e:?}");
    }

    #[test]
    fn bad_input_does_not_panic_or_corrupt() {
        let mut p = Predictor::new(params(0));
        let bad = Measurement {
            pos: Vec2::new(f64::NAN, 1.0),
            heading: Some(f64::INFINITY),
        };
        p.observe(&[(ROBOT, bad)], Duration::ZERO);
        assert!(p.estimate(ROBOT).is_none());
        let ok = Measurement {
            pos: Vec2::new(1.0, 1.0),
            heading: Some(f64::NAN),
        };
        p.observe(&[(ROBOT, ok)], FRAME);
        p.observe(&[(ROBOT, ok)], Duration::ZERO); // older frame: ignored
        let e = p.estimate(ROBOT).unwrap();
        assert!(e.pos.is_finite() && e.heading.is_none());
    }
}
