//! The spec's `Goal`: an ordered list of actions; the first possible one
//! is the next step.

use tracing::debug;

use crate::action::{Action, Check, Ctx, with};
use crate::actions::*;
use crate::conditions::{AT_GUARD_POSITION, AT_INTERCEPT_POINT};

/// A strategy for one situation: an ordered list of actions, the one
/// closest to the goal's aim first.
pub trait Goal {
    /// The goal's name, as in the tables.
    fn name(&self) -> &'static str;

    /// The actions, in the order they are tried.
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>>;

    /// The first action whose preconditions all hold, recording every test
    /// in `log`; `None` if none is possible.
    fn generate_action<'w>(
        &self,
        ctx: Ctx<'w>,
        log: &mut Vec<Check>,
    ) -> Option<Box<dyn Action + 'w>> {
        let found = self.actions(ctx).into_iter().find(|a| a.is_possible(log));
        if found.is_none() {
            debug!(goal = self.name(), "no action possible");
        }
        found
    }
}

/// Spec table 1: get into the score zone and face the defender.
#[derive(Clone, Copy, Debug, Default)]
pub struct AttackPosition;

impl Goal for AttackPosition {
    fn name(&self) -> &'static str {
        "AttackPosition"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![
            Box::new(TurnToDefenderToReceive::new(ctx)),
            Box::new(GoToScoreZone::new(ctx)),
            Box::new(TurnToScoreZone::new(ctx)),
        ]
    }
}

/// Spec table 2: shoot, turning to the goal first.
#[derive(Clone, Copy, Debug, Default)]
pub struct Score;

impl Goal for Score {
    fn name(&self) -> &'static str {
        "Score"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![Box::new(Shoot::new(ctx)), Box::new(TurnToGoal::new(ctx))]
    }
}

/// Spec table 3: get the ball into the grabbers.
#[derive(Clone, Copy, Debug, Default)]
pub struct GetBall;

fn get_ball_actions<'w>(ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
    vec![
        Box::new(GrabBall::new(ctx)),
        Box::new(GoToGrabStaticBall::new(ctx)),
        Box::new(OpenGrabbers::new(ctx)),
        Box::new(GoToBallOpeningDistance::new(ctx)),
        Box::new(TurnToBall::new(ctx)),
    ]
}

impl Goal for GetBall {
    fn name(&self) -> &'static str {
        "GetBall"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        get_ball_actions(ctx)
    }
}

/// Spec table 4: stand between their ball holder and its teammate.
#[derive(Clone, Copy, Debug, Default)]
pub struct AttackerBlock;

impl Goal for AttackerBlock {
    fn name(&self) -> &'static str {
        "AttackerBlock"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![
            Box::new(TurnToBlockingAngle::new(ctx)),
            Box::new(GoToBlockingPosition::new(ctx)),
            Box::new(TurnToFaceBlockingPosition::new(ctx)),
        ]
    }
}

/// Defender: stand on the guard line between the ball and our goal, facing
/// the ball.
#[derive(Clone, Copy, Debug, Default)]
pub struct DefendGoal;

impl Goal for DefendGoal {
    fn name(&self) -> &'static str {
        "DefendGoal"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![
            Box::new(with(TurnToBall::new(ctx), &[AT_GUARD_POSITION])),
            Box::new(GoToGuardPosition::new(ctx)),
            Box::new(TurnToGuardPosition::new(ctx)),
        ]
    }
}

/// Defender: get in the way of a ball rolling at our goal.
#[derive(Clone, Copy, Debug, Default)]
pub struct Intercept;

impl Goal for Intercept {
    fn name(&self) -> &'static str {
        "Intercept"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![
            Box::new(with(TurnToBall::new(ctx), &[AT_INTERCEPT_POINT])),
            Box::new(GoToInterceptPoint::new(ctx)),
            Box::new(TurnToInterceptPoint::new(ctx)),
        ]
    }
}

/// Defender: a free ball in our half: kick it away if it is at the
/// grabbers and we face upfield, else get it (as GetBall).
#[derive(Clone, Copy, Debug, Default)]
pub struct Clear;

impl Goal for Clear {
    fn name(&self) -> &'static str {
        "Clear"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        let mut v: Vec<Box<dyn Action + 'w>> = vec![Box::new(KickClear::new(ctx))];
        v.extend(get_ball_actions(ctx));
        v
    }
}

/// Defender holding the ball: pass to our attacker, or clear upfield when
/// the lane is blocked.
#[derive(Clone, Copy, Debug, Default)]
pub struct PassToAttacker;

impl Goal for PassToAttacker {
    fn name(&self) -> &'static str {
        "PassToAttacker"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![
            Box::new(Pass::new(ctx)),
            Box::new(ClearUpfield::new(ctx)),
            Box::new(TurnToAttacker::new(ctx)),
        ]
    }
}
