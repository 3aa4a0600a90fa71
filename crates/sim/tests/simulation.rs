//! The whole simulation: real firmware over the simulated radio, rules,
//! determinism.

use std::time::Duration;

use comms::Link;
use protocol::{DataRepr, DeviceId};
use sim::pitch::Side;
use sim::{Pose2d, RulesParams, SimEvent, SimParams, Simulation};
use vision::{Role, Team};

fn one_robot(seed: u64) -> Simulation {
    Simulation::new(SimParams {
        seed,
        robots: vec![(Team::Yellow, Role::Pink)],
        rules: RulesParams {
            ball_idle_s: 0.0,
            ..RulesParams::default()
        },
        ..SimParams::default()
    })
    .unwrap()
}

/// Send `payload` to robot `id` as one real radio frame from the computer.
fn send(sim: &Simulation, link: &mut impl Link, id: DeviceId, payload: &[u8]) {
    let mut line = [0u8; 64];
    let n = DataRepr {
        target: id,
        source: DeviceId::COMPUTER,
        payload,
    }
    .emit(&mut line)
    .unwrap();
    link.write(&line[..n], sim.now()).unwrap();
}

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn move_300_over_the_radio_ends_300_mm_away_plus_minus_noise() {
    for seed in [1, 2, 3] {
        let mut sim = one_robot(seed);
        let i = sim.robot_index(Team::Yellow, Role::Pink).unwrap();
        let body = sim.robots()[i].body;
        let start = Pose2d {
            mm: [800.0, 600.0],
            heading: 0.6,
        };
        sim.physics_mut().place_robot(body, start);
        let mut link = sim.computer_link(Team::Yellow);
        send(&sim, &mut link, DeviceId::ROBOT_1, &[0x02, 0x2c, 0x01]); // move 300
        sim.step(ms(3000));
        let mut buf = [0u8; 64];
        let n = link.read(&mut buf, sim.now()).unwrap();
        assert!(buf[..n].starts_with(b"c$"), "acked: {:?}", &buf[..n]);
        let end = sim.robot_pose(Team::Yellow, Role::Pink).unwrap();
        let d = dist(start.mm, end.mm);
        assert!((d - 300.0).abs() < 15.0, "seed {seed}: moved {d} mm");
        // forward, along the heading
        let along =
            (end.mm[0] - start.mm[0]) * 0.6f64.cos() + (end.mm[1] - start.mm[1]) * 0.6f64.sin();
        assert!(along > 285.0, "seed {seed}: {along}");
        assert!(
            (end.heading - 0.6).abs() < 0.05,
            "seed {seed}: heading {}",
            end.heading
        );
    }
}

#[test]
fn firmware_grabbers_closed_on_the_ball_carry_it_and_a_kick_sends_it_off() {
    let mut sim = one_robot(4);
    let i = sim.robot_index(Team::Yellow, Role::Pink).unwrap();
    let body = sim.robots()[i].body;
    sim.physics_mut().place_robot(
        body,
        Pose2d {
            mm: [700.0, 1100.0],
            heading: 0.0,
        },
    );
    let mut link = sim.computer_link(Team::Yellow);
    send(&sim, &mut link, DeviceId::ROBOT_1, &[0x06]); // open
    sim.step(ms(1000));
    sim.physics_mut()
        .place_ball([700.0 + 78.0, 1100.0], [0.0, 0.0]);
    send(&sim, &mut link, DeviceId::ROBOT_1, &[0x07]); // close
    sim.step(ms(1500));
    assert!(sim.physics().is_holding(body), "holding after close");
    send(&sim, &mut link, DeviceId::ROBOT_1, &[0x02, 0xf4, 0x01]); // move 500
    sim.step(ms(3000));
    let pose = sim.robot_pose(Team::Yellow, Role::Pink).unwrap();
    assert!(pose.mm[0] > 1150.0, "{pose:?}");
    let ball = sim.physics().ball_mm();
    assert!(
        dist(ball, [pose.mm[0] + 76.5, pose.mm[1]]) < 20.0,
        "carried: {ball:?} {pose:?}"
    );
    send(&sim, &mut link, DeviceId::ROBOT_1, &[0x04, 0xc8, 0x00]); // kick 200 ms
    // force-close 300 ms, open partly 150 ms, then the 200 ms kick
    sim.step(ms(1000));
    assert_eq!(sim.physics().kicks(body), 1);
    assert!(!sim.physics().is_holding(body));
    sim.step(ms(4000));
    let after = sim.physics().ball_mm();
    assert!(
        after[0] - ball[0] > 600.0,
        "kicked from {ball:?} to {after:?}"
    );
}

