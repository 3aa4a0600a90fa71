//! The actions of the attacker's (spec tables 1-4) and the defender's goals.
//! Each is one instruction with its preconditions; all work for either of
//! our robots (`ctx.player`).

use std::time::Duration;

use protocol::{Instruction, Program};

use crate::action::{
    Action, Ctx, Precondition, drive_to, kick, move_by, single, turn_to_heading, turn_to_point,
};
use crate::conditions::*;

/// Defines an action type: a struct holding its [`Ctx`], its precondition
/// list, and a `plan` computing (program, delay).
macro_rules! action {
    ($(#[$m:meta])* $name:ident, [$($pre:expr),* $(,)?], |$ctx:ident| $plan:expr) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug)]
        pub struct $name<'w> {
            pub ctx: Ctx<'w>,
        }

        impl<'w> $name<'w> {
            pub fn new(ctx: Ctx<'w>) -> Self {
                $name { ctx }
            }

            fn plan(&self) -> Option<(Program, Duration)> {
                let $ctx = &self.ctx;
                $plan
            }
        }

        impl Action for $name<'_> {
            fn name(&self) -> &'static str {
                stringify!($name)
            }
            fn ctx(&self) -> &Ctx<'_> {
                &self.ctx
            }
            fn preconditions(&self) -> Vec<Precondition> {
                vec![$($pre),*]
            }
            fn program(&self) -> Option<Program> {
                self.plan().map(|p| p.0)
            }
            fn get_delay(&self) -> Duration {
                self.plan()
                    .map(|p| p.1)
                    .unwrap_or(self.ctx.params.default_delay)
            }
        }
    };
}

fn grabbers(ctx: &Ctx<'_>, i: Instruction) -> Option<(Program, Duration)> {
    Some((
        single(i),
        ctx.params
            .clamp_delay(Duration::from_millis(ctx.params.grabber_ms)),
    ))
}

// ----- AttackPosition (table 1) -----

action!(
    /// Turn to face our teammate, to receive a pass (the ball if the
    /// teammate is not tracked).
    TurnToDefenderToReceive,
    [IN_SCORE_ZONE],
    |c| turn_to_point(c, c.mate().map(|m| m.pos).or(c.ball()))
);
action!(
    /// Drive to the nearest point of the score zone.
    GoToScoreZone,
    [FACING_SCORE_ZONE],
    |c| drive_to(c, score_zone_target(c), 0.0)
);
action!(
    /// Turn to face the nearest point of the score zone.
    TurnToScoreZone,
    [],
    |c| turn_to_point(c, score_zone_target(c))
);

// ----- Score (table 2) -----

action!(
    /// Kick at the goal, for the distance to the goal line plus the
    /// overshoot.
    Shoot,
    [HAS_BALL, CAN_SCORE],
    |c| {
        let me = c.me()?;
        let target = c.world.shot_target(c.id())?;
        Some(kick(c, me.pos.distance(target) + c.params.shot_overshoot_mm))
    }
);
action!(
    /// Turn to the best clear aim point in the goal mouth.
    TurnToGoal,
    [HAS_BALL],
    |c| turn_to_point(c, c.world.best_shot_target(c.id()))
);

// ----- GetBall (table 3; also the defender's Clear) -----

action!(
    /// Close the grabbers on the ball.
    GrabBall,
    [CAN_CATCH_BALL, GRABBERS_OPEN],
    |c| grabbers(c, Instruction::CloseGrabbers)
);
action!(
    /// Drive up to a static ball so that it ends between the grabbers.
    GoToGrabStaticBall,
    [BALL_STATIC, FACING_BALL, GRABBERS_OPEN],
    |c| drive_to(c, c.ball(), c.world.params().hold_distance)
);
action!(
    /// Open the grabbers (the ball is near).
    OpenGrabbers,
    [BALL_IN_GRAB_RANGE, GRABBERS_CLOSED],
    |c| grabbers(c, Instruction::OpenGrabbers)
);
action!(
    /// Drive towards the ball, stopping at the grabber-opening distance
    /// (never backing off).
    GoToBallOpeningDistance,
    [FACING_BALL],
    |c| {
        let me = c.me()?;
        let ball = c.ball()?;
        Some(move_by(
            c,
            (me.pos.distance(ball) - c.params.opening_distance).max(0.0),
        ))
    }
);
action!(
    /// Turn to face the ball.
    TurnToBall,
    [],
    |c| turn_to_point(c, c.ball())
);

// ----- AttackerBlock (table 4) -----

action!(
    /// In the blocking position: face the ball, so a pass runs into the
    /// grabbers.
    TurnToBlockingAngle,
    [IN_BLOCKING_POSITION],
    |c| turn_to_point(c, c.ball())
);
action!(
    /// Drive to the blocking position.
    GoToBlockingPosition,
    [FACING_BLOCKING_POSITION],
    |c| drive_to(c, c.world.blocking_position(c.id()), 0.0)
);
action!(
    /// Turn to face the blocking position.
    TurnToFaceBlockingPosition,
    [],
    |c| turn_to_point(c, c.world.blocking_position(c.id()))
);

// ----- the defender's DefendGoal and Intercept -----

action!(
    /// Drive to the guard position (on the guard line, between ball and goal).
    GoToGuardPosition,
    [FACING_GUARD_POSITION],
    |c| drive_to(c, Some(c.world.guard_position()), 0.0)
);
action!(
    /// Turn to face the guard position.
    TurnToGuardPosition,
    [],
    |c| turn_to_point(c, Some(c.world.guard_position()))
);
action!(
    /// Drive to where the rolling ball will cross the guard line.
    GoToInterceptPoint,
    [FACING_INTERCEPT_POINT],
    |c| drive_to(c, c.world.intercept_point(), 0.0)
);
action!(
    /// Turn to face the intercept point.
    TurnToInterceptPoint,
    [],
    |c| turn_to_point(c, c.world.intercept_point())
);

// ----- the defender's Clear and PassToAttacker -----

action!(
    /// The ball is at the grabbers and we face upfield: kick it away at
    /// full strength without stopping to grab it.
    KickClear,
    [CAN_CATCH_BALL, FACING_UPFIELD],
    |c| Some(kick(c, c.world.pitch().params.length))
);
action!(
    /// Pass to our attacker: a kick for the distance to it.
    Pass,
    [HAS_BALL, FACING_TEAMMATE, PASS_LANE_CLEAR],
    |c| {
        let me = c.me()?;
        let mate = c.mate()?;
        Some(kick(c, me.pos.distance(mate.pos)))
    }
);
action!(
    /// No pass possible, facing upfield: clear the ball at full strength.
    ClearUpfield,
    [HAS_BALL, PASS_LANE_BLOCKED, FACING_UPFIELD],
    |c| Some(kick(c, c.world.pitch().params.length))
);
action!(
    /// Turn (holding the ball) to face our attacker; upfield if it is not
    /// tracked.
    TurnToAttacker,
    [HAS_BALL],
    |c| match c.mate() {
        Some(m) => turn_to_point(c, Some(m.pos)),
        None => Some(turn_to_heading(c, upfield_heading(c))),
    }
);
