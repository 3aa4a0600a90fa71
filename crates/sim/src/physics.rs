//! Rigid-body physics of the pitch, the ball and the robots (rapier2d).
//!
//! Internally metres and seconds (rapier is tuned for SI units); the public
//! API speaks pitch millimetres and radians, pitch frame (x right, y up,
//! heading counter-clockwise from +x).
//!
//! Robots are dynamic bodies whose velocity is set every step from a
//! differential-drive wheel model (speed and acceleration limited), so they
//! push the ball and each other and are stopped by walls while their wheels
//! keep turning (the encoders then count travel that did not happen, as on a
//! real robot). The ball's rolling resistance is applied by hand each step: a
//! constant deceleration (rolling friction on carpet) plus a small viscous
//! term, so a kicked ball slows and really stops.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier2d::prelude::*;

use crate::pitch;

const MM: f32 = 0.001;

/// Physics parameters. Every field documents its default and effect.
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicsParams {
    /// Rigid-body time step, seconds. Default `0.01` (100 Hz): the ball
    /// (3 m/s at most) moves at most 30 mm a step, less than the walls'
    /// thickness. Smaller is more accurate and slower. At most 0.05.
    pub dt: f32,
    /// Control sub-steps per rigid-body step. Default `5`: the wheels,
    /// encoders, grabbers, kicker and the firmware run every 2 ms, so
    /// odometry and the firmware's stop decisions are fine-grained while
    /// rapier runs at 100 Hz.
    pub control_substeps: u32,
    /// rapier solver iterations per step. Default `1` (enough for a few
    /// bodies without stacks; more is stiffer and slower).
    pub solver_iterations: usize,
    /// rapier's continuous collision detection. Default `false`: at 100 Hz
    /// the ball moves at most 30 mm a step and the walls are 100 mm thick,
    /// while rapier would sweep every robot (thin grabber arms make them
    /// "fast" bodies) at a third of the step's cost. `true` is safer for
    /// much faster balls.
    pub ccd: bool,
    /// Ball radius, mm. Default `24.5` (49 mm ball).
    pub ball_radius_mm: f32,
    /// Ball mass, kg. Default `0.046`.
    pub ball_mass_kg: f32,
    /// Constant rolling-resistance deceleration of the ball on the carpet,
    /// m/s^2. Default `0.35`. With `ball_damping` a ball kicked at 1.5 m/s
    /// rolls about 1.6 m.
    pub ball_rolling_decel: f32,
    /// Viscous speed loss of the ball, 1/s. Default `0.4`.
    pub ball_damping: f32,
    /// Below this speed, m/s, the ball is stopped. Default `0.005`.
    pub ball_stop_speed: f32,
    /// Restitution (bounciness) of the ball. Default `0.6`; rapier averages
    /// it with the other collider's.
    pub ball_restitution: f32,
    /// Restitution of the walls. Default `0.6`.
    pub wall_restitution: f32,
    /// Restitution of robots. Default `0.2`.
    pub robot_restitution: f32,
    /// Friction coefficient of every collider. Default `0.2`.
    pub friction: f32,
    /// Robot parameters (all robots alike).
    pub robot: RobotParams,
}

impl Default for PhysicsParams {
    fn default() -> Self {
        PhysicsParams {
            dt: 0.01,
            control_substeps: 5,
            solver_iterations: 1,
            ccd: false,
            ball_radius_mm: 24.5,
            ball_mass_kg: 0.046,
            ball_rolling_decel: 0.35,
            ball_damping: 0.4,
            ball_stop_speed: 0.005,
            ball_restitution: 0.6,
            wall_restitution: 0.6,
            robot_restitution: 0.2,
            friction: 0.2,
            robot: RobotParams::default(),
        }
    }
}

