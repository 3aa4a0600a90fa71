//! A simulated match: the simulator's frames through the real chain, both
//! teams driven by Touchline.
//!
//! Every decision goes frame -> [`vision::Detector`] (once per frame, both
//! teams share the camera) -> each team's [`world::World`] -> each planner,
//! called at the delays it returns -> [`comms::CommsManager::send`] ->
//! simulated radio -> the robots' real firmware -> physics. Time is the
//! simulator's, on its 2 ms control grid; nothing reads the wall clock
//! except to measure how long the stages take (those figures never feed
//! back into the match, so a seed gives the same match bit for bit).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use comms::ChannelLink;
use sim::pitch::Side as SimSide;
use sim::{FrameTruth, RenderParams, RulesParams, SimEvent, SimParams, Simulation};
use vision::{Detections, Detector, Geometry, Team};
use world::{Player, Possession, Side};

use crate::RunnerError;
use crate::stats::{
    DetectionCounts, GoalRecord, MatchSummary, PlannerCounts, PossessionSummary, RadioSummary,
    StageTimes, TeamPlannerCounts, VisionSummary, hidden_dot_shares, median,
};
use crate::team::{TeamConfig, TeamController};

/// How a simulated match is set up. Every field documents its default.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchConfig {
    /// Seed of everything random in the simulator (slip, noise, radio
    /// faults). Default `0`.
    pub seed: u64,
    /// Match length, simulated time. Default 180 s.
    pub duration: Duration,
    /// Halves; teams change ends at half-time. Default `2`.
    pub halves: u32,
    /// Camera frame rate, frames per simulated second. Default `30`.
    pub fps: f64,
    /// Chance that a whole radio line is lost, per receiver. Default `0`.
    pub radio_loss: f64,
    /// How often each team's comms manager is polled, simulated time.
    /// Default 4 ms (rounded up to the simulator's 2 ms control step).
    pub poll_interval: Duration,
    /// Both teams' world, planner and comms settings. Default
    /// [`MatchConfig::sim_team`].
    pub team: TeamConfig,
    /// The camera. Default [`RenderParams::default`] (640 x 480, noisy).
    pub render: RenderParams,
    /// A ball that moves less than `ball_idle_mm` for this long (and is
    /// not in a robot's grabbers) is put on the nearest free neutral spot;
    /// 0 disables. Default 5 s (the simulator's default is 10 s).
    pub ball_idle_s: f64,
    /// See `ball_idle_s`. Default 60 mm (the simulator's is 20 mm): a ball
    /// pinned between two robots pushing nose to nose creeps a few mm per
    /// second, which a 20 mm window counts as moving for ever.
    pub ball_idle_mm: f64,
}

impl Default for MatchConfig {
    fn default() -> Self {
        MatchConfig {
            seed: 0,
            duration: Duration::from_secs(180),
            halves: 2,
            fps: 30.0,
            radio_loss: 0.0,
            poll_interval: Duration::from_millis(4),
            team: Self::sim_team(),
            render: RenderParams::default(),
            ball_idle_s: 5.0,
            ball_idle_mm: 60.0,
        }
    }
}

impl MatchConfig {
    /// The team settings used in simulation: defaults, except the
    /// predictor's latency compensation, 30 ms instead of the 2016
    /// camera's 100 ms: here a frame is detected the instant it is
    /// rendered, a planner runs on average half a frame (17 ms) after the
    /// frame it reads, and a program reaches the robot in a few ms (the
    /// median send-to-ack round trip `touchline match` measures is 10 ms).
    /// And a hidden ball is taken as held only within 60 mm of a robot's
    /// hold point (world default 110 mm): vision does not report red near a
    /// plate, so a free ball touching a robot vanishes and was believed
    /// held; over seeds 0-3 (180 s) this cut the frames a world model
    /// believed a free ball held from 28-42% to 16-28%.
    pub fn sim_team() -> TeamConfig {
        let mut t = TeamConfig::default();
        t.world.predictor.latency = Duration::from_millis(30);
        t.world.hold_radius = 60.0;
        t
    }

