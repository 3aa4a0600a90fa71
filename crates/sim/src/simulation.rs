//! The whole simulated match: physics, four robots running the real
//! firmware, two radio channels, the camera, and the rules (kick-off, goals,
//! idle ball, match clock).

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

use comms::{Channel, ChannelLink, EndpointId, RadioParams};
use serde::{Deserialize, Serialize};
use vision::{Role, Team};

use crate::physics::{Physics, PhysicsParams, Pose2d};
use crate::pitch::{self, Side};
use crate::render::{RenderParams, Renderer, Rgb};
use crate::robot::SimRobot;
use crate::scene::{FrameTruth, Scene, SceneRobot, dist};

/// Match rules. Every field documents its default and effect.
#[derive(Clone, Debug, PartialEq)]
pub struct RulesParams {
    /// Length of each half, seconds of simulated time. Default `300`.
    pub half_length_s: f64,
    /// Number of halves. Default `2`; teams change ends at half-time.
    pub halves: u32,
    /// A ball that has moved less than `ball_idle_mm` for this long is
    /// re-placed at the free neutral spot nearest to it. Default `10` s;
    /// 0 disables re-placing.
    pub ball_idle_s: f64,
    /// See `ball_idle_s`. Default `20` mm.
    pub ball_idle_mm: f64,
}

impl Default for RulesParams {
    fn default() -> Self {
        RulesParams {
            half_length_s: 300.0,
            halves: 2,
            ball_idle_s: 10.0,
            ball_idle_mm: 20.0,
        }
    }
}

/// Simulation parameters. Every field documents its default and effect.
#[derive(Clone, Debug, PartialEq)]
pub struct SimParams {
    /// Master seed: robot slip, encoder noise, radio faults, camera noise
    /// and carpet all derive from it. Default `0`.
    pub seed: u64,
    /// The robots on the pitch. Default: all four (both teams, both roles).
    pub robots: Vec<(Team, Role)>,
    pub physics: PhysicsParams,
    /// The camera. Its `seed` is replaced by one derived from `seed`.
    pub render: RenderParams,
    /// Both teams' radio channels (computer = endpoint 0, pink robot 1,
    /// green robot 2). `seed` is replaced by one derived from `seed` per team.
    pub radio: RadioParams,
    pub rules: RulesParams,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            seed: 0,
            robots: Team::ALL
                .into_iter()
                .flat_map(|t| Role::ALL.into_iter().map(move |r| (t, r)))
                .collect(),
            physics: PhysicsParams::default(),
            render: RenderParams::default(),
            radio: RadioParams::default(),
            rules: RulesParams::default(),
        }
    }
}

/// Something that happened in the match.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SimEvent {
    /// Robots and ball put at their kick-off places.
    KickOff {
        at_ms: u64,
    },
    /// `scorer` scored; `score` is [yellow, blue] after the goal.
    Goal {
        at_ms: u64,
        scorer: Team,
        goal: Side,
        score: [u32; 2],
    },
    /// The idle ball was moved from `from` to `to` (pitch mm).
    BallReplaced {
        at_ms: u64,
        from: [f64; 2],
        to: [f64; 2],
    },
    HalfTime {
        at_ms: u64,
    },
    FullTime {
        at_ms: u64,
        score: [u32; 2],
    },
}

/// Error building a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("invalid simulation parameters: {0}")]
    Invalid(String),
}

/// A simulated match. Single-threaded; time only moves in [`Simulation::step`].
pub struct Simulation {
    params: SimParams,
    physics: Physics,
    robots: Vec<SimRobot>,
    channels: [Rc<RefCell<Channel>>; 2],
    renderer: Renderer,
    /// Simulated time, microseconds.
    now_us: u64,
    /// Control sub-steps done since the last body step.
    substep: u32,
    /// Time passed to `step` not simulated yet (less than a sub-step).
    pending_us: u64,
    score: [u32; 2],
    half: u32,
    finished: bool,
    events: Vec<SimEvent>,
    idle_anchor: [f64; 2],
    idle_since_us: u64,
    scene: Scene,
}

