//! `touchline packet`: checksum, encode, ack and decode radio frames.

use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Subcommand;
use protocol::{AckRepr, DataRepr, DeviceId, Kind, Packet, ROBOT_BUFFER_LEN, trim_line_end};
use serde::Serialize;

#[derive(Subcommand)]
pub enum PacketCmd {
    /// Print the two checksum characters of TEXT (target, source and base64 data).
    Checksum { text: String },
    /// Print the data frame (without CR LF) carrying the bytes HEX.
    Encode {
        /// Target device id: 1, 2, c, d or e.
        #[arg(long)]
        to: String,
        /// Source device id: 1, 2, c, d or e.
        #[arg(long)]
        from: String,
        /// Payload as hex digits (spaces allowed; empty for no payload).
        hex: String,
    },
    /// Print the ack (without CR LF) a receiver sends for PACKET.
    Ack { packet: String },
    /// Decode LINE (with or without CR LF) and print it as JSON.
    Decode { line: String },
}

pub fn run(cmd: PacketCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        PacketCmd::Checksum { text } => {
            let sum = protocol::checksum(text.as_bytes())
                .with_context(|| format!("cannot checksum {text:?}"))?;
            println!("{}", String::from_utf8_lossy(&sum));
        }
        PacketCmd::Encode { to, from, hex } => {
            let target = parse_device(&to).context("--to")?;
            let source = parse_device(&from).context("--from")?;
            let payload = parse_hex(&hex)?;
            let repr = DataRepr {
                target,
                source,
                payload: &payload,
            };
            let mut line = vec![0u8; repr.buffer_len()];
            let n = repr.emit(&mut line)?;
            if !target.is_computer() && n > ROBOT_BUFFER_LEN {
                eprintln!(
                    "warning: the frame is {n} bytes with CR LF; a robot discards frames over {ROBOT_BUFFER_LEN}"
                );
            }
            println!("{}", String::from_utf8_lossy(trim_line_end(&line[..n])));
        }
        PacketCmd::Ack { packet } => {
            let p = check_line(&packet)?;
            if p.kind() == Kind::Ack {
                bail!("{packet:?} is an ack; acks are not acknowledged");
            }
            let ack = AckRepr::for_packet(&p).context("not an ackable data frame")?;
            println!(
                "{}",
                String::from_utf8_lossy(trim_line_end(&ack.to_bytes()))
            );
        }
        PacketCmd::Decode { line } => {
            let p = check_line(&line)?;
            let mut payload = vec![0u8; p.payload_len()];
            let data = p.decode_payload(&mut payload)?;
            let out = Decoded {
                kind: match p.kind() {
                    Kind::Data => "data",
                    Kind::Ack => "ack",
                },
                target: p.target().map(|d| d.to_string()),
                source: p.source().map(|d| d.to_string()),
                data_hex: (p.kind() == Kind::Data).then(|| to_hex(data)),
                checksum: String::from_utf8_lossy(&p.checksum()).into_owned(),
            };
            println!("{}", serde_json::to_string(&out)?);
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Serialize)]
struct Decoded {
    kind: &'static str,
    target: Option<String>,
    source: Option<String>,
    data_hex: Option<String>,
    checksum: String,
}

fn check_line(line: &str) -> anyhow::Result<Packet<&[u8]>> {
    Packet::new_checked(trim_line_end(line.as_bytes()))
        .with_context(|| format!("invalid frame {line:?}"))
}

/// A device id from its one-character name.
pub fn parse_device(s: &str) -> anyhow::Result<DeviceId> {
    match s.as_bytes() {
        [b] => Ok(DeviceId::new(*b)?),
        _ => bail!("device id {s:?} must be one character: 1, 2, c, d or e"),
    }
}

/// Bytes from hex digits; whitespace between bytes is ignored.
pub fn parse_hex(s: &str) -> anyhow::Result<Vec<u8>> {
    let digits: Vec<(usize, char)> = s
        .char_indices()
        .filter(|(_, c)| !c.is_whitespace())
        .collect();
    if let Some(&(i, c)) = digits.iter().find(|(_, c)| !c.is_ascii_hexdigit()) {
        bail!("invalid hex digit {c:?} at position {i} of {s:?}");
    }
    if digits.len() % 2 != 0 {
        bail!("odd number of hex digits in {s:?}");
    }
    Ok(digits
        .chunks(2)
        .map(|p| {
            let hi = p[0].1.to_digit(16).unwrap_or(0);
            let lo = p[1].1.to_digit(16).unwrap_or(0);
            (hi * 16 + lo) as u8
        })
        .collect())
}

/// Lower-case hex, no separators.
pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