    /// Checks every field; the error names the bad one.
    pub fn validate(&self) -> Result<(), RunnerError> {
        let bad = |m: String| Err(RunnerError::Config(m));
        if self.duration.is_zero() {
            return bad("duration must be more than 0 s".into());
        }
        if self.duration > Duration::from_secs(24 * 3600) {
            return bad(format!(
                "duration {} s is more than a day",
                self.duration.as_secs()
            ));
        }
        if self.halves == 0 || self.halves > 10 {
            return bad(format!("halves = {} must be 1 to 10", self.halves));
        }
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= 240.0) {
            return bad(format!("fps = {} must be 1 to 240", self.fps));
        }
        if !(self.radio_loss.is_finite() && (0.0..1.0).contains(&self.radio_loss)) {
            return bad(format!(
                "radio loss {} must be at least 0 and less than 1",
                self.radio_loss
            ));
        }
        if self.poll_interval.is_zero() || self.poll_interval > Duration::from_millis(100) {
            return bad(format!(
                "poll interval {:?} must be more than 0 and at most 100 ms",
                self.poll_interval
            ));
        }
        if !(self.ball_idle_s.is_finite() && self.ball_idle_s >= 0.0) {
            return bad(format!("ball idle time {} must be >= 0", self.ball_idle_s));
        }
        if !(self.ball_idle_mm.is_finite() && self.ball_idle_mm >= 0.0) {
            return bad(format!(
                "ball idle distance {} must be >= 0",
                self.ball_idle_mm
            ));
        }
        Ok(())
    }
}

fn team_index(t: Team) -> usize {
    match t {
        Team::Yellow => 0,
        Team::Blue => 1,
    }
}

fn world_side(s: SimSide) -> Side {
    match s {
        SimSide::Left => Side::Left,
        SimSide::Right => Side::Right,
    }
}

/// What happened in one frame, for progress bars and live views.
#[derive(Clone, Debug)]
pub struct FrameReport {
    pub frame: u64,
    /// Simulated time of the frame.
    pub time: Duration,
    /// The simulator's events since the previous frame.
    pub events: Vec<SimEvent>,
    /// Stage times of this frame, microseconds of wall time.
    pub stages_us: BTreeMap<String, f64>,
}

/// Running totals (see [`MatchSummary`] for the figures made from them).
#[derive(Clone, Debug, Default)]
struct Totals {
    render_us: Vec<f64>,
    vision_us: Vec<f64>,
    predictor_us: Vec<f64>,
    /// Per planner run.
    planner_us: Vec<f64>,
    /// Per frame interval (all the physics and firmware between frames).
    physics_us: Vec<f64>,
    radio_us: Vec<f64>,
    detection: DetectionCounts,
    /// Frames the ball was held by [yellow, blue], and free.
    held: [u64; 2],
    free: u64,
    /// Frames both world models' possession (which team, or free) agreed
    /// with the truth; summed over the two teams.
    belief_agrees: u64,
    /// ... believed held (by either team) while it was free in truth.
    belief_held_truth_free: u64,
    goals: Vec<GoalRecord>,
    ball_replaced: u64,
    vision_errors: u64,
}

/// A simulated 2-a-side match driven by two Touchline teams.
pub struct Match {
    config: MatchConfig,
    sim: Simulation,
    detector: Detector,
    geometry: Geometry,
    /// `[yellow, blue]`.
    teams: [TeamController<ChannelLink>; 2],
    frame: u64,
    next_poll_us: u64,
    sub_us: u64,
    end_us: u64,
    rgb: Vec<u8>,
    truth: FrameTruth,
    detections: Detections,
    pending_events: Vec<SimEvent>,
    totals: Totals,
    started: Instant,
    wall: Duration,
    finished: bool,
}

impl Match {
    /// Build the simulator, the detector and both teams.
    pub fn new(config: MatchConfig) -> Result<Self, RunnerError> {
        config.validate()?;
        let half_s = config.duration.as_secs_f64() / config.halves as f64;
        let mut params = SimParams {
            seed: config.seed,
            render: config.render.clone(),
            rules: RulesParams {
                half_length_s: half_s,
                halves: config.halves,
                ball_idle_s: config.ball_idle_s,
                ball_idle_mm: config.ball_idle_mm,
            },
            ..SimParams::default()
        };
        params.radio.packet_loss = config.radio_loss;
        let mut sim = Simulation::new(params).map_err(|e| RunnerError::Config(e.to_string()))?;
        let cal = sim.calibration().clone();
        let detector =
            Detector::new(&cal).map_err(|e| RunnerError::Config(format!("vision: {e}")))?;
        let geometry =
            Geometry::new(&cal).map_err(|e| RunnerError::Config(format!("camera: {e}")))?;
        let make = |team: Team, sim: &Simulation, k: u64| {
            let mut tc = config.team.clone();
            // Each team's back-off RNG differs (and follows the match seed).
            tc.comms.seed = config.seed.wrapping_mul(2).wrapping_add(k);
            TeamController::new(
                team,
                world_side(sim.defends(team)),
                sim.computer_link(team),
                tc,
            )
        };
        let teams = [make(Team::Yellow, &sim, 0)?, make(Team::Blue, &sim, 1)?];
        let pending_events = sim.take_events();
        let sub_us = (sim.physics().control_dt() as f64 * 1e6).round().max(1.0) as u64;
        // The whole duration, on the control grid: the clock runs to it.
        let end_us = (config.duration.as_micros() as u64).div_ceil(sub_us) * sub_us;
        Ok(Match {
            config,
            sim,
            detector,
            geometry,
            teams,
            frame: 0,
            next_poll_us: 0,
            sub_us,
            end_us,
            rgb: Vec::new(),
            truth: FrameTruth::default(),
            detections: Detections::default(),
            pending_events,
            totals: Totals::default(),
            started: Instant::now(),
            wall: Duration::ZERO,
            finished: false,
        })
    }

