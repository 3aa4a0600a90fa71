//! Match figures: the summary `touchline match` prints (and `--json`
//! serialises), and the ground-truth comparison behind the detection rate.

use std::collections::BTreeMap;

use planner::PlannerStats;
use serde::Serialize;
use sim::render::plate;
use sim::{FrameTruth, Scene};
use vision::{Detections, Team};

/// A detection counts as the truth's object when it is this close, mm.
pub const MATCH_RADIUS_MM: f64 = 60.0;

/// Median of `v` (mean of the middle two for an even count); 0 when empty.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return 0.0;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Vision against the renderer's ground truth, summed over frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectionCounts {
    /// Robots in the truth whose plate dots are visible (no dot more than
    /// [`HIDDEN_DOT_SHARE`] hidden by another robot).
    pub robots_truth: u64,
    /// ... found (same team and role, within [`MATCH_RADIUS_MM`]).
    pub robots_found: u64,
    /// Robot detections matching no robot of the truth.
    pub false_robots: u64,
    /// Robots of the truth with a plate dot hidden by another robot (not
    /// in `robots_truth`).
    pub robots_hidden: u64,
    /// ... of those, found.
    pub robots_hidden_found: u64,
    /// Frames with a visible ball (not held in grabbers).
    pub balls_truth: u64,
    /// ... found within [`MATCH_RADIUS_MM`].
    pub balls_found: u64,
    /// Ball detections with no visible ball within the radius.
    pub false_balls: u64,
    /// Sum of the found robots' position errors, mm.
    pub robot_error_sum_mm: f64,
    /// Visible balls farther than [`CLEAR_OF_ROBOTS_MM`] from every robot
    /// centre (vision ignores red near a plate: pink markers look red).
    pub balls_clear: u64,
    /// ... of those, found.
    pub balls_clear_found: u64,
}

/// See [`DetectionCounts::balls_clear`].
pub const CLEAR_OF_ROBOTS_MM: f64 = 150.0;

/// A robot whose plate has a dot more hidden than this (share of the dot's
/// area under robots drawn after it) is not expected to be seen: it counts
/// in [`DetectionCounts::robots_hidden`], not in the detection rate.
pub const HIDDEN_DOT_SHARE: f64 = 0.05;

/// Per robot of `scene` (in its order, which is the truth's and the
/// renderer's drawing order): the largest share of one of its five plate
/// dots that the plates of robots drawn after it cover, 0 to 1. The
/// renderer (`sim::render`) draws every chassis and grabber arm under
/// every plate, so only plates hide dots; the physics' plates meet plate
/// to plate, so they overlap only by the few mm a contact gives (the
/// plate reaches 67.5 mm ahead of the centre, the chassis 50 mm).
/// Sampled on a 2.5 mm grid over each dot.
pub fn hidden_dot_shares(scene: &Scene) -> Vec<f64> {
    let n = scene.robots.len();
    (0..n)
        .map(|i| {
            let r = &scene.robots[i];
            let later = &scene.robots[i + 1..];
            if later.iter().all(|o| dist(o.mm, r.mm) > 400.0) {
                return 0.0;
            }
            let (c, s) = (r.heading.cos(), r.heading.sin());
            let dots = (0..5).map(|k| {
                if k == 4 {
                    ([0.0, 0.0], plate::CENTRE_DOT_MM / 2.0)
                } else {
                    // the odd dot at +135 deg from the heading, then the rest
                    let a = 0.75 * std::f64::consts::PI + k as f64 * std::f64::consts::FRAC_PI_2;
                    (
                        [
                            plate::CORNER_DIST_MM * a.cos(),
                            plate::CORNER_DIST_MM * a.sin(),
                        ],
                        plate::CORNER_DOT_MM / 2.0,
                    )
                }
            });
            let mut worst = 0.0f64;
            for ([du, dv], rad) in dots {
                let (mut all, mut hidden) = (0u32, 0u32);
                let steps = (rad / 2.5).ceil() as i32;
                for a in -steps..=steps {
                    for b in -steps..=steps {
                        let (pu, pv) = (a as f64 * 2.5, b as f64 * 2.5);
                        if pu * pu + pv * pv > rad * rad {
                            continue;
                        }
                        let (u, v) = (du + pu, dv + pv);
                        let p = [r.mm[0] + u * c - v * s, r.mm[1] + u * s + v * c];
                        all += 1;
                        hidden += later.iter().any(|o| covers(o, p)) as u32;
                    }
                }
                worst = worst.max(hidden as f64 / all.max(1) as f64);
            }
            worst
        })
        .collect()
}

