//! World queries on hand-made positions, and the world's frame updates.

use std::f64::consts::{FRAC_PI_2, PI};
use std::time::Duration;

use vision::types::{BallDetection, Detections, RobotDetection, Role, Team};

use crate::*;

const TOL: f64 = 0.15;

/// Yellow, defending the left goal, attacking x = 3000.
fn world() -> World {
    World::new(WorldParams::default(), Team::Yellow, Side::Left)
}

fn put(w: &mut World, id: RobotId, x: f64, y: f64, heading: f64) {
    w.set_robot(RobotState::at(id, Vec2::new(x, y), heading));
}

fn ball(w: &mut World, x: f64, y: f64, vx: f64, vy: f64) {
    w.set_ball(Some(BallState::at(Vec2::new(x, y), Vec2::new(vx, vy))));
}

#[test]
fn ids_follow_team_and_attacker_colour() {
    let w = world();
    let a = w.our(Player::Attacker);
    assert_eq!((a.team, a.role), (Team::Yellow, Role::Pink));
    let d = w.their(Player::Defender);
    assert_eq!((d.team, d.role), (Team::Blue, Role::Green));
    assert!(w.is_ours(a) && !w.is_ours(d));
    assert_eq!(w.player_of(d), Player::Defender);
    assert_eq!(w.attacking_side(), Side::Right);
}

#[test]
fn catch_area_and_grab_range() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 1000.0, 1000.0, 0.0);
    ball(&mut w, 1100.0, 1010.0, 0.0, 0.0);
    assert!(w.can_catch_ball(a));
    assert!(w.ball_in_grab_range(a));
    // Behind the robot: in grab range, not catchable.
    ball(&mut w, 900.0, 1000.0, 0.0, 0.0);
    assert!(!w.can_catch_ball(a));
    assert!(w.ball_in_grab_range(a));
    // Ahead but off to the side.
    ball(&mut w, 1100.0, 1100.0, 0.0, 0.0);
    assert!(!w.can_catch_ball(a));
    // Far.
    ball(&mut w, 1400.0, 1000.0, 0.0, 0.0);
    assert!(!w.ball_in_grab_range(a));
    // Turned to face it from the side: catchable again.
    put(&mut w, a, 1400.0, 900.0, FRAC_PI_2);
    assert!(w.can_catch_ball(a));
}

#[test]
fn possession_needs_closed_grabbers_for_us_only() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 1000.0, 1000.0, 0.0);
    ball(&mut w, 1090.0, 1000.0, 0.0, 0.0);
    assert_eq!(w.possession(), Possession::Free);
    w.record_grabbers(Player::Attacker, Grabbers::Closed);
    assert_eq!(w.possession(), Possession::OurAttacker);
    assert!(w.has_ball(a));
    w.record_grabbers(Player::Attacker, Grabbers::Open);
    assert_eq!(w.possession(), Possession::Free);

    let t = w.their(Player::Defender);
    put(&mut w, t, 2500.0, 1000.0, PI);
    ball(&mut w, 2410.0, 1000.0, 0.0, 0.0);
    assert_eq!(w.possession(), Possession::TheirDefender);
    let ta = w.their(Player::Attacker);
    put(&mut w, ta, 1600.0, 500.0, 0.0);
    ball(&mut w, 1690.0, 500.0, 0.0, 0.0);
    assert_eq!(w.possession(), Possession::TheirAttacker);
    let d = w.our(Player::Defender);
    put(&mut w, d, 300.0, 1100.0, 0.0);
    w.record_grabbers(Player::Defender, Grabbers::Closed);
    ball(&mut w, 390.0, 1100.0, 0.0, 0.0);
    assert_eq!(w.possession(), Possession::OurDefender);
}

#[test]
fn grabber_beliefs() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    assert!(
        w.grabbers_closed(a) && !w.grabbers_open(a),
        "unknown counts as closed"
    );
    w.record_grabbers(Player::Attacker, Grabbers::Open);
    assert!(w.grabbers_open(a) && !w.grabbers_closed(a));
    let t = w.their(Player::Attacker);
    assert!(!w.grabbers_open(t) && !w.grabbers_closed(t));
}

