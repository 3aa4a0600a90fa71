//! Physics behaviour with motors driven directly (no firmware).

use sim::{Actuators, Grabber, Physics, PhysicsParams, Pose2d};

fn run(p: &mut Physics, seconds: f64) {
    let n = (seconds / p.params().dt as f64).round() as usize;
    for _ in 0..n {
        p.step();
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn a_rolled_ball_slows_and_stops_within_a_plausible_distance() {
    let mut p = Physics::new(PhysicsParams::default(), 1).unwrap();
    p.place_ball([500.0, 1100.0], [1500.0, 0.0]);
    run(&mut p, 1.0);
    let v1 = p.ball_velocity_mm_s()[0];
    assert!(v1 > 100.0 && v1 < 1500.0, "still rolling, slower: {v1}");
    run(&mut p, 9.0);
    let end = p.ball_mm();
    assert_eq!(p.ball_velocity_mm_s(), [0.0, 0.0], "ball stopped");
    let d = end[0] - 500.0;
    // 1.5 m/s on carpet: between 1 and 2.5 m
    assert!((1000.0..2500.0).contains(&d), "rolled {d} mm");
    assert!((end[1] - 1100.0).abs() < 1.0);
}

#[test]
fn a_ball_bounces_off_the_wall() {
    let mut p = Physics::new(PhysicsParams::default(), 1).unwrap();
    p.place_ball([2700.0, 500.0], [2000.0, 0.0]);
    run(&mut p, 0.5);
    let v = p.ball_velocity_mm_s();
    assert!(v[0] < -300.0, "came back: {v:?}");
    assert!(p.ball_mm()[0] < 3000.0);
}

#[test]
fn full_motors_reach_about_one_metre_per_second_with_the_acceleration_limit() {
    let mut p = Physics::new(PhysicsParams::default(), 2).unwrap();
    let i = p.add_robot(Pose2d {
        mm: [500.0, 1100.0],
        heading: 0.0,
    });
    p.set_actuators(
        i,
        Actuators {
            motors: [255, 255],
            ..Default::default()
        },
    );
    run(&mut p, 0.2);
    // 0.2 s at 2.5 m/s^2: 0.5 m/s, 50 mm travelled
    let x02 = p.robot_pose(i).mm[0] - 500.0;
    assert!((40.0..60.0).contains(&x02), "{x02}");
    run(&mut p, 1.0);
    let x12 = p.robot_pose(i).mm[0] - 500.0;
    // 0.4 s ramp (200 mm) then 0.8 s at ~0.99 m/s
    assert!((900.0..1050.0).contains(&x12), "{x12}");
    let enc = p.encoders(i);
    let enc_mm = (enc[0] as f64 + enc[1] as f64) / 2.0 * 0.698;
    assert!(
        enc_mm > x12 && enc_mm < x12 * 1.05,
        "slip: enc {enc_mm} body {x12}"
    );
}

#[test]
fn opposite_motors_spin_on_the_spot() {
    let mut p = Physics::new(PhysicsParams::default(), 3).unwrap();
    let i = p.add_robot(Pose2d {
        mm: [1000.0, 1000.0],
        heading: 0.0,
    });
    p.set_actuators(
        i,
        Actuators {
            motors: [-100, 100],
            ..Default::default()
        },
    );
    run(&mut p, 0.5);
    let pose = p.robot_pose(i);
    assert!(pose.heading > 0.5, "turned left: {}", pose.heading);
    assert!(dist(pose.mm, [1000.0, 1000.0]) < 10.0);
}

#[test]
fn a_robot_is_stopped_by_the_wall() {
    let mut p = Physics::new(PhysicsParams::default(), 4).unwrap();
    let i = p.add_robot(Pose2d {
        mm: [2700.0, 300.0],
        heading: 0.0,
    });
    p.set_actuators(
        i,
        Actuators {
            motors: [255, 255],
            ..Default::default()
        },
    );
    run(&mut p, 2.0);
    let x = p.robot_pose(i).mm[0];
    assert!(x < 3000.0 - 85.0 && x > 2850.0, "{x}");
}

#[test]
fn a_driving_robot_pushes_the_ball_and_closed_grabbers_carry_it() {
    let mut p = Physics::new(PhysicsParams::default(), 5).unwrap();
    let i = p.add_robot(Pose2d {
        mm: [1000.0, 1100.0],
        heading: 0.0,
    });
    p.place_ball([1150.0, 1100.0], [0.0, 0.0]);
    // open grabbers, creep onto the ball
    p.set_actuators(
        i,
        Actuators {
            grabber: Grabber::Open,
            ..Default::default()
        },
    );
    run(&mut p, 0.3);
    p.set_actuators(
        i,
        Actuators {
            motors: [60, 60],
            grabber: Grabber::Open,
            ..Default::default()
        },
    );
    run(&mut p, 1.0);
    assert!(!p.is_holding(i));
    // close on it
    p.set_actuators(
        i,
        Actuators {
            grabber: Grabber::CloseSlow,
            ..Default::default()
        },
    );
    run(&mut p, 0.5);
    assert!(p.is_holding(i), "holding after closing");
    // turn and drive: the ball comes along
    p.set_actuators(
        i,
        Actuators {
            motors: [-80, 80],
            grabber: Grabber::CloseSlow,
            ..Default::default()
        },
    );
    run(&mut p, 0.4);
    p.set_actuators(
        i,
        Actuators {
            motors: [150, 150],
            grabber: Grabber::CloseSlow,
            ..Default::default()
        },
    );
    run(&mut p, 1.0);
    let pose = p.robot_pose(i);
    let ball = p.ball_mm();
    assert!(p.is_holding(i));
    let ahead = [
        pose.mm[0] + 76.5 * pose.heading.cos(),
        pose.mm[1] + 76.5 * pose.heading.sin(),
    ];
    assert!(dist(ball, ahead) < 30.0, "ball {ball:?} robot {pose:?}");
    assert!(dist(ball, [1150.0, 1100.0]) > 300.0, "moved with the robot");
}

#[test]
fn longer_kicks_kick_further() {
    let mut speeds = Vec::new();
    for kick_ms in [150.0, 250.0, 350.0] {
        let mut p = Physics::new(PhysicsParams::default(), 6).unwrap();
        let i = p.add_robot(Pose2d {
            mm: [400.0, 1100.0],
            heading: 0.0,
        });
        p.place_ball([400.0 + 80.0, 1100.0], [0.0, 0.0]);
        p.set_actuators(
            i,
            Actuators {
                grabber: Grabber::Open,
                ..Default::default()
            },
        );
        run(&mut p, 0.3);
        p.set_actuators(
            i,
            Actuators {
                grabber: Grabber::Stop,
                kicker: true,
                ..Default::default()
            },
        );
        run(&mut p, kick_ms / 1000.0);
        p.set_actuators(i, Actuators::default());
        run(&mut p, 0.01);
        assert_eq!(p.kicks(i), 1);
        speeds.push(p.ball_velocity_mm_s()[0]);
    }
    assert!(
        speeds[0] < speeds[1] && speeds[1] < speeds[2],
        "launch speeds {speeds:?}"
    );
    assert!(
        speeds[0] > 300.0 && speeds[2] < 3100.0,
        "launch speeds {speeds:?}"
    );
}

#[test]
fn a_ball_bounces_off_a_robot() {
    let mut p = Physics::new(PhysicsParams::default(), 8).unwrap();
    // robot side-on (facing +y), the ball rolled at its flank
    let i = p.add_robot(Pose2d {
        mm: [1500.0, 1100.0],
        heading: std::f64::consts::FRAC_PI_2,
    });
    p.place_ball([1100.0, 1100.0], [1200.0, 0.0]);
    run(&mut p, 0.6);
    let v = p.ball_velocity_mm_s();
    assert!(v[0] < -100.0, "bounced back: {v:?}");
    assert!(p.ball_mm()[0] < 1500.0 - 90.0);
    // the robot was pushed a little, not through
    assert!(p.robot_pose(i).mm[0] >= 1500.0);
}

#[test]
fn bad_physics_parameters_are_named() {
    let bad = PhysicsParams {
        ball_radius_mm: -1.0,
        ..PhysicsParams::default()
    };
    assert!(
        Physics::new(bad, 0)
            .err()
            .unwrap()
            .contains("ball_radius_mm")
    );
    let bad = PhysicsParams {
        control_substeps: 0,
        ..PhysicsParams::default()
    };
    assert!(
        Physics::new(bad, 0)
            .err()
            .unwrap()
            .contains("control_substeps")
    );
    let mut bad = PhysicsParams::default();
    bad.robot.slip = 0.9;
    assert!(Physics::new(bad, 0).err().unwrap().contains("slip"));
}

#[test]
fn robots_driven_head_on_meet_plate_to_plate() {
    // the chassis ends 50 mm ahead of the centre, the plate 67.5 mm: two
    // robots nose to nose stop with their plates touching, not overlapping
    let mut p = Physics::new(PhysicsParams::default(), 4).unwrap();
    // the ball out of the way
    p.place_ball([300.0, 2000.0], [0.0, 0.0]);
    let a = p.add_robot(Pose2d {
        mm: [1200.0, 1100.0],
        heading: 0.0,
    });
    let b = p.add_robot(Pose2d {
        mm: [1800.0, 1100.0],
        heading: std::f64::consts::PI,
    });
    for i in [a, b] {
        p.set_actuators(
            i,
            Actuators {
                motors: [200, 200],
                ..Default::default()
            },
        );
    }
    run(&mut p, 2.0);
    let d = dist(p.robot_pose(a).mm, p.robot_pose(b).mm);
    // (contacts give a few mm under motors pushing on)
    assert!(d >= 135.0 - 6.0, "plates overlap: centres {d:.1} mm apart");
    assert!(
        d < 160.0,
        "the robots did not meet: centres {d:.1} mm apart"
    );
}
