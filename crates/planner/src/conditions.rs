//! Named preconditions, shared by the actions. Each reads the world for
//! the action's robot (`ctx.player`), so "attacker in score zone" in the
//! spec's tables is [`IN_SCORE_ZONE`] tested on the attacker.

use world::{Side, Vec2};

use crate::action::{Ctx, Precondition};

/// Where the robot goes to get into the score zone: the nearest point of
/// the zone, pulled in by the position tolerance so that arriving counts.
pub fn score_zone_target(ctx: &Ctx<'_>) -> Option<Vec2> {
    let me = ctx.me()?;
    let z = ctx.world.score_zone();
    let m = ctx
        .params
        .position_tolerance
        .min((z.max.x - z.min.x) / 2.0)
        .min((z.max.y - z.min.y) / 2.0)
        .max(0.0);
    let inner = world::Rect {
        min: z.min + Vec2::new(m, m),
        max: z.max - Vec2::new(m, m),
    };
    Some(inner.clamp(me.pos))
}

/// Heading of the attacking direction (towards the goal we attack).
pub fn upfield_heading(ctx: &Ctx<'_>) -> f64 {
    match ctx.world.attacking_side() {
        Side::Right => 0.0,
        Side::Left => std::f64::consts::PI,
    }
}

/// The pass lane to our teammate is clear (false if the teammate is not tracked).
fn pass_lane_clear(c: &Ctx<'_>) -> bool {
    match (c.me(), c.mate()) {
        (Some(me), Some(mate)) => c.world.path_clear(me.pos, mate.pos, &[me.id, mate.id]),
        _ => false,
    }
}

pub const IN_SCORE_ZONE: Precondition = Precondition {
    name: "in score zone",
    test: |c| c.world.in_score_zone(c.id()),
};
pub const FACING_SCORE_ZONE: Precondition = Precondition {
    name: "facing score zone",
    test: |c| c.facing(score_zone_target(c)),
};
pub const HAS_BALL: Precondition = Precondition {
    name: "has ball",
    test: |c| c.world.has_ball(c.id()),
};
pub const CAN_SCORE: Precondition = Precondition {
    name: "can score",
    test: |c| c.world.can_score(c.id()),
};
pub const CAN_CATCH_BALL: Precondition = Precondition {
    name: "can catch ball",
    test: |c| c.world.can_catch_ball(c.id()),
};
pub const GRABBERS_OPEN: Precondition = Precondition {
    name: "grabbers open",
    test: |c| c.world.grabbers_open(c.id()),
};
pub const GRABBERS_CLOSED: Precondition = Precondition {
    name: "grabbers closed",
    test: |c| c.world.grabbers_closed(c.id()),
};
pub const BALL_STATIC: Precondition = Precondition {
    name: "ball static",
    test: |c| c.world.ball_static(),
};
pub const FACING_BALL: Precondition = Precondition {
    name: "facing ball",
    test: |c| c.facing(c.ball()),
};
pub const BALL_IN_GRAB_RANGE: Precondition = Precondition {
    name: "ball in grab range",
    test: |c| c.world.ball_in_grab_range(c.id()),
};
pub const IN_BLOCKING_POSITION: Precondition = Precondition {
    name: "in blocking position",
    test: |c| c.at(c.world.blocking_position(c.id())),
};
pub const FACING_BLOCKING_POSITION: Precondition = Precondition {
    name: "facing blocking position",
    test: |c| c.facing(c.world.blocking_position(c.id())),
};
pub const AT_GUARD_POSITION: Precondition = Precondition {
    name: "at guard position",
    test: |c| c.at(Some(c.world.guard_position())),
};
pub const FACING_GUARD_POSITION: Precondition = Precondition {
    name: "facing guard position",
    test: |c| c.facing(Some(c.world.guard_position())),
};
pub const AT_INTERCEPT_POINT: Precondition = Precondition {
    name: "at intercept point",
    test: |c| c.at(c.world.intercept_point()),
};
pub const FACING_INTERCEPT_POINT: Precondition = Precondition {
    name: "facing intercept point",
    test: |c| c.facing(c.world.intercept_point()),
};
pub const FACING_TEAMMATE: Precondition = Precondition {
    name: "facing teammate",
    test: |c| c.facing(c.mate().map(|m| m.pos)),
};
pub const PASS_LANE_CLEAR: Precondition = Precondition {
    name: "pass lane clear",
    test: pass_lane_clear,
};
pub const PASS_LANE_BLOCKED: Precondition = Precondition {
    name: "pass lane blocked",
    test: |c| !pass_lane_clear(c),
};
pub const FACING_UPFIELD: Precondition = Precondition {
    name: "facing away from our goal",
    test: |c| {
        c.world
            .is_facing_heading(c.id(), upfield_heading(c), c.params.upfield_tolerance)
    },
};