#[test]
fn facing_with_tolerance() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 0.0 + 500.0, 500.0, 0.1);
    assert!(w.is_facing(a, Vec2::new(1500.0, 500.0), TOL));
    assert!(!w.is_facing(a, Vec2::new(1500.0, 500.0), 0.05));
    assert!(!w.is_facing(a, Vec2::new(500.0, 1500.0), TOL));
    // Wrap-around: heading just below 2 pi faces +x.
    put(&mut w, a, 500.0, 500.0, -0.05);
    assert!(w.is_facing(a, Vec2::new(1500.0, 500.0), TOL));
    assert!(w.is_facing_heading(a, 2.0 * PI - 0.1, TOL));
    // Unknown robot faces nothing.
    assert!(!w.is_facing(w.our(Player::Defender), Vec2::ZERO, PI));
}

#[test]
fn score_zone_is_in_front_of_their_box() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 2000.0, 1100.0, 0.0);
    assert!(w.in_score_zone(a));
    put(&mut w, a, 2600.0, 1100.0, 0.0);
    assert!(!w.in_score_zone(a), "inside their defence box");
    assert!(w.in_defence_box(a, Side::Right));
    put(&mut w, a, 1000.0, 1100.0, 0.0);
    assert!(!w.in_score_zone(a), "own half");
    // Blue attacks the left goal.
    let mut b = World::new(WorldParams::default(), Team::Blue, Side::Right);
    let ba = b.our(Player::Attacker);
    put(&mut b, ba, 1000.0, 1100.0, 0.0);
    assert!(b.in_score_zone(ba));
}

#[test]
fn clear_shot_only_when_aimed_and_unblocked() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 2000.0, 1100.0, 0.0);
    assert!(w.can_score(a));
    // Aimed at the wall beside the goal.
    put(&mut w, a, 2000.0, 1100.0, 0.5);
    assert!(!w.can_score(a));
    // Aimed away from the goal.
    put(&mut w, a, 2000.0, 1100.0, PI);
    assert!(!w.can_score(a));
    // Their defender in the corridor.
    put(&mut w, a, 2000.0, 1100.0, 0.0);
    let t = w.their(Player::Defender);
    put(&mut w, t, 2800.0, 1130.0, PI);
    assert!(!w.can_score(a));
    // ...but a corner of the mouth is open, and the best target finds it.
    let target = w.best_shot_target(a).unwrap();
    assert!(w.path_clear(Vec2::new(2077.0, 1100.0), target, &[a]));
    assert!((target.y - 1130.0).abs() > 100.0, "{target:?}");
    let aim = w.robot(a).unwrap().pos.angle_to(target);
    put(&mut w, a, 2000.0, 1100.0, aim);
    assert!(w.can_score(a));
}

#[test]
fn when_every_aim_is_blocked_the_least_blocked_is_taken_and_shooting_allowed() {
    // Seed 2 match, 61-90 s: their attacker 220 mm in front, their keeper on
    // the line: no clear aim anywhere.
    let mut w = World::new(WorldParams::default(), Team::Blue, Side::Right);
    let a = w.our(Player::Attacker);
    put(&mut w, a, 2016.0, 1113.0, PI);
    let (ta, td) = (w.their(Player::Attacker), w.their(Player::Defender));
    put(&mut w, ta, 1798.0, 1020.0, 0.0);
    put(&mut w, td, 246.0, 1101.0, 0.0);
    let target = w.best_shot_target(a).unwrap();
    // Away from their attacker (below the line) and the keeper (centre).
    assert!(target.y > 1300.0 && target.x == 0.0, "{target:?}");
    assert!(
        w.can_score(a),
        "aimed into the mouth, nothing better to wait for"
    );
    // Aimed at the wall, still no.
    put(&mut w, a, 2016.0, 1113.0, PI - 0.8);
    assert!(!w.can_score(a));
}

#[test]
fn ball_static_threshold() {
    let mut w = world();
    assert!(!w.ball_static(), "no ball");
    ball(&mut w, 1000.0, 1000.0, 30.0, 40.0);
    assert!(w.ball_static());
    ball(&mut w, 1000.0, 1000.0, 300.0, 0.0);
    assert!(!w.ball_static());
}

