//! One test per goal-selection row and per action precondition, plus
//! plan_and_act walk-throughs.

use std::f64::consts::{FRAC_PI_2, PI};
use std::time::Duration;

use protocol::{DeviceId, Instruction, Program};
use world::{
    BallState, BallStatus, Grabbers, Player, Possession, RobotId, RobotState, Side, Team, Vec2,
    World, WorldParams,
};

use crate::action::{Action, Check, Ctx};
use crate::actions::*;
use crate::comms::{Comms, RecordingComms, SendError};
use crate::goal::*;
use crate::params::PlannerParams;
use crate::strategy::{AttackerStrategy, DefenderStrategy, Strategy};
use crate::{Planner, grabber_effect, with};

// ----- set-up helpers -----

/// Yellow defends the left goal and attacks x = 3000.
fn world() -> World {
    World::new(WorldParams::default(), Team::Yellow, Side::Left)
}

fn put(w: &mut World, id: RobotId, x: f64, y: f64, heading: f64) {
    w.set_robot(RobotState::at(id, Vec2::new(x, y), heading));
}

fn ball(w: &mut World, x: f64, y: f64) {
    w.set_ball(Some(BallState::at(Vec2::new(x, y), Vec2::ZERO)));
}

fn rolling(w: &mut World, x: f64, y: f64, vx: f64, vy: f64) {
    w.set_ball(Some(BallState::at(Vec2::new(x, y), Vec2::new(vx, vy))));
}

fn a(w: &World) -> RobotId {
    w.our(Player::Attacker)
}
fn d(w: &World) -> RobotId {
    w.our(Player::Defender)
}
fn ta(w: &World) -> RobotId {
    w.their(Player::Attacker)
}
fn td(w: &World) -> RobotId {
    w.their(Player::Defender)
}

static PARAMS: std::sync::LazyLock<PlannerParams> =
    std::sync::LazyLock::new(PlannerParams::default);

fn ctx(w: &World, player: Player) -> Ctx<'_> {
    Ctx {
        world: w,
        player,
        device: DeviceId::ROBOT_2,
        params: &PARAMS,
    }
}

/// `Ok(())`: the action is possible. `Err(name)`: it is not, and the
/// precondition that stopped it is `name`.
fn expect(action: &dyn Action, outcome: Result<(), &str>) {
    let mut log: Vec<Check> = Vec::new();
    let possible = action.is_possible(&mut log);
    match outcome {
        Ok(()) => {
            assert!(possible, "{} should be possible: {log:?}", action.name());
            assert!(log.iter().all(|c| c.passed));
        }
        Err(name) => {
            assert!(
                !possible,
                "{} should not be possible: {log:?}",
                action.name()
            );
            let last = log.last().expect("a failed check");
            assert_eq!(
                (
                    last.precondition.as_str(),
                    last.passed,
                    last.action.as_str()
                ),
                (name, false, action.name())
            );
        }
    }
}

fn only(p: &Option<Program>) -> Instruction {
    let p = p.expect("a program");
    assert_eq!(p.len(), 1, "{p:?}");
    p.instructions()[0]
}

// ----- spec table 5: goal by possession (attacker) -----

fn attacker_goal(w: &World) -> &'static str {
    AttackerStrategy
        .select_goal(&ctx(w, Player::Attacker))
        .name()
}

/// Our attacker at (1500, 1100) facing +x; helpers put the ball where the
/// row needs it.
fn possession_world(p: Possession) -> World {
    let mut w = world();
    let (at, dt, tat, tdt) = (a(&w), d(&w), ta(&w), td(&w));
    put(&mut w, at, 1500.0, 1100.0, 0.0);
    put(&mut w, dt, 300.0, 1100.0, 0.0);
    put(&mut w, tat, 1000.0, 600.0, PI);
    put(&mut w, tdt, 2700.0, 1100.0, PI);
    match p {
        Possession::OurAttacker => {
            w.record_grabbers(Player::Attacker, Grabbers::Closed);
            ball(&mut w, 1590.0, 1100.0);
        }
        Possession::OurDefender => {
            w.record_grabbers(Player::Defender, Grabbers::Closed);
            ball(&mut w, 390.0, 1100.0);
        }
        Possession::TheirAttacker => ball(&mut w, 910.0, 600.0),
        Possession::TheirDefender => ball(&mut w, 2610.0, 1100.0),
        Possession::Free => ball(&mut w, 1500.0, 1800.0),
    }
    assert_eq!(w.possession(), p);
    w
}

