//! `web::TickInfo` for one frame: what the live view and the replay viewer
//! show (detections, both teams' world models with their planners'
//! decisions, the ball and its predicted path, score, clock, stage times).

use std::collections::BTreeMap;
use std::time::Duration;

use comms::Link;
use sim::SimEvent;
use vision::{Detections, Team};
use web::{BallState, Clock, RobotState, Score, Stats, TickInfo};
use world::{BallStatus, Player, TrackStatus, World};

use crate::sim_match::{FrameReport, Match};
use crate::team::{TeamController, device_of};

/// Seconds ahead of the ball's predicted path points (constant velocity,
/// as the predictor models it).
pub const PREDICTION_STEPS_S: [f64; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];

/// The robots of `team` as `team`'s own world model sees them, with the
/// planners' last goal, action and program.
pub fn our_robots<L: Link>(t: &TeamController<L>) -> Vec<RobotState> {
    let w = t.world();
    let mut out = Vec::new();
    for player in [Player::Attacker, Player::Defender] {
        let id = w.our(player);
        let Some(r) = w.robot(id) else { continue };
        let d = t.last_decision(player);
        out.push(RobotState {
            id: (device_of(id.role).as_byte() as char).to_string(),
            team: id.team,
            role: id.role,
            pitch_mm: [r.pos.x, r.pos.y],
            heading_deg: r.heading.to_degrees().rem_euclid(360.0),
            velocity_mm_s: Some([r.vel.x, r.vel.y]),
            lost: matches!(r.status, TrackStatus::Missing { .. }),
            ours: true,
            goal: d.and_then(|d| d.goal.clone()),
            action: d.and_then(|d| d.action.clone()),
            program: t.last_program(player).map(str::to_string),
            px: None,
            heading_px_deg: None,
        });
    }
    out
}

/// The ball as `world` sees it, with its predicted path.
pub fn ball_state(world: &World) -> Option<BallState> {
    let b = world.ball()?;
    let predicted_mm = PREDICTION_STEPS_S
        .iter()
        .map(|s| world.inside_walls(b.pos + b.vel * *s))
        .map(|p| [p.x, p.y])
        .collect();
    Some(BallState {
        pitch_mm: [b.pos.x, b.pos.y],
        velocity_mm_s: Some([b.vel.x, b.vel.y]),
        predicted_mm,
        held: matches!(b.status, BallStatus::Held { .. }),
        lost: matches!(
            b.status,
            BallStatus::Tracked {
                track: TrackStatus::Missing { .. }
            }
        ),
        px: None,
        predicted_px: Vec::new(),
    })
}

/// One line of an event, as the viewer shows it.
pub fn event_text(e: &SimEvent) -> String {
    match e {
        SimEvent::KickOff { .. } => "kick-off".into(),
        SimEvent::Goal { scorer, score, .. } => {
            format!("goal: {} ({}-{})", scorer.name(), score[0], score[1])
        }
        SimEvent::BallReplaced { to, .. } => {
            format!("ball re-placed at ({:.0}, {:.0}) mm", to[0], to[1])
        }
        SimEvent::HalfTime { .. } => "half-time".into(),
        SimEvent::FullTime { score, .. } => format!("full time ({}-{})", score[0], score[1]),
    }
}

/// Pieces of a tick that do not depend on where the frames come from.
pub struct TickParts<'a> {
    pub frame: u64,
    pub time: Duration,
    pub size: [u32; 2],
    pub pitch_size_mm: [f64; 2],
    pub score: [u32; 2],
    pub clock: Option<Clock>,
    pub detections: &'a Detections,
    pub robots: Vec<RobotState>,
    pub ball: Option<BallState>,
    pub fps: f64,
    pub stages_us: BTreeMap<String, f64>,
    pub events: Vec<String>,
}

impl TickParts<'_> {
    pub fn into_tick(self) -> TickInfo {
        TickInfo {
            frame: self.frame,
            time_ms: self.time.as_secs_f64() * 1e3,
            width: self.size[0],
            height: self.size[1],
            pitch_size_mm: Some(self.pitch_size_mm),
            has_image: false,
            image: None,
            score: Score {
                yellow: self.score[0],
                blue: self.score[1],
            },
            clock: self.clock,
            detections: self.detections.clone(),
            robots: self.robots,
            ball: self.ball,
            stats: Stats {
                fps: Some(self.fps),
                display_fps: None,
                stages_us: self.stages_us,
            },
            events: self.events,
        }
    }
}

/// The tick of the frame `report` describes (call right after
/// [`Match::step_frame`] returned it).
pub fn tick_info(game: &Match, report: &FrameReport) -> TickInfo {
    let cfg = game.config();
    let mut robots = Vec::new();
    for t in game.teams() {
        robots.extend(our_robots(t));
    }
    let sim = game.sim();
    let half_s = cfg.duration.as_secs_f64() / cfg.halves as f64;
    let half = ((report.time.as_secs_f64() / half_s).floor() as u32).min(cfg.halves - 1) + 1;
    TickParts {
        frame: report.frame,
        time: report.time,
        size: [cfg.render.width, cfg.render.height],
        pitch_size_mm: sim.calibration().pitch.size_mm,
        score: sim.score(),
        clock: Some(Clock {
            elapsed_s: report.time.as_secs_f64(),
            duration_s: Some(cfg.duration.as_secs_f64()),
            half: (cfg.halves > 1).then_some(half.min(255) as u8),
        }),
        detections: game.detections(),
        robots,
        // Both teams see the same ball; show yellow's estimate.
        ball: ball_state(game.team(Team::Yellow).world()),
        fps: cfg.fps,
        stages_us: report.stages_us.clone(),
        events: report.events.iter().map(event_text).collect(),
    }
    .into_tick()
}