#[test]
fn blocking_position_is_on_the_pass_line() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    let td = w.their(Player::Defender);
    let ta = w.their(Player::Attacker);
    put(&mut w, a, 1500.0, 1100.0, 0.0);
    put(&mut w, td, 2600.0, 1100.0, PI);
    put(&mut w, ta, 1000.0, 600.0, 0.0);
    ball(&mut w, 2510.0, 1100.0, 0.0, 0.0);
    assert_eq!(w.possession(), Possession::TheirDefender);
    let p = w.blocking_position(a).unwrap();
    let (d, t) =
        geometry::distance_to_segment(p, Vec2::new(2510.0, 1100.0), Vec2::new(1000.0, 600.0));
    assert!(d < 1e-6 && (t - 0.4).abs() < 1e-6, "{p:?}");
    // Their attacker unknown: block the way to our goal.
    w.remove_robot(ta);
    let p = w.blocking_position(a).unwrap();
    let (d, _) =
        geometry::distance_to_segment(p, Vec2::new(2510.0, 1100.0), Vec2::new(0.0, 1100.0));
    assert!(d < 1e-6);
}

#[test]
fn guard_position_between_ball_and_goal() {
    let mut w = world();
    assert_eq!(w.guard_position(), Vec2::new(250.0, 1100.0));
    // Ball straight out: centre.
    ball(&mut w, 1500.0, 1100.0, 0.0, 0.0);
    assert_eq!(w.guard_position(), Vec2::new(250.0, 1100.0));
    // Ball up and out: on the line from the goal centre to the ball.
    ball(&mut w, 1250.0, 1500.0, 0.0, 0.0);
    let g = w.guard_position();
    assert!(
        (g.x - 250.0).abs() < 1e-9 && (g.y - 1180.0).abs() < 1e-9,
        "{g:?}"
    );
    // Ball near the corner: clamped to the post.
    ball(&mut w, 300.0, 2100.0, 0.0, 0.0);
    assert_eq!(w.guard_position(), Vec2::new(250.0, 1400.0));
}

#[test]
fn intercept_point_only_for_balls_heading_at_goal() {
    let mut w = world();
    ball(&mut w, 1250.0, 1100.0, -1000.0, 100.0);
    let p = w.intercept_point().unwrap();
    assert!(
        (p.x - 250.0).abs() < 1e-9 && (p.y - 1200.0).abs() < 1e-9,
        "{p:?}"
    );
    ball(&mut w, 1250.0, 1100.0, 1000.0, 0.0);
    assert!(w.intercept_point().is_none(), "going away");
    ball(&mut w, 1250.0, 1100.0, -500.0, 600.0);
    assert!(w.intercept_point().is_none(), "going wide");
    ball(&mut w, 1250.0, 1100.0, -20.0, 0.0);
    assert!(w.intercept_point().is_none(), "static");
}

#[test]
fn hand_placed_held_ball_sits_in_the_grabbers() {
    let mut w = world();
    let t = w.their(Player::Attacker);
    put(&mut w, t, 1000.0, 1000.0, FRAC_PI_2);
    w.set_ball(Some(BallState {
        pos: Vec2::ZERO,
        vel: Vec2::ZERO,
        status: BallStatus::Held { by: t },
    }));
    let b = w.ball().unwrap();
    assert!((b.pos.y - 1077.0).abs() < 1e-9 && (b.pos.x - 1000.0).abs() < 1e-9);
    assert_eq!(w.possession(), Possession::TheirAttacker);
    assert!(!w.ball_static());
}

fn detection(team: Team, role: Role, x: f64, y: f64, heading_deg: f64) -> RobotDetection {
    RobotDetection {
        team,
        role,
        px: [x / 5.0, 480.0 - y / 5.0],
        heading_deg,
        pitch_mm: [x, y],
        confidence: 1.0,
    }
}

fn frame(i: u32) -> Duration {
    Duration::from_millis(40) * i
}

fn no_latency() -> WorldParams {
    let mut p = WorldParams::default();
    p.predictor.latency = Duration::ZERO;
    p
}

#[test]
fn update_positions_tracks_and_converts_headings() {
    let mut w = World::new(no_latency(), Team::Yellow, Side::Left);
    let det = Detections {
        robots: vec![detection(Team::Blue, Role::Green, 2000.0, 700.0, 90.0)],
        ball: Some(BallDetection {
            px: [0.0, 0.0],
            pitch_mm: [1500.0, 1100.0],
            confidence: 1.0,
        }),
    };
    w.update_positions(&det, frame(0));
    let r = w.robot(w.their(Player::Defender)).unwrap();
    assert_eq!(r.pos, Vec2::new(2000.0, 700.0));
    assert!((r.heading - FRAC_PI_2).abs() < 1e-9);
    assert_eq!(w.ball().unwrap().pos, Vec2::new(1500.0, 1100.0));
    assert_eq!(w.time(), frame(0));

    // A camera whose image is mirrored left-right: screen heading 0 (image
    // +x) is pitch heading pi.
    let mirror = |p: [f64; 2]| [3000.0 - p[0] * 5.0, (480.0 - p[1]) * 5.0];
    let mut m = World::new(no_latency(), Team::Yellow, Side::Left);
    let det = Detections {
        robots: vec![detection(Team::Blue, Role::Green, 2000.0, 700.0, 0.0)],
        ball: None,
    };
    m.update_positions_mapped(&det, frame(0), &mirror);
    let h = m.robot(m.their(Player::Defender)).unwrap().heading;
    assert!((h.abs() - PI).abs() < 1e-9, "{h}");
}

