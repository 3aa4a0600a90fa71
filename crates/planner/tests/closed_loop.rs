//! Closed-loop checks of world + predictor + planner against a small
//! kinematic stand-in for the pitch (not the simulator crate): robots turn
//! at 180 deg/s and drive at 600 mm/s executing the programs sent to them,
//! the ball rolls with friction and bounces off the walls, and "vision"
//! reports noisy positions 100 ms late, hiding a held ball. The question
//! these tests answer: do the goals and actions converge (no dithering,
//! no dead ends) from varied starts?

use std::collections::VecDeque;
use std::f64::consts::PI;
use std::time::Duration;

use planner::{Comms, Planner, PlannerParams, SendError};
use protocol::{DeviceId, Instruction, Program};
use world::{
    Measurement, ObjectId, Player, RobotId, Side, Team, Vec2, World, WorldParams, wrap_angle,
};

const STEP: Duration = Duration::from_millis(10);
const FRAME_EVERY: u32 = 4; // 40 ms: 25 frames per second
const VISION_DELAY_FRAMES: usize = 2; // 80 ms old when it reaches the world (+ up to 40 ms)

struct Bot {
    id: RobotId,
    pos: Vec2,
    heading: f64,
    program: VecDeque<Instruction>,
    /// Remaining of the current instruction: degrees, mm or ms.
    remaining: Option<(Instruction, f64)>,
    open: bool,
    holding: bool,
}

impl Bot {
    fn new(id: RobotId, pos: Vec2, heading: f64) -> Self {
        Bot {
            id,
            pos,
            heading,
            program: VecDeque::new(),
            remaining: None,
            open: false,
            holding: false,
        }
    }

    fn hold_point(&self) -> Vec2 {
        self.pos + Vec2::from_heading(self.heading) * 77.0
    }

    fn in_catch_area(&self, p: Vec2) -> bool {
        let b = p.to_body(self.pos, self.heading);
        (45.0..=110.0).contains(&b.x) && b.y.abs() <= 55.0
    }
}

struct Ball {
    pos: Vec2,
    vel: Vec2,
}

struct Pitch {
    bots: Vec<Bot>,
    ball: Ball,
    goals: Vec<(Side, Duration)>,
}

impl Pitch {
    fn bot(&mut self, id: RobotId) -> &mut Bot {
        self.bots.iter_mut().find(|b| b.id == id).unwrap()
    }

    fn step(&mut self, now: Duration) {
        let dt = STEP.as_secs_f64();
        for i in 0..self.bots.len() {
            let ball_pos = self.ball.pos;
            let b = &mut self.bots[i];
            if b.remaining.is_none() {
                if let Some(next) = b.program.pop_front() {
                    let amount = match next {
                        Instruction::Spin(m) => f64::from(m) / 60.0,
                        Instruction::Move(mm) => f64::from(mm),
                        Instruction::Wait(ms) | Instruction::Brake(ms) => f64::from(ms),
                        _ => 0.0,
                    };
                    b.remaining = Some((next, amount));
                }
            }
            let Some((ins, left)) = b.remaining else {
                continue;
            };
            let mut kicked = None;
            let left = match ins {
                Instruction::Spin(_) => {
                    let d = (180.0 * dt).min(left.abs()) * left.signum();
                    b.heading = wrap_angle(b.heading - d.to_radians());
                    left - d
                }
                Instruction::Move(_) => {
                    let d = (600.0 * dt).min(left.abs()) * left.signum();
                    let p = b.pos + Vec2::from_heading(b.heading) * d;
                    b.pos = Vec2::new(p.x.clamp(90.0, 2910.0), p.y.clamp(90.0, 2110.0));
                    left - d
                }
                Instruction::Wait(_) | Instruction::Brake(_) => left - 1000.0 * dt,
                Instruction::OpenGrabbers => {
                    b.open = true;
                    b.holding = false;
                    0.0
                }
                Instruction::CloseGrabbers => {
                    b.open = false;
                    b.holding = b.in_catch_area(ball_pos);
                    0.0
                }
                Instruction::Kick(ms) => {
                    if b.holding || b.in_catch_area(ball_pos) {
                        kicked = Some(Vec2::from_heading(b.heading) * (6.0 * f64::from(ms)));
                    }
                    b.holding = false;
                    b.open = true;
                    0.0
                }
                _ => 0.0,
            };
            b.remaining = (left.abs() > 1e-9).then_some((ins, left));
            if let Some(v) = kicked {
                self.ball.pos = self.bots[i].hold_point() + v * 0.01;
                self.ball.vel = v;
            }
        }
        // The ball: held, or rolling with friction, pushed by robot bodies.
        if let Some(h) = self.bots.iter().find(|b| b.holding) {
            self.ball.pos = h.hold_point();
            self.ball.vel = Vec2::ZERO;
        } else {
            let speed = self.ball.vel.length();
            if speed > 0.0 {
                let slowed = (speed - 300.0 * dt).max(0.0);
                self.ball.vel = self.ball.vel * (slowed / speed);
            }
            self.ball.pos = self.ball.pos + self.ball.vel * dt;
            for b in &self.bots {
                let d = self.ball.pos - b.pos;
                let dist = d.length();
                let open_front = b.open && b.in_catch_area(self.ball.pos);
                if dist < 114.5 && dist > 0.0 && !open_front {
                    self.ball.pos = b.pos + d * (114.5 / dist);
                    let n = d * (1.0 / dist);
                    let vn = self.ball.vel.dot(n);
                    if vn < 0.0 {
                        self.ball.vel = self.ball.vel - n * (2.0 * vn);
                    }
                }
            }
            let p = self.ball.pos;
            let in_mouth = (p.y - 1100.0).abs() < 300.0;
            // The ball's edge reaching the goal line inside the mouth: in.
            if in_mouth && (p.x <= 24.5 || p.x >= 2975.5) {
                let side = if p.x <= 24.5 { Side::Left } else { Side::Right };
                self.goals.push((side, now));
                self.ball = Ball {
                    pos: Vec2::new(1500.0, 1100.0),
                    vel: Vec2::ZERO,
                };
                return;
            }
            if p.x < 24.5 || p.x > 2975.5 {
                self.ball.vel.x = -self.ball.vel.x;
                self.ball.pos.x = p.x.clamp(24.5, 2975.5);
            }
            if p.y < 24.5 || p.y > 2175.5 {
                self.ball.vel.y = -self.ball.vel.y;
                self.ball.pos.y = p.y.clamp(24.5, 2175.5);
            }
        }
    }

