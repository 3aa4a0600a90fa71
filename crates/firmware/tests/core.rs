//! Behaviour of the firmware core on the host model robot.

use firmware::command::op;
use firmware::model::{ModelParams, ModelRobot, Recorded};
use firmware::{Config, Event, Firmware, GrabberMotion, Outcome, QUEUE_CAPACITY};
use protocol::{DataRepr, DeviceId, Instruction, Packet, Program, trim_line_end};

/// The model robot plus a record of events.
type Rig = Recorded<ModelRobot, Vec<Event>>;

struct Sim {
    fw: Firmware,
    hw: Rig,
    now: u32,
}

impl Sim {
    fn new(config: Config) -> Self {
        Sim {
            fw: Firmware::new(config),
            hw: Recorded {
                hw: ModelRobot::new(ModelParams::default()),
                events: Vec::new(),
            },
            now: 0,
        }
    }

    fn send_bytes(&mut self, payload: &[u8]) -> Vec<u8> {
        let mut line = [0u8; 128];
        let n = DataRepr {
            target: DeviceId::ROBOT_2,
            source: DeviceId::COMPUTER,
            payload,
        }
        .emit(&mut line)
        .unwrap();
        for &b in &line[..n] {
            self.fw.on_byte(b, self.now, &mut self.hw);
        }
        line[..n].to_vec()
    }

    fn send(&mut self, program: &[Instruction]) -> Vec<u8> {
        let p = Program::from_instructions(program).unwrap();
        let mut bytes = [0u8; 64];
        let n = p.encode(&mut bytes).unwrap();
        self.send_bytes(&bytes[..n])
    }

    fn run_until(&mut self, t: u32) {
        while self.now < t {
            self.now += 1;
            self.hw.hw.advance(1);
            self.fw.poll(self.now, &mut self.hw);
        }
    }

    /// (start_ms, op, arg, interruptible) of each started command.
    fn started(&self) -> Vec<(u32, u8, i32, bool)> {
        self.hw
            .events
            .iter()
            .filter_map(|e| match *e {
                Event::CommandStarted {
                    now_ms,
                    op,
                    arg,
                    interruptible,
                } => Some((now_ms, op, arg, interruptible)),
                _ => None,
            })
            .collect()
    }

    fn ended(&self) -> Vec<(u32, Outcome)> {
        self.hw
            .events
            .iter()
            .filter_map(|e| match *e {
                Event::CommandEnded { now_ms, outcome } => Some((now_ms, outcome)),
                _ => None,
            })
            .collect()
    }
}

fn robot2() -> Config {
    Config::new(b'2')
}

#[test]
fn state_fits_in_1024_bytes() {
    println!(
        "size_of::<Firmware>() = {}",
        core::mem::size_of::<Firmware>()
    );
    assert!(core::mem::size_of::<Firmware>() <= 1024);
}

#[test]
fn acks_valid_packets_with_the_packets_checksum() {
    let mut s = Sim::new(robot2());
    let line = s.send(&[Instruction::Wait(10)]);
    let p = Packet::new_checked(trim_line_end(&line)).unwrap();
    let ck = p.checksum();
    let expected = [b'c', b'$', ck[0], ck[1], b'\r', b'\n'];
    assert_eq!(s.hw.hw.serial(), &expected);
    assert!(s.hw.events.contains(&Event::AckSent {
        now_ms: 0,
        target: b'c',
        checksum: ck
    }));
}

#[test]
fn ignores_packets_for_others_and_garbage() {
    let mut s = Sim::new(Config::new(b'1'));
    s.send(&[Instruction::Wait(10)]); // addressed to robot 2
    for &b in b"garbage\r\n2$AA\r\n" {
        s.fw.on_byte(b, 0, &mut s.hw);
    }
    assert!(s.hw.hw.serial().is_empty());
    assert!(s.fw.queue().is_empty());
    assert_eq!(s.fw.receiver_stats().not_for_us, 2);
}

#[test]
fn kick_runs_uninterruptible_sequence_then_nop() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Kick(200)]);
    // A new program during the kick waits for the kick to finish.
    s.run_until(400);
    s.send(&[Instruction::Wait(50)]);
    s.run_until(2000);
    let started = s.started();
    let ops: Vec<(u8, bool)> = started.iter().map(|c| (c.1, c.3)).collect();
    assert_eq!(
        ops,
        [
            (op::CLOSE_FAST, false),
            (op::OPEN_GRABBERS, false),
            (op::KICK, false),
            (op::OPEN_GRABBERS, false),
            (op::WAIT, true),
        ]
    );
    // The nop was replaced before it started; the kick itself started at
    // 300 + 150 ms and lasted its 200 ms.
    assert_eq!(started[2].0, 450);
    assert_eq!(started[3].0, 650);
    assert!(s.ended().iter().all(|e| e.1 == Outcome::Done));
    assert!(!s.hw.hw.kicker());
    assert_eq!(s.hw.hw.grabbers(), GrabberMotion::Stop);
}