#[test]
fn table5_our_attacker_has_ball_selects_score() {
    assert_eq!(
        attacker_goal(&possession_world(Possession::OurAttacker)),
        "Score"
    );
}

#[test]
fn table5_our_defender_has_ball_selects_attack_position() {
    assert_eq!(
        attacker_goal(&possession_world(Possession::OurDefender)),
        "AttackPosition"
    );
}

#[test]
fn table5_their_attacker_has_ball_selects_attack_position() {
    assert_eq!(
        attacker_goal(&possession_world(Possession::TheirAttacker)),
        "AttackPosition"
    );
}

#[test]
fn table5_their_defender_has_ball_selects_attacker_block() {
    assert_eq!(
        attacker_goal(&possession_world(Possession::TheirDefender)),
        "AttackerBlock"
    );
}

#[test]
fn table5_ball_free_selects_get_ball() {
    assert_eq!(
        attacker_goal(&possession_world(Possession::Free)),
        "GetBall"
    );
}

// ----- defender goal table (README) -----

fn defender_goal(w: &World) -> &'static str {
    DefenderStrategy
        .select_goal(&ctx(w, Player::Defender))
        .name()
}

#[test]
fn defender_our_defender_has_ball_selects_pass_to_attacker() {
    assert_eq!(
        defender_goal(&possession_world(Possession::OurDefender)),
        "PassToAttacker"
    );
}

#[test]
fn defender_our_attacker_has_ball_selects_defend_goal() {
    assert_eq!(
        defender_goal(&possession_world(Possession::OurAttacker)),
        "DefendGoal"
    );
}

#[test]
fn defender_their_attacker_has_ball_selects_defend_goal() {
    assert_eq!(
        defender_goal(&possession_world(Possession::TheirAttacker)),
        "DefendGoal"
    );
}

#[test]
fn defender_their_defender_has_ball_selects_defend_goal() {
    assert_eq!(
        defender_goal(&possession_world(Possession::TheirDefender)),
        "DefendGoal"
    );
}

#[test]
fn defender_free_ball_rolling_at_our_goal_selects_intercept() {
    let mut w = possession_world(Possession::Free);
    rolling(&mut w, 1200.0, 1800.0, -900.0, -700.0);
    assert_eq!(defender_goal(&w), "Intercept");
}

#[test]
fn defender_free_ball_in_our_half_selects_clear() {
    let mut w = possession_world(Possession::Free);
    ball(&mut w, 1000.0, 1800.0);
    assert_eq!(defender_goal(&w), "Clear");
}

#[test]
fn defender_free_ball_in_their_half_selects_defend_goal() {
    let mut w = possession_world(Possession::Free);
    ball(&mut w, 2200.0, 1800.0);
    assert_eq!(defender_goal(&w), "DefendGoal");
}

// ----- table 1: AttackPosition -----

#[test]
fn turn_to_defender_to_receive_needs_in_score_zone() {
    let mut w = world();
    let (at, dt) = (a(&w), d(&w));
    put(&mut w, dt, 300.0, 1100.0, 0.0);
    put(&mut w, at, 2000.0, 1100.0, 0.0);
    let action = TurnToDefenderToReceive::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // Facing +x, the defender is behind: half a turn (either way).
    assert_eq!(only(&action.program()), Instruction::Spin(-10800));
    put(&mut w, at, 1200.0, 1100.0, 0.0);
    expect(
        &TurnToDefenderToReceive::new(ctx(&w, Player::Attacker)),
        Err("in score zone"),
    );
}

