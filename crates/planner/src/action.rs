//! The spec's `Action`: named preconditions, `perform(comms)`, `get_delay`.

use std::time::Duration;

use protocol::{DeviceId, Instruction, Program};
use serde::{Deserialize, Serialize};
use tracing::debug;
use world::{Player, RobotId, RobotState, Vec2, World, angle_diff};

use crate::comms::{Comms, SendError};
use crate::params::PlannerParams;

/// What an action knows: the world, which of our robots it drives (and its
/// radio id), and the planner's parameters.
#[derive(Clone, Copy, Debug)]
pub struct Ctx<'w> {
    pub world: &'w World,
    pub player: Player,
    pub device: DeviceId,
    pub params: &'w PlannerParams,
}

impl<'w> Ctx<'w> {
    /// Our robot's id.
    pub fn id(&self) -> RobotId {
        self.world.our(self.player)
    }
    /// Our robot's state, if tracked.
    pub fn me(&self) -> Option<&'w RobotState> {
        self.world.robot(self.world.our(self.player))
    }
    /// Our teammate's state, if tracked.
    pub fn mate(&self) -> Option<&'w RobotState> {
        self.world.robot(self.world.our(self.player.other()))
    }
    /// The ball's position, if known.
    pub fn ball(&self) -> Option<Vec2> {
        self.world.ball().map(|b| b.pos)
    }
    /// Facing `p` within the planner's tolerance.
    pub fn facing(&self, p: Option<Vec2>) -> bool {
        p.is_some_and(|p| {
            self.world
                .is_facing(self.id(), p, self.params.facing_tolerance)
        })
    }
    /// Within the position tolerance of `p`.
    pub fn at(&self, p: Option<Vec2>) -> bool {
        p.is_some_and(|p| {
            self.world
                .is_at(self.id(), p, self.params.position_tolerance)
        })
    }
}

/// A precondition's test.
pub type Test = fn(&Ctx<'_>) -> bool;

/// A named precondition (the spec's `(condition, name)` pair).
#[derive(Clone, Copy, Debug)]
pub struct Precondition {
    pub name: &'static str,
    pub test: Test,
}

/// One precondition test, as recorded for the decision log.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Check {
    pub action: String,
    pub precondition: String,
    pub passed: bool,
}

/// One instruction to one robot, with preconditions for its execution.
///
/// Implement `name`, `ctx` and `program` (and `preconditions`,
/// `get_delay` where the defaults do not fit). `perform` sends `program`
/// with one call to the comms; override it only with the same rule: no more
/// than one call per run (the planner refuses a second).
pub trait Action {
    /// The action's name, as in the tables.
    fn name(&self) -> &'static str;

    /// The context the action was made with.
    fn ctx(&self) -> &Ctx<'_>;

    /// Named preconditions, tested in order. Default: none.
    fn preconditions(&self) -> Vec<Precondition> {
        Vec::new()
    }

    /// The program `perform` sends; `None` sends nothing.
    fn program(&self) -> Option<Program>;

    /// Test the preconditions in order, logging each test (tracing, debug
    /// level) and recording it in `log`; stops at the first false one.
    fn is_possible(&self, log: &mut Vec<Check>) -> bool {
        let ctx = self.ctx();
        debug!(robot = ctx.player.name(), "Testing action: {}", self.name());
        for p in self.preconditions() {
            let passed = (p.test)(ctx);
            log.push(Check {
                action: self.name().to_string(),
                precondition: p.name.to_string(),
                passed,
            });
            if !passed {
                debug!(
                    robot = ctx.player.name(),
                    "Precondition is false: {}", p.name
                );
                return false;
            }
        }
        debug!(
            robot = ctx.player.name(),
            "Action possible: {}",
            self.name()
        );
        true
    }

    /// Do comms to perform the action: at most one call to `comms`.
    /// Returns the program sent, if any.
    fn perform(&self, comms: &mut dyn Comms) -> Result<Option<Program>, SendError> {
        match self.program() {
            Some(p) => {
                comms.send(self.ctx().device, &p)?;
                Ok(Some(p))
            }
            None => Ok(None),
        }
    }