    /// What the camera sees now (deterministic pseudo-noise).
    fn observe(&self, k: u64) -> Vec<(ObjectId, Measurement)> {
        let noise = |i: u64| {
            let x = (k.wrapping_mul(2654435761).wrapping_add(i * 40503)) % 1000;
            (x as f64 / 1000.0 - 0.5) * 8.0
        };
        let mut out: Vec<(ObjectId, Measurement)> = self
            .bots
            .iter()
            .enumerate()
            .map(|(i, b)| {
                (
                    ObjectId::Robot(b.id),
                    Measurement {
                        pos: b.pos + Vec2::new(noise(3 * i as u64), noise(3 * i as u64 + 1)),
                        heading: Some(b.heading + noise(3 * i as u64 + 2) * 0.005),
                    },
                )
            })
            .collect();
        if !self.bots.iter().any(|b| b.holding) {
            out.push((
                ObjectId::Ball,
                Measurement {
                    pos: self.ball.pos + Vec2::new(noise(20), noise(21)),
                    heading: None,
                },
            ));
        }
        out
    }
}

/// Ideal radio: programs reach the robot at once.
struct Radio<'a> {
    pitch: &'a mut Pitch,
    id: RobotId,
    sent: &'a mut u32,
}

impl Comms for Radio<'_> {
    fn send(&mut self, _robot: DeviceId, program: &Program) -> Result<(), SendError> {
        let b = self.pitch.bot(self.id);
        b.program = program.instructions().iter().copied().collect();
        b.remaining = None;
        *self.sent += 1;
        Ok(())
    }
}

struct Team1 {
    world: World,
    planners: Vec<(Planner, Duration)>,
}

fn team(team: Team, side: Side, players: &[Player]) -> Team1 {
    let world = World::new(WorldParams::default(), team, side);
    let planners = players
        .iter()
        .map(|p| {
            let dev = match p {
                Player::Attacker => DeviceId::ROBOT_2,
                Player::Defender => DeviceId::ROBOT_1,
            };
            let planner = match p {
                Player::Attacker => Planner::attacker(dev, PlannerParams::default()),
                Player::Defender => Planner::defender(dev, PlannerParams::default()),
            };
            (planner, Duration::ZERO)
        })
        .collect();
    Team1 { world, planners }
}

/// Run for `limit`; returns the goals and the number of programs sent.
fn play(pitch: &mut Pitch, teams: &mut [Team1], limit: Duration) -> u32 {
    let mut frames: VecDeque<(Duration, Vec<(ObjectId, Measurement)>)> = VecDeque::new();
    let mut sent = 0;
    let mut k = 0u64;
    let mut now = Duration::ZERO;
    let mut i = 0u32;
    while now < limit {
        if i % FRAME_EVERY == 0 {
            frames.push_back((now, pitch.observe(k)));
            k += 1;
            if frames.len() > VISION_DELAY_FRAMES {
                let (taken, ms) = frames.pop_front().unwrap();
                for t in teams.iter_mut() {
                    t.world.update_measurements(&ms, taken);
                    for (planner, next) in &mut t.planners {
                        if now >= *next {
                            let id = t.world.our(planner.player());
                            let mut radio = Radio {
                                pitch,
                                id,
                                sent: &mut sent,
                            };
                            *next = now + planner.plan_and_act(&mut t.world, &mut radio);
                        }
                    }
                }
            }
        }
        pitch.step(now);
        if !pitch.goals.is_empty() {
            break;
        }
        now += STEP;
        i += 1;
    }
    sent
}