#[test]
fn go_to_score_zone_needs_facing_score_zone() {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 1000.0, 1100.0, 0.0);
    let action = GoToScoreZone::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // The zone starts at x = 1750; 60 mm in.
    assert_eq!(only(&action.program()), Instruction::Move(810));
    put(&mut w, at, 1000.0, 1100.0, FRAC_PI_2);
    expect(
        &GoToScoreZone::new(ctx(&w, Player::Attacker)),
        Err("facing score zone"),
    );
}

#[test]
fn turn_to_score_zone_has_no_preconditions() {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 1000.0, 1100.0, FRAC_PI_2);
    let action = TurnToScoreZone::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // From facing +y to facing +x: 90 degrees clockwise.
    assert_eq!(only(&action.program()), Instruction::Spin(5400));
}

// ----- table 2: Score -----

fn holding_world(heading: f64) -> World {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 2000.0, 1100.0, heading);
    w.record_grabbers(Player::Attacker, Grabbers::Closed);
    w.set_ball(Some(BallState {
        pos: Vec2::ZERO,
        vel: Vec2::ZERO,
        status: BallStatus::Held { by: at },
    }));
    w
}

#[test]
fn shoot_needs_has_ball() {
    let mut w = holding_world(0.0);
    let action = Shoot::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // 1000 mm to the goal line, plus 500: 170 + 54 = 224 ms.
    assert_eq!(only(&action.program()), Instruction::Kick(224));
    w.set_ball(None);
    expect(&Shoot::new(ctx(&w, Player::Attacker)), Err("has ball"));
}

#[test]
fn shoot_needs_can_score() {
    let w = holding_world(0.6);
    expect(&Shoot::new(ctx(&w, Player::Attacker)), Err("can score"));
    let mut w = holding_world(0.0);
    let t = td(&w);
    put(&mut w, t, 2800.0, 1100.0, PI);
    expect(&Shoot::new(ctx(&w, Player::Attacker)), Err("can score"));
}

#[test]
fn turn_to_goal_needs_has_ball() {
    let mut w = holding_world(FRAC_PI_2);
    let action = TurnToGoal::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    match only(&action.program()) {
        // Clockwise, towards the goal, within the mouth.
        Instruction::Spin(m) => assert!((4000..=5400).contains(&m), "{m}"),
        i => panic!("{i:?}"),
    }
    w.set_ball(None);
    expect(&TurnToGoal::new(ctx(&w, Player::Attacker)), Err("has ball"));
}

// ----- table 3: GetBall -----

/// Attacker at (1000, 1000) facing +x, ball `dx` mm ahead.
fn ball_ahead(dx: f64, grabbers: Grabbers) -> World {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, 0.0);
    ball(&mut w, 1000.0 + dx, 1000.0);
    w.record_grabbers(Player::Attacker, grabbers);
    w
}

#[test]
fn grab_ball_needs_can_catch_ball() {
    let w = ball_ahead(90.0, Grabbers::Open);
    let action = GrabBall::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::CloseGrabbers);
    let w = ball_ahead(250.0, Grabbers::Open);
    expect(
        &GrabBall::new(ctx(&w, Player::Attacker)),
        Err("can catch ball"),
    );
}

#[test]
fn grab_ball_needs_grabbers_open() {
    let w = ball_ahead(90.0, Grabbers::Closed);
    expect(
        &GrabBall::new(ctx(&w, Player::Attacker)),
        Err("grabbers open"),
    );
}

#[test]
fn go_to_grab_static_ball_needs_ball_static() {
    let w = ball_ahead(400.0, Grabbers::Open);
    let action = GoToGrabStaticBall::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // Stop with the ball at the hold point, 77 mm ahead.
    assert_eq!(only(&action.program()), Instruction::Move(323));
    let mut w = ball_ahead(400.0, Grabbers::Open);
    rolling(&mut w, 1400.0, 1000.0, 300.0, 0.0);
    expect(
        &GoToGrabStaticBall::new(ctx(&w, Player::Attacker)),
        Err("ball static"),
    );
}

#[test]
fn go_to_grab_static_ball_needs_facing_ball() {
    let mut w = ball_ahead(400.0, Grabbers::Open);
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, 1.0);
    expect(
        &GoToGrabStaticBall::new(ctx(&w, Player::Attacker)),
        Err("facing ball"),
    );
}