#[test]
fn ball_hidden_by_its_holder_follows_it() {
    let mut w = World::new(no_latency(), Team::Yellow, Side::Left);
    let holder = |x: f64| detection(Team::Blue, Role::Pink, x, 1000.0, 0.0);
    // The ball in front of their attacker, then it disappears under the
    // grabbers and the robot drives on.
    w.update_positions(
        &Detections {
            robots: vec![holder(1000.0)],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [1090.0, 1000.0],
                confidence: 1.0,
            }),
        },
        frame(0),
    );
    assert_eq!(w.possession(), Possession::TheirAttacker);
    for i in 1..=30 {
        let x = 1000.0 + 10.0 * i as f64;
        w.update_positions(
            &Detections {
                robots: vec![holder(x)],
                ball: None,
            },
            frame(i),
        );
        let b = w.ball().expect("hidden, not gone");
        assert!(matches!(b.status, BallStatus::Held { .. }), "frame {i}");
        assert_eq!(w.possession(), Possession::TheirAttacker);
    }
    // 30 frames is beyond N = 10, yet the ball is still there, in front of
    // the holder.
    let b = w.ball().unwrap();
    assert!(b.pos.x > 1350.0, "{b:?}");
    // Kicked out: seen again, free.
    w.update_positions(
        &Detections {
            robots: vec![holder(1300.0)],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [1500.0, 1000.0],
                confidence: 1.0,
            }),
        },
        frame(31),
    );
    assert!(matches!(
        w.ball().unwrap().status,
        BallStatus::Tracked { .. }
    ));
    assert_eq!(w.possession(), Possession::Free);
}

#[test]
fn ball_missing_away_from_robots_is_lost_after_n() {
    let mut w = World::new(no_latency(), Team::Yellow, Side::Left);
    w.update_positions(
        &Detections {
            robots: vec![],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [1500.0, 1100.0],
                confidence: 1.0,
            }),
        },
        frame(0),
    );
    for i in 1..=10 {
        w.update_positions(&Detections::default(), frame(i));
        assert!(w.ball().is_some(), "frame {i}");
    }
    w.update_positions(&Detections::default(), frame(11));
    assert!(w.ball().is_none());
}

#[test]
fn snapshot_roundtrips_through_json() {
    let mut w = world();
    let a = w.our(Player::Attacker);
    put(&mut w, a, 1.0, 2.0, 0.5);
    ball(&mut w, 3.0, 4.0, 0.0, 0.0);
    w.record_grabbers(Player::Attacker, Grabbers::Open);
    let s = w.snapshot();
    let json = serde_json::to_string(&s).unwrap();
    assert!(json.contains("\"yellow\""), "{json}");
    let back: WorldSnapshot = serde_json::from_str(&json).unwrap();
    assert_eq!(back, s);
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn num() -> impl Strategy<Value = f64> {
        prop_oneof![
            -5000.0..8000.0f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
        ]
    }

    fn robot() -> impl Strategy<Value = RobotDetection> {
        (any::<bool>(), any::<bool>(), num(), num(), num(), num()).prop_map(
            |(yellow, pink, x, y, h, c)| RobotDetection {
                team: if yellow { Team::Yellow } else { Team::Blue },
                role: if pink { Role::Pink } else { Role::Green },
                px: [x / 5.0, y / 5.0],
                heading_deg: h,
                pitch_mm: [x, y],
                confidence: c,
            },
        )
    }

    proptest! {
        /// Any detections, in any order of time, never panic, and every
        /// query answers with finite positions.
        #[test]
        fn arbitrary_frames_never_panic(
            frames in proptest::collection::vec(
                (proptest::collection::vec(robot(), 0..6), proptest::option::of((num(), num())), 0u64..2000),
                1..30,
            )
        ) {
            let mut w = World::new(WorldParams::default(), Team::Blue, Side::Right);
            for (robots, ball, ms) in frames {
                let det = Detections {
                    robots,
                    ball: ball.map(|(x, y)| BallDetection { px: [0.0, 0.0], pitch_mm: [x, y], confidence: 1.0 }),
                };
                w.update_positions(&det, Duration::from_millis(ms));
                w.update_positions_mapped(&det, Duration::from_millis(ms), &|p| [p[0] * 5.0, p[1] * 5.0]);
                for r in w.robots() {
                    prop_assert!(r.pos.is_finite() && r.heading.is_finite());
                }
                if let Some(b) = w.ball() {
                    prop_assert!(b.pos.is_finite());
                }
                for p in Player::ALL {
                    for id in [w.our(p), w.their(p)] {
                        let _ = (w.can_catch_ball(id), w.ball_in_grab_range(id), w.can_score(id));
                        let _ = (w.best_shot_target(id), w.blocking_position(id), w.in_score_zone(id));
                    }
                }
                prop_assert!(w.guard_position().is_finite());
                let _ = (w.intercept_point(), w.ball_static(), w.possession());
            }
        }
    }
}