    /// Time until the planner should run again. Default: the planner's
    /// default delay.
    fn get_delay(&self) -> Duration {
        self.ctx().params.default_delay
    }
}

/// An action with extra preconditions tested before its own (the spec's
/// `additional_preconds`).
pub struct With<A> {
    pub action: A,
    pub extra: Vec<Precondition>,
}

/// Give `action` the extra preconditions `extra`.
pub fn with<A: Action>(action: A, extra: &[Precondition]) -> With<A> {
    With {
        action,
        extra: extra.to_vec(),
    }
}

impl<A: Action> Action for With<A> {
    fn name(&self) -> &'static str {
        self.action.name()
    }
    fn ctx(&self) -> &Ctx<'_> {
        self.action.ctx()
    }
    fn preconditions(&self) -> Vec<Precondition> {
        let mut p = self.extra.clone();
        p.extend(self.action.preconditions());
        p
    }
    fn program(&self) -> Option<Program> {
        self.action.program()
    }
    fn perform(&self, comms: &mut dyn Comms) -> Result<Option<Program>, SendError> {
        self.action.perform(comms)
    }
    fn get_delay(&self) -> Duration {
        self.action.get_delay()
    }
}

// ----- building programs -----

/// One-instruction program (always fits a frame).
pub fn single(i: Instruction) -> Program {
    let mut p = Program::new();
    let _ = p.try_push(i);
    p
}

/// The spin, in arc-minutes clockwise, that turns `ctx`'s robot to
/// `heading` (radians CCW) the short way round.
pub fn spin_minutes(ctx: &Ctx<'_>, heading: f64) -> i16 {
    let Some(me) = ctx.me() else { return 0 };
    let ccw = angle_diff(heading, me.heading);
    (-ccw.to_degrees() * 60.0)
        .round()
        .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// Program and delay turning to `heading`.
pub fn turn_to_heading(ctx: &Ctx<'_>, heading: f64) -> (Program, Duration) {
    let minutes = spin_minutes(ctx, heading);
    let secs = f64::from(minutes).abs() / 60.0 / ctx.params.spin_rate_deg_s.max(1.0)
        + ctx.params.turn_settle.as_secs_f64();
    (
        single(Instruction::Spin(minutes)),
        ctx.params
            .clamp_delay(Duration::from_secs_f64(secs.clamp(0.0, 10.0))),
    )
}

/// Program and delay turning to face `target`.
pub fn turn_to_point(ctx: &Ctx<'_>, target: Option<Vec2>) -> Option<(Program, Duration)> {
    let me = ctx.me()?;
    let t = target?;
    Some(turn_to_heading(ctx, me.pos.angle_to(t)))
}

/// Program and delay moving `distance` mm forward (negative: back),
/// limited to `max_move_mm`.
pub fn move_by(ctx: &Ctx<'_>, distance: f64) -> (Program, Duration) {
    let max = ctx.params.max_move_mm.clamp(0.0, f64::from(i16::MAX));
    let d = if distance.is_finite() { distance } else { 0.0 };
    let mm = d.clamp(-max, max).round() as i16;
    let secs = f64::from(mm).abs() / ctx.params.drive_speed_mm_s.max(1.0);
    let delay = Duration::from_secs_f64(secs.clamp(0.0, 10.0)).min(ctx.params.max_move_delay);
    (single(Instruction::Move(mm)), ctx.params.clamp_delay(delay))
}

/// Program and delay driving forward to `target` (the robot is facing it).
pub fn drive_to(
    ctx: &Ctx<'_>,
    target: Option<Vec2>,
    stop_short: f64,
) -> Option<(Program, Duration)> {
    let me = ctx.me()?;
    let t = target?;
    Some(move_by(ctx, me.pos.distance(t) - stop_short))
}

/// Program and delay of a kick to send the ball `distance` mm.
pub fn kick(ctx: &Ctx<'_>, distance: f64) -> (Program, Duration) {
    let ms = ctx.params.kick_ms(distance);
    (
        single(Instruction::Kick(ms)),
        ctx.params.clamp_delay(Duration::from_millis(
            u64::from(ms) + ctx.params.kick_settle_ms,
        )),
    )
}