#[test]
fn go_to_grab_static_ball_needs_grabbers_open() {
    let w = ball_ahead(400.0, Grabbers::Closed);
    expect(
        &GoToGrabStaticBall::new(ctx(&w, Player::Attacker)),
        Err("grabbers open"),
    );
}

#[test]
fn open_grabbers_needs_ball_in_grab_range() {
    let w = ball_ahead(280.0, Grabbers::Closed);
    let action = OpenGrabbers::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::OpenGrabbers);
    let w = ball_ahead(600.0, Grabbers::Closed);
    expect(
        &OpenGrabbers::new(ctx(&w, Player::Attacker)),
        Err("ball in grab range"),
    );
}

#[test]
fn open_grabbers_needs_grabbers_closed() {
    let w = ball_ahead(280.0, Grabbers::Open);
    expect(
        &OpenGrabbers::new(ctx(&w, Player::Attacker)),
        Err("grabbers closed"),
    );
    // Never commanded: treated as closed, so the robot opens them.
    let w = ball_ahead(280.0, Grabbers::Unknown);
    expect(&OpenGrabbers::new(ctx(&w, Player::Attacker)), Ok(()));
}

#[test]
fn go_to_ball_opening_distance_needs_facing_ball() {
    let w = ball_ahead(1000.0, Grabbers::Closed);
    let action = GoToBallOpeningDistance::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Move(750));
    // Already closer than the opening distance: no backing off.
    let w = ball_ahead(200.0, Grabbers::Open);
    assert_eq!(
        only(&GoToBallOpeningDistance::new(ctx(&w, Player::Attacker)).program()),
        Instruction::Move(0)
    );
    let mut w = ball_ahead(1000.0, Grabbers::Closed);
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, PI);
    expect(
        &GoToBallOpeningDistance::new(ctx(&w, Player::Attacker)),
        Err("facing ball"),
    );
}

#[test]
fn turn_to_ball_has_no_preconditions() {
    let mut w = ball_ahead(1000.0, Grabbers::Closed);
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, -FRAC_PI_2);
    let action = TurnToBall::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    // From facing -y to +x: 90 degrees counter-clockwise = -5400 clockwise.
    assert_eq!(only(&action.program()), Instruction::Spin(-5400));
}

// ----- table 4: AttackerBlock -----

fn block_world(at_pos: Vec2, heading: f64) -> World {
    let mut w = possession_world(Possession::TheirDefender);
    let at = a(&w);
    put(&mut w, at, at_pos.x, at_pos.y, heading);
    w
}

#[test]
fn turn_to_blocking_angle_needs_in_blocking_position() {
    let w = possession_world(Possession::TheirDefender);
    let p = w.blocking_position(a(&w)).unwrap();
    let w = block_world(p, PI / 2.0);
    let action = TurnToBlockingAngle::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert!(matches!(only(&action.program()), Instruction::Spin(_)));
    let w = block_world(p + Vec2::new(200.0, 0.0), PI / 2.0);
    expect(
        &TurnToBlockingAngle::new(ctx(&w, Player::Attacker)),
        Err("in blocking position"),
    );
}

#[test]
fn go_to_blocking_position_needs_facing_blocking_position() {
    let w = possession_world(Possession::TheirDefender);
    let p = w.blocking_position(a(&w)).unwrap();
    let from = p + Vec2::new(-500.0, 0.0);
    let w = block_world(from, 0.0);
    let action = GoToBlockingPosition::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Move(500));
    let w = block_world(from, PI);
    expect(
        &GoToBlockingPosition::new(ctx(&w, Player::Attacker)),
        Err("facing blocking position"),
    );
}

#[test]
fn turn_to_face_blocking_position_has_no_preconditions() {
    let w = block_world(Vec2::new(500.0, 300.0), 0.0);
    let action = TurnToFaceBlockingPosition::new(ctx(&w, Player::Attacker));
    expect(&action, Ok(()));
    assert!(matches!(only(&action.program()), Instruction::Spin(_)));
}

