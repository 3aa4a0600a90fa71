//! The world model the planner reads: every robot, the ball, possession,
//! our grabbers, and the queries the planner's preconditions use.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use vision::types::{Detections, Role, Team};

use crate::geometry::{Pitch, PitchParams, Rect, Side, Vec2, angle_diff, distance_to_segment};
use crate::predictor::{Measurement, ObjectId, Predictor, PredictorParams, TrackStatus};
use crate::state::{BallState, BallStatus, Grabbers, Player, Possession, RobotId, RobotState};

/// World model parameters. Defaults in each field's doc.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WorldParams {
    /// Pitch dimensions. Default: the 2016 pitch.
    pub pitch: PitchParams,
    /// Predictor tuning. Default: [`PredictorParams::default`].
    pub predictor: PredictorParams,
    /// The teammate colour of each team's attacker. Default pink (2016);
    /// the other colour is the defender.
    pub attacker_role: Role,
    /// Robot radius for collision and corridor checks, mm. Default 90.
    pub robot_radius: f64,
    /// Ball radius, mm. Default 24.5.
    pub ball_radius: f64,
    /// The catch area (the mouth between the open grabbers), in the robot's
    /// frame: the ball's centre at least this far ahead of the robot's
    /// centre, mm. Default 45 (the chassis front face of a 180 mm robot
    /// whose grabber arms reach 40 mm past it, as the simulator builds it).
    pub catch_near: f64,
    /// ... and at most this far ahead, mm. Default 110 (the arms' tips).
    pub catch_far: f64,
    /// ... and at most this far to either side, mm. Default 55.
    pub catch_half_width: f64,
    /// "Grab range": the ball within this distance of the robot's centre,
    /// mm; where the grabbers are opened. Default 300.
    pub grab_range: f64,
    /// Where a held ball sits: this far ahead of the holder's centre, mm.
    /// Default 77 (against the front face, 50 mm out, plus the ball radius).
    pub hold_distance: f64,
    /// A ball that disappears within this distance of a robot's hold point
    /// is taken to be held by it, mm. Default 110.
    pub hold_radius: f64,
    /// The ball is static below this speed, mm/s. Default 80.
    pub ball_static_speed: f64,
    /// Shots aim at least this far inside the posts, mm. Default 60.
    pub post_margin: f64,
    /// The defender's guard line: this far out from our goal line, mm.
    /// Default 250.
    pub guard_offset: f64,
    /// The blocking position: this fraction of the way from the ball to the
    /// robot it would be passed to. Default 0.4.
    pub block_fraction: f64,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            pitch: PitchParams::default(),
            predictor: PredictorParams::default(),
            attacker_role: Role::Pink,
            robot_radius: 90.0,
            ball_radius: 24.5,
            catch_near: 45.0,
            catch_far: 110.0,
            catch_half_width: 55.0,
            grab_range: 300.0,
            hold_distance: 77.0,
            hold_radius: 110.0,
            ball_static_speed: 80.0,
            post_margin: 60.0,
            guard_offset: 250.0,
            block_fraction: 0.4,
        }
    }
}

/// A serialisable picture of the world at one time (replays, the web UI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub time: Duration,
    pub our_team: Team,
    pub our_side: Side,
    pub robots: Vec<RobotState>,
    pub ball: Option<BallState>,
    pub possession: Possession,
    pub grabbers: BTreeMap<Player, Grabbers>,
}

/// The world as our team sees it.
#[derive(Clone, Debug)]
pub struct World {
    params: WorldParams,
    pitch: Pitch,
    our_team: Team,
    our_side: Side,
    predictor: Predictor,
    robots: BTreeMap<RobotId, RobotState>,
    ball: Option<BallState>,
    grabbers: BTreeMap<Player, Grabbers>,
    possession: Possession,
    time: Duration,
}

impl World {
    /// An empty world for `our_team`, which defends the goal on `our_side`.
    pub fn new(params: WorldParams, our_team: Team, our_side: Side) -> Self {
        World {
            pitch: Pitch::new(params.pitch.clone()),
            predictor: Predictor::new(params.predictor.clone()),
            params,
            our_team,
            our_side,
            robots: BTreeMap::new(),
            ball: None,
            grabbers: BTreeMap::new(),
            possession: Possession::Free,
            time: Duration::ZERO,
        }
    }

    // ----- identities -----

