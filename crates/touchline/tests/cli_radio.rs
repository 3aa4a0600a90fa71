//! `touchline radio` end to end through a pseudo-terminal: the binary opens
//! the pty's slave as its serial port; a fake radio stick on the master side
//! answers the AT set-up and plays a robot running the real firmware core.
//! Nothing asserts on durations; generous timeouts only keep a bug from
//! hanging the run.

#[path = "../../comms/tests/support/fake_stick.rs"]
mod fake_stick;

use std::process::{Command, Output};

use fake_stick::{FakeStick, FirmwareRobot, RecordingRobot, StickBehaviour};
use protocol::{DataRepr, DeviceId};

fn touchline(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args(args)
        .output()
        .expect("run touchline")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn setup_sends_the_at_sequence() {
    let (robot, _) = FirmwareRobot::new(DeviceId::ROBOT_1);
    let stick = FakeStick::start(StickBehaviour::default(), robot);
    let port = stick.path.to_string_lossy().into_owned();
    let out = touchline(&[
        "radio",
        "setup",
        "--port",
        &port,
        "--channel",
        "60",
        "--key",
        "0123456789abcdef0123456789abcdef",
        "--guard-silence-ms",
        "10",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("channel 60"),
        "{}",
        text(&out.stdout)
    );
    assert_eq!(
        *stick.commands.lock().unwrap(),
        vec![
            "~~~",
            "ATEE1",
            "ATAC",
            "ATEK0123456789abcdef0123456789abcdef",
            "ATID6810",
            "ATCN60",
            "ATAC",
            "ATWR",
            "ATDN"
        ]
    );
}

#[test]
fn setup_names_the_command_a_silent_stick_stopped_at() {
    let (robot, _) = FirmwareRobot::new(DeviceId::ROBOT_1);
    let behaviour = StickBehaviour {
        guard: "+++".into(),
        answer: 3, // guard, ATEE1, ATAC
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let port = stick.path.to_string_lossy().into_owned();
    let out = touchline(&[
        "radio",
        "setup",
        "--port",
        &port,
        "--channel",
        "67",
        "--guard",
        "+++",
        "--guard-silence-ms",
        "10",
        "--timeout-ms",
        "1000",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("did not answer ATEK<key>"), "{err}");
    assert!(!err.contains("00000000000000000000000000000000"), "{err}");
}

#[test]
fn send_waits_for_the_firmware_robots_ack() {
    let (robot, log) = FirmwareRobot::new(DeviceId::ROBOT_2);
    let behaviour = StickBehaviour {
        data_mode: true,
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let port = stick.path.to_string_lossy().into_owned();
    let out = touchline(&[
        "radio",
        "send",
        "--port",
        &port,
        "--robot",
        "2",
        "spin 900; move 300",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.starts_with("robot 2 acked 2c"), "{stdout}");
    // The resend count depends on real-time scheduling; only its presence is checked.
    assert!(
        stdout.contains(" ms, ") && stdout.contains(" resend"),
        "{stdout}"
    );
    let log = log.lock().unwrap();
    assert_eq!(log.programs, 1);
    // 0x09: the low-level spin, 900 arc-minutes.
    assert_eq!(log.commands.first(), Some(&(0x09, 900)));
}

#[test]
fn send_refuses_bad_input_clearly() {
    let out = touchline(&[
        "radio",
        "send",
        "--port",
        "/dev/null",
        "--robot",
        "3",
        "spin 900",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--robot must be 1 or 2"));
    let out = touchline(&[
        "radio",
        "send",
        "--port",
        "/dev/null",
        "--robot",
        "1",
        "spin 900; jump 3",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("jump"), "{}", text(&out.stderr));
    let out = touchline(&[
        "radio",
        "send",
        "--port",
        "/nonexistent/stick",
        "--robot",
        "1",
        "spin 900",
    ]);
    assert_eq!(out.status.code(), Some(1));
    // What was done, which path and why, each said once.
    let e = text(&out.stderr);
    assert_eq!(
        e.trim_end(),
        "error: cannot use the radio stick: link disconnected: \
         cannot open /nonexistent/stick: No such file or directory",
        "{e}"
    );
    for sub in [&["listen"][..], &["setup", "--channel", "67"][..]] {
        let mut args = vec!["radio"];
        args.extend_from_slice(sub);
        args.extend_from_slice(&["--port", "/nonexistent/stick"]);
        let out = touchline(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let e = text(&out.stderr);
        assert!(e.starts_with("error: cannot use the radio stick: "), "{e}");
        assert_eq!(e.matches("/nonexistent/stick").count(), 1, "{e}");
        assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
    }
}

#[test]
fn send_without_a_robot_gives_up_with_the_resend_count() {
    // A stick in data mode with nobody on the air: robot 1 never answers
    // (the firmware robot behind it is robot 2).
    let (robot, _) = FirmwareRobot::new(DeviceId::ROBOT_2);
    let behaviour = StickBehaviour {
        data_mode: true,
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let port = stick.path.to_string_lossy().into_owned();
    let out = touchline(&[
        "radio",
        "send",
        "--port",
        &port,
        "--robot",
        "1",
        "move 10",
        "--timeout-ms",
        "600",
        "--resend-min-ms",
        "100",
        "--resend-max-ms",
        "150",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("no ack from robot 1 within 600 ms"), "{err}");
    assert!(err.contains("resends of 1c"), "{err}");
}

/// The traffic `listen_*` tests play: a debug message from robot 2, a
/// program for robot 1, an ack, a line with a bad checksum and a data
/// message from robot 1; and the acks the computer owes for it (the two
/// robot messages', in order).
fn listen_traffic() -> (Vec<u8>, Vec<u8>) {
    let mut greeting = Vec::new();
    let mut acks = Vec::new();
    let mut line = [0u8; 64];
    let debug = DataRepr {
        target: DeviceId::DEBUG,
        source: DeviceId::ROBOT_2,
        payload: b"hello",
    };
    let n = debug.emit(&mut line).unwrap();
    greeting.extend_from_slice(&line[..n]);
    acks.extend_from_slice(&debug.ack().to_bytes());
    let program = DataRepr {
        target: DeviceId::ROBOT_1,
        source: DeviceId::COMPUTER,
        payload: &[0x03, 0x84, 0x03],
    };
    let n = program.emit(&mut line).unwrap();
    greeting.extend_from_slice(&line[..n]);
    greeting.extend_from_slice(b"c$La\r\n2cXXXX\r\n");
    let data = DataRepr {
        target: DeviceId::COMPUTER,
        source: DeviceId::ROBOT_1,
        payload: &[0x01, 0x02],
    };
    let n = data.emit(&mut line).unwrap();
    greeting.extend_from_slice(&line[..n]);
    acks.extend_from_slice(&data.ack().to_bytes());
    (greeting, acks)
}

/// Run `radio listen` (plus `extra` arguments) against a stick that plays
/// [`listen_traffic`]; its JSON lines and the bytes it sent the radio.
fn listen_to_traffic(extra: &[&str], want_sent: usize) -> (Vec<serde_json::Value>, Vec<u8>) {
    let (greeting, _) = listen_traffic();
    let (robot, sent) = RecordingRobot::new();
    let behaviour = StickBehaviour {
        data_mode: true,
        greeting,
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let port = stick.path.to_string_lossy().into_owned();
    let mut args = vec!["radio", "listen", "--port", &port, "--for-ms", "1500"];
    args.extend_from_slice(extra);
    let out = touchline(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let lines: Vec<serde_json::Value> = text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // What the binary wrote is in the pty until the stick thread reads it.
    let t = std::time::Instant::now();
    while sent.lock().unwrap().len() < want_sent && t.elapsed().as_secs() < 5 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(100));
    drop(stick);
    let sent = sent.lock().unwrap().clone();
    (lines, sent)
}

#[test]
fn listen_prints_decoded_traffic_and_acks_robot_messages() {
    let (_, acks) = listen_traffic();
    let (lines, sent) = listen_to_traffic(&[], acks.len());
    assert_eq!(lines.len(), 5, "{lines:?}");
    assert_eq!(lines[0]["kind"], "data");
    assert_eq!(lines[0]["target"], "d");
    assert_eq!(lines[0]["source"], "2");
    assert_eq!(lines[0]["text"], "hello");
    assert_eq!(lines[0]["acked"], true);
    assert_eq!(lines[1]["program"], "spin 900");
    assert_eq!(lines[1]["data_hex"], "038403");
    assert!(lines[1].get("acked").is_none(), "{:?}", lines[1]);
    assert_eq!(lines[2]["kind"], "ack");
    assert_eq!(lines[2]["checksum"], "La");
    assert_eq!(lines[3]["kind"], "malformed");
    assert!(lines[3]["error"].as_str().unwrap().contains("checksum"));
    assert_eq!(lines[4]["target"], "c");
    assert_eq!(lines[4]["source"], "1");
    assert_eq!(lines[4]["data_hex"], "0102");
    assert_eq!(lines[4]["acked"], true);
    // The two robot messages acked (`2$..`, `1$..`), nothing else sent: not
    // the program (robot 1's to ack), the ack or the malformed line.
    assert!(acks.starts_with(b"2$") && acks[6..].starts_with(b"1$"));
    assert_eq!(text(&sent), text(&acks));
}

#[test]
fn listen_no_ack_sends_nothing() {
    let (lines, sent) = listen_to_traffic(&["--no-ack"], 1);
    assert_eq!(lines.len(), 5, "{lines:?}");
    assert_eq!(lines[0]["acked"], false);
    assert_eq!(lines[4]["acked"], false);
    assert!(sent.is_empty(), "sent {:?}", text(&sent));
}

#[test]
fn send_reports_a_lost_stick_once_not_every_poll() {
    // The stick goes away 300 ms into a send that robot 1 never acks: the
    // binary keeps resending into a missing device for the rest of its
    // timeout. Before, that printed one WARN per 1 ms poll (958 lines).
    let (robot, _) = FirmwareRobot::new(DeviceId::ROBOT_2);
    let behaviour = StickBehaviour {
        data_mode: true,
        ..StickBehaviour::default()
    };
    let stick = FakeStick::start(behaviour, robot);
    let port = stick.path.to_string_lossy().into_owned();
    let child = Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args([
            "radio",
            "send",
            "--port",
            &port,
            "--robot",
            "1",
            "move 10",
            "--timeout-ms",
            "1500",
            "--resend-min-ms",
            "50",
            "--resend-max-ms",
            "80",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run touchline");
    std::thread::sleep(std::time::Duration::from_millis(300));
    stick.unplug();
    let out = child.wait_with_output().expect("wait for touchline");
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert!(
        lines.len() <= 8,
        "{} stderr lines for one lost device:\n{err}",
        lines.len()
    );
    let lost: Vec<&&str> = lines
        .iter()
        .filter(|l| l.starts_with("radio stick") && l.contains("unreachable"))
        .collect();
    assert_eq!(lost.len(), 1, "reported once:\n{err}");
    assert!(!lost[0].contains('\u{1b}'), "no ANSI codes: {:?}", lost[0]);
    assert!(err.contains("no ack from robot 1 within 1500 ms"), "{err}");
    assert!(err.contains("last link error"), "{err}");
}