// ----- defender: DefendGoal, Intercept -----

#[test]
fn defend_goal_turn_to_ball_needs_at_guard_position() {
    let mut w = world();
    let dt = d(&w);
    ball(&mut w, 1500.0, 1100.0);
    put(&mut w, dt, 250.0, 1100.0, FRAC_PI_2);
    let action = with(
        TurnToBall::new(ctx(&w, Player::Defender)),
        &[crate::conditions::AT_GUARD_POSITION],
    );
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Spin(5400));
    put(&mut w, dt, 600.0, 1100.0, FRAC_PI_2);
    let action = with(
        TurnToBall::new(ctx(&w, Player::Defender)),
        &[crate::conditions::AT_GUARD_POSITION],
    );
    expect(&action, Err("at guard position"));
}

#[test]
fn go_to_guard_position_needs_facing_guard_position() {
    let mut w = world();
    let dt = d(&w);
    ball(&mut w, 1500.0, 1100.0);
    put(&mut w, dt, 650.0, 1100.0, PI);
    let action = GoToGuardPosition::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Move(400));
    put(&mut w, dt, 650.0, 1100.0, 0.0);
    expect(
        &GoToGuardPosition::new(ctx(&w, Player::Defender)),
        Err("facing guard position"),
    );
    expect(&TurnToGuardPosition::new(ctx(&w, Player::Defender)), Ok(()));
}

#[test]
fn intercept_turn_to_ball_needs_at_intercept_point() {
    let mut w = world();
    let dt = d(&w);
    rolling(&mut w, 1250.0, 1100.0, -1000.0, 100.0);
    put(&mut w, dt, 250.0, 1200.0, 0.5);
    let action = with(
        TurnToBall::new(ctx(&w, Player::Defender)),
        &[crate::conditions::AT_INTERCEPT_POINT],
    );
    expect(&action, Ok(()));
    put(&mut w, dt, 250.0, 900.0, 0.5);
    let action = with(
        TurnToBall::new(ctx(&w, Player::Defender)),
        &[crate::conditions::AT_INTERCEPT_POINT],
    );
    expect(&action, Err("at intercept point"));
}

#[test]
fn go_to_intercept_point_needs_facing_intercept_point() {
    let mut w = world();
    let dt = d(&w);
    rolling(&mut w, 1250.0, 1100.0, -1000.0, 100.0);
    put(&mut w, dt, 250.0, 800.0, FRAC_PI_2);
    let action = GoToInterceptPoint::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Move(400));
    put(&mut w, dt, 250.0, 800.0, -FRAC_PI_2);
    expect(
        &GoToInterceptPoint::new(ctx(&w, Player::Defender)),
        Err("facing intercept point"),
    );
    expect(
        &TurnToInterceptPoint::new(ctx(&w, Player::Defender)),
        Ok(()),
    );
}

// ----- defender: Clear, PassToAttacker -----

#[test]
fn kick_clear_needs_can_catch_ball() {
    let mut w = world();
    let dt = d(&w);
    put(&mut w, dt, 500.0, 1100.0, 0.2);
    ball(&mut w, 590.0, 1120.0);
    let action = KickClear::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Kick(278));
    ball(&mut w, 800.0, 1100.0);
    expect(
        &KickClear::new(ctx(&w, Player::Defender)),
        Err("can catch ball"),
    );
}

#[test]
fn kick_clear_needs_facing_away_from_our_goal() {
    let mut w = world();
    let dt = d(&w);
    put(&mut w, dt, 500.0, 1100.0, PI);
    ball(&mut w, 410.0, 1100.0);
    expect(
        &KickClear::new(ctx(&w, Player::Defender)),
        Err("facing away from our goal"),
    );
}

/// Our defender at (400, 1100) holding the ball, facing `heading`; our
/// attacker at (1600, 1100).
fn defender_holding(heading: f64) -> World {
    let mut w = world();
    let (at, dt) = (a(&w), d(&w));
    put(&mut w, at, 1600.0, 1100.0, PI);
    put(&mut w, dt, 400.0, 1100.0, heading);
    w.record_grabbers(Player::Defender, Grabbers::Closed);
    w.set_ball(Some(BallState {
        pos: Vec2::ZERO,
        vel: Vec2::ZERO,
        status: BallStatus::Held { by: dt },
    }));
    assert_eq!(w.possession(), Possession::OurDefender);
    w
}