    pub fn params(&self) -> &WorldParams {
        &self.params
    }
    pub fn pitch(&self) -> &Pitch {
        &self.pitch
    }
    pub fn our_team(&self) -> Team {
        self.our_team
    }
    /// The side whose goal we defend.
    pub fn our_side(&self) -> Side {
        self.our_side
    }
    /// The side whose goal we attack.
    pub fn attacking_side(&self) -> Side {
        self.our_side.other()
    }
    /// Time of the latest frame.
    pub fn time(&self) -> Duration {
        self.time
    }
    pub fn predictor(&self) -> &Predictor {
        &self.predictor
    }

    /// The id of our (`ours`) or their robot playing `player`.
    pub fn id(&self, ours: bool, player: Player) -> RobotId {
        let team = if ours {
            self.our_team
        } else {
            self.our_team.other()
        };
        let role = match player {
            Player::Attacker => self.params.attacker_role,
            Player::Defender => other_role(self.params.attacker_role),
        };
        RobotId { team, role }
    }
    pub fn our(&self, player: Player) -> RobotId {
        self.id(true, player)
    }
    pub fn their(&self, player: Player) -> RobotId {
        self.id(false, player)
    }
    pub fn is_ours(&self, id: RobotId) -> bool {
        id.team == self.our_team
    }
    pub fn player_of(&self, id: RobotId) -> Player {
        if id.role == self.params.attacker_role {
            Player::Attacker
        } else {
            Player::Defender
        }
    }

    // ----- state -----

    /// A tracked robot; `None` if never seen or lost.
    pub fn robot(&self, id: RobotId) -> Option<&RobotState> {
        self.robots.get(&id)
    }
    pub fn robots(&self) -> impl Iterator<Item = &RobotState> {
        self.robots.values()
    }
    /// The ball; `None` if never seen or lost.
    pub fn ball(&self) -> Option<&BallState> {
        self.ball.as_ref()
    }
    pub fn possession(&self) -> Possession {
        self.possession
    }
    /// Our belief about `player`'s grabbers.
    pub fn grabbers(&self, player: Player) -> Grabbers {
        self.grabbers.get(&player).copied().unwrap_or_default()
    }

    /// Record the grabber command our planner just sent to `player`. Open
    /// grabbers (or a kick) release a ball we believed that robot held:
    /// it becomes a missing ball at the hold point, to be seen again or
    /// lost.
    pub fn record_grabbers(&mut self, player: Player, state: Grabbers) {
        self.grabbers.insert(player, state);
        let id = self.our(player);
        if state == Grabbers::Open {
            if let Some(b) = &mut self.ball {
                if b.status == (BallStatus::Held { by: id }) {
                    b.status = BallStatus::Tracked {
                        track: TrackStatus::Missing { frames: 1 },
                    };
                }
            }
        }
        self.refresh_possession();
    }