/// Does robot `o`'s plate (as the renderer draws it) cover pitch point `p`?
fn covers(o: &sim::SceneRobot, p: [f64; 2]) -> bool {
    let (dx, dy) = (p[0] - o.mm[0], p[1] - o.mm[1]);
    let (c, s) = (o.heading.cos(), o.heading.sin());
    let u = dx * c + dy * s;
    let v = -dx * s + dy * c;
    let half = plate::SIDE_MM / 2.0;
    u.abs() <= half && v.abs() <= half
}

impl DetectionCounts {
    /// Compare one frame. A ball held in grabbers is not expected to be
    /// seen, nor a robot whose `hidden` share (per truth robot, see
    /// [`hidden_dot_shares`]; missing = 0) is over [`HIDDEN_DOT_SHARE`].
    pub fn add_frame(
        &mut self,
        truth: &FrameTruth,
        det: &Detections,
        ball_held: bool,
        hidden: &[f64],
    ) {
        for (i, t) in truth.robots.iter().enumerate() {
            let found = det
                .robots
                .iter()
                .find(|d| d.team == t.team && d.role == t.role)
                .map(|d| dist(d.pitch_mm, t.pitch_mm))
                .filter(|e| *e <= MATCH_RADIUS_MM);
            if hidden.get(i).copied().unwrap_or(0.0) > HIDDEN_DOT_SHARE {
                self.robots_hidden += 1;
                self.robots_hidden_found += found.is_some() as u64;
                continue;
            }
            self.robots_truth += 1;
            if let Some(e) = found {
                self.robots_found += 1;
                self.robot_error_sum_mm += e;
            }
        }
        for d in &det.robots {
            let matched = truth.robots.iter().any(|t| {
                t.team == d.team
                    && t.role == d.role
                    && dist(d.pitch_mm, t.pitch_mm) <= MATCH_RADIUS_MM
            });
            if !matched {
                self.false_robots += 1;
            }
        }
        let visible = truth.ball.as_ref().filter(|_| !ball_held);
        if let Some(b) = visible {
            self.balls_truth += 1;
            let found = det
                .ball
                .as_ref()
                .is_some_and(|d| dist(d.pitch_mm, b.pitch_mm) <= MATCH_RADIUS_MM);
            let clear = truth
                .robots
                .iter()
                .all(|r| dist(r.pitch_mm, b.pitch_mm) > CLEAR_OF_ROBOTS_MM);
            self.balls_found += found as u64;
            if clear {
                self.balls_clear += 1;
                self.balls_clear_found += found as u64;
            }
        }
        if let Some(d) = &det.ball {
            let near = truth
                .ball
                .as_ref()
                .is_some_and(|b| dist(d.pitch_mm, b.pitch_mm) <= MATCH_RADIUS_MM);
            if !near {
                self.false_balls += 1;
            }
        }
    }