#[test]
fn pass_needs_has_ball() {
    let w = defender_holding(0.0);
    let action = Pass::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    // 1200 mm: 170 + 43.2 = 213 ms.
    assert_eq!(only(&action.program()), Instruction::Kick(213));
    let mut w = defender_holding(0.0);
    w.set_ball(None);
    expect(&Pass::new(ctx(&w, Player::Defender)), Err("has ball"));
}

#[test]
fn pass_needs_facing_teammate() {
    let w = defender_holding(0.5);
    expect(
        &Pass::new(ctx(&w, Player::Defender)),
        Err("facing teammate"),
    );
}

#[test]
fn pass_needs_pass_lane_clear() {
    let mut w = defender_holding(0.0);
    let t = ta(&w);
    put(&mut w, t, 1000.0, 1120.0, PI);
    expect(
        &Pass::new(ctx(&w, Player::Defender)),
        Err("pass lane clear"),
    );
}

#[test]
fn clear_upfield_needs_has_ball() {
    let mut w = defender_holding(0.0);
    let t = ta(&w);
    put(&mut w, t, 1000.0, 1120.0, PI);
    let action = ClearUpfield::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Kick(278));
    w.set_ball(None);
    expect(
        &ClearUpfield::new(ctx(&w, Player::Defender)),
        Err("has ball"),
    );
}

#[test]
fn clear_upfield_needs_pass_lane_blocked() {
    let w = defender_holding(0.0);
    expect(
        &ClearUpfield::new(ctx(&w, Player::Defender)),
        Err("pass lane blocked"),
    );
}

#[test]
fn clear_upfield_needs_facing_away_from_our_goal() {
    let mut w = defender_holding(PI);
    let t = ta(&w);
    put(&mut w, t, 1000.0, 1120.0, PI);
    expect(
        &ClearUpfield::new(ctx(&w, Player::Defender)),
        Err("facing away from our goal"),
    );
}

#[test]
fn turn_to_attacker_needs_has_ball() {
    let w = defender_holding(FRAC_PI_2);
    let action = TurnToAttacker::new(ctx(&w, Player::Defender));
    expect(&action, Ok(()));
    assert_eq!(only(&action.program()), Instruction::Spin(5400));
    let mut w = defender_holding(FRAC_PI_2);
    w.set_ball(None);
    expect(
        &TurnToAttacker::new(ctx(&w, Player::Defender)),
        Err("has ball"),
    );
}

// ----- goals pick the first possible action -----

#[test]
fn goal_picks_the_first_possible_action_and_logs_why() {
    // Facing away from a far ball with closed grabbers: everything but
    // TurnToBall fails, each for a recorded reason.
    let mut w = ball_ahead(1000.0, Grabbers::Closed);
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, PI);
    let mut log = Vec::new();
    let action = GetBall
        .generate_action(ctx(&w, Player::Attacker), &mut log)
        .unwrap();
    assert_eq!(action.name(), "TurnToBall");
    let failed: Vec<(&str, &str)> = log
        .iter()
        .filter(|c| !c.passed)
        .map(|c| (c.action.as_str(), c.precondition.as_str()))
        .collect();
    assert_eq!(
        failed,
        vec![
            ("GrabBall", "can catch ball"),
            ("GoToGrabStaticBall", "facing ball"),
            ("OpenGrabbers", "ball in grab range"),
            ("GoToBallOpeningDistance", "facing ball"),
        ]
    );
}

// ----- plan_and_act -----

