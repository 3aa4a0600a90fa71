//! End to end over a pseudo-terminal: the real serial code path
//! (`SerialLink` on the pty's slave) against a fake radio stick on the
//! master side. Real time is used only to pace the loops; nothing asserts on
//! durations (the overall deadlines are only there so a bug cannot hang CI).

mod support;

use std::time::{Duration, Instant};

use comms::{
    Clock, CommsConfig, CommsEvent, CommsManager, Link, SerialConfig, SerialLink, StickConfig,
    setup_stick,
};
use protocol::{DeviceId, Instruction, Program};
use support::fake_stick::{AckRobot, FakeStick, FirmwareRobot, RealClock, StickBehaviour};

fn quick_stick_config(channel: u8) -> StickConfig {
    StickConfig {
        guard_silence: Duration::from_millis(20),
        // Generous: a loaded machine must not turn a slow answer into a
        // failure (the silent-stick test simply waits this long).
        reply_timeout: Duration::from_secs(2),
        ..StickConfig::new(channel)
    }
}

#[test]
fn sets_up_the_stick_over_a_pty() {
    let (robot, _) = AckRobot::new(DeviceId::ROBOT_2);
    let stick = FakeStick::start(StickBehaviour::default(), robot);
    let mut clock = RealClock::new();
    let mut link =
        SerialLink::open(SerialConfig::new(stick.path.to_string_lossy()), clock.now()).unwrap();
    let mut cfg = quick_stick_config(67);
    cfg.key = "00112233445566778899aabbccddeeff".into();
    setup_stick(&mut link, cfg, &mut clock, Duration::from_millis(2)).unwrap();
    assert_eq!(
        *stick.commands.lock().unwrap(),
        vec![
            "~~~",
            "ATEE1",
            "ATAC",
            "ATEK00112233445566778899aabbccddeeff",
            "ATID6810",
            "ATCN67",
            "ATAC",
            "ATWR",
            "ATDN"
        ]
    );
}

