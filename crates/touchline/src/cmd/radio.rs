//! `touchline radio`: the radio stick on a serial port: set it up, send a
//! program to a robot and wait for the ack, or listen to the traffic.
//!
//! Glue only: the protocol work is in `comms` (manager, serial link, stick
//! set-up) and `protocol`. This is the real-time loop, so it reads the clock.

use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use comms::{
    Clock, CommsConfig, CommsEvent, CommsManager, Link, SerialConfig, SerialLink, StickConfig,
    setup_stick,
};
use protocol::{AckRepr, AddressFilter, DeviceId, Kind, Program, Receiver};

use super::bytecode::{assemble, disassemble};
use super::packet::to_hex;

#[derive(Args, Clone, Debug)]
pub struct PortArgs {
    /// Serial device of the radio stick, e.g. /dev/ttyACM0.
    #[arg(long)]
    port: String,
    /// Baud rate of the stick.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
}

impl PortArgs {
    fn open(&self, now: Duration) -> anyhow::Result<SerialLink> {
        let mut config = SerialConfig::new(&self.port);
        config.baud = self.baud;
        SerialLink::open(config, now).map_err(|e| {
            let on = on_port(&self.port, &e);
            anyhow::Error::new(e).context(format!("cannot use the radio stick{on}"))
        })
    }
}

/// `" on PORT"` to name the stick's port in a message about `e`, or `""`
/// when `e` already names it: a serial link's errors do ("cannot open
/// /dev/ttyACM0: No such file or directory"), and the path said twice reads
/// as two devices.
pub(super) fn on_port(port: &str, e: &dyn std::fmt::Display) -> String {
    if e.to_string().contains(port) {
        String::new()
    } else {
        format!(" on {port}")
    }
}