#[test]
fn a_goal_is_scored_counted_and_the_pitch_reset_to_kick_off() {
    let mut sim = Simulation::new(SimParams {
        seed: 5,
        ..SimParams::default()
    })
    .unwrap();
    assert!(matches!(
        sim.take_events()[..],
        [SimEvent::KickOff { at_ms: 0 }]
    ));
    // yellow attacks the right goal in the first half
    sim.physics_mut()
        .place_ball([2800.0, 1100.0], [1500.0, 0.0]);
    sim.step(ms(500));
    let ev = sim.take_events();
    assert!(
        matches!(
            ev[..],
            [
                SimEvent::Goal {
                    scorer: Team::Yellow,
                    goal: Side::Right,
                    score: [1, 0],
                    ..
                },
                SimEvent::KickOff { .. }
            ]
        ),
        "{ev:?}"
    );
    assert_eq!(sim.score(), [1, 0]);
    assert!(dist(sim.physics().ball_mm(), [1500.0, 1100.0]) < 1.0);
    for (team, role) in SimParams::default().robots {
        let p = sim.robot_pose(team, role).unwrap();
        let k = sim.kick_off_pose(team, role);
        assert!(dist(p.mm, k.mm) < 5.0, "{team:?} {role:?} {p:?}");
    }
    // and into the left goal: blue scores
    sim.physics_mut()
        .place_ball([200.0, 1000.0], [-1500.0, 0.0]);
    sim.step(ms(500));
    assert_eq!(sim.score(), [1, 1]);
}

#[test]
fn an_idle_ball_is_replaced_at_the_nearest_free_neutral_spot() {
    let mut sim = Simulation::new(SimParams {
        seed: 6,
        robots: vec![],
        ..SimParams::default()
    })
    .unwrap();
    sim.take_events();
    sim.physics_mut().place_ball([100.0, 100.0], [0.0, 0.0]);
    sim.step(ms(9000));
    assert!(sim.take_events().is_empty());
    sim.step(ms(2000));
    let ev = sim.take_events();
    assert!(
        matches!(
            ev[..],
            [SimEvent::BallReplaced {
                to: [750.0, 550.0],
                ..
            }]
        ),
        "{ev:?}"
    );
    assert!(dist(sim.physics().ball_mm(), [750.0, 550.0]) < 1e-3);
}

#[test]
fn the_clock_runs_halves_swaps_ends_and_stops_at_full_time() {
    let mut sim = Simulation::new(SimParams {
        seed: 7,
        rules: RulesParams {
            half_length_s: 1.0,
            ..RulesParams::default()
        },
        ..SimParams::default()
    })
    .unwrap();
    sim.take_events();
    assert_eq!(sim.defends(Team::Yellow), Side::Left);
    sim.step(ms(600));
    assert_eq!(sim.clock_remaining(), ms(400));
    sim.step(ms(500));
    assert_eq!(sim.half(), 1);
    assert_eq!(sim.defends(Team::Yellow), Side::Right);
    let p = sim.robot_pose(Team::Yellow, Role::Green).unwrap();
    assert!(p.mm[0] > 2000.0, "yellow defender now on the right: {p:?}");
    sim.step(ms(1000));
    assert!(sim.finished());
    let ev = sim.take_events();
    assert!(
        matches!(ev[0], SimEvent::HalfTime { at_ms: 1000 }),
        "{ev:?}"
    );
    assert!(
        matches!(
            ev.last(),
            Some(SimEvent::FullTime {
                at_ms: 2000,
                score: [0, 0]
            })
        ),
        "{ev:?}"
    );
    let t = sim.now();
    sim.step(ms(1000));
    assert_eq!(sim.now(), t, "time stops at full time");
}

