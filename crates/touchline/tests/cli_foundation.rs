//! The foundation CLI contract: `touchline packet`, `bytecode`, `firmware trace`.

use std::process::{Command, Output};

fn touchline(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args(args)
        .output()
        .expect("run touchline")
}

fn ok(args: &[&str]) -> String {
    let out = touchline(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .trim_end()
        .to_string()
}

fn fails(args: &[&str]) -> String {
    let out = touchline(args);
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail");
    assert!(out.stdout.is_empty());
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn checksum_spec_example() {
    assert_eq!(ok(&["packet", "checksum", "dt6bas2"]), "La");
    assert!(fails(&["packet", "checksum", "ab$c"]).contains("'$'"));
}

#[test]
fn encode_ack_decode() {
    let pkt = ok(&["packet", "encode", "--to", "2", "--from", "c", "038403"]);
    assert_eq!(pkt, "2cA4QDmn");
    assert_eq!(ok(&["packet", "ack", &pkt]), "c$mn");
    assert_eq!(ok(&["packet", "ack", "2cA4QDmn\r\n"]), "c$mn");
    let json = ok(&["packet", "decode", "2cA4QDmn\r\n"]);
    assert_eq!(
        json,
        r#"{"kind":"data","target":"2","source":"c","data_hex":"038403","checksum":"mn"}"#
    );
    let json = ok(&["packet", "decode", "c$mn"]);
    assert_eq!(
        json,
        r#"{"kind":"ack","target":"c","source":null,"data_hex":null,"checksum":"mn"}"#
    );
    // Empty payload.
    let empty = ok(&["packet", "encode", "--to", "1", "--from", "c", ""]);
    assert!(ok(&["packet", "decode", &empty]).contains(r#""data_hex":"""#));
}

#[test]
fn invalid_input_names_the_problem() {
    assert!(fails(&["packet", "decode", "2cA4QDmm"]).contains("bad checksum"));
    assert!(fails(&["packet", "decode", "xcA4QDmn"]).contains("unknown device"));
    assert!(fails(&["packet", "decode", "2c"]).contains("too short"));
    assert!(fails(&["packet", "decode", "2cA=QDmn"]).contains("invalid base64"));
    // A stray character is named, with its place, before the bad length it
    // makes (5 data characters here).
    let err = fails(&["packet", "decode", "2cA4\rQDmn"]);
    assert!(
        err.contains(r"invalid base64 character '\r' (0x0d) at index 4"),
        "{err}"
    );
    // Indices past 255 are the real ones.
    let long = format!("2c{}=AAA", "A".repeat(300));
    let err = fails(&["packet", "decode", &format!("{long}AA")]);
    assert!(err.contains("'=' (0x3d) at index 302"), "{err}");
    let err = fails(&["packet", "checksum", &long]);
    assert!(err.contains("'=' (0x3d) at index 302"), "{err}");
    assert!(fails(&["packet", "ack", "c$mn"]).contains("acks are not acknowledged"));
    assert!(fails(&["packet", "encode", "--to", "x", "--from", "c", "00"]).contains("--to"));
    assert!(fails(&["packet", "encode", "--to", "2", "--from", "c", "0g"]).contains("'g'"));
}

const ALL: &str = "spin 900; move 300; kick 200; open; close; speed 200; wait 100; brake 50";

#[test]
fn bytecode_round_trip() {
    let hex = ok(&["bytecode", "asm", ALL]);
    assert_eq!(hex, "038403022c0104c800060709c8006400013200");
    assert_eq!(ok(&["bytecode", "disasm", &hex]), ALL);
    let hex = ok(&["bytecode", "asm", "seq 513; move -300"]);
    assert_eq!(hex, "0e010202d4fe");
    assert_eq!(ok(&["bytecode", "disasm", &hex]), "seq 513; move -300");
}

#[test]
fn bytecode_errors_name_token_or_byte() {
    assert!(fails(&["bytecode", "asm", "spin 9x"]).contains("\"9x\""));
    assert!(fails(&["bytecode", "asm", "jump 3"]).contains("\"jump\""));
    assert!(fails(&["bytecode", "asm", "speed 256"]).contains("\"256\""));
    assert!(fails(&["bytecode", "asm", "open 1"]).contains("takes 0 arguments"));
    let e = fails(&["bytecode", "asm", &"kick 1; ".repeat(14)]);
    assert!(e.contains("42 bytes") && e.contains("40"), "{e}");
    assert!(fails(&["bytecode", "disasm", "0605"]).contains("unknown opcode 0x05 at byte 1"));
    assert!(fails(&["bytecode", "disasm", "0602"]).contains("truncated argument"));
}

#[test]
fn firmware_trace_kick_and_replacement() {
    // spin 900 at 0; kick at 300 (queued behind nothing: the spin is done);
    // a move at 2000 replaced at 2300 by an empty program.
    let out = ok(&[
        "firmware",
        "trace",
        "--at",
        "0:038403",
        "--at",
        "300:04c800",
        "--at",
        "2000:02e803",
        "--at",
        "2300:",
        "--until",
        "3000",
    ]);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let acks: Vec<&serde_json::Value> = lines.iter().filter(|l| l.get("ack").is_some()).collect();
    assert_eq!(acks.len(), 4);
    assert_eq!(acks[0]["ack"], "c$mn");
    assert_eq!(acks[0]["ack_ms"], 0);
    let cmds: Vec<&serde_json::Value> = lines.iter().filter(|l| l.get("op").is_some()).collect();
    let ops: Vec<&str> = cmds.iter().map(|c| c["op"].as_str().unwrap()).collect();
    assert_eq!(
        ops,
        [
            "spin",
            "close_fast",
            "open_grabbers",
            "kick",
            "open_grabbers",
            "nop",
            "move"
        ]
    );
    assert_eq!(cmds[0]["arg"], 900);
    assert_eq!(cmds[0]["interruptible"], true);
    assert_eq!(cmds[0]["outcome"], "done");
    assert_eq!(cmds[3]["arg"], 200);
    assert_eq!(cmds[3]["interruptible"], false);
    let kick_len = cmds[3]["end_ms"].as_u64().unwrap() - cmds[3]["start_ms"].as_u64().unwrap();
    assert_eq!(kick_len, 200);
    assert_eq!(cmds[6]["outcome"], "replaced");
    assert_eq!(cmds[6]["end_ms"], 2300);
    // Each packet is complete at its --at time: acked and started then.
    assert_eq!(cmds[0]["start_ms"], 0);
    assert_eq!(acks[2]["ack_ms"], 2000);
    assert_eq!(cmds[6]["start_ms"], 2000);
    assert_eq!(acks[3]["ack_ms"], 2300);
    // Time order.
    let t = |l: &serde_json::Value| {
        l.get("start_ms")
            .or(l.get("ack_ms"))
            .unwrap()
            .as_u64()
            .unwrap()
    };
    assert!(lines.windows(2).all(|w| t(&w[0]) <= t(&w[1])));
}

#[test]
fn firmware_trace_running_at_until() {
    let out = ok(&["firmware", "trace", "--at", "5:00e803", "--until", "100"]);
    assert_eq!(
        out,
        "{\"ack_ms\":5,\"ack\":\"c$WR\"}\n{\"start_ms\":5,\"end_ms\":null,\"op\":\"wait\",\"arg\":1000,\"interruptible\":true,\"outcome\":\"running\"}"
    );
    assert!(fails(&["firmware", "trace", "--at", "x:00", "--until", "1"]).contains("bad time"));
    assert!(
        fails(&[
            "firmware", "trace", "--at", "0:00", "--robot", "c", "--until", "1"
        ])
        .contains("--robot")
    );
}

#[test]
fn firmware_trace_sequence_dedupe() {
    // The same `seq 7; wait 500` twice (a resend after a lost ack).
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "firmware",
            "trace",
            "--at",
            "0:0e070000f401",
            "--at",
            "100:0e070000f401",
            "--until",
            "1000",
        ];
        a.extend_from_slice(extra);
        a
    };
    let out = ok(&args(&[]));
    assert_eq!(out.lines().filter(|l| l.contains("\"ack\"")).count(), 2);
    let cmds: Vec<&str> = out.lines().filter(|l| l.contains("\"op\"")).collect();
    assert_eq!(cmds.len(), 1);
    assert!(cmds[0].contains("\"outcome\":\"done\""));
    // Strict 2016: the resend replaces the running wait.
    let out = ok(&args(&["--no-dedupe"]));
    let cmds: Vec<&str> = out.lines().filter(|l| l.contains("\"op\"")).collect();
    assert_eq!(cmds.len(), 2);
    assert!(cmds[0].contains("\"outcome\":\"replaced\""));
}