#[test]
fn new_program_replaces_running_interruptible_command() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Wait(1000), Instruction::Wait(1000)]);
    s.run_until(100);
    s.send(&[Instruction::Spin(900)]);
    s.run_until(3000);
    let started = s.started();
    assert_eq!(started.len(), 2);
    assert_eq!(
        (started[1].0, started[1].1, started[1].2),
        (100, op::SPIN, 900)
    );
    assert_eq!(s.ended()[0], (100, Outcome::Replaced));
    assert_eq!(s.ended()[1].1, Outcome::Done);
}

#[test]
fn empty_program_cancels_interruptible_commands() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Move(2000)]);
    s.run_until(300);
    assert!(s.hw.hw.motors()[0] > 0);
    s.send(&[]);
    assert!(s.fw.queue().is_empty());
    assert!(s.hw.hw.braking());
    assert_eq!(s.ended(), [(300, Outcome::Replaced)]);
}

#[test]
fn move_finishes_on_odometry_near_target() {
    for d in [50i16, 100, 200, 300, 400, 500, -50, -300, -500] {
        let mut s = Sim::new(robot2());
        s.send(&[Instruction::Move(d)]);
        s.run_until(4000);
        let (t_end, outcome) = s.ended()[0];
        assert_eq!(outcome, Outcome::Done, "move {d}");
        let err = s.hw.hw.distance_mm() - f64::from(d);
        println!("move {d}: {err:.2} mm off, ended at {t_end} ms");
        // README: within 2 mm of a 50 to 500 mm move (at most 1.6 measured).
        assert!(err.abs() < 2.0, "move {d}: ended {err:.2} mm off");
        // A profile, not a bang-bang: 300 mm at up to 1 m/s takes > 0.3 s.
        assert!(t_end as f64 > f64::from(d.unsigned_abs()) / 1.0 * 0.9);
        assert!(s.hw.hw.heading_arcmin().abs() < 30.0);
    }
}

#[test]
fn spin_turns_clockwise_by_arcminutes() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Spin(5400)]); // 90 degrees clockwise
    s.run_until(4000);
    assert_eq!(s.ended()[0].1, Outcome::Done);
    let err = s.hw.hw.heading_arcmin() - 5400.0;
    println!(
        "spin 5400: {err:.1} arc-minutes off, ended at {} ms",
        s.ended()[0].0
    );
    // README: within 45 arc-minutes of a 90 degree spin (41.9 measured).
    assert!(err.abs() < 45.0, "spin ended {err:.1} arc-minutes off");
    assert!(s.hw.hw.distance_mm().abs() < 5.0);
}

#[test]
fn speed_scales_motor_output_and_zero_speed_times_out() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Speed(100), Instruction::Move(1000)]);
    s.run_until(200);
    assert!(s.hw.hw.motors()[0] <= 100);
    assert!(s.hw.hw.motors()[0] > 50);
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Speed(0), Instruction::Move(10)]);
    s.run_until(20_000);
    // 1000 + 2 * 10 mm * 255 / 1 = 6100 ms.
    assert_eq!(s.ended()[1], (6100, Outcome::TimedOut));
}

#[test]
fn brake_then_release() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::Brake(100)]);
    s.run_until(50);
    assert!(s.hw.hw.braking());
    s.run_until(200);
    assert!(!s.hw.hw.braking());
}

fn error_frames(serial: &[u8]) -> Vec<Vec<u8>> {
    serial
        .split(|&b| b == b'\n')
        .filter(|l| l.first() == Some(&b'e'))
        .map(|l| {
            let p = Packet::new_checked(trim_line_end(l)).unwrap();
            assert_eq!(p.source(), Some(DeviceId::ROBOT_2));
            let mut out = [0u8; 8];
            p.decode_payload(&mut out).unwrap().to_vec()
        })
        .collect()
}

