//! `touchline firmware trace`: run the firmware core on the host model robot.

use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use firmware::command::op;
use firmware::model::{ModelParams, ModelRobot, Recorded};
use firmware::{Config, Event, Firmware, Outcome};
use protocol::{DataRepr, DeviceId, MAX_PROGRAM_LEN};
use serde::Serialize;

use super::packet::{parse_device, parse_hex};

#[derive(Subcommand)]
pub enum FirmwareCmd {
    /// Deliver programs at given times and print the low-level commands and acks as JSON lines.
    ///
    /// Each program reaches the robot as a complete radio packet at its time
    /// (all its bytes through the receiver in that millisecond); the core is
    /// polled every 1 ms on the host model robot. Lines, in time order:
    /// `{"start_ms","end_ms","op","arg","interruptible","outcome"}` per started
    /// low-level command and `{"ack_ms","ack"}` per ack sent. `op` is one of
    /// wait, brake, open_grabbers, close_slow, close_fast, kick, move, spin,
    /// speed, nop; `arg` in its own units (ms, mm, arc-minutes, 0-255; 0 for
    /// nop); `outcome` done, timed_out, replaced or running (then `end_ms` is
    /// null). Refused and duplicate programs are noted on stderr.
    #[command(verbatim_doc_comment)]
    Trace(TraceArgs),
}

#[derive(Args)]
pub struct TraceArgs {
    /// A program (hex bytecode, may be empty) delivered at MS milliseconds: MS:HEX. Repeatable.
    #[arg(long = "at", value_name = "MS:HEX", required = true)]
    at: Vec<String>,
    /// Stop the run at this time (ms, inclusive).
    #[arg(long, value_name = "MS")]
    until: u32,
    /// The robot's id (1 or 2); packets are addressed to it.
    #[arg(long, default_value = "2")]
    robot: String,
    /// The packets' source id.
    #[arg(long, default_value = "c")]
    from: String,
    /// Strict 2016 behaviour: ignore the sequence instruction (no dedupe).
    #[arg(long)]
    no_dedupe: bool,
}

pub fn run(cmd: FirmwareCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        FirmwareCmd::Trace(args) => {
            for line in trace(&args)? {
                println!("{line}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Serialize)]
struct CommandLine {
    start_ms: u32,
    end_ms: Option<u32>,
    op: &'static str,
    arg: i32,
    interruptible: bool,
    outcome: &'static str,
}

#[derive(Serialize)]
struct AckLine {
    ack_ms: u32,
    ack: String,
}

enum Line {
    Command(CommandLine),
    Ack(AckLine),
}

fn parse_at(s: &str) -> anyhow::Result<(u32, Vec<u8>)> {
    let (ms, hex) = s
        .split_once(':')
        .with_context(|| format!("--at {s:?}: expected MS:HEX, e.g. 0:038403"))?;
    let ms: u32 = ms
        .trim()
        .parse()
        .with_context(|| format!("--at {s:?}: bad time {ms:?}"))?;
    let bytes = parse_hex(hex).with_context(|| format!("--at {s:?}"))?;
    Ok((ms, bytes))
}

fn trace(args: &TraceArgs) -> anyhow::Result<Vec<String>> {
    let robot = parse_device(&args.robot).context("--robot")?;
    if robot != DeviceId::ROBOT_1 && robot != DeviceId::ROBOT_2 {
        bail!("--robot must be 1 or 2, not {robot}");
    }
    let source = parse_device(&args.from).context("--from")?;
    let mut programs = args
        .at
        .iter()
        .map(|s| parse_at(s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    programs.sort_by_key(|p| p.0);

    // Each packet is complete at its time: all its bytes reach the receiver
    // (one by one, in order) in the millisecond given, so the ack and the
    // first command carry exactly that time. Packets at the same time go in
    // the order given.
    let mut arrivals: Vec<(u64, u8)> = Vec::new();
    for (ms, payload) in &programs {
        if payload.len() > MAX_PROGRAM_LEN {
            eprintln!(
                "warning: the {}-byte program at {ms} ms makes a frame over 60 bytes; the robot will discard it",
                payload.len()
            );
        }
        let repr = DataRepr {
            target: robot,
            source,
            payload,
        };
        let mut line = vec![0u8; repr.buffer_len()];
        let n = repr.emit(&mut line)?;
        arrivals.extend(line[..n].iter().map(|&b| (u64::from(*ms) * 1000, b)));
    }

    let mut config = Config::new(robot.as_byte());
    config.dedupe_sequence = !args.no_dedupe;
    let params = ModelParams {
        um_per_tick: config.um_per_tick,
        wheel_base_mm: config.wheel_base_mm,
        ..ModelParams::default()
    };
    let mut fw = Firmware::new(config);
    // the model robot plus everything the trace needs to see (acks and
    // error frames are reported through events too)
    let mut hw = Recorded {
        hw: ModelRobot::new(params),
        events: Vec::<Event>::new(),
    };
    let mut next = 0;
    for now in 0..=args.until {
        while let Some(&(us, b)) = arrivals.get(next) {
            if us / 1000 > u64::from(now) {
                break;
            }
            fw.on_byte(b, now, &mut hw);
            next += 1;
        }
        fw.poll(now, &mut hw);
        hw.hw.advance(1);
    }

    let mut lines: Vec<Line> = Vec::new();
    let mut running: Option<usize> = None;
    for e in &hw.events {
        match *e {
            Event::CommandStarted {
                now_ms,
                op: code,
                arg,
                interruptible,
            } => {
                running = Some(lines.len());
                lines.push(Line::Command(CommandLine {
                    start_ms: now_ms,
                    end_ms: None,
                    op: op::name(code),
                    arg,
                    interruptible,
                    outcome: "running",
                }));
            }
            Event::CommandEnded { now_ms, outcome } => {
                if let Some(Line::Command(c)) = running.take().and_then(|i| lines.get_mut(i)) {
                    c.end_ms = Some(now_ms);
                    c.outcome = match outcome {
                        Outcome::Done => "done",
                        Outcome::TimedOut => "timed_out",
                        Outcome::Replaced => "replaced",
                    };
                }
            }
            Event::AckSent {
                now_ms,
                target,
                checksum,
            } => lines.push(Line::Ack(AckLine {
                ack_ms: now_ms,
                ack: format!(
                    "{}${}{}",
                    target as char, checksum[0] as char, checksum[1] as char
                ),
            })),
            Event::ProgramRefused { now_ms } => {
                eprintln!("note: program refused at {now_ms} ms (error frame sent to e)")
            }
            Event::DuplicateDropped { now_ms, sequence } => {
                eprintln!("note: duplicate program seq {sequence} acked but not run at {now_ms} ms")
            }
        }
    }
    lines
        .iter()
        .map(|l| {
            Ok(match l {
                Line::Command(c) => serde_json::to_string(c)?,
                Line::Ack(a) => serde_json::to_string(a)?,
            })
        })
        .collect()
}