    /// Place a robot by hand (tests, set-ups); the predictor is bypassed
    /// until the next frame.
    pub fn set_robot(&mut self, state: RobotState) {
        self.robots.insert(state.id, state);
        self.refresh_possession();
    }
    pub fn remove_robot(&mut self, id: RobotId) {
        self.robots.remove(&id);
        self.refresh_possession();
    }
    /// Place (or remove) the ball by hand; a `Held` ball is put at its
    /// holder's hold point.
    pub fn set_ball(&mut self, ball: Option<BallState>) {
        self.ball = ball;
        if let Some(BallStatus::Held { by }) = self.ball.map(|b| b.status) {
            if let Some(h) = self.robots.get(&by) {
                let (pos, vel) = (self.hold_point(h), h.vel);
                if let Some(b) = &mut self.ball {
                    b.pos = pos;
                    b.vel = vel;
                }
            }
        }
        self.refresh_possession();
    }
    pub fn set_time(&mut self, time: Duration) {
        self.time = time;
    }

    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            time: self.time,
            our_team: self.our_team,
            our_side: self.our_side,
            robots: self.robots.values().copied().collect(),
            ball: self.ball,
            possession: self.possession,
            grabbers: self.grabbers.clone(),
        }
    }

    // ----- updates -----

    /// Fuse one frame of detections taken at `time`. Headings: vision's
    /// screen heading is used as the pitch heading, which holds when the
    /// camera looks straight down with pitch y = image up (the 2016 set-up
    /// and the simulator's). With a tilted camera use
    /// [`World::update_positions_mapped`].
    pub fn update_positions(&mut self, detections: &Detections, time: Duration) {
        self.update_with_heading(detections, time, |d| Some(d.heading_deg.to_radians()));
    }

    /// Like [`World::update_positions`], but each robot's pitch heading is
    /// computed by mapping two image points (the plate centre and a point
    /// 10 px along the screen heading) to the pitch with `px_to_pitch`
    /// (e.g. `|p| geometry.px_to_pitch(p)`), so it is right for any camera
    /// pose the calibration describes.
    pub fn update_positions_mapped(
        &mut self,
        detections: &Detections,
        time: Duration,
        px_to_pitch: &dyn Fn([f64; 2]) -> [f64; 2],
    ) {
        self.update_with_heading(detections, time, |d| {
            let h = d.heading_deg.to_radians();
            // Image y points down: screen CCW means -y in pixels.
            let p0 = d.px;
            let p1 = [d.px[0] + 10.0 * h.cos(), d.px[1] - 10.0 * h.sin()];
            let (a, b) = (
                Vec2::from_array(px_to_pitch(p0)),
                Vec2::from_array(px_to_pitch(p1)),
            );
            let v = b - a;
            (v.is_finite() && v.length() > 0.0).then(|| v.angle())
        });
    }

    fn update_with_heading(
        &mut self,
        detections: &Detections,
        time: Duration,
        heading: impl Fn(&vision::types::RobotDetection) -> Option<f64>,
    ) {
        let mut robots: Vec<&vision::types::RobotDetection> = detections.robots.iter().collect();
        // Best first: the predictor takes the first measurement per object.
        robots.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
        let mut ms: Vec<(ObjectId, Measurement)> = robots
            .into_iter()
            .map(|d| {
                (
                    ObjectId::Robot(RobotId {
                        team: d.team,
                        role: d.role,
                    }),
                    Measurement {
                        pos: Vec2::from_array(d.pitch_mm),
                        heading: heading(d),
                    },
                )
            })
            .collect();
        if let Some(b) = &detections.ball {
            ms.push((
                ObjectId::Ball,
                Measurement {
                    pos: Vec2::from_array(b.pitch_mm),
                    heading: None,
                },
            ));
        }
        self.update_measurements(&ms, time);
    }

    /// Fuse one frame of pitch measurements taken at `time`.
    pub fn update_measurements(
        &mut self,
        measurements: &[(ObjectId, Measurement)],
        time: Duration,
    ) {
        let ball_seen = measurements
            .iter()
            .any(|(id, m)| *id == ObjectId::Ball && m.pos.is_finite());
        let previous_ball = self.ball;
        self.predictor.observe(measurements, time);
        self.time = self.time.max(time);

        self.robots.clear();
        for (id, e) in self.predictor_robots() {
            self.robots.insert(
                id,
                RobotState {
                    id,
                    pos: e.pos,
                    heading: e.heading.unwrap_or(0.0),
                    vel: e.vel,
                    angular_vel: e.angular_vel.unwrap_or(0.0),
                    status: e.status,
                },
            );
        }

        let ball_track = self
            .predictor
            .estimate(ObjectId::Ball)
            .filter(|e| ball_seen && e.status == TrackStatus::Seen);
        self.ball = match ball_track {
            Some(e) => Some(BallState {
                pos: e.pos,
                vel: e.vel,
                status: BallStatus::Tracked { track: e.status },
            }),
            None => match self.holder_of_hidden_ball(previous_ball) {
                Some(by) => self.held_ball(by),
                None => self.predictor.estimate(ObjectId::Ball).map(|e| BallState {
                    pos: e.pos,
                    vel: e.vel,
                    status: BallStatus::Tracked { track: e.status },
                }),
            },
        };
        self.refresh_possession();
    }

    fn predictor_robots(&self) -> Vec<(RobotId, crate::predictor::Estimate)> {
        let mut out = Vec::new();
        for team in Team::ALL {
            for role in Role::ALL {
                let id = RobotId { team, role };
                if let Some(e) = self.predictor.estimate(ObjectId::Robot(id)) {
                    out.push((id, e));
                }
            }
        }
        out
    }

    /// Who holds a ball that was not seen in this frame: the previous
    /// holder if still tracked, else the robot whose hold point the ball
    /// was last near.
    fn holder_of_hidden_ball(&self, previous: Option<BallState>) -> Option<RobotId> {
        let previous = previous?;
        // Our robots hide the ball only in closed grabbers: we know ours.
        let can_hold = |id: RobotId| {
            !self.is_ours(id) || self.grabbers(self.player_of(id)) == Grabbers::Closed
        };
        if let BallStatus::Held { by } = previous.status {
            return (self.robots.contains_key(&by) && can_hold(by)).then_some(by);
        }
        self.robots
            .values()
            .filter(|r| can_hold(r.id))
            .map(|r| (r.id, self.hold_point(r).distance(previous.pos)))
            .filter(|(_, d)| *d <= self.params.hold_radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(id, _)| id)
    }

    fn held_ball(&mut self, by: RobotId) -> Option<BallState> {
        let r = *self.robots.get(&by)?;
        // Pin the predictor's ball track to the holder at the frame time.
        if let Some(now) = self.predictor.estimate_now(ObjectId::Robot(by)) {
            let h = now.heading.unwrap_or(r.heading);
            self.predictor.hold_ball(
                now.pos + Vec2::from_heading(h) * self.params.hold_distance,
                now.vel,
            );
        }
        Some(BallState {
            pos: self.hold_point(&r),
            vel: r.vel,
            status: BallStatus::Held { by },
        })
    }

    fn hold_point(&self, r: &RobotState) -> Vec2 {
        r.pos + Vec2::from_heading(r.heading) * self.params.hold_distance
    }

    fn refresh_possession(&mut self) {
        self.possession = self.compute_possession();
    }

    fn compute_possession(&self) -> Possession {
        let Some(ball) = self.ball else {
            return Possession::Free;
        };
        if let BallStatus::Held { by } = ball.status {
            return Possession::of(self.is_ours(by), self.player_of(by));
        }
        self.robots
            .values()
            .filter(|r| self.in_catch_area(r, ball.pos))
            // Ours hold the ball only with closed grabbers; theirs we cannot know.
            .filter(|r| {
                !self.is_ours(r.id) || self.grabbers(self.player_of(r.id)) == Grabbers::Closed
            })
            .min_by(|a, b| {
                a.pos
                    .distance(ball.pos)
                    .total_cmp(&b.pos.distance(ball.pos))
            })
            .map(|r| Possession::of(self.is_ours(r.id), self.player_of(r.id)))
            .unwrap_or(Possession::Free)
    }

    fn in_catch_area(&self, r: &RobotState, p: Vec2) -> bool {
        let b = p.to_body(r.pos, r.heading);
        b.x >= self.params.catch_near
            && b.x <= self.params.catch_far
            && b.y.abs() <= self.params.catch_half_width
    }

    // ----- queries -----

    /// The robot holds the ball.
    pub fn has_ball(&self, id: RobotId) -> bool {
        self.possession == Possession::of(self.is_ours(id), self.player_of(id))
    }

    /// The ball is in the robot's catch area (between open grabbers, or
    /// right in front of them).
    pub fn can_catch_ball(&self, id: RobotId) -> bool {
        match (self.robot(id), self.ball) {
            (Some(r), Some(b)) => self.in_catch_area(r, b.pos),
            _ => false,
        }
    }

    /// The ball is within grab range of the robot's centre.
    pub fn ball_in_grab_range(&self, id: RobotId) -> bool {
        match (self.robot(id), self.ball) {
            (Some(r), Some(b)) => r.pos.distance(b.pos) <= self.params.grab_range,
            _ => false,
        }
    }

    /// Our robot's grabbers are open (per the last command we sent).
    /// Always false for their robots.
    pub fn grabbers_open(&self, id: RobotId) -> bool {
        self.is_ours(id) && self.grabbers(self.player_of(id)) == Grabbers::Open
    }

    /// Our robot's grabbers are closed, or we never sent a grabber command
    /// (then they may be anything, and opening them is the safe move).
    pub fn grabbers_closed(&self, id: RobotId) -> bool {
        self.is_ours(id) && self.grabbers(self.player_of(id)) != Grabbers::Open
    }

    /// The robot faces `point` within `tolerance` radians.
    pub fn is_facing(&self, id: RobotId, point: Vec2, tolerance: f64) -> bool {
        self.robot(id).is_some_and(|r| {
            r.pos.distance(point) < 1e-9
                || angle_diff(r.pos.angle_to(point), r.heading).abs() <= tolerance
        })
    }

    /// The robot's heading is within `tolerance` radians of `heading`.
    pub fn is_facing_heading(&self, id: RobotId, heading: f64, tolerance: f64) -> bool {
        self.robot(id)
            .is_some_and(|r| angle_diff(heading, r.heading).abs() <= tolerance)
    }

    /// The robot is within `tolerance` mm of `point`.
    pub fn is_at(&self, id: RobotId, point: Vec2, tolerance: f64) -> bool {
        self.robot(id)
            .is_some_and(|r| r.pos.distance(point) <= tolerance)
    }

    /// The zone our attacker shoots from (in front of their defence box).
    pub fn score_zone(&self) -> Rect {
        self.pitch.score_zone(self.attacking_side())
    }

    /// The robot stands in our score zone.
    pub fn in_score_zone(&self, id: RobotId) -> bool {
        self.robot(id)
            .is_some_and(|r| self.score_zone().contains(r.pos))
    }

    /// The robot stands in `side`'s defence box.
    pub fn in_defence_box(&self, id: RobotId, side: Side) -> bool {
        self.robot(id)
            .is_some_and(|r| self.pitch.defence_box(side).contains(r.pos))
    }

    /// The ball is tracked and slower than the static threshold. A held
    /// ball is not static: it goes where its holder goes.
    pub fn ball_static(&self) -> bool {
        self.ball.is_some_and(|b| {
            matches!(b.status, BallStatus::Tracked { .. })
                && b.vel.length() < self.params.ball_static_speed
        })
    }

    /// No robot other than those in `except` is within a robot radius plus
    /// a ball radius of the segment `from`-`to`.
    pub fn path_clear(&self, from: Vec2, to: Vec2, except: &[RobotId]) -> bool {
        let clearance = self.params.robot_radius + self.params.ball_radius;
        self.robots
            .values()
            .filter(|r| !except.contains(&r.id))
            .all(|r| distance_to_segment(r.pos, from, to).0 > clearance)
    }

    /// Where a ball kicked by `id` along its heading would cross the goal
    /// line of the goal we attack, if that is inside the posts (less the
    /// post margin).
    pub fn shot_target(&self, id: RobotId) -> Option<Vec2> {
        let r = self.robot(id)?;
        let goal = self.pitch.goal(self.attacking_side());
        let dir = Vec2::from_heading(r.heading);
        if dir.x.abs() < 1e-9 {
            return None;
        }
        let t = (goal.centre.x - r.pos.x) / dir.x;
        if t <= 0.0 {
            return None;
        }
        let y = r.pos.y + t * dir.y;
        let half = goal.width / 2.0 - self.params.post_margin;
        ((y - goal.centre.y).abs() <= half).then_some(Vec2::new(goal.centre.x, y))
    }

    /// The robot would score by kicking now: its heading points into the
    /// goal mouth and no other robot is in the corridor from the ball (or
    /// its hold point) to there. When no aim point in the mouth is clear
    /// at all (a robot right in front, the keeper covering the rest), any
    /// heading into the mouth counts: shooting is then the best chance,
    /// and waiting for a clear shot that cannot come froze the attacker
    /// (seed 2 match, 61-90 s).
    pub fn can_score(&self, id: RobotId) -> bool {
        let Some(r) = self.robot(id) else {
            return false;
        };
        let Some(target) = self.shot_target(id) else {
            return false;
        };
        let from = self.hold_point(r);
        self.path_clear(from, target, &[id])
            || !self
                .aim_points()
                .iter()
                .any(|p| self.path_clear(from, *p, &[id]))
    }

    /// Seven aim points across the attacked goal's mouth, inside the post
    /// margin.
    fn aim_points(&self) -> Vec<Vec2> {
        let goal = self.pitch.goal(self.attacking_side());
        let half = (goal.width / 2.0 - self.params.post_margin).max(0.0);
        (0..=6)
            .map(|i| Vec2::new(goal.centre.x, goal.centre.y - half + half * i as f64 / 3.0))
            .collect()
    }

    /// How far the nearest other robot is from the segment, mm.
    fn corridor_gap(&self, from: Vec2, to: Vec2, except: RobotId) -> f64 {
        self.robots
            .values()
            .filter(|r| r.id != except)
            .map(|r| distance_to_segment(r.pos, from, to).0)
            .fold(f64::INFINITY, f64::min)
    }

    /// The best point in the goal mouth for `id` to aim at: among aim points
    /// across the mouth, a clear one nearest the current heading; if none
    /// is clear, the least blocked one.
    pub fn best_shot_target(&self, id: RobotId) -> Option<Vec2> {
        let r = self.robot(id)?;
        let from = self.hold_point(r);
        let aims = self.aim_points();
        let clear = aims
            .iter()
            .copied()
            .filter(|p| self.path_clear(from, *p, &[id]))
            .min_by(|a, b| {
                let da = angle_diff(r.pos.angle_to(*a), r.heading).abs();
                let db = angle_diff(r.pos.angle_to(*b), r.heading).abs();
                da.total_cmp(&db)
            });
        clear.or_else(|| {
            aims.iter().copied().max_by(|a, b| {
                self.corridor_gap(from, *a, id)
                    .total_cmp(&self.corridor_gap(from, *b, id))
            })
        })
    }

    /// Where `id` (ours) should stand to block a pass from the ball to the
    /// robot the holder would pass to (the holder's teammate; our goal if
    /// that robot is not tracked): `block_fraction` of the way along that
    /// line, kept a robot radius inside the walls.
    pub fn blocking_position(&self, id: RobotId) -> Option<Vec2> {
        let ball = self.ball?;
        let holder = match ball.status {
            BallStatus::Held { by } => Some(by),
            BallStatus::Tracked { .. } => self
                .robots
                .values()
                .filter(|r| r.id != id && self.in_catch_area(r, ball.pos))
                .map(|r| r.id)
                .next(),
        };
        let receiver = holder
            .map(|h| RobotId {
                team: h.team,
                role: other_role(h.role),
            })
            .and_then(|rid| self.robot(rid))
            .filter(|r| r.id != id)
            .map(|r| r.pos)
            .unwrap_or(self.pitch.goal(self.our_side).centre);
        let p = ball.pos + (receiver - ball.pos) * self.params.block_fraction;
        Some(self.inside_walls(p))
    }

    /// Where our defender guards the goal: on the guard line (`guard_offset`
    /// out from our goal line), where the line from the ball to our goal
    /// centre crosses it, kept within the goal mouth's width.
    pub fn guard_position(&self) -> Vec2 {
        let goal = self.pitch.goal(self.our_side);
        let gx = goal.centre.x + self.our_side.inward() * self.params.guard_offset;
        let half = goal.width / 2.0;
        let y = match self.ball {
            None => goal.centre.y,
            Some(b) => {
                let dx = b.pos.x - goal.centre.x;
                let reach = (gx - goal.centre.x) / dx;
                if dx * self.our_side.inward() > self.params.guard_offset && reach.is_finite() {
                    goal.centre.y + reach * (b.pos.y - goal.centre.y)
                } else {
                    b.pos.y
                }
            }
        };
        Vec2::new(gx, y.clamp(goal.centre.y - half, goal.centre.y + half))
    }

    /// If the free ball is rolling towards our goal and would cross our
    /// guard line within the goal mouth (widened by a robot radius), the
    /// crossing point (ignoring bounces).
    pub fn intercept_point(&self) -> Option<Vec2> {
        let b = self.ball?;
        if !matches!(b.status, BallStatus::Tracked { .. })
            || b.vel.length() < self.params.ball_static_speed
        {
            return None;
        }
        let inward = self.our_side.inward();
        if b.vel.x * inward >= 0.0 {
            return None;
        }
        let goal = self.pitch.goal(self.our_side);
        let gx = goal.centre.x + inward * self.params.guard_offset;
        let t = (gx - b.pos.x) / b.vel.x;
        if !t.is_finite() || t < 0.0 {
            return None;
        }
        let y = b.pos.y + b.vel.y * t;
        let half = goal.width / 2.0;
        ((y - goal.centre.y).abs() <= half + self.params.robot_radius)
            .then(|| Vec2::new(gx, y.clamp(goal.centre.y - half, goal.centre.y + half)))
    }

    /// `p` moved a robot radius inside the walls.
    pub fn inside_walls(&self, p: Vec2) -> Vec2 {
        let r = self.params.robot_radius;
        let b = self.pitch.bounds();
        Rect {
            min: b.min + Vec2::new(r, r),
            max: b.max - Vec2::new(r, r),
        }
        .clamp(p)
    }
}

fn other_role(r: Role) -> Role {
    match r {
        Role::Pink => Role::Green,
        Role::Green => Role::Pink,
    }
}