    /// Objects found / objects in the truth (robots with visible plates and
    /// visible ball).
    pub fn rate(&self) -> f64 {
        ratio(
            self.robots_found + self.balls_found,
            self.robots_truth + self.balls_truth,
        )
    }
    /// Robots found / robots whose plate dots are visible.
    pub fn robot_rate(&self) -> f64 {
        ratio(self.robots_found, self.robots_truth)
    }
    /// Robots found / all robots, hidden plates included.
    pub fn all_robot_rate(&self) -> f64 {
        ratio(
            self.robots_found + self.robots_hidden_found,
            self.robots_truth + self.robots_hidden,
        )
    }
    pub fn ball_rate(&self) -> f64 {
        ratio(self.balls_found, self.balls_truth)
    }
    /// Ball detection rate away from robots.
    pub fn clear_ball_rate(&self) -> f64 {
        ratio(self.balls_clear_found, self.balls_clear)
    }
    pub fn mean_robot_error(&self) -> f64 {
        if self.robots_found == 0 {
            0.0
        } else {
            self.robot_error_sum_mm / self.robots_found as f64
        }
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ScoreSummary {
    pub yellow: u32,
    pub blue: u32,
}

/// One goal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoalRecord {
    /// Simulated time of the goal, s.
    pub time_s: f64,
    pub scorer: Team,
    /// The score after it.
    pub yellow: u32,
    pub blue: u32,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct VisionSummary {
    /// Median wall time of one detection, microseconds.
    pub median_us: f64,
    /// Robots with visible plates and visible balls found / present, over
    /// all frames.
    pub detection_rate: f64,
    /// Robots found / robots whose plate dots are all visible (no dot more
    /// than 5% under another robot).
    pub robot_detection_rate: f64,
    /// Robots found / all robots, hidden plates included.
    pub all_robot_detection_rate: f64,
    /// Robot-frames left out of `robot_detection_rate`: a plate dot hidden
    /// by another robot (robots pushing face to face overlap plates).
    pub robots_hidden: u64,
    pub ball_detection_rate: f64,
    /// Ball detection rate when the ball is more than 150 mm from every
    /// robot's centre.
    pub clear_ball_detection_rate: f64,
    pub false_robots: u64,
    pub false_balls: u64,
    /// Mean distance of found robots from the truth, mm.
    pub mean_robot_error_mm: f64,
    /// Frames vision refused (bad frame); should be 0.
    pub errors: u64,
}

/// Medians, microseconds of wall time: per frame (render, vision,
/// predictor = both worlds' update, physics = everything simulated between
/// two frames, radio = polling between two frames) and per planner run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub render: f64,
    pub vision: f64,
    pub predictor: f64,
    pub planner: f64,
    pub physics: f64,
    pub radio: f64,
}

/// Both teams' radio traffic.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RadioSummary {
    /// Programs transmitted (first transmissions).
    pub sent: u64,
    /// Retransmissions.
    pub resent: u64,
    pub acked: u64,
    /// Unacked programs replaced by a newer one.
    pub superseded: u64,
    /// Unacked at the end of the match (at most one per robot).
    pub pending: u64,
    /// Radio lines lost on air (programs and acks, both directions).
    pub lost: u64,
    /// Bytes corrupted on air.
    pub corrupted: u64,
    /// Lines the managers could not parse.
    pub malformed: u64,
    /// Planner sends the manager refused.
    pub send_errors: u64,
    /// Median send-to-ack time, ms.
    pub median_round_trip_ms: f64,
    /// Error messages from the robots' firmware (acked programs it then
    /// refused, e.g. queue full during a kick).
    pub robot_errors: u64,
}

/// Share of frames the ball was held in each team's grabbers (truth).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PossessionSummary {
    pub yellow: f64,
    pub blue: f64,
    pub free: f64,
    /// Share of frames a team's world model had possession (which team
    /// holds the ball, or free) right, averaged over the two teams.
    pub belief_agrees: f64,
    /// Share of frames a world model believed the ball held while it was
    /// free (a ball vision cannot see next to a robot is taken as held).
    pub belief_held_truth_free: f64,
}

/// How often each goal and action ran, for one planner.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlannerCounts {
    pub runs: u64,
    pub goals: BTreeMap<String, u64>,
    pub actions: BTreeMap<String, u64>,
    pub send_errors: u64,
}