/// Our attacker at (1000, 1000) facing +x with the ball 77 mm ahead, then
/// the ball disappears for `hidden` frames.
fn our_hidden_ball(grabbers: Grabbers, hidden: u32) -> World {
    let mut w = World::new(no_latency(), Team::Yellow, Side::Left);
    w.record_grabbers(Player::Attacker, grabbers);
    let me = |x| detection(Team::Yellow, Role::Pink, x, 1000.0, 0.0);
    w.update_positions(
        &Detections {
            robots: vec![me(1000.0)],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [1077.0, 1000.0],
                confidence: 1.0,
            }),
        },
        frame(0),
    );
    for i in 1..=hidden {
        w.update_positions(
            &Detections {
                robots: vec![me(1000.0)],
                ball: None,
            },
            frame(i),
        );
    }
    w
}

#[test]
fn our_robot_hides_the_ball_only_with_closed_grabbers() {
    let w = our_hidden_ball(Grabbers::Closed, 3);
    assert!(matches!(w.ball().unwrap().status, BallStatus::Held { .. }));
    assert_eq!(w.possession(), Possession::OurAttacker);
    let w = our_hidden_ball(Grabbers::Open, 3);
    assert!(matches!(
        w.ball().unwrap().status,
        BallStatus::Tracked {
            track: TrackStatus::Missing { frames: 3 }
        }
    ));
    assert_eq!(w.possession(), Possession::Free);
}

/// Regression (seed 2 match, 152-178 s): after our kick the world kept the
/// ball "held" by the kicker, so the attacker kicked at nothing for 26 s.
#[test]
fn our_kick_releases_a_held_ball() {
    let mut w = our_hidden_ball(Grabbers::Closed, 3);
    assert_eq!(w.possession(), Possession::OurAttacker);
    // The planner records a kick as open grabbers.
    w.record_grabbers(Player::Attacker, Grabbers::Open);
    assert_eq!(w.possession(), Possession::Free);
    // Still unseen: a missing ball, not re-captured by the kicker, and lost
    // after N frames.
    let me = detection(Team::Yellow, Role::Pink, 1000.0, 1000.0, 0.0);
    for i in 4..=14 {
        w.update_positions(
            &Detections {
                robots: vec![me.clone()],
                ball: None,
            },
            frame(i),
        );
        assert_ne!(w.possession(), Possession::OurAttacker, "frame {i}");
    }
    assert!(w.ball().is_none());
}

/// Regression (seed 2 match, 150 s): a ball believed held, seen again far
/// from the holder, must be taken as seen.
#[test]
fn held_ball_seen_far_away_is_free_again() {
    let mut w = our_hidden_ball(Grabbers::Closed, 5);
    w.update_positions(
        &Detections {
            robots: vec![detection(Team::Yellow, Role::Pink, 1000.0, 1000.0, 0.0)],
            ball: Some(BallDetection {
                px: [0.0, 0.0],
                pitch_mm: [1400.0, 1500.0],
                confidence: 1.0,
            }),
        },
        frame(6),
    );
    let b = w.ball().unwrap();
    assert!(matches!(
        b.status,
        BallStatus::Tracked {
            track: TrackStatus::Seen
        }
    ));
    assert!(b.pos.distance(Vec2::new(1400.0, 1500.0)) < 1.0);
    assert_eq!(w.possession(), Possession::Free);
}