#[test]
fn full_queue_refuses_program_with_error_packet() {
    let mut s = Sim::new(robot2());
    // 8 kicks: 40 commands. The first kick's nop is the first interruptible
    // command, so a new program may use everything after the first 4.
    s.send(&[Instruction::Kick(10); 8]);
    assert_eq!(s.fw.queue().len(), 40);
    let keep = s.fw.queue().first_interruptible();
    assert_eq!(keep, 4);
    let free = QUEUE_CAPACITY - keep;
    // 13 close = 65 commands > 60 free.
    s.send(&[Instruction::CloseGrabbers; 13]);
    assert_eq!(error_frames(s.hw.hw.serial()), [vec![0x01, 65, free as u8]]);
    assert_eq!(s.fw.stats().refused, 1);
    // The queue is untouched.
    assert_eq!(s.fw.queue().len(), 40);
    assert!(
        s.hw.events
            .iter()
            .any(|e| matches!(e, Event::ProgramRefused { .. }))
    );
}

#[test]
fn bad_bytecode_is_acked_then_refused() {
    let mut s = Sim::new(robot2());
    s.send_bytes(&[0x06, 0x05]);
    s.send_bytes(&[0x00, 0x01]);
    assert_eq!(
        error_frames(s.hw.hw.serial()),
        [vec![0x02, 1, 0x05], vec![0x03, 0, 0x00]]
    );
    assert_eq!(s.hw.hw.serial().iter().filter(|&&b| b == b'$').count(), 2);
    assert!(s.fw.queue().is_empty());
}

#[test]
fn a_41_byte_program_with_a_bare_newline_runs() {
    // 13 x wait 1 (39 bytes) + speed 200 (2): 41 bytes, 55 base64 characters,
    // 59 with the header and checksum: 60 bytes on the wire with a bare '\n'.
    let mut program = [0x00, 0x01, 0x00].repeat(13);
    program.extend([0x09, 200]);
    assert_eq!(program.len(), protocol::MAX_PROGRAM_LEN + 1);
    let mut line = [0u8; 80];
    let n = DataRepr {
        target: DeviceId::ROBOT_2,
        source: DeviceId::COMPUTER,
        payload: &program,
    }
    .emit(&mut line)
    .unwrap();
    line[n - 2] = b'\n';
    let line = &line[..n - 1];
    assert_eq!(line.len(), 60);
    let mut s = Sim::new(robot2());
    for &b in line {
        s.fw.on_byte(b, s.now, &mut s.hw);
    }
    let serial = s.hw.hw.serial().to_vec();
    assert!(serial.starts_with(b"c$"), "acked: {serial:?}");
    assert_eq!(error_frames(&serial), Vec::<Vec<u8>>::new());
    assert_eq!((s.fw.stats().programs, s.fw.stats().refused), (1, 0));
    assert_eq!(s.fw.queue().len(), 14);
    s.run_until(20);
    assert_eq!(s.fw.speed(), 200);
    assert!(s.fw.queue().is_empty());
}

#[test]
fn sequence_dedupe_drops_a_resend() {
    let program = [Instruction::Seq(7), Instruction::Wait(500)];
    let mut s = Sim::new(robot2());
    s.send(&program);
    s.run_until(100);
    s.send(&program);
    s.run_until(1000);
    // Acked twice, executed once: the wait was not restarted.
    assert_eq!(s.hw.hw.serial().iter().filter(|&&b| b == b'$').count(), 2);
    assert_eq!(s.ended(), [(500, Outcome::Done)]);
    assert_eq!(s.fw.stats().duplicates, 1);
    // A new sequence number runs.
    s.send(&[Instruction::Seq(8), Instruction::Wait(5)]);
    s.run_until(1100);
    assert_eq!(s.ended().len(), 2);

    // Off: strict 2016 behaviour, the resend replaces the running wait.
    let mut s = Sim::new(Config {
        dedupe_sequence: false,
        ..robot2()
    });
    s.send(&program);
    s.run_until(100);
    s.send(&program);
    s.run_until(1000);
    assert_eq!(s.ended(), [(100, Outcome::Replaced), (600, Outcome::Done)]);
}

#[test]
fn uninterruptible_prefix_survives_replacement() {
    let mut s = Sim::new(robot2());
    s.send(&[Instruction::OpenGrabbers, Instruction::Move(500)]);
    s.run_until(100);
    s.send(&[Instruction::Wait(10)]);
    s.run_until(2000);
    let ops: Vec<u8> = s.started().iter().map(|c| c.1).collect();
    assert_eq!(
        ops,
        [
            op::CLOSE_FAST,
            op::OPEN_GRABBERS,
            op::OPEN_GRABBERS,
            op::WAIT
        ]
    );
}