fn team_index(t: Team) -> usize {
    match t {
        Team::Yellow => 0,
        Team::Blue => 1,
    }
}

fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Simulation {
    pub fn new(params: SimParams) -> Result<Self, SimError> {
        let bad = SimError::Invalid;
        let mut seen = Vec::new();
        for r in &params.robots {
            if seen.contains(r) {
                return Err(bad(format!(
                    "robot {} {} listed twice",
                    r.0.name(),
                    r.1.name()
                )));
            }
            seen.push(*r);
        }
        let rules = &params.rules;
        if !(rules.half_length_s.is_finite() && rules.half_length_s > 0.0) {
            return Err(bad(format!(
                "rules.half_length_s = {} must be positive",
                rules.half_length_s
            )));
        }
        if rules.halves == 0 {
            return Err(bad("rules.halves must be at least 1".into()));
        }
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !ok(rules.ball_idle_s) || !ok(rules.ball_idle_mm) {
            return Err(bad("rules.ball_idle_s and ball_idle_mm must be >= 0".into()));
        }
        params
            .radio
            .validate()
            .map_err(|e| bad(format!("radio: {e}")))?;
        let mut physics = Physics::new(params.physics.clone(), mix(params.seed, 1)).map_err(bad)?;
        let renderer = Renderer::new(RenderParams {
            seed: mix(params.seed, 2),
            ..params.render.clone()
        })
        .map_err(bad)?;
        let channels = [3u64, 4].map(|k| {
            Rc::new(RefCell::new(Channel::new(
                RadioParams {
                    seed: mix(params.seed, k),
                    ..params.radio
                },
                3,
            )))
        });
        let mut robots = Vec::new();
        for &(team, role) in &params.robots {
            let body = physics.add_robot(Pose2d {
                mm: pitch::CENTRE_MM,
                heading: 0.0,
            });
            let ch = channels[team_index(team)].clone();
            robots.push(SimRobot::new(team, role, body, ch, &physics));
        }
        let mut sim = Simulation {
            params,
            physics,
            robots,
            channels,
            renderer,
            now_us: 0,
            substep: 0,
            pending_us: 0,
            score: [0, 0],
            half: 0,
            finished: false,
            events: Vec::new(),
            idle_anchor: pitch::CENTRE_MM,
            idle_since_us: 0,
            scene: Scene::default(),
        };
        sim.kick_off();
        Ok(sim)
    }

    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Simulated time since the start.
    pub fn now(&self) -> Duration {
        Duration::from_micros(self.now_us)
    }

    /// [yellow, blue].
    pub fn score(&self) -> [u32; 2] {
        self.score
    }

    /// Current half, 0-based.
    pub fn half(&self) -> u32 {
        self.half
    }

    /// Time left in the current half.
    pub fn clock_remaining(&self) -> Duration {
        let half_us = (self.params.rules.half_length_s * 1e6) as u64;
        let end = half_us * (self.half as u64 + 1);
        Duration::from_micros(end.saturating_sub(self.now_us))
    }

    /// The match is over (the physics stops; `step` does nothing).
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Take the events since the last call.
    pub fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }

    /// The goal `team` defends now: yellow the left one in the first half.
    pub fn defends(&self, team: Team) -> Side {
        let left = (team == Team::Yellow) == (self.half % 2 == 0);
        if left { Side::Left } else { Side::Right }
    }

    /// The team's radio channel (the computer is endpoint 0).
    pub fn channel(&self, team: Team) -> &Rc<RefCell<Channel>> {
        &self.channels[team_index(team)]
    }

    /// A `comms::Link` for the team's computer (endpoint 0 of its channel);
    /// pass it simulated time ([`Simulation::now`]).
    pub fn computer_link(&self, team: Team) -> ChannelLink {
        ChannelLink::new(self.channel(team).clone(), EndpointId(0))
    }

    pub fn physics(&self) -> &Physics {
        &self.physics
    }

    /// Direct access (tests, scenario set-up).
    pub fn physics_mut(&mut self) -> &mut Physics {
        &mut self.physics
    }

    pub fn robots(&self) -> &[SimRobot] {
        &self.robots
    }

    /// Index of the robot `(team, role)` in [`Simulation::robots`].
    pub fn robot_index(&self, team: Team, role: Role) -> Option<usize> {
        self.robots
            .iter()
            .position(|r| r.team == team && r.role == role)
    }

    /// Pose of robot `(team, role)`.
    pub fn robot_pose(&self, team: Team, role: Role) -> Option<Pose2d> {
        self.robot_index(team, role)
            .map(|i| self.physics.robot_pose(self.robots[i].body))
    }

    /// Kick-off place of a robot: the pink (attacker) 250 mm from the
    /// centre spot in its own half, the green (defender) in front of its goal.
    pub fn kick_off_pose(&self, team: Team, role: Role) -> Pose2d {
        let (sign, heading) = match self.defends(team) {
            Side::Left => (-1.0, 0.0),
            Side::Right => (1.0, std::f64::consts::PI),
        };
        let dx = match role {
            Role::Pink => 250.0,
            Role::Green => 1100.0,
        };
        Pose2d {
            mm: [pitch::CENTRE_MM[0] + sign * dx, pitch::CENTRE_MM[1]],
            heading,
        }
    }

    /// Put robots and ball at their kick-off places.
    pub fn kick_off(&mut self) {
        for i in 0..self.robots.len() {
            let (team, role, body) = (
                self.robots[i].team,
                self.robots[i].role,
                self.robots[i].body,
            );
            let pose = self.kick_off_pose(team, role);
            self.physics.place_robot(body, pose);
        }
        self.physics.place_ball(pitch::CENTRE_MM, [0.0, 0.0]);
        self.idle_anchor = pitch::CENTRE_MM;
        self.idle_since_us = self.now_us;
        self.events.push(SimEvent::KickOff {
            at_ms: self.now_us / 1000,
        });
    }

    /// Advance simulated time by `dt`, in control sub-steps of
    /// `physics.dt / control_substeps` (2 ms by default). A remainder shorter
    /// than a sub-step is carried over to the next call, so calls of 33.3 ms
    /// keep pace with a 30 fps clock on average.
    pub fn step(&mut self, dt: Duration) {
        let sub_us = (self.physics.control_dt() as f64 * 1e6).round().max(1.0) as u64;
        self.pending_us += dt.as_micros() as u64;
        while self.pending_us >= sub_us && !self.finished {
            self.pending_us -= sub_us;
            self.substep_once(sub_us);
        }
        if self.finished {
            self.pending_us = 0;
        }
    }

    fn substep_once(&mut self, sub_us: u64) {
        self.now_us += sub_us;
        let now = Duration::from_micros(self.now_us);
        for r in &mut self.robots {
            r.tick(&mut self.physics, now);
        }
        let cdt = self.physics.control_dt();
        self.physics.control_step(cdt);
        self.substep += 1;
        if self.substep >= self.params.physics.control_substeps {
            self.substep = 0;
            self.physics.body_step();
            self.apply_rules();
        }
    }

    fn apply_rules(&mut self) {
        let at_ms = self.now_us / 1000;
        let ball = self.physics.ball_mm();
        let r = self.params.physics.ball_radius_mm as f64;
        if let Some(goal) = pitch::in_goal(ball, r) {
            let scorer = if self.defends(Team::Yellow) == goal {
                Team::Blue
            } else {
                Team::Yellow
            };
            self.score[team_index(scorer)] += 1;
            self.events.push(SimEvent::Goal {
                at_ms,
                scorer,
                goal,
                score: self.score,
            });
            self.kick_off();
            return;
        }
        // a ball that got out of the walls (it should not) goes back at once
        let r_out = 2.0 * r;
        let inside = ball[0] > -pitch::GOAL_DEPTH_MM - r_out
            && ball[0] < pitch::LENGTH_MM + pitch::GOAL_DEPTH_MM + r_out
            && ball[1] > -r_out
            && ball[1] < pitch::WIDTH_MM + r_out;
        // (NaN compares false, so a non-finite ball is "outside" too)
        if !inside {
            let to = self.free_neutral_spot(pitch::CENTRE_MM);
            self.physics.place_ball(to, [0.0, 0.0]);
            self.events.push(SimEvent::BallReplaced {
                at_ms,
                from: ball,
                to,
            });
            self.idle_anchor = to;
            self.idle_since_us = self.now_us;
            return;
        }
        // idle ball
        let rules = &self.params.rules;
        if dist(ball, self.idle_anchor) > rules.ball_idle_mm {
            self.idle_anchor = ball;
            self.idle_since_us = self.now_us;
        } else if rules.ball_idle_s > 0.0
            && (self.now_us - self.idle_since_us) as f64 >= rules.ball_idle_s * 1e6
        {
            let to = self.free_neutral_spot(ball);
            let held = (0..self.robots.len()).any(|i| self.physics.is_holding(self.robots[i].body));
            if !held {
                self.physics.place_ball(to, [0.0, 0.0]);
                self.events.push(SimEvent::BallReplaced {
                    at_ms,
                    from: ball,
                    to,
                });
                self.idle_anchor = to;
            }
            self.idle_since_us = self.now_us;
        }
        // clock
        let half_us = (self.params.rules.half_length_s * 1e6) as u64;
        if self.now_us >= half_us * (self.half as u64 + 1) {
            self.half += 1;
            if self.half >= self.params.rules.halves {
                self.finished = true;
                self.events.push(SimEvent::FullTime {
                    at_ms,
                    score: self.score,
                });
            } else {
                self.events.push(SimEvent::HalfTime { at_ms });
                self.kick_off();
            }
        }
    }

    /// The neutral spot (centre, or one of the four quarter points) nearest
    /// to `p` with no robot within 250 mm.
    fn free_neutral_spot(&self, p: [f64; 2]) -> [f64; 2] {
        let (l, w) = (pitch::LENGTH_MM, pitch::WIDTH_MM);
        let spots = [
            pitch::CENTRE_MM,
            [l * 0.25, w * 0.25],
            [l * 0.25, w * 0.75],
            [l * 0.75, w * 0.25],
            [l * 0.75, w * 0.75],
        ];
        let free = |s: &[f64; 2]| {
            self.robots
                .iter()
                .all(|r| dist(self.physics.robot_pose(r.body).mm, *s) > 250.0)
        };
        spots
            .iter()
            .filter(|s| free(s))
            .min_by(|a, b| dist(**a, p).total_cmp(&dist(**b, p)))
            .copied()
            .unwrap_or(pitch::CENTRE_MM)
    }

    /// What the camera sees now.
    pub fn scene(&self) -> Scene {
        let mut s = Scene::default();
        self.fill_scene(&mut s);
        s
    }

    fn fill_scene(&self, s: &mut Scene) {
        s.robots.clear();
        for r in &self.robots {
            let pose = self.physics.robot_pose(r.body);
            s.robots.push(SceneRobot {
                team: r.team,
                role: r.role,
                mm: pose.mm,
                heading: pose.heading,
                grabber_opening: self.physics.grabber_opening(r.body),
            });
        }
        let b = self.physics.ball_mm();
        // a ball in a goal pocket is still seen (the camera sees the goals)
        s.ball = Some(b);
    }

    /// Render the camera frame now into `out` and return its ground truth.
    pub fn render_into(&mut self, out: &mut Rgb) -> FrameTruth {
        let mut scene = std::mem::take(&mut self.scene);
        self.fill_scene(&mut scene);
        let t = self.renderer.render_into(&scene, out);
        self.scene = scene;
        t
    }

    /// The camera's calibration (write it for vision).
    pub fn calibration(&self) -> &vision::Calibration {
        self.renderer.calibration()
    }

    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }
}
