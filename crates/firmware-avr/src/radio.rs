//! Boot-time radio set-up (REFERENCE.md, Radio): after `STARTUP_MS`, send the
//! guard string, then each AT command with a CR, each awaiting `OK` for at
//! most `REPLY_TIMEOUT_MS`.
//!
//! When no radio answers:
//! - no `OK` to the guard within `GUARD_TIMEOUT_MS`: the radio is taken to be
//!   absent or already in transparent mode with its settings stored
//!   (`ATWR` of an earlier boot); the set-up stops there and the robot goes on
//!   to normal operation;
//! - a command without `OK` within `REPLY_TIMEOUT_MS`: it is counted as failed
//!   and the next command is sent anyway (so `ATDN` still leaves command mode).
//!
//! Either way the firmware then runs; the LED on D13 is lit only when every
//! step was answered. Bytes received during set-up are discarded, up to a
//! quiet gap of `QUIET_MS` at its end (so a reply's trailing CR cannot be
//! glued to the front of the first radio packet, which would make the
//! receiver drop that packet).

use crate::clock::millis;
use crate::settings::{RADIO_CHANNEL, RADIO_GUARD, RADIO_KEY, ROBOT_ID};
use crate::uart;
use crate::watchdog;
use protocol::DeviceId;
use protocol::packet::DataRepr;

pub const STARTUP_MS: u32 = 100;
pub const GUARD_TIMEOUT_MS: u32 = 1000;
pub const REPLY_TIMEOUT_MS: u32 = 500;

/// What the set-up achieved.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Setup {
    /// The guard was answered.
    pub command_mode: bool,
    /// AT commands not answered with OK.
    pub failed: u8,
}

impl Setup {
    pub fn ok(&self) -> bool {
        self.command_mode && self.failed == 0
    }
}

/// Wait until `OK` arrives or `timeout_ms` passes. After `OK`, the rest of
/// the reply line (up to its CR, at most `LINE_END_MS`) is read too, so that
/// it does not end up in front of the first radio packet.
fn await_ok(timeout_ms: u32) -> bool {
    let start = millis();
    let mut prev = 0u8;
    let mut buf = [0u8; 1];
    while millis().wrapping_sub(start) < timeout_ms {
        watchdog::feed();
        if uart::read(&mut buf) == 1 {
            if prev == b'O' && buf[0] == b'K' {
                let t = millis();
                while millis().wrapping_sub(t) < LINE_END_MS {
                    watchdog::feed();
                    if uart::read(&mut buf) == 1 && (buf[0] == b'\r' || buf[0] == b'\n') {
                        break;
                    }
                }
                return true;
            }
            prev = buf[0];
        }
    }
    false
}

/// How long to wait for the CR that ends an `OK` reply.
pub const LINE_END_MS: u32 = 5;
/// Quiet time required after the set-up before the firmware starts (any
/// bytes still arriving from the radio's command mode are discarded).
pub const QUIET_MS: u32 = 10;

/// Discard input until `QUIET_MS` pass without a byte.
fn drain_until_quiet() {
    let mut buf = [0u8; 8];
    let mut t = millis();
    while millis().wrapping_sub(t) < QUIET_MS {
        watchdog::feed();
        if uart::read(&mut buf) > 0 {
            t = millis();
        }
    }
}

fn command(parts: &[&str]) -> bool {
    for p in parts {
        uart::write_blocking(p.as_bytes());
    }
    uart::write_blocking(b"\r");
    await_ok(REPLY_TIMEOUT_MS)
}

pub fn setup() -> Setup {
    let start = millis();
    while millis().wrapping_sub(start) < STARTUP_MS {
        watchdog::feed();
    }
    uart::discard_input();

    uart::write_blocking(RADIO_GUARD.as_bytes());
    let mut result = Setup {
        command_mode: await_ok(GUARD_TIMEOUT_MS),
        failed: 0,
    };
    if result.command_mode {
        let commands: [&[&str]; 8] = [
            &["ATEE1"],
            &["ATAC"],
            &["ATEK", RADIO_KEY],
            &["ATID6810"],
            &["ATCN", RADIO_CHANNEL],
            &["ATAC"],
            &["ATWR"],
            &["ATDN"],
        ];
        for c in commands {
            if !command(c) {
                result.failed += 1;
            }
        }
    }
    uart::flush();
    drain_until_quiet();
    result
}

/// First byte of the boot report.
pub const BOOT_REPORT: u8 = b'B';

/// Send one frame to the debug target `d` after the set-up: payload
/// `[b'B', reset flags, set-up]`, where the reset flags are MCUSR's
/// (bit 0 power-on, 1 external reset, 2 brown-out, 3 watchdog) and the set-up
/// byte is `0x80` when the guard was answered, plus the number of AT commands
/// left unanswered. A robot that keeps sending brown-out boots has a power
/// problem (the 2016 kicker reset the board through the regulator).
pub fn report_boot(reset_flags: u8, setup: Setup) {
    let Ok(source) = DeviceId::new(ROBOT_ID) else {
        return;
    };
    let payload = [
        BOOT_REPORT,
        reset_flags,
        ((setup.command_mode as u8) << 7) | (setup.failed & 0x7f),
    ];
    let frame = DataRepr {
        target: DeviceId::DEBUG,
        source,
        payload: &payload,
    };
    let mut line = [0u8; 16];
    if let Ok(n) = frame.emit(&mut line) {
        uart::write_blocking(&line[..n]);
    }
}