    pub fn config(&self) -> &MatchConfig {
        &self.config
    }

    pub fn sim(&self) -> &Simulation {
        &self.sim
    }

    /// `[yellow, blue]`.
    pub fn teams(&self) -> &[TeamController<ChannelLink>; 2] {
        &self.teams
    }

    pub fn team(&self, team: Team) -> &TeamController<ChannelLink> {
        &self.teams[team_index(team)]
    }

    /// Frames processed so far.
    pub fn frames(&self) -> u64 {
        self.frame
    }

    /// The last frame (RGB, `render.width x render.height`).
    pub fn frame_rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The last frame's ground truth.
    pub fn truth(&self) -> &FrameTruth {
        &self.truth
    }

    /// What vision saw in the last frame.
    pub fn detections(&self) -> &Detections {
        &self.detections
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Simulated time now.
    pub fn now(&self) -> Duration {
        self.sim.now()
    }

    fn align_up(&self, us: u64) -> u64 {
        us.div_ceil(self.sub_us) * self.sub_us
    }

    /// Time of frame `n`, on the control grid.
    fn frame_time_us(&self, n: u64) -> u64 {
        let t = (n as f64 * 1e6 / self.config.fps).round() as u64;
        self.align_up(t)
    }

    /// Advance to the next camera frame and process it (polls and planner
    /// runs on the way). `None` once the match is over.
    pub fn step_frame(&mut self) -> Option<FrameReport> {
        if self.finished {
            return None;
        }
        let frame_us = self.frame_time_us(self.frame);
        let mut physics_us = 0.0;
        let mut planner_us = 0.0;
        let mut radio_us = 0.0;
        loop {
            let plan_us = self
                .teams
                .iter()
                .map(|t| self.align_up(t.next_plan_time().as_micros() as u64))
                .min()
                .unwrap_or(u64::MAX);
            let now_us = self.sim.now().as_micros() as u64;
            let target = frame_us.min(self.next_poll_us).min(plan_us).max(now_us);
            if target >= self.end_us || self.sim.finished() {
                // Nothing left to do before the end: run the clock to the
                // whole duration (the last sub-steps, the final whistle),
                // not stop at the last event before it.
                if !self.sim.finished() && now_us < self.end_us {
                    self.sim.step(Duration::from_micros(self.end_us - now_us));
                    self.handle_sim_events();
                }
                self.finish();
                return None;
            }
            if target > now_us {
                let t0 = Instant::now();
                self.sim.step(Duration::from_micros(target - now_us));
                physics_us += t0.elapsed().as_secs_f64() * 1e6;
                self.handle_sim_events();
                if self.sim.finished() {
                    self.finish();
                    return None;
                }
            }
            let now = self.sim.now();
            let now_us = now.as_micros() as u64;
            let mut stages = None;
            if now_us >= frame_us {
                stages = Some(self.process_frame(now));
            }
            if now_us >= self.next_poll_us {
                let t0 = Instant::now();
                for t in &mut self.teams {
                    t.poll(now);
                }
                radio_us += t0.elapsed().as_secs_f64() * 1e6;
                let step = self.align_up(self.config.poll_interval.as_micros() as u64);
                self.next_poll_us = now_us + step.max(self.sub_us);
            }
            for t in &mut self.teams {
                if t.next_plan_time() <= now {
                    let t0 = Instant::now();
                    let ran = t.plan_due(now);
                    let us = t0.elapsed().as_secs_f64() * 1e6;
                    let n = ran.iter().filter(|r| **r).count();
                    if n > 0 {
                        planner_us += us;
                        for _ in 0..n {
                            self.totals.planner_us.push(us / n as f64);
                        }
                    }
                }
            }
            if let Some(mut stages) = stages {
                self.totals.physics_us.push(physics_us);
                self.totals.radio_us.push(radio_us);
                stages.insert("physics".into(), physics_us);
                stages.insert("planner".into(), planner_us);
                stages.insert("radio".into(), radio_us);
                self.frame += 1;
                return Some(FrameReport {
                    frame: self.frame - 1,
                    time: now,
                    events: std::mem::take(&mut self.pending_events),
                    stages_us: stages,
                });
            }
        }
    }

    /// Play to the end; `on_frame` sees every frame's report.
    pub fn run(&mut self, mut on_frame: impl FnMut(&Match, &FrameReport)) -> MatchSummary {
        while let Some(r) = self.step_frame() {
            on_frame(self, &r);
        }
        self.summary()
    }

    fn finish(&mut self) {
        if !self.finished {
            self.finished = true;
            self.wall = self.started.elapsed();
            // a last poll: acks already on air are counted
            let now = self.sim.now();
            for t in &mut self.teams {
                t.poll(now);
            }
        }
    }

    fn handle_sim_events(&mut self) {
        let events = self.sim.take_events();
        for e in &events {
            match e {
                SimEvent::KickOff { .. } => {
                    let now = self.sim.now();
                    for i in 0..2 {
                        let team = self.teams[i].team();
                        let side = world_side(self.sim.defends(team));
                        self.teams[i].restart(side, now);
                    }
                }
                SimEvent::Goal {
                    at_ms,
                    scorer,
                    score,
                    ..
                } => self.totals.goals.push(GoalRecord {
                    time_s: *at_ms as f64 / 1000.0,
                    scorer: *scorer,
                    yellow: score[0],
                    blue: score[1],
                }),
                SimEvent::BallReplaced { .. } => self.totals.ball_replaced += 1,
                SimEvent::HalfTime { .. } | SimEvent::FullTime { .. } => {}
            }
        }
        self.pending_events.extend(events);
    }

    fn process_frame(&mut self, now: Duration) -> BTreeMap<String, f64> {
        let mut stages = BTreeMap::new();
        let t0 = Instant::now();
        self.truth = self.sim.render_into(&mut self.rgb);
        let render_us = t0.elapsed().as_secs_f64() * 1e6;
        let (w, h) = (
            self.config.render.width as usize,
            self.config.render.height as usize,
        );
        let t1 = Instant::now();
        self.detections = match self.detector.detect_rgb(w, h, &self.rgb) {
            Ok(d) => d,
            Err(e) => {
                tracing::warn!("vision failed on frame {}: {e}", self.frame);
                self.totals.vision_errors += 1;
                Detections::default()
            }
        };
        let vision_us = t1.elapsed().as_secs_f64() * 1e6;
        let t2 = Instant::now();
        for t in &mut self.teams {
            t.observe(&self.detections, now, Some(&self.geometry));
        }
        let predictor_us = t2.elapsed().as_secs_f64() * 1e6;
        self.totals.render_us.push(render_us);
        self.totals.vision_us.push(vision_us);
        self.totals.predictor_us.push(predictor_us);
        stages.insert("render".into(), render_us);
        stages.insert("vision".into(), vision_us);
        stages.insert("predictor".into(), predictor_us);

        // ground truth: detection rate and possession
        let robots = self.sim.robots();
        let holder = robots
            .iter()
            .find(|r| self.sim.physics().is_holding(r.body))
            .map(|r| r.team);
        // robots whose plate another robot partly hides are not expected
        let hidden = hidden_dot_shares(&self.sim.scene());
        self.totals
            .detection
            .add_frame(&self.truth, &self.detections, holder.is_some(), &hidden);
        match holder {
            Some(t) => self.totals.held[team_index(t)] += 1,
            None => self.totals.free += 1,
        }
        for t in &self.teams {
            let ours = t.team();
            let believed = match t.world().possession() {
                Possession::Free => None,
                Possession::OurAttacker | Possession::OurDefender => Some(ours),
                Possession::TheirAttacker | Possession::TheirDefender => Some(ours.other()),
            };
            if believed == holder {
                self.totals.belief_agrees += 1;
            } else if holder.is_none() {
                self.totals.belief_held_truth_free += 1;
            }
        }
        stages
    }

    /// The match's figures so far (all of them once it has finished).
    pub fn summary(&self) -> MatchSummary {
        let wall = if self.finished {
            self.wall
        } else {
            self.started.elapsed()
        };
        let score = self.sim.score();
        let frames = self.frame;
        let possession = {
            let n = (self.totals.held[0] + self.totals.held[1] + self.totals.free).max(1) as f64;
            PossessionSummary {
                yellow: self.totals.held[0] as f64 / n,
                blue: self.totals.held[1] as f64 / n,
                free: self.totals.free as f64 / n,
                belief_agrees: self.totals.belief_agrees as f64 / (2.0 * n),
                belief_held_truth_free: self.totals.belief_held_truth_free as f64 / (2.0 * n),
            }
        };
        let mut radio = RadioSummary::default();
        let mut round_trips = Vec::new();
        for t in &self.teams {
            let s = t.comms_stats();
            radio.sent += s.sent;
            radio.resent += s.resent;
            radio.acked += s.acked;
            radio.superseded += s.superseded;
            radio.malformed += s.malformed;
            radio.pending += [protocol::DeviceId::ROBOT_1, protocol::DeviceId::ROBOT_2]
                .iter()
                .filter(|d| t.comms().is_pending(**d))
                .count() as u64;
            radio.send_errors += t.planner_stats().iter().map(|p| p.send_errors).sum::<u64>();
            radio.robot_errors += t.radio().robot_errors.values().sum::<u64>();
            round_trips.extend(t.radio().round_trips.iter().map(|d| d.as_secs_f64() * 1e3));
        }
        for team in Team::ALL {
            let c = self.sim.channel(team).borrow().stats();
            radio.lost += c.lines_lost;
            radio.corrupted += c.bytes_corrupted;
        }
        radio.median_round_trip_ms = median(&round_trips);
        let kicks = {
            let mut k = [0u64; 2];
            for r in self.sim.robots() {
                k[team_index(r.team)] += self.sim.physics().kicks(r.body) as u64;
            }
            k
        };
        let planner_counts = |t: &TeamController<ChannelLink>| TeamPlannerCounts {
            attacker: PlannerCounts::from(t.planner(Player::Attacker).stats()),
            defender: PlannerCounts::from(t.planner(Player::Defender).stats()),
        };
        let d = &self.totals.detection;
        MatchSummary {
            seed: self.config.seed,
            score: crate::stats::ScoreSummary {
                yellow: score[0],
                blue: score[1],
            },
            goals: self.totals.goals.clone(),
            sim_seconds: self.sim.now().as_secs_f64(),
            wall_seconds: wall.as_secs_f64(),
            frames,
            fps: self.config.fps,
            vision: VisionSummary {
                median_us: median(&self.totals.vision_us),
                detection_rate: d.rate(),
                robot_detection_rate: d.robot_rate(),
                all_robot_detection_rate: d.all_robot_rate(),
                robots_hidden: d.robots_hidden,
                ball_detection_rate: d.ball_rate(),
                clear_ball_detection_rate: d.clear_ball_rate(),
                false_robots: d.false_robots,
                false_balls: d.false_balls,
                mean_robot_error_mm: d.mean_robot_error(),
                errors: self.totals.vision_errors,
            },
            stages_us: StageTimes {
                render: median(&self.totals.render_us),
                vision: median(&self.totals.vision_us),
                predictor: median(&self.totals.predictor_us),
                planner: median(&self.totals.planner_us),
                physics: median(&self.totals.physics_us),
                radio: median(&self.totals.radio_us),
            },
            radio,
            possession,
            kicks: crate::stats::ScoreSummary {
                yellow: kicks[0] as u32,
                blue: kicks[1] as u32,
            },
            ball_replaced: self.totals.ball_replaced,
            planner: BTreeMap::from([
                ("yellow".to_string(), planner_counts(&self.teams[0])),
                ("blue".to_string(), planner_counts(&self.teams[1])),
            ]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn play(duration: Duration) -> (Match, MatchSummary) {
        let mut game = Match::new(MatchConfig {
            duration,
            ..MatchConfig::default()
        })
        .expect("valid config");
        let summary = game.run(|_, _| {});
        (game, summary)
    }

    #[test]
    fn the_clock_runs_to_the_whole_duration() {
        // 2 ms control grid: 0.5 s is on it; the last frame is at 0.4667 s
        // and the last poll at 0.496 s, yet the clock reaches 0.5 s and the
        // simulator blows the final whistle.
        let (game, s) = play(Duration::from_millis(500));
        assert_eq!(s.sim_seconds, 0.5);
        assert_eq!(game.now(), Duration::from_millis(500));
        assert!(game.sim().finished(), "no final whistle");
        assert_eq!(s.frames, 15, "no frame at the end time itself");
        // off the grid: up to the next grid point, never short of it
        let (_, s) = play(Duration::from_micros(300_100));
        assert_eq!(s.sim_seconds, 0.302);
    }
}