impl From<&PlannerStats> for PlannerCounts {
    fn from(s: &PlannerStats) -> Self {
        PlannerCounts {
            runs: s.runs,
            goals: s.goals.clone(),
            actions: s.actions.clone(),
            send_errors: s.send_errors,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TeamPlannerCounts {
    pub attacker: PlannerCounts,
    pub defender: PlannerCounts,
}

/// Everything `touchline match` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MatchSummary {
    pub seed: u64,
    pub score: ScoreSummary,
    pub goals: Vec<GoalRecord>,
    pub sim_seconds: f64,
    pub wall_seconds: f64,
    pub frames: u64,
    pub fps: f64,
    pub vision: VisionSummary,
    pub stages_us: StageTimes,
    pub radio: RadioSummary,
    pub possession: PossessionSummary,
    /// Kicks fired (shots and passes), from the simulator.
    pub kicks: ScoreSummary,
    /// Times the idle ball was put back on a neutral spot.
    pub ball_replaced: u64,
    /// `"yellow"` / `"blue"` -> attacker and defender counts.
    pub planner: BTreeMap<String, TeamPlannerCounts>,
}

impl MatchSummary {
    /// The summary without wall-clock figures: equal for equal seeds.
    pub fn deterministic_part(&self) -> MatchSummary {
        MatchSummary {
            wall_seconds: 0.0,
            vision: VisionSummary {
                median_us: 0.0,
                ..self.vision.clone()
            },
            stages_us: StageTimes::default(),
            ..self.clone()
        }
    }

    /// The human-readable report.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "score: yellow {} - {} blue   (seed {}, {:.1} s simulated in {:.1} s, {} frames at {} fps)",
            self.score.yellow,
            self.score.blue,
            self.seed,
            self.sim_seconds,
            self.wall_seconds,
            self.frames,
            self.fps
        );
        if self.goals.is_empty() {
            let _ = writeln!(s, "goals: none");
        } else {
            let _ = writeln!(s, "goals:");
            for g in &self.goals {
                let m = (g.time_s / 60.0).floor();
                let _ = writeln!(
                    s,
                    "  {:>2}:{:04.1}  {:<6}  ({}-{})",
                    m,
                    g.time_s - 60.0 * m,
                    g.scorer.name(),
                    g.yellow,
                    g.blue
                );
            }
        }
        let _ = writeln!(
            s,
            "possession (ball in grabbers): yellow {:.0}%, blue {:.0}%, free {:.0}% (world models right {:.0}%, believed held when free {:.0}%); kicks: yellow {}, blue {}; ball re-placed {} times",
            100.0 * self.possession.yellow,
            100.0 * self.possession.blue,
            100.0 * self.possession.free,
            100.0 * self.possession.belief_agrees,
            100.0 * self.possession.belief_held_truth_free,
            self.kicks.yellow,
            self.kicks.blue,
            self.ball_replaced
        );
        let v = &self.vision;
        let _ = writeln!(
            s,
            "vision: median {:.0} us/frame; detection rate {:.1}% (robots {:.1}%, {:.1}% with the {} robot-frames whose plate another robot partly hides, ball {:.1}%, ball away from robots {:.1}%), false robots {}, false balls {}, mean robot error {:.1} mm",
            v.median_us,
            100.0 * v.detection_rate,
            100.0 * v.robot_detection_rate,
            100.0 * v.all_robot_detection_rate,
            v.robots_hidden,
            100.0 * v.ball_detection_rate,
            100.0 * v.clear_ball_detection_rate,
            v.false_robots,
            v.false_balls,
            v.mean_robot_error_mm
        );
        let st = &self.stages_us;
        let _ = writeln!(
            s,
            "stage medians (us): render {:.0}, vision {:.0}, predictor {:.0}, planner {:.0}/run, physics {:.0}/frame, radio {:.0}/frame",
            st.render, st.vision, st.predictor, st.planner, st.physics, st.radio
        );
        let r = &self.radio;
        let _ = writeln!(
            s,
            "radio: sent {}, resent {}, acked {}, superseded {}, pending {}, lost on air {}, send errors {}, robot errors {}, median round trip {:.1} ms",
            r.sent,
            r.resent,
            r.acked,
            r.superseded,
            r.pending,
            r.lost,
            r.send_errors,
            r.robot_errors,
            r.median_round_trip_ms
        );
        for (team, p) in &self.planner {
            for (name, c) in [("attacker", &p.attacker), ("defender", &p.defender)] {
                let join = |m: &BTreeMap<String, u64>| {
                    m.iter()
                        .map(|(k, v)| format!("{k} {v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                let _ = writeln!(s, "{team} {name}: {} runs", c.runs);
                let _ = writeln!(s, "  goals: {}", join(&c.goals));
                let _ = writeln!(s, "  actions: {}", join(&c.actions));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::{BallTruth, RobotTruth};
    use vision::{BallDetection, RobotDetection, Role};

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
        assert_eq!(median(&[f64::NAN, 5.0]), 5.0);
    }

    fn truth() -> FrameTruth {
        FrameTruth {
            image: String::new(),
            robots: vec![RobotTruth {
                team: Team::Yellow,
                role: Role::Pink,
                px: [0.0, 0.0],
                heading_deg: 0.0,
                pitch_mm: [1000.0, 1000.0],
            }],
            ball: Some(BallTruth {
                px: [0.0, 0.0],
                pitch_mm: [2000.0, 500.0],
            }),
        }
    }

    fn robot(team: Team, role: Role, mm: [f64; 2]) -> RobotDetection {
        RobotDetection {
            team,
            role,
            px: [0.0, 0.0],
            heading_deg: 0.0,
            pitch_mm: mm,
            confidence: 1.0,
        }
    }

    #[test]
    fn detections_are_matched_by_identity_and_distance() {
        let mut c = DetectionCounts::default();
        let det = Detections {
            robots: vec![
                robot(Team::Yellow, Role::Pink, [1030.0, 1040.0]),
                robot(Team::Blue, Role::Pink, [1000.0, 1000.0]),
            ],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [2100.0, 500.0],
                confidence: 1.0,
            }),
        };
        c.add_frame(&truth(), &det, false, &[]);
        assert_eq!((c.robots_truth, c.robots_found, c.false_robots), (1, 1, 1));
        assert!((c.mean_robot_error() - 50.0).abs() < 1e-9);
        // 100 mm off: not the ball, and a false ball
        assert_eq!((c.balls_truth, c.balls_found, c.false_balls), (1, 0, 1));
        assert!((c.rate() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn plates_overlapping_face_to_face_hide_the_first_drawn_ones_dots() {
        let robot = |team, x: f64, heading: f64| sim::SceneRobot {
            team,
            role: Role::Pink,
            mm: [x, 1000.0],
            heading,
            grabber_opening: 0.0,
        };
        let scene = |gap: f64| Scene {
            robots: vec![
                robot(Team::Yellow, 1000.0, 0.0),
                robot(Team::Blue, 1000.0 + gap, std::f64::consts::PI),
            ],
            ball: None,
        };
        // chassis front faces touching: the blue plate (drawn last) covers
        // about half of each yellow front dot
        let h = hidden_dot_shares(&scene(100.0));
        assert!(h[0] > 0.3 && h[0] < 0.7 && h[1] == 0.0, "{h:?}");
        // plates edge to edge: nothing hidden (the later robot's grabber
        // arms reach over the earlier plate, but are drawn under it)
        assert_eq!(hidden_dot_shares(&scene(136.0)), vec![0.0, 0.0]);
        // a hidden robot is counted apart
        let mut c = DetectionCounts::default();
        c.add_frame(&truth(), &Detections::default(), false, &[0.5]);
        assert_eq!(
            (c.robots_truth, c.robots_hidden, c.robots_hidden_found),
            (0, 1, 0)
        );
    }

    #[test]
    fn a_held_ball_is_not_expected() {
        let mut c = DetectionCounts::default();
        c.add_frame(&truth(), &Detections::default(), true, &[0.0]);
        assert_eq!((c.balls_truth, c.robots_truth, c.robots_found), (0, 1, 0));
        assert_eq!(c.rate(), 0.0);
    }
}