#[derive(Subcommand)]
pub enum RadioCmd {
    /// Set up the radio stick: guard string, then ATEE1, ATAC, ATEK<key>,
    /// ATID<pan>, ATCN<channel>, ATAC, ATWR, ATDN, each answered OK.
    Setup {
        #[command(flatten)]
        port: PortArgs,
        /// Radio channel (group 11 used 60, group 12 used 67).
        #[arg(long)]
        channel: u8,
        /// AES key, 32 hex digits.
        #[arg(long, env = "TOUCHLINE_RADIO_KEY", default_value = comms::stick::DEFAULT_KEY, hide_default_value = true, hide_env_values = true)]
        key: String,
        /// String that puts the stick into command mode.
        #[arg(long, default_value = "~~~")]
        guard: String,
        /// PAN ID, 4 hex digits.
        #[arg(long, default_value = "6810")]
        pan_id: String,
        /// Silence before the guard string, ms.
        #[arg(long, default_value_t = 1000)]
        guard_silence_ms: u64,
        /// How long to wait for each OK, ms.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Send a program (text form, as `bytecode asm`) to a robot and wait
    /// for its ack; prints the round-trip time and the resends it took.
    Send {
        #[command(flatten)]
        port: PortArgs,
        /// Robot id: 1 or 2.
        #[arg(long)]
        robot: String,
        /// The program, e.g. "spin 900; move 300".
        program: String,
        /// Give up after this many ms without an ack.
        #[arg(long, default_value_t = 10_000)]
        timeout_ms: u64,
        /// Strict 2016: no sequence instruction in front of the program.
        #[arg(long)]
        no_seq: bool,
        /// Shortest random resend back-off, ms.
        #[arg(long, default_value_t = 100)]
        resend_min_ms: u64,
        /// Longest random resend back-off, ms.
        #[arg(long, default_value_t = 1000)]
        resend_max_ms: u64,
    },
    /// Print the decoded radio traffic as it arrives, one JSON object a line.
    /// Each valid robot-to-computer message (targets c, d, e) is acked, as
    /// the computer's side of the protocol does (its line has "acked": true).
    Listen {
        #[command(flatten)]
        port: PortArgs,
        /// Stop after this many ms (default: run until interrupted).
        #[arg(long)]
        for_ms: Option<u64>,
        /// Listen passively: send no acks (the robots will resend).
        #[arg(long)]
        no_ack: bool,
    },
}

/// The wall clock (the binary's real-time loop is the one place that reads it).
struct WallClock(Instant);

impl Clock for WallClock {
    fn now(&mut self) -> Duration {
        self.0.elapsed()
    }
    fn sleep(&mut self, d: Duration) {
        std::thread::sleep(d);
    }
}

pub fn run(cmd: RadioCmd) -> anyhow::Result<ExitCode> {
    let mut clock = WallClock(Instant::now());
    match cmd {
        RadioCmd::Setup {
            port,
            channel,
            key,
            guard,
            pan_id,
            guard_silence_ms,
            timeout_ms,
        } => {
            let config = StickConfig {
                guard,
                key,
                pan_id,
                channel,
                guard_silence: Duration::from_millis(guard_silence_ms),
                reply_timeout: Duration::from_millis(timeout_ms),
            };
            config.validate()?;
            let mut link = port.open(clock.now())?;
            let pan = config.pan_id.clone();
            setup_stick(&mut link, config, &mut clock, Duration::from_millis(2)).map_err(|e| {
                let on = on_port(&port.port, &e);
                anyhow::Error::new(e).context(format!("set-up of the radio stick{on} failed"))
            })?;
            println!(
                "radio stick on {} set up: channel {channel}, PAN ID {pan}, encryption on",
                port.port
            );
        }
        RadioCmd::Send {
            port,
            robot,
            program,
            timeout_ms,
            no_seq,
            resend_min_ms,
            resend_max_ms,
        } => {
            return send(
                &mut clock,
                port,
                &robot,
                &program,
                timeout_ms,
                no_seq,
                (resend_min_ms, resend_max_ms),
            );
        }
        RadioCmd::Listen {
            port,
            for_ms,
            no_ack,
        } => listen(&mut clock, port, for_ms, !no_ack)?,
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_robot(text: &str) -> anyhow::Result<DeviceId> {
    match text.as_bytes() {
        [b @ (b'1' | b'2')] => Ok(DeviceId::new(*b)?),
        _ => bail!("--robot must be 1 or 2, got {text:?}"),
    }
}

fn send(
    clock: &mut WallClock,
    port: PortArgs,
    robot: &str,
    text: &str,
    timeout_ms: u64,
    no_seq: bool,
    (resend_min_ms, resend_max_ms): (u64, u64),
) -> anyhow::Result<ExitCode> {
    let robot = parse_robot(robot)?;
    let program: Program = assemble(text).with_context(|| format!("bad program {text:?}"))?;
    // The firmware drops a program whose sequence number equals the last one
    // it ran; start each invocation somewhere new.
    let wall = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    let first_sequence = (wall.as_millis() % 60_000) as u16 + 1;
    let config = CommsConfig {
        resend_min: Duration::from_millis(resend_min_ms),
        resend_max: Duration::from_millis(resend_max_ms),
        sequence_numbers: !no_seq,
        first_sequence,
        seed: wall.as_nanos() as u64,
    };
    let link = port.open(clock.now())?;
    let mut mgr = CommsManager::new(link, config)?;
    mgr.send(robot, &program, clock.now())?;
    let packet = mgr
        .pending_frame(robot)
        .map(|f| String::from_utf8_lossy(protocol::trim_line_end(f)).into_owned())
        .unwrap_or_default();
    let deadline = clock.now() + Duration::from_millis(timeout_ms);
    // Reported on a change only: a missing stick fails every 1 ms poll.
    let mut link_up = true;
    loop {
        let now = clock.now();
        match mgr.poll(now) {
            Err(e) if link_up => {
                eprintln!(
                    "radio stick{} unreachable ({e}); resending if it comes back within the timeout",
                    on_port(&port.port, &e)
                );
                link_up = false;
            }
            Ok(()) if !link_up => {
                eprintln!("radio stick {} is back", port.port);
                link_up = true;
            }
            _ => {}
        }
        for event in mgr.drain_events() {
            match event {
                CommsEvent::Acked {
                    robot: r,
                    round_trip,
                    resends,
                    ..
                } if r == robot => {
                    println!(
                        "robot {robot} acked {packet} after {:.1} ms, {resends} resend{}",
                        round_trip.as_secs_f64() * 1000.0,
                        if resends == 1 { "" } else { "s" }
                    );
                    return Ok(ExitCode::SUCCESS);
                }
                CommsEvent::Message {
                    from,
                    kind,
                    payload,
                } => {
                    eprintln!("robot {from} says ({kind:?}): {}", to_hex(&payload));
                }
                CommsEvent::Acked { .. } => {}
            }
        }
        if now >= deadline {
            bail!(
                "no ack from robot {robot} within {timeout_ms} ms ({} resends of {packet}){}",
                mgr.pending_resends(robot).unwrap_or(0),
                mgr.last_link_error()
                    .map(|e| format!("; last link error: {e}"))
                    .unwrap_or_default()
            );
        }
        clock.sleep(Duration::from_millis(1));
    }
}

/// The ack for a valid robot-to-computer data frame (target `c`, `d` or `e`,
/// source a robot), which the computer must send back; `None` for anything
/// else (acks are never acked, frames for a robot are the robot's to ack).
fn robot_message_ack(p: &protocol::Packet<&[u8]>) -> Option<AckRepr> {
    let to_computer = p.target().is_some_and(DeviceId::is_computer);
    let from_robot = p.source().is_some_and(|s| !s.is_computer());
    if to_computer && from_robot {
        AckRepr::for_packet(p)
    } else {
        None
    }
}

fn listen(
    clock: &mut WallClock,
    port: PortArgs,
    for_ms: Option<u64>,
    ack: bool,
) -> anyhow::Result<()> {
    let mut link = port.open(clock.now())?;
    let mut rx: Receiver<255> = Receiver::new(AddressFilter::any());
    let end = for_ms.map(|ms| clock.now() + Duration::from_millis(ms));
    let mut buf = [0u8; 256];
    let mut was_connected = true;
    use std::io::Write;
    let stdout = std::io::stdout();
    loop {
        let now = clock.now();
        if end.is_some_and(|e| now >= e) {
            return Ok(());
        }
        let n = match link.read(&mut buf, now) {
            Ok(n) => {
                if !was_connected {
                    eprintln!("radio stick {} is back", port.port);
                    was_connected = true;
                }
                n
            }
            Err(e) => {
                if was_connected {
                    eprintln!("{e}; waiting for it to come back");
                    was_connected = false;
                }
                0
            }
        };
        let mut out = stdout.lock();
        for &b in &buf[..n] {
            let Some(result) = rx.push(b) else {
                continue;
            };
            let t_ms = now.as_secs_f64() * 1000.0;
            let json = match result {
                Ok(p) => {
                    let mut v = frame_json(&p, t_ms);
                    if let Some(a) = robot_message_ack(&p) {
                        let acked = ack
                            && match link.write(&a.to_bytes(), now) {
                                Ok(()) => true,
                                Err(e) => {
                                    eprintln!(
                                        "could not ack the message from robot {}: {e}",
                                        a.target
                                    );
                                    false
                                }
                            };
                        v["acked"] = acked.into();
                    }
                    v
                }
                Err(e) => serde_json::json!({
                    "t_ms": round1(t_ms),
                    "kind": "malformed",
                    "error": e.to_string(),
                }),
            };
            writeln!(out, "{json}")?;
        }
        out.flush()?;
        drop(out);
        if n == 0 {
            clock.sleep(Duration::from_millis(1));
        }
    }
}

fn round1(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

fn frame_json(p: &protocol::Packet<&[u8]>, t_ms: f64) -> serde_json::Value {
    let checksum = String::from_utf8_lossy(&p.checksum()).into_owned();
    let target = p.target().map(|t| t.to_string());
    match p.kind() {
        Kind::Ack => serde_json::json!({
            "t_ms": round1(t_ms),
            "kind": "ack",
            "target": target,
            "checksum": checksum,
        }),
        Kind::Data => {
            let mut buf = [0u8; 255];
            let payload = p.decode_payload(&mut buf).unwrap_or(&[]);
            let mut v = serde_json::json!({
                "t_ms": round1(t_ms),
                "kind": "data",
                "target": target,
                "source": p.source().map(|s| s.to_string()),
                "data_hex": to_hex(payload),
                "checksum": checksum,
            });
            let to_robot = p.target().is_some_and(|t| !t.is_computer());
            if to_robot {
                v["program"] = match Program::decode(payload) {
                    Ok(prog) => disassemble(&prog).into(),
                    Err(e) => format!("undecodable: {e}").into(),
                };
            } else if p.target() == Some(DeviceId::DEBUG) {
                v["text"] = String::from_utf8_lossy(payload).into_owned().into();
            }
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::on_port;

    #[test]
    fn the_port_is_named_once() {
        let named = "link disconnected: cannot open /dev/ttyACM0: No such file or directory";
        assert_eq!(on_port("/dev/ttyACM0", &named), "");
        let unnamed = "radio stick did not answer ATDN with OK within 2s";
        assert_eq!(on_port("/dev/ttyACM0", &unnamed), " on /dev/ttyACM0");
    }
}