fn yellow(role: world::Role) -> RobotId {
    RobotId {
        team: Team::Yellow,
        role,
    }
}
fn blue(role: world::Role) -> RobotId {
    RobotId {
        team: Team::Blue,
        role,
    }
}

#[test]
fn lone_attacker_scores_from_varied_starts() {
    let starts = [
        (Vec2::new(400.0, 400.0), 0.0, Vec2::new(1500.0, 1100.0)),
        (Vec2::new(2500.0, 1900.0), PI, Vec2::new(800.0, 300.0)),
        (
            Vec2::new(1500.0, 200.0),
            -PI / 2.0,
            Vec2::new(2300.0, 1800.0),
        ),
        (
            Vec2::new(2800.0, 1100.0),
            PI / 2.0,
            Vec2::new(2600.0, 400.0),
        ),
        (Vec2::new(300.0, 1800.0), 2.0, Vec2::new(200.0, 200.0)),
    ];
    for (n, (pos, heading, ball)) in starts.into_iter().enumerate() {
        let mut pitch = Pitch {
            bots: vec![Bot::new(yellow(world::Role::Pink), pos, heading)],
            ball: Ball {
                pos: ball,
                vel: Vec2::ZERO,
            },
            goals: Vec::new(),
        };
        let mut teams = [team(Team::Yellow, Side::Left, &[Player::Attacker])];
        let sent = play(&mut pitch, &mut teams, Duration::from_secs(40));
        let stats = teams[0].planners[0].0.stats();
        eprintln!("start {n}: goals {:?}, {sent} programs", pitch.goals);
        assert_eq!(
            pitch.goals.first().map(|g| g.0),
            Some(Side::Right),
            "start {n}: no goal in 40 s; {sent} programs, {stats:?}"
        );
    }
}

#[test]
fn attacker_scores_past_a_standing_goalkeeper() {
    let mut pitch = Pitch {
        bots: vec![
            Bot::new(yellow(world::Role::Pink), Vec2::new(600.0, 1100.0), 0.0),
            Bot::new(blue(world::Role::Green), Vec2::new(2850.0, 1100.0), PI),
        ],
        ball: Ball {
            pos: Vec2::new(1500.0, 1100.0),
            vel: Vec2::ZERO,
        },
        goals: Vec::new(),
    };
    let mut teams = [team(Team::Yellow, Side::Left, &[Player::Attacker])];
    play(&mut pitch, &mut teams, Duration::from_secs(40));
    let stats = teams[0].planners[0].0.stats();
    assert_eq!(
        pitch.goals.first().map(|g| g.0),
        Some(Side::Right),
        "{stats:?}"
    );
}

#[test]
fn defender_keeps_a_lone_attacker_out_longer_than_no_defender() {
    // Blue attacks the left goal. Without a yellow defender it scores; with
    // one, it takes longer or does not score in the time.
    let setup = |with_defender: bool| {
        let mut bots = vec![Bot::new(
            blue(world::Role::Pink),
            Vec2::new(2400.0, 1100.0),
            PI,
        )];
        if with_defender {
            bots.push(Bot::new(
                yellow(world::Role::Green),
                Vec2::new(250.0, 1100.0),
                0.0,
            ));
        }
        Pitch {
            bots,
            ball: Ball {
                pos: Vec2::new(1300.0, 900.0),
                vel: Vec2::ZERO,
            },
            goals: Vec::new(),
        }
    };
    let limit = Duration::from_secs(60);
    let mut open = setup(false);
    let mut blue_team = [team(Team::Blue, Side::Right, &[Player::Attacker])];
    play(&mut open, &mut blue_team, limit);
    let open_time = open
        .goals
        .first()
        .map(|g| g.1)
        .expect("scores without a defender");

    let mut guarded = setup(true);
    let mut teams = [
        team(Team::Blue, Side::Right, &[Player::Attacker]),
        team(Team::Yellow, Side::Left, &[Player::Defender]),
    ];
    play(&mut guarded, &mut teams, limit);
    let guarded_time = guarded.goals.first().map(|g| g.1).unwrap_or(limit);
    let defender_stats = teams[1].planners[0].0.stats();
    eprintln!(
        "open {open_time:?}, guarded {:?}, defender {defender_stats:?}",
        guarded.goals
    );
    assert!(
        guarded_time > open_time,
        "open {open_time:?}, guarded {guarded_time:?}, defender {defender_stats:?}"
    );
}