impl PhysicsParams {
    /// Check the values; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("dt", self.dt),
            ("ball_radius_mm", self.ball_radius_mm),
            ("ball_mass_kg", self.ball_mass_kg),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("physics.{name} = {v} must be a positive number"));
            }
        }
        if self.dt > 0.05 {
            return Err(format!("physics.dt = {} s must be at most 0.05", self.dt));
        }
        if self.control_substeps == 0 || self.dt / self.control_substeps as f32 > 0.01 {
            return Err(format!(
                "physics.control_substeps = {}: the firmware must be polled at least every 10 ms (dt {} s)",
                self.control_substeps, self.dt
            ));
        }
        if !(1..=16).contains(&self.solver_iterations) {
            return Err(format!(
                "physics.solver_iterations = {} must be 1..=16",
                self.solver_iterations
            ));
        }
        let nonneg = [
            ("ball_rolling_decel", self.ball_rolling_decel),
            ("ball_damping", self.ball_damping),
            ("ball_stop_speed", self.ball_stop_speed),
            ("ball_restitution", self.ball_restitution),
            ("wall_restitution", self.wall_restitution),
            ("robot_restitution", self.robot_restitution),
            ("friction", self.friction),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("physics.{name} = {v} must be a number >= 0"));
            }
        }
        self.robot.validate()
    }
}

/// Robot parameters. Every field documents its default and effect.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotParams {
    /// Footprint side (square chassis incl. grabber arms), mm. Default `180`.
    pub size_mm: f32,
    /// Mass, kg. Default `1.0`.
    pub mass_kg: f32,
    /// Wheel speed at motor value 255, m/s. Default `1.0` (REFERENCE.md).
    pub max_wheel_speed: f32,
    /// Wheel acceleration limit when driven, m/s^2. Default `2.5`.
    pub max_wheel_accel: f32,
    /// Wheel deceleration when the motors coast (value 0), m/s^2. Default `1.5`.
    pub coast_decel: f32,
    /// Wheel deceleration under active brake, m/s^2. Default `5.0`.
    pub brake_decel: f32,
    /// Distance between the wheels' contact points, mm. Default `155`
    /// (must match the firmware `Config::wheel_base_mm` for spins to be right).
    pub wheel_base_mm: f32,
    /// Wheel travel per encoder count, micrometres. Default `698` (80 mm
    /// wheel, 360 counts a turn; must match `Config::um_per_tick`).
    pub um_per_tick: f32,
    /// Mean fraction of wheel travel lost to slip on the carpet. Default
    /// `0.01`: the body moves 1% less than the encoders count.
    pub slip: f32,
    /// Standard deviation of the per-wheel slip fraction, drawn once per
    /// robot from the seed. Default `0.005`.
    pub slip_spread: f32,
    /// Standard deviation of the noise on each encoder reading, counts (not
    /// cumulative). Default `0.5`.
    pub encoder_noise_ticks: f32,
    /// Time for the grabbers to open fully, s. Default `0.25`.
    pub grabber_open_time: f32,
    /// Time to close fully at full power, s. Default `0.15`.
    pub grabber_fast_close_time: f32,
    /// Time to close fully at low power, s. Default `0.4`.
    pub grabber_slow_close_time: f32,
    /// Kicker dead time before the arm reaches the ball, ms. Default `100`:
    /// shorter kicks do not move the ball.
    pub kick_dead_ms: f32,
    /// Ball speed gained per ms of kick beyond the dead time, m/s. Default
    /// `0.012` (a 224 ms kick, the 2016 planner's 1500 mm kick, launches at
    /// about 1.5 m/s).
    pub kick_gain: f32,
    /// Highest ball speed a kick gives, m/s. Default `3.0`.
    pub kick_max_speed: f32,
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            size_mm: 180.0,
            mass_kg: 1.0,
            max_wheel_speed: 1.0,
            max_wheel_accel: 2.5,
            coast_decel: 1.5,
            brake_decel: 5.0,
            wheel_base_mm: 155.0,
            um_per_tick: 698.0,
            slip: 0.01,
            slip_spread: 0.005,
            encoder_noise_ticks: 0.5,
            grabber_open_time: 0.25,
            grabber_fast_close_time: 0.15,
            grabber_slow_close_time: 0.4,
            kick_dead_ms: 100.0,
            kick_gain: 0.012,
            kick_max_speed: 3.0,
        }
    }
}