fn scripted_run(seed: u64) -> (Vec<u8>, Vec<String>) {
    let mut sim = Simulation::new(SimParams {
        seed,
        ..SimParams::default()
    })
    .unwrap();
    let mut links = [
        sim.computer_link(Team::Yellow),
        sim.computer_link(Team::Blue),
    ];
    let programs: [&[u8]; 3] = [
        &[0x02, 0x90, 0x01],
        &[0x03, 0x10, 0x0e, 0x02, 0xc8, 0x00],
        &[0x06, 0x04, 0xc8, 0x00],
    ];
    let mut log = Vec::new();
    let mut frame = Vec::new();
    for k in 0..6u64 {
        for (t, link) in links.iter_mut().enumerate() {
            for id in [DeviceId::ROBOT_1, DeviceId::ROBOT_2] {
                let p = programs[((k as usize) + t + id.as_byte() as usize) % 3];
                send(&sim, link, id, p);
            }
        }
        for _ in 0..15 {
            sim.step(ms(33));
            sim.render_into(&mut frame);
        }
        for r in sim.robots() {
            let p = sim.physics().robot_pose(r.body);
            log.push(format!(
                "{:?} {:?} {:?} {:?}",
                r.team,
                r.role,
                p.mm.map(f64::to_bits),
                p.heading.to_bits()
            ));
        }
        log.push(format!(
            "ball {:?}",
            sim.physics().ball_mm().map(f64::to_bits)
        ));
    }
    (frame, log)
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let (fa, la) = scripted_run(11);
    let (fb, lb) = scripted_run(11);
    assert_eq!(la, lb);
    assert_eq!(fa, fb);
    let (fc, lc) = scripted_run(12);
    assert_ne!(la, lc, "another seed, another run (slip, noise)");
    assert_ne!(fa, fc);
}

#[test]
fn rendered_truth_follows_the_simulation() {
    let mut sim = Simulation::new(SimParams {
        seed: 8,
        ..SimParams::default()
    })
    .unwrap();
    let mut frame = Vec::new();
    let truth = sim.render_into(&mut frame);
    assert_eq!(frame.len(), 640 * 480 * 3);
    assert_eq!(truth.robots.len(), 4);
    let g = vision::Geometry::new(sim.calibration()).unwrap();
    for t in &truth.robots {
        let p = sim.robot_pose(t.team, t.role).unwrap();
        assert!(dist(t.pitch_mm, p.mm) < 1e-9);
        assert!(dist(g.px_to_pitch(t.px), p.mm) < 1e-3);
    }
    assert!(dist(truth.ball.unwrap().pitch_mm, [1500.0, 1100.0]) < 1e-3);
}

#[test]
fn bad_simulation_parameters_are_errors() {
    let err = |p: SimParams| Simulation::new(p).err().expect("an error").to_string();
    let dup = SimParams {
        robots: vec![(Team::Blue, Role::Pink), (Team::Blue, Role::Pink)],
        ..SimParams::default()
    };
    assert!(err(dup).contains("twice"));
    let mut p = SimParams::default();
    p.physics.dt = 0.0;
    assert!(err(p).contains("dt"));
    let p = SimParams {
        rules: RulesParams {
            halves: 0,
            ..RulesParams::default()
        },
        ..SimParams::default()
    };
    assert!(Simulation::new(p).is_err());
}

#[test]
fn a_lost_packet_is_neither_acked_nor_executed() {
    let mut p = SimParams {
        seed: 9,
        robots: vec![(Team::Blue, Role::Green)],
        ..SimParams::default()
    };
    p.radio.packet_loss = 1.0;
    let mut sim = Simulation::new(p).unwrap();
    let start = sim.robot_pose(Team::Blue, Role::Green).unwrap();
    let mut link = sim.computer_link(Team::Blue);
    send(&sim, &mut link, DeviceId::ROBOT_2, &[0x02, 0x2c, 0x01]);
    sim.step(ms(2000));
    let mut buf = [0u8; 64];
    assert_eq!(link.read(&mut buf, sim.now()).unwrap(), 0, "no ack");
    let end = sim.robot_pose(Team::Blue, Role::Green).unwrap();
    assert!(dist(start.mm, end.mm) < 1.0);
    // the other team's channel is a different medium: its robot 2 is not this one
    let mut yellow = sim.computer_link(Team::Yellow);
    send(&sim, &mut yellow, DeviceId::ROBOT_2, &[0x02, 0x2c, 0x01]);
    sim.step(ms(2000));
    let end = sim.robot_pose(Team::Blue, Role::Green).unwrap();
    assert!(dist(start.mm, end.mm) < 1.0);
}

#[test]
fn a_ball_outside_the_walls_is_put_back_at_once() {
    let mut sim = Simulation::new(SimParams {
        seed: 10,
        robots: vec![],
        ..SimParams::default()
    })
    .unwrap();
    sim.take_events();
    sim.physics_mut().place_ball([1000.0, 2400.0], [0.0, 0.0]);
    sim.step(ms(20));
    let ev = sim.take_events();
    assert!(
        matches!(
            ev[..],
            [SimEvent::BallReplaced {
                to: [1500.0, 1100.0],
                ..
            }]
        ),
        "{ev:?}"
    );
}