#[test]
fn plan_and_act_gets_the_ball_and_scores() {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 1000.0, 1100.0, PI);
    ball(&mut w, 2000.0, 1100.0);
    let mut planner = Planner::attacker(DeviceId::ROBOT_2, PlannerParams::default());
    let mut comms = RecordingComms::default();
    let mut step = |w: &mut World, comms: &mut RecordingComms| {
        let delay = planner.plan_and_act(w, comms);
        let d = planner.last_decision().unwrap().clone();
        assert!(delay >= Duration::from_millis(100) && delay <= Duration::from_secs(1));
        (
            d.goal.unwrap(),
            d.action.unwrap(),
            comms.sent.last().unwrap().1.instructions()[0],
        )
    };
    assert_eq!(
        step(&mut w, &mut comms),
        (
            "GetBall".into(),
            "TurnToBall".into(),
            Instruction::Spin(-10800)
        )
    );
    put(&mut w, at, 1000.0, 1100.0, 0.0);
    assert_eq!(
        step(&mut w, &mut comms),
        (
            "GetBall".into(),
            "GoToBallOpeningDistance".into(),
            Instruction::Move(750)
        )
    );
    put(&mut w, at, 1750.0, 1100.0, 0.0);
    assert_eq!(
        step(&mut w, &mut comms),
        (
            "GetBall".into(),
            "OpenGrabbers".into(),
            Instruction::OpenGrabbers
        )
    );
    assert_eq!(w.grabbers(Player::Attacker), Grabbers::Open, "world told");
    assert_eq!(
        step(&mut w, &mut comms),
        (
            "GetBall".into(),
            "GoToGrabStaticBall".into(),
            Instruction::Move(173)
        )
    );
    put(&mut w, at, 1923.0, 1100.0, 0.0);
    assert_eq!(
        step(&mut w, &mut comms),
        (
            "GetBall".into(),
            "GrabBall".into(),
            Instruction::CloseGrabbers
        )
    );
    assert_eq!(w.possession(), Possession::OurAttacker);
    assert_eq!(
        step(&mut w, &mut comms),
        ("Score".into(), "Shoot".into(), Instruction::Kick(227))
    );
    assert_eq!(
        w.grabbers(Player::Attacker),
        Grabbers::Open,
        "a kick opens them"
    );
    assert!(comms.sent.iter().all(|(dev, _)| *dev == DeviceId::ROBOT_2));
    let stats = planner.stats();
    assert_eq!(stats.runs, 6);
    assert_eq!(stats.goals["GetBall"], 5);
    assert_eq!(stats.actions["Shoot"], 1);
}

#[test]
fn plan_and_act_without_our_robot_sends_nothing() {
    let mut w = world();
    ball(&mut w, 1000.0, 1000.0);
    let mut planner = Planner::defender(DeviceId::ROBOT_1, PlannerParams::default());
    let mut comms = RecordingComms::default();
    let delay = planner.plan_and_act(&mut w, &mut comms);
    assert_eq!(delay, PlannerParams::default().default_delay);
    assert!(comms.sent.is_empty());
    assert_eq!(planner.last_decision().unwrap().goal, None);
}

/// An action that breaks the one-call rule.
struct Chatty<'w> {
    ctx: Ctx<'w>,
}

impl Action for Chatty<'_> {
    fn name(&self) -> &'static str {
        "Chatty"
    }
    fn ctx(&self) -> &Ctx<'_> {
        &self.ctx
    }
    fn program(&self) -> Option<Program> {
        Program::from_instructions(&[Instruction::Brake(10)]).ok()
    }
    fn perform(&self, comms: &mut dyn Comms) -> Result<Option<Program>, SendError> {
        let p = self.program().unwrap();
        comms.send(self.ctx.device, &p)?;
        comms.send(self.ctx.device, &p)?;
        Ok(Some(p))
    }
}

struct ChattyGoal;
impl Goal for ChattyGoal {
    fn name(&self) -> &'static str {
        "Chatty"
    }
    fn actions<'w>(&self, ctx: Ctx<'w>) -> Vec<Box<dyn Action + 'w>> {
        vec![Box::new(Chatty { ctx })]
    }
}

struct ChattyStrategy;
impl Strategy for ChattyStrategy {
    fn name(&self) -> &'static str {
        "chatty"
    }
    fn select_goal(&self, _: &Ctx<'_>) -> Box<dyn Goal> {
        Box::new(ChattyGoal)
    }
}