impl RobotParams {
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("size_mm", self.size_mm),
            ("mass_kg", self.mass_kg),
            ("max_wheel_speed", self.max_wheel_speed),
            ("max_wheel_accel", self.max_wheel_accel),
            ("coast_decel", self.coast_decel),
            ("brake_decel", self.brake_decel),
            ("wheel_base_mm", self.wheel_base_mm),
            ("um_per_tick", self.um_per_tick),
            ("grabber_open_time", self.grabber_open_time),
            ("grabber_fast_close_time", self.grabber_fast_close_time),
            ("grabber_slow_close_time", self.grabber_slow_close_time),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("robot.{name} = {v} must be a positive number"));
            }
        }
        let nonneg = [
            ("slip_spread", self.slip_spread),
            ("encoder_noise_ticks", self.encoder_noise_ticks),
            ("kick_dead_ms", self.kick_dead_ms),
            ("kick_gain", self.kick_gain),
            ("kick_max_speed", self.kick_max_speed),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("robot.{name} = {v} must be a number >= 0"));
            }
        }
        if !(self.slip.is_finite() && (0.0..0.5).contains(&self.slip)) {
            return Err(format!("robot.slip = {} must be in [0, 0.5)", self.slip));
        }
        if !(100.0..=300.0).contains(&self.size_mm) {
            return Err(format!(
                "robot.size_mm = {} must be 100..=300",
                self.size_mm
            ));
        }
        Ok(())
    }
}

/// The grabbers' position and the motor driving them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Grabber {
    /// Motor off.
    #[default]
    Stop,
    Open,
    CloseSlow,
    CloseFast,
}

/// What a robot's actuators are told to do (from its firmware, or directly
/// in tests).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Actuators {
    /// Motor values -255..=255, [left, right]; positive drives forward.
    pub motors: [i16; 2],
    /// Active brake (until the next non-brake command).
    pub brake: bool,
    pub kicker: bool,
    pub grabber: Grabber,
}

/// A robot's pose, pitch frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2d {
    /// Centre, mm.
    pub mm: [f64; 2],
    /// Heading, radians, counter-clockwise from +x.
    pub heading: f64,
}

/// Physical state of one robot beyond its rigid body.
#[derive(Clone, Debug)]
struct RobotBody {
    body: RigidBodyHandle,
    bar: ColliderHandle,
    act: Actuators,
    /// Actual wheel surface speeds, m/s, [left, right].
    wheel: [f32; 2],
    /// Wheel travel since boot, m (what the encoders measure).
    travel: [f64; 2],
    /// Per-wheel slip fraction, drawn at creation.
    slip: [f32; 2],
    /// 0 = closed, 1 = fully open.
    opening: f32,
    holding: bool,
    kicker_on_s: f32,
    kicks: u32,
    /// Ball speed of a kick decided in a control sub-step, applied at the
    /// next body step.
    pending_kick: Option<f32>,
}

/// Collision groups: grabbers touch the ball and the walls, not robots;
/// plates touch only other plates.
mod groups {
    use rapier2d::prelude::{Group, InteractionGroups, InteractionTestMode};
    const BALL: Group = Group::GROUP_1;
    const WALL: Group = Group::GROUP_2;
    const CHASSIS: Group = Group::GROUP_3;
    const GRABBER: Group = Group::GROUP_4;
    const PLATE: Group = Group::GROUP_5;
    pub fn ball() -> InteractionGroups {
        InteractionGroups::new(BALL, Group::ALL, InteractionTestMode::And)
    }
    pub fn wall() -> InteractionGroups {
        InteractionGroups::new(WALL, Group::ALL, InteractionTestMode::And)
    }
    pub fn chassis() -> InteractionGroups {
        InteractionGroups::new(CHASSIS, Group::ALL, InteractionTestMode::And)
    }
    pub fn grabber() -> InteractionGroups {
        InteractionGroups::new(GRABBER, BALL.union(WALL), InteractionTestMode::And)
    }
    /// The plate on top of a robot: it overhangs the chassis front (over
    /// the mouth, above the ball) and meets only other robots' plates.
    pub fn plate() -> InteractionGroups {
        InteractionGroups::new(PLATE, PLATE, InteractionTestMode::And)
    }
}