#[test]
fn a_stick_that_stops_answering_is_named() {
    let (robot, _) = AckRobot::new(DeviceId::ROBOT_2);
    let behaviour = StickBehaviour {
        answer: 5, // guard, ATEE1, ATAC, ATEK, ATID
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let mut clock = RealClock::new();
    let mut link =
        SerialLink::open(SerialConfig::new(stick.path.to_string_lossy()), clock.now()).unwrap();
    let e = setup_stick(
        &mut link,
        quick_stick_config(60),
        &mut clock,
        Duration::from_millis(2),
    )
    .unwrap_err();
    assert_eq!(e.command(), Some("ATCN60"), "{e}");
    assert!(e.to_string().contains("did not answer ATCN60"), "{e}");
}

#[test]
fn a_missing_device_is_a_clear_error() {
    let e = SerialLink::open(
        SerialConfig::new("/nonexistent/touchline-radio"),
        Duration::ZERO,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("/nonexistent/touchline-radio"),
        "{e}"
    );
}

fn wait_for_ack(
    m: &mut CommsManager<SerialLink>,
    clock: &mut RealClock,
    robot: DeviceId,
) -> (Duration, u32) {
    let give_up = Instant::now() + Duration::from_secs(20);
    while Instant::now() < give_up {
        let _ = m.poll(clock.now());
        for e in m.drain_events() {
            if let CommsEvent::Acked {
                robot: r,
                round_trip,
                resends,
                ..
            } = e
            {
                if r == robot {
                    return (round_trip, resends);
                }
            }
        }
        clock.sleep(Duration::from_millis(1));
    }
    panic!("no ack from {robot} (stats {:?})", m.stats());
}

#[test]
fn manager_gets_acks_over_the_serial_port() {
    let (robot, received) = AckRobot::new(DeviceId::ROBOT_2);
    let behaviour = StickBehaviour {
        data_mode: true,
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let mut clock = RealClock::new();
    let link =
        SerialLink::open(SerialConfig::new(stick.path.to_string_lossy()), clock.now()).unwrap();
    let mut m = CommsManager::new(link, CommsConfig::default()).unwrap();
    let p = Program::from_instructions(&[Instruction::Spin(900), Instruction::Move(300)]).unwrap();
    m.send(DeviceId::ROBOT_2, &p, clock.now()).unwrap();
    wait_for_ack(&mut m, &mut clock, DeviceId::ROBOT_2);
    let got = received.lock().unwrap().clone();
    let decoded = Program::decode(&got[0]).unwrap();
    assert_eq!(
        decoded.instructions(),
        &[
            Instruction::Seq(1),
            Instruction::Spin(900),
            Instruction::Move(300)
        ]
    );
    assert_eq!(m.stats().acked, 1);
}

#[test]
fn reconnects_when_the_device_comes_back() {
    let dir = std::env::temp_dir().join(format!("touchline-comms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let alias = dir.join("radio");
    let data = || StickBehaviour {
        data_mode: true,
        ..StickBehaviour::default()
    };

    let (robot, _) = AckRobot::new(DeviceId::ROBOT_1);
    let first = FakeStick::start(data(), robot);
    let _ = std::fs::remove_file(&alias);
    std::os::unix::fs::symlink(&first.path, &alias).unwrap();

    let mut clock = RealClock::new();
    let mut config = SerialConfig::new(alias.to_string_lossy());
    config.reconnect_min = Duration::from_millis(20);
    config.reconnect_max = Duration::from_millis(100);
    let link = SerialLink::open(config, clock.now()).unwrap();
    let mut m = CommsManager::new(link, CommsConfig::default()).unwrap();
    let p = Program::from_instructions(&[Instruction::Move(100)]).unwrap();
    m.send(DeviceId::ROBOT_1, &p, clock.now()).unwrap();
    wait_for_ack(&mut m, &mut clock, DeviceId::ROBOT_1);

    // Unplug: the master closes, the path disappears.
    first.unplug();
    std::fs::remove_file(&alias).unwrap();
    let give_up = Instant::now() + Duration::from_secs(10);
    while m.link().is_connected() {
        assert!(Instant::now() < give_up, "disconnect never noticed");
        let _ = m.poll(clock.now());
        clock.sleep(Duration::from_millis(1));
    }
    assert_eq!(m.link().disconnects(), 1);
    // Sent while unplugged: kept, resent once the stick is back.
    m.send(DeviceId::ROBOT_1, &p, clock.now()).unwrap();
    assert!(m.is_pending(DeviceId::ROBOT_1));
    for _ in 0..20 {
        let _ = m.poll(clock.now());
        clock.sleep(Duration::from_millis(2));
    }
    assert!(!m.link().is_connected());

    // Plug in again (a new pty behind the same path).
    let (robot, received) = AckRobot::new(DeviceId::ROBOT_1);
    let second = FakeStick::start(data(), robot);
    std::os::unix::fs::symlink(&second.path, &alias).unwrap();
    let (_, resends) = wait_for_ack(&mut m, &mut clock, DeviceId::ROBOT_1);
    assert!(resends >= 1);
    assert!(m.link().is_connected());
    assert_eq!(m.link().connects(), 2);
    assert!(!received.lock().unwrap().is_empty());
    drop(second);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn writes_while_disconnected_are_errors_not_panics() {
    let mut link = SerialLink::new_disconnected(SerialConfig::new("/nonexistent/tty"));
    assert!(link.write(b"x", Duration::ZERO).is_err());
    let mut buf = [0u8; 4];
    assert!(link.read(&mut buf, Duration::from_millis(1)).is_err());
    // Reopen attempts back off: 100 ms, then 200, 400, ... up to 2 s.
    assert_eq!(link.retry_at(), Some(Duration::from_millis(100)));
    assert!(link.read(&mut buf, Duration::from_millis(100)).is_err());
    assert_eq!(link.retry_at(), Some(Duration::from_millis(300)));
    assert!(link.read(&mut buf, Duration::from_millis(300)).is_err());
    assert_eq!(link.retry_at(), Some(Duration::from_millis(700)));
    let mut t = Duration::from_millis(700);
    for _ in 0..10 {
        let _ = link.read(&mut buf, t);
        t = link.retry_at().unwrap();
    }
    let a = link.retry_at().unwrap();
    let _ = link.read(&mut buf, a);
    assert_eq!(link.retry_at().unwrap() - a, Duration::from_secs(2));
    assert_eq!(link.connects(), 0);
}

/// The whole path: set-up over the pty, then a program to a robot running
/// the real firmware core behind the fake stick; its ack comes back, and the
/// robot starts the commands the program compiles to.
#[test]
fn set_up_then_drive_a_firmware_robot() {
    let (robot, log) = FirmwareRobot::new(DeviceId::ROBOT_2);
    let stick = FakeStick::start(StickBehaviour::default(), robot);
    let mut clock = RealClock::new();
    let mut link =
        SerialLink::open(SerialConfig::new(stick.path.to_string_lossy()), clock.now()).unwrap();
    setup_stick(
        &mut link,
        quick_stick_config(67),
        &mut clock,
        Duration::from_millis(2),
    )
    .unwrap();
    let mut m = CommsManager::new(link, CommsConfig::default()).unwrap();
    let p = Program::from_instructions(&[Instruction::Spin(900), Instruction::Move(300)]).unwrap();
    m.send(DeviceId::ROBOT_2, &p, clock.now()).unwrap();
    // (How many resends it took depends on real-time scheduling: not checked.)
    wait_for_ack(&mut m, &mut clock, DeviceId::ROBOT_2);
    let give_up = Instant::now() + Duration::from_secs(10);
    loop {
        let started = log.lock().unwrap().commands.clone();
        // 0x09 = low-level spin, 900 arc-minutes.
        if started.contains(&(0x09, 900)) {
            break;
        }
        assert!(Instant::now() < give_up, "spin never started: {started:?}");
        clock.sleep(Duration::from_millis(2));
    }
    assert_eq!(log.lock().unwrap().programs, 1);
}