#[test]
fn a_second_send_in_one_action_is_refused() {
    let mut w = world();
    let at = a(&w);
    put(&mut w, at, 1000.0, 1000.0, 0.0);
    let mut planner = Planner::new(
        Player::Attacker,
        DeviceId::ROBOT_2,
        Box::new(ChattyStrategy),
        PlannerParams::default(),
    );
    let mut comms = RecordingComms::default();
    planner.plan_and_act(&mut w, &mut comms);
    assert_eq!(comms.sent.len(), 1);
    let d = planner.last_decision().unwrap();
    assert!(d.error.as_deref().unwrap().contains("at most one"), "{d:?}");
    assert_eq!(planner.stats().send_errors, 1);
}

#[test]
fn kick_duration_formula() {
    let p = PlannerParams::default();
    assert_eq!(p.kick_ms(0.0), 170);
    assert_eq!(p.kick_ms(250.0), 179);
    assert_eq!(p.kick_ms(1500.0), 224);
    assert_eq!(p.kick_ms(10_000.0), 350);
    assert_eq!(p.kick_ms(f64::NAN), 170);
    assert_eq!(p.kick_ms(-5.0), 170);
}

#[test]
fn grabber_effect_of_programs() {
    let p = |is: &[Instruction]| Program::from_instructions(is).unwrap();
    assert_eq!(grabber_effect(&p(&[Instruction::Spin(5)])), None);
    assert_eq!(
        grabber_effect(&p(&[Instruction::OpenGrabbers, Instruction::CloseGrabbers])),
        Some(Grabbers::Closed)
    );
    assert_eq!(
        grabber_effect(&p(&[Instruction::Kick(200)])),
        Some(Grabbers::Open)
    );
}

#[test]
fn random_worlds_never_panic_and_send_at_most_one_program() {
    use world::{Measurement, ObjectId, Role};
    // A small deterministic generator (no extra dependencies).
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut num = |scale: f64| -> f64 {
        match next() % 20 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            _ => (next() % 100_000) as f64 / 100_000.0 * scale - scale * 0.1,
        }
    };
    let params = PlannerParams::default();
    let mut programs = 0;
    for run in 0..200u64 {
        let mut w = World::new(WorldParams::default(), Team::Yellow, Side::Left);
        let mut attacker = Planner::attacker(DeviceId::ROBOT_2, params.clone());
        let mut defender = Planner::defender(DeviceId::ROBOT_1, params.clone());
        for frame in 0..20u64 {
            let mut ms = Vec::new();
            for team in [Team::Yellow, Team::Blue] {
                for role in [Role::Pink, Role::Green] {
                    if num(1.0) < 0.8 {
                        ms.push((
                            ObjectId::Robot(RobotId { team, role }),
                            Measurement {
                                pos: Vec2::new(num(3000.0), num(2200.0)),
                                heading: Some(num(7.0)),
                            },
                        ));
                    }
                }
            }
            if num(1.0) < 0.7 {
                ms.push((
                    ObjectId::Ball,
                    Measurement {
                        pos: Vec2::new(num(3000.0), num(2200.0)),
                        heading: None,
                    },
                ));
            }
            w.update_measurements(&ms, Duration::from_millis(40 * frame));
            for g in [Grabbers::Open, Grabbers::Closed] {
                if num(1.0) < 0.1 {
                    w.record_grabbers(Player::Attacker, g);
                }
            }
            for planner in [&mut attacker, &mut defender] {
                let mut comms = RecordingComms::default();
                let delay = planner.plan_and_act(&mut w, &mut comms);
                assert!(
                    delay >= params.default_delay && delay <= params.max_delay,
                    "run {run} frame {frame}: {delay:?}"
                );
                assert!(comms.sent.len() <= 1);
                programs += comms.sent.len();
                let d = planner.last_decision().unwrap();
                assert_eq!(d.program.is_some(), comms.sent.len() == 1, "{d:?}");
            }
        }
    }
    // The worlds were varied enough to make the planner act.
    assert!(programs > 1000, "{programs}");
}