/// Where the ball sits when held, robot frame, metres.
fn mouth_hold_point(p: &RobotParams, ball_r: f32) -> Vector {
    Vector::new(front_face(p) + ball_r + 0.002, 0.0)
}

/// x of the chassis front face (the back of the mouth), robot frame, m.
fn front_face(p: &RobotParams) -> f32 {
    p.size_mm * MM / 2.0 - 0.04
}

/// The physics world: pitch walls, one ball, robots.
pub struct Physics {
    params: PhysicsParams,
    world: PhysicsWorld,
    ball: RigidBodyHandle,
    robots: Vec<RobotBody>,
    rng: ChaCha8Rng,
    time_s: f64,
    steps: u64,
}

impl Physics {
    /// An empty pitch with the ball at the centre. `seed` draws the robots'
    /// slip and the encoder noise.
    pub fn new(params: PhysicsParams, seed: u64) -> Result<Self, String> {
        params.validate()?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = params.dt;
        world.integration_parameters.num_solver_iterations = params.solver_iterations;
        if !params.ccd {
            world.integration_parameters.max_ccd_substeps = 0;
        }
        add_walls(&mut world, &params);
        let r = params.ball_radius_mm * MM;
        let ball_body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                pitch::CENTRE_MM[0] as f32 * MM,
                pitch::CENTRE_MM[1] as f32 * MM,
            ))
            .lock_rotations()
            .ccd_enabled(params.ccd)
            .build();
        let ball_collider = ColliderBuilder::ball(r)
            .collision_groups(groups::ball())
            .mass(params.ball_mass_kg)
            .restitution(params.ball_restitution)
            .friction(0.0)
            .build();
        let (ball, _) = world.insert(ball_body, ball_collider);
        Ok(Physics {
            params,
            world,
            ball,
            robots: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            time_s: 0.0,
            steps: 0,
        })
    }

    pub fn params(&self) -> &PhysicsParams {
        &self.params
    }

    /// Simulated time since creation, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken since creation.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Add a robot; returns its index.
    pub fn add_robot(&mut self, pose: Pose2d) -> usize {
        let p = &self.params.robot;
        let half = p.size_mm * MM / 2.0;
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(pose.mm[0] as f32 * MM, pose.mm[1] as f32 * MM))
            .rotation(pose.heading as f32)
            .can_sleep(false)
            // mass centred on the body origin, so the robot spins on the spot
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                p.mass_kg,
                p.mass_kg * (2.0 * half * half) * 2.0 / 3.0 / 2.0,
            ))
            .build();
        let chassis_half_len = (half + front_face(p)) / 2.0;
        let chassis_centre = front_face(p) - chassis_half_len;
        let chassis = ColliderBuilder::cuboid(chassis_half_len, half)
            .translation(Vector::new(chassis_centre, 0.0))
            .density(0.0)
            .restitution(self.params.robot_restitution)
            .friction(self.params.friction)
            .collision_groups(groups::chassis())
            .build();
        let (body, _) = self.world.insert(body, chassis);
        // the grabber arms either side of the mouth touch the ball and the
        // walls, not other robots (robots meet chassis to chassis or plate
        // to plate)
        let arm_half_len = (half - front_face(p)) / 2.0;
        let arms: Vec<(Pose, SharedShape)> = [-1.0f32, 1.0]
            .iter()
            .map(|side| {
                (
                    Pose::translation(front_face(p) + arm_half_len, side * (half - 0.01)),
                    SharedShape::cuboid(arm_half_len, 0.01),
                )
            })
            .collect();
        let arms = ColliderBuilder::compound(arms)
            .density(0.0)
            .restitution(self.params.robot_restitution)
            .friction(self.params.friction)
            .collision_groups(groups::grabber())
            .build();
        self.world.insert_collider(arms, Some(body));
        // the plate: two robots meet plate to plate where it overhangs
        let plate_half = (crate::render::plate::SIDE_MM as f32) * MM / 2.0;
        let plate = ColliderBuilder::cuboid(plate_half, plate_half)
            .density(0.0)
            .restitution(self.params.robot_restitution)
            .friction(self.params.friction)
            .collision_groups(groups::plate())
            .build();
        self.world.insert_collider(plate, Some(body));
        // closed grabbers form a bar across the mouth
        let bar = ColliderBuilder::cuboid(0.006, half - 0.02)
            .translation(Vector::new(half - 0.006, 0.0))
            .density(0.0)
            .restitution(self.params.robot_restitution)
            .friction(self.params.friction)
            .collision_groups(groups::grabber())
            .enabled(true)
            .build();
        let bar = self.world.insert_collider(bar, Some(body));
        let spread = Normal::new(0.0f32, p.slip_spread.max(1e-9)).expect("finite spread");
        let slip = [0, 1].map(|_| (p.slip + spread.sample(&mut self.rng)).clamp(0.0, 0.5));
        self.robots.push(RobotBody {
            body,
            bar,
            act: Actuators::default(),
            wheel: [0.0; 2],
            travel: [0.0; 2],
            slip,
            opening: 0.0,
            holding: false,
            kicker_on_s: 0.0,
            kicks: 0,
            pending_kick: None,
        });
        self.robots.len() - 1
    }

    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// Set what robot `i`'s actuators do from now on.
    pub fn set_actuators(&mut self, i: usize, act: Actuators) {
        self.robots[i].act = act;
    }

    pub fn actuators(&self, i: usize) -> Actuators {
        self.robots[i].act
    }

    /// Robot `i`'s pose.
    pub fn robot_pose(&self, i: usize) -> Pose2d {
        let b = &self.world.bodies[self.robots[i].body];
        let t = b.translation();
        Pose2d {
            mm: [t.x as f64 / MM as f64, t.y as f64 / MM as f64],
            heading: b.rotation().angle() as f64,
        }
    }

    /// Teleport robot `i` (stopped, wheels at rest, grabbers unchanged).
    pub fn place_robot(&mut self, i: usize, pose: Pose2d) {
        let r = &mut self.robots[i];
        r.wheel = [0.0; 2];
        r.holding = false;
        let b = &mut self.world.bodies[r.body];
        b.set_position(
            Pose::new(
                Vector::new(pose.mm[0] as f32 * MM, pose.mm[1] as f32 * MM),
                pose.heading as f32,
            ),
            true,
        );
        b.set_linvel(Vector::ZERO, true);
        b.set_angvel(0.0, true);
    }

    /// Robot `i`'s encoder counts since creation, [left, right], with noise.
    pub fn encoders(&mut self, i: usize) -> [i32; 2] {
        let p = &self.params.robot;
        let sigma = p.encoder_noise_ticks;
        let per_tick = p.um_per_tick as f64 * 1e-6;
        let r = &self.robots[i];
        let travel = r.travel;
        let mut out = [0i32; 2];
        for k in 0..2 {
            let noise = if sigma > 0.0 {
                Normal::new(0.0f64, sigma as f64)
                    .expect("finite sigma")
                    .sample(&mut self.rng)
            } else {
                0.0
            };
            out[k] = ((travel[k] / per_tick) + noise).round() as i64 as i32;
        }
        out
    }

    /// Grabber opening of robot `i`: 0 closed, 1 open.
    pub fn grabber_opening(&self, i: usize) -> f32 {
        self.robots[i].opening
    }

    /// Is robot `i` holding the ball in its closed grabbers?
    pub fn is_holding(&self, i: usize) -> bool {
        self.robots[i].holding
    }

    /// Kicks robot `i` has delivered to the ball.
    pub fn kicks(&self, i: usize) -> u32 {
        self.robots[i].kicks
    }

    /// Ball centre, mm.
    pub fn ball_mm(&self) -> [f64; 2] {
        let t = self.world.bodies[self.ball].translation();
        [t.x as f64 / MM as f64, t.y as f64 / MM as f64]
    }

    /// Ball velocity, mm/s.
    pub fn ball_velocity_mm_s(&self) -> [f64; 2] {
        let v = self.world.bodies[self.ball].linvel();
        [v.x as f64 / MM as f64, v.y as f64 / MM as f64]
    }

    /// Teleport the ball (velocity in mm/s); any robot holding it lets go.
    pub fn place_ball(&mut self, mm: [f64; 2], velocity_mm_s: [f64; 2]) {
        for r in &mut self.robots {
            r.holding = false;
        }
        let b = &mut self.world.bodies[self.ball];
        b.set_translation(Vector::new(mm[0] as f32 * MM, mm[1] as f32 * MM), true);
        b.set_linvel(
            Vector::new(velocity_mm_s[0] as f32 * MM, velocity_mm_s[1] as f32 * MM),
            true,
        );
    }

    /// Control sub-step length, seconds: `dt / control_substeps`.
    pub fn control_dt(&self) -> f32 {
        self.params.dt / self.params.control_substeps as f32
    }

    /// Advance one full step of `params.dt`: `control_substeps` control
    /// sub-steps with the current actuators, then the bodies.
    pub fn step(&mut self) {
        let cdt = self.control_dt();
        for _ in 0..self.params.control_substeps {
            self.control_step(cdt);
        }
        self.body_step();
    }

    /// Advance the robots' wheels, encoders, grabbers and kicker timing by
    /// `dt` seconds (cheap; no rigid-body step). The sim calls this once per
    /// firmware poll, then [`Physics::body_step`] every `control_substeps`.
    pub fn control_step(&mut self, dt: f32) {
        let rp = &self.params.robot;
        let ball_r = self.params.ball_radius_mm * MM;
        let ball_pos = self.world.bodies[self.ball].translation();
        for r in &mut self.robots {
            for k in 0..2 {
                let cmd = r.act.motors[k].clamp(-255, 255);
                let (target, rate) = if r.act.brake {
                    (0.0, rp.brake_decel)
                } else if cmd == 0 {
                    (0.0, rp.coast_decel)
                } else {
                    (cmd as f32 / 255.0 * rp.max_wheel_speed, rp.max_wheel_accel)
                };
                let dv = (target - r.wheel[k]).clamp(-rate * dt, rate * dt);
                r.wheel[k] += dv;
                r.travel[k] += (r.wheel[k] * dt) as f64;
            }
            let rate = match r.act.grabber {
                Grabber::Stop => 0.0,
                Grabber::Open => 1.0 / rp.grabber_open_time,
                Grabber::CloseSlow => -1.0 / rp.grabber_slow_close_time,
                Grabber::CloseFast => -1.0 / rp.grabber_fast_close_time,
            };
            let was = r.opening;
            r.opening = (r.opening + rate * dt).clamp(0.0, 1.0);
            let pose = *self.world.bodies[r.body].position();
            let in_mouth = in_mouth(rp, ball_r, pose.inverse_transform_point(ball_pos));
            if rate < 0.0 && was >= 0.5 && r.opening < 0.5 && in_mouth {
                r.holding = true;
            }
            if r.opening >= 0.5 {
                r.holding = false;
            }
            // kicker: the impulse grows with the time it is on
            if r.act.kicker {
                r.kicker_on_s += dt;
            } else if r.kicker_on_s > 0.0 {
                let ms = r.kicker_on_s * 1000.0;
                r.kicker_on_s = 0.0;
                let speed = ((ms - rp.kick_dead_ms).max(0.0) * rp.kick_gain).min(rp.kick_max_speed);
                if speed > 0.0 && in_mouth {
                    r.holding = false;
                    r.kicks += 1;
                    r.pending_kick = Some(speed);
                }
            }
        }
    }

    /// Set the bodies' velocities from the wheels, resolve holding and
    /// kicks, apply the ball's rolling resistance and step rapier by `dt`.
    pub fn body_step(&mut self) {
        let dt = self.params.dt;
        let rp = &self.params.robot;
        let ball_r = self.params.ball_radius_mm * MM;
        let ball_pos = self.world.bodies[self.ball].translation();
        let mut ball_set: Option<(Vector, Vector)> = None;
        for r in &mut self.robots {
            let pose = *self.world.bodies[r.body].position();
            let local_ball = pose.inverse_transform_point(ball_pos);
            if r.holding && (local_ball - mouth_hold_point(rp, ball_r)).length() > 0.04 {
                // knocked out of the grabbers
                r.holding = false;
            }
            let vl = r.wheel[0] * (1.0 - r.slip[0]);
            let vr = r.wheel[1] * (1.0 - r.slip[1]);
            let v = (vl + vr) / 2.0;
            let w = (vr - vl) / (rp.wheel_base_mm * MM);
            let fwd = pose.rotation.transform_vector(Vector::X);
            let b = &mut self.world.bodies[r.body];
            b.set_linvel(fwd * v, true);
            b.set_angvel(w, true);
            if let Some(speed) = r.pending_kick.take() {
                ball_set = Some((ball_pos, fwd * (v + speed)));
            } else if r.holding {
                let hold = pose.transform_point(mouth_hold_point(rp, ball_r));
                let rel = hold - pose.translation;
                let vel = fwd * v + Vector::new(-rel.y, rel.x) * w;
                ball_set = Some((hold, vel));
            }
            let bar_enabled = r.opening < 0.3 && !r.holding && !in_mouth(rp, ball_r, local_ball);
            if let Some(c) = self.world.colliders.get_mut(r.bar) {
                if c.is_enabled() != bar_enabled {
                    c.set_enabled(bar_enabled);
                }
            }
        }
        let b = &mut self.world.bodies[self.ball];
        if let Some((pos, vel)) = ball_set {
            b.set_translation(pos, true);
            b.set_linvel(vel, true);
        } else {
            let v = b.linvel();
            let s = v.length();
            if s > 0.0 {
                let p = &self.params;
                let ns = (s - p.ball_rolling_decel * dt).max(0.0) * (1.0 - p.ball_damping * dt);
                let nv = if ns < p.ball_stop_speed {
                    Vector::ZERO
                } else {
                    v * (ns / s)
                };
                b.set_linvel(nv, false);
            }
        }
        self.world.step();
        self.time_s += dt as f64;
        self.steps += 1;
    }
}

/// Is the ball (robot frame, m) in the mouth between the grabber arms?
fn in_mouth(rp: &RobotParams, ball_r: f32, local_ball: Vector) -> bool {
    let ff = front_face(rp);
    local_ball.x >= ff - 0.005
        && local_ball.x <= ff + 2.5 * ball_r
        && local_ball.y.abs() <= rp.size_mm * MM / 2.0 - 0.02 - ball_r * 0.5
}

/// Fixed walls round the floor, with a goal pocket in each short end.
fn add_walls(world: &mut PhysicsWorld, params: &PhysicsParams) {
    let t = 0.05f32; // wall half thickness, m
    let l = pitch::LENGTH_MM as f32 * MM;
    let w = pitch::WIDTH_MM as f32 * MM;
    let (gy0, gy1) = pitch::goal_mouth_y();
    let (gy0, gy1) = (gy0 as f32 * MM, gy1 as f32 * MM);
    let gd = pitch::GOAL_DEPTH_MM as f32 * MM;
    let mut parts: Vec<(Pose, SharedShape)> = Vec::new();
    let mut wall = |cx: f32, cy: f32, hx: f32, hy: f32| {
        parts.push((Pose::translation(cx, cy), SharedShape::cuboid(hx, hy)));
    };
    // long walls
    wall(l / 2.0, -t, l / 2.0 + 2.0 * t + gd, t);
    wall(l / 2.0, w + t, l / 2.0 + 2.0 * t + gd, t);
    for x_line in [0.0f32, l] {
        let out = if x_line == 0.0 { -1.0 } else { 1.0 };
        // end wall either side of the goal mouth
        wall(x_line + out * t, gy0 / 2.0, t, gy0 / 2.0);
        wall(x_line + out * t, (w + gy1) / 2.0, t, (w - gy1) / 2.0);
        // goal pocket: side walls and back wall
        let mid = x_line + out * gd / 2.0;
        wall(mid, gy0 - t, gd / 2.0, t);
        wall(mid, gy1 + t, gd / 2.0, t);
        wall(
            x_line + out * (gd + t),
            (gy0 + gy1) / 2.0,
            t,
            (gy1 - gy0) / 2.0 + 2.0 * t,
        );
    }
    world.insert_collider(
        ColliderBuilder::compound(parts)
            .collision_groups(groups::wall())
            .restitution(params.wall_restitution)
            .friction(params.friction)
            .build(),
        None,
    );
}
