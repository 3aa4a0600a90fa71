//! The firmware core: receiver, compiler, queue and drive controller.

use protocol::{
    AckRepr, AddressFilter, DataRepr, DeviceId, Error, Instruction, Instructions, Kind,
    MAX_FRAME_PAYLOAD_LEN, RobotReceiver,
};

use crate::command::{Command, Queue, op};
use crate::compile::{MAX_EXPANSION, compile, expansion_len};
use crate::hardware::{Config, Event, GrabberMotion, Hardware, Outcome};

/// Low-level command queue capacity, in commands (4 bytes each: the same
/// 256 bytes the 2016 firmware used).
pub const QUEUE_CAPACITY: usize = 64;

/// Drive controller constants. The motor law is documented in the README.
pub mod drive {
    /// Deceleration the speed profile plans for, mm/s^2 (the robots manage
    /// about 2500; planning for less leaves margin for lag).
    pub const DECEL_MM_S2: u32 = 2000;
    /// Speed at motor output 255, mm/s.
    pub const FULL_SPEED_MM_S: u32 = 1000;
    /// Smallest output while a move or spin is short of its target, so that
    /// friction cannot stall it just before the end.
    pub const MIN_OUTPUT: u32 = 30;
    /// Output change per encoder tick of imbalance between the wheels.
    pub const SKEW_GAIN: i32 = 8;
    /// Largest correction applied for imbalance.
    pub const MAX_SKEW_CORRECTION: i32 = 60;
    /// Timeout = TIMEOUT_BASE_MS + TIMEOUT_MS_PER_MM * travel_mm * 255 / speed:
    /// twice the time at full speed, stretched by the speed modifier, plus 1 s.
    pub const TIMEOUT_BASE_MS: u32 = 1000;
    pub const TIMEOUT_MS_PER_MM: u32 = 2;
}

/// Error codes: first payload byte of a frame to target `e`.
pub mod error_code {
    /// `[0x01, needed, free]`: the program compiles to `needed` commands but
    /// only `free` slots are free after the non-interruptible part.
    pub const QUEUE_FULL: u8 = 0x01;
    /// `[0x02, offset, opcode]`: unknown opcode at this byte of the program.
    pub const UNKNOWN_OPCODE: u8 = 0x02;
    /// `[0x03, offset, opcode]`: the argument of this instruction is cut off.
    pub const TRUNCATED_ARGUMENT: u8 = 0x03;
    /// `[0x04, 0, 0]`: the payload could not be decoded. Cannot happen: the
    /// receiver hands out only checked frames, and the payload buffer holds
    /// the largest payload such a frame carries (`MAX_FRAME_PAYLOAD_LEN`,
    /// 41 bytes with a bare `\n`); kept so that a broken invariant is
    /// reported rather than ignored.
    pub const BAD_PAYLOAD: u8 = 0x04;
}

/// Integer square root, digit by digit: no lookup table (`u32::isqrt`
/// brings a 512-byte one, which the AVR keeps in SRAM).
const fn isqrt(mut n: u32) -> u32 {
    let mut root = 0u32;
    let mut bit = 1u32 << 30;
    while bit > n {
        bit >>= 2;
    }
    while bit != 0 {
        if n >= root + bit {
            n -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    root
}

/// Counters of what the core did with packets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub programs: u16,
    pub refused: u16,
    pub duplicates: u16,
}

/// What the front command is doing.
#[derive(Clone, Copy, Debug)]
struct Active {
    started: bool,
    start_ms: u32,
    enc0: [i32; 2],
    target_ticks: i32,
    dir: i8,
    timeout_ms: u32,
    /// Deceleration ramp in encoder ticks: output^2 = remaining * ramp_q8 / 256.
    ramp_q8: u32,
}

impl Active {
    const IDLE: Active = Active {
        started: false,
        start_ms: 0,
        enc0: [0; 2],
        target_ticks: 0,
        dir: 1,
        timeout_ms: 0,
        ramp_q8: 0,
    };
}

/// The whole robot state (see `size_of` test: well under 1024 bytes).
#[derive(Clone, Debug)]
pub struct Firmware {
    config: Config,
    rx: RobotReceiver,
    queue: Queue<QUEUE_CAPACITY>,
    active: Active,
    speed: u8,
    last_seq: Option<u16>,
    stats: Stats,
}

impl Firmware {
    /// A robot at boot: empty queue, full speed modifier.
    pub const fn new(config: Config) -> Self {
        let filter = match DeviceId::new(config.id) {
            Ok(id) => AddressFilter::only(id),
            Err(_) => AddressFilter::none(),
        };
        Firmware {
            config,
            rx: RobotReceiver::new(filter),
            queue: Queue::new(),
            active: Active::IDLE,
            speed: 255,
            last_seq: None,
            stats: Stats {
                programs: 0,
                refused: 0,
                duplicates: 0,
            },
        }
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The low-level command queue; the front is running.
    pub fn queue(&self) -> &Queue<QUEUE_CAPACITY> {
        &self.queue
    }

    /// Receiver counters.
    pub fn receiver_stats(&self) -> &protocol::ReceiverStats {
        self.rx.stats()
    }

    /// Program counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The global speed modifier (255 = full).
    pub fn speed(&self) -> u8 {
        self.speed
    }

    /// One byte from the radio UART.
    pub fn on_byte(&mut self, byte: u8, now_ms: u32, hw: &mut impl Hardware) {
        // Room for every frame the receiver hands out, including a 60-byte
        // line ended by a bare '\n' (41 bytes, one more than a program sent
        // with "\r\n" can have): such a program is run like any other.
        let mut payload = [0u8; MAX_FRAME_PAYLOAD_LEN];
        let len = {
            let Some(Ok(packet)) = self.rx.push(byte) else {
                return;
            };
            // Acks for us answer our error messages; nothing to do.
            if packet.kind() == Kind::Ack {
                return;
            }
            let Some(ack) = AckRepr::for_packet(&packet) else {
                return;
            };
            hw.serial_write(&ack.to_bytes());
            hw.event(Event::AckSent {
                now_ms,
                target: ack.target.as_byte(),
                checksum: ack.checksum,
            });
            packet.decode_payload(&mut payload).map(|p| p.len())
        };
        match len {
            Ok(n) => self.accept_program(&payload[..n], now_ms, hw),
            Err(_) => self.refuse([error_code::BAD_PAYLOAD, 0, 0], now_ms, hw),
        }
    }

    /// Advance the queue and the drive controller.
    pub fn poll(&mut self, now_ms: u32, hw: &mut impl Hardware) {
        self.advance(now_ms, hw);
    }

    fn accept_program(&mut self, bytes: &[u8], now_ms: u32, hw: &mut impl Hardware) {
        let mut needed = 0usize;
        let mut sequence = None;
        for (k, item) in Instructions::new(bytes).enumerate() {
            match item {
                Ok(i) => {
                    if let (0, Instruction::Seq(n)) = (k, i) {
                        sequence = Some(n);
                    }
                    needed += expansion_len(i);
                }
                Err(e) => {
                    let code = match e {
                        Error::UnknownOpcode { offset, opcode } => {
                            [error_code::UNKNOWN_OPCODE, offset, opcode]
                        }
                        Error::TruncatedArgument { offset, opcode } => {
                            [error_code::TRUNCATED_ARGUMENT, offset, opcode]
                        }
                        _ => [error_code::BAD_PAYLOAD, 0, 0],
                    };
                    self.refuse(code, now_ms, hw);
                    return;
                }
            }
        }
        if let Some(n) = sequence {
            if self.config.dedupe_sequence && self.last_seq == Some(n) {
                self.stats.duplicates = self.stats.duplicates.saturating_add(1);
                hw.event(Event::DuplicateDropped {
                    now_ms,
                    sequence: n,
                });
                return;
            }
        }
        let keep = self.queue.first_interruptible();
        let free = QUEUE_CAPACITY - keep;
        if needed > free {
            let clamp = |n: usize| n.min(255) as u8;
            self.refuse(
                [error_code::QUEUE_FULL, clamp(needed), clamp(free)],
                now_ms,
                hw,
            );
            return;
        }
        if keep == 0 && self.active.started {
            if let Some(c) = self.queue.front() {
                self.finish(c, Outcome::Replaced, now_ms, hw);
            }
        }
        self.queue.truncate(keep);
        for i in Instructions::new(bytes).flatten() {
            let (cmds, n): ([Command; MAX_EXPANSION], usize) = compile(i);
            for &c in &cmds[..n] {
                // Cannot fail: room was checked above.
                let _ = self.queue.try_push(c);
            }
        }
        self.last_seq = sequence;
        self.stats.programs = self.stats.programs.saturating_add(1);
        self.advance(now_ms, hw);
    }

    fn refuse(&mut self, payload: [u8; 3], now_ms: u32, hw: &mut impl Hardware) {
        self.stats.refused = self.stats.refused.saturating_add(1);
        if let Ok(source) = DeviceId::new(self.config.id) {
            let mut line = [0u8; 16];
            let frame = DataRepr {
                target: DeviceId::ERROR,
                source,
                payload: &payload,
            };
            if let Ok(n) = frame.emit(&mut line) {
                hw.serial_write(&line[..n]);
            }
        }
        hw.event(Event::ProgramRefused { now_ms });
    }

    /// Start, run and finish commands until one is still running.
    fn advance(&mut self, now_ms: u32, hw: &mut impl Hardware) {
        // Each pass either returns or pops one command: bounded.
        for _ in 0..=QUEUE_CAPACITY {
            let Some(cmd) = self.queue.front() else {
                return;
            };
            if !self.active.started {
                self.start(cmd, now_ms, hw);
            }
            match self.step(cmd, now_ms, hw) {
                Some(outcome) => {
                    self.finish(cmd, outcome, now_ms, hw);
                    self.queue.pop_front();
                }
                None => return,
            }
        }
    }

    fn start(&mut self, cmd: Command, now_ms: u32, hw: &mut impl Hardware) {
        self.active = Active {
            started: true,
            start_ms: now_ms,
            ..Active::IDLE
        };
        match cmd.op() {
            op::BRAKE => hw.brake(),
            op::OPEN_GRABBERS => hw.set_grabbers(GrabberMotion::Open),
            op::CLOSE_SLOW => hw.set_grabbers(GrabberMotion::CloseSlow),
            op::CLOSE_FAST => hw.set_grabbers(GrabberMotion::CloseFast),
            op::KICK => hw.set_kicker(true),
            op::SPEED => self.speed = cmd.arg().min(255) as u8,
            op::MOVE | op::SPIN => {
                let v = cmd.arg() as i16;
                let um_per_tick = u64::from(self.config.um_per_tick.max(1));
                let mag = u64::from(v.unsigned_abs());
                let travel_um = if cmd.op() == op::MOVE {
                    mag * 1000
                } else {
                    // Each wheel travels (wheel_base / 2) * angle; angle in
                    // arc-minutes is A * pi / 10800 rad; pi ~ 355/113.
                    u64::from(self.config.wheel_base_mm) * mag * 500 * 355 / (113 * 10800)
                };
                let ticks = (travel_um + um_per_tick / 2) / um_per_tick;
                self.active.target_ticks = ticks.min(i32::MAX as u64) as i32;
                self.active.dir = if v < 0 { -1 } else { 1 };
                self.active.enc0 = hw.encoders();
                // v = sqrt(2 * DECEL * remaining_mm) mm/s and output = v * 255 /
                // FULL_SPEED, so output^2 = remaining_ticks * um_per_tick / 1000
                // * 2 * DECEL * 255^2 / FULL_SPEED^2; the constant is worked
                // out once here, in 24.8 fixed point.
                let full = u64::from(drive::FULL_SPEED_MM_S);
                let ramp = (2 * u64::from(drive::DECEL_MM_S2) * 255 * 255 * 256)
                    .saturating_mul(um_per_tick)
                    / (1000 * full * full);
                self.active.ramp_q8 = ramp.min(u64::from(u32::MAX)) as u32;
                let travel_mm = (travel_um / 1000).min(u64::from(u32::MAX)) as u32;
                let speed = u32::from(self.speed.max(1));
                self.active.timeout_ms = drive::TIMEOUT_BASE_MS.saturating_add(
                    drive::TIMEOUT_MS_PER_MM
                        .saturating_mul(travel_mm)
                        .saturating_mul(255)
                        / speed,
                );
            }
            _ => {}
        }
        hw.event(Event::CommandStarted {
            now_ms,
            op: cmd.op(),
            arg: cmd.arg_value(),
            interruptible: cmd.interruptible(),
        });
    }

    /// Run the front command for this instant; `Some` when it has ended.
    fn step(&mut self, cmd: Command, now_ms: u32, hw: &mut impl Hardware) -> Option<Outcome> {
        let elapsed = now_ms.wrapping_sub(self.active.start_ms);
        match cmd.op() {
            op::WAIT
            | op::BRAKE
            | op::OPEN_GRABBERS
            | op::CLOSE_SLOW
            | op::CLOSE_FAST
            | op::KICK => (elapsed >= u32::from(cmd.arg())).then_some(Outcome::Done),
            op::MOVE | op::SPIN => self.drive(cmd.op() == op::MOVE, elapsed, hw),
            _ => Some(Outcome::Done),
        }
    }

    // Runs every poll while driving: i32/u32 only (u64 arithmetic and
    // runtime divisions are slow on the AVR).
    fn drive(&mut self, straight: bool, elapsed: u32, hw: &mut impl Hardware) -> Option<Outcome> {
        let a = self.active;
        let enc = hw.encoders();
        let dl = enc[0].wrapping_sub(a.enc0[0]);
        let dr = enc[1].wrapping_sub(a.enc0[1]);
        let dir = i32::from(a.dir);
        let (progress, skew) = if straight {
            (dl.saturating_add(dr) / 2, dl.saturating_sub(dr))
        } else {
            (dl.saturating_sub(dr) / 2, dl.saturating_add(dr))
        };
        // Not `progress.saturating_mul(dir)`: a checked or saturating i32
        // multiply becomes a call to `__mulosi4`, and on the AVR
        // compiler_builtins' one stores a 4-byte overflow flag where the
        // caller passes a 2-byte C `int`: it overwrote the saved frame pointer
        // and crashed the firmware at the first drive poll (found by the
        // simavr harness; `.ci/parts/avr.sh` now refuses an ELF that links it).
        let progress = if a.dir < 0 {
            progress.saturating_neg()
        } else {
            progress
        };
        let remaining = a.target_ticks.saturating_sub(progress);
        if remaining <= 0 {
            return Some(Outcome::Done);
        }
        if elapsed >= a.timeout_ms {
            return Some(Outcome::TimedOut);
        }
        // output^2 = remaining_ticks * ramp_q8 / 256, see `start`.
        let out_sq = ((remaining as u32).saturating_mul(a.ramp_q8) >> 8).min(255 * 255);
        let out = isqrt(out_sq).clamp(drive::MIN_OUTPUT, 255);
        // (speed + 1) / 256 instead of speed / 255: exact at 0 and 255, no division.
        let out = ((out * (u32::from(self.speed) + 1)) >> 8) as i32;
        let corr = (skew.clamp(-1000, 1000) * drive::SKEW_GAIN)
            .clamp(-drive::MAX_SKEW_CORRECTION, drive::MAX_SKEW_CORRECTION);
        let (left, right) = if straight {
            (dir * out - corr, dir * out + corr)
        } else {
            (dir * out - corr, -dir * out - corr)
        };
        hw.set_motors(left.clamp(-255, 255) as i16, right.clamp(-255, 255) as i16);
        None
    }

    fn finish(&mut self, cmd: Command, outcome: Outcome, now_ms: u32, hw: &mut impl Hardware) {
        match cmd.op() {
            op::BRAKE => hw.set_motors(0, 0),
            // Braking, not coasting, stops within a few mm of the target and
            // holds the robot there until the next motion.
            op::MOVE | op::SPIN => hw.brake(),
            op::OPEN_GRABBERS | op::CLOSE_SLOW | op::CLOSE_FAST => {
                hw.set_grabbers(GrabberMotion::Stop)
            }
            op::KICK => hw.set_kicker(false),
            _ => {}
        }
        self.active = Active::IDLE;
        hw.event(Event::CommandEnded { now_ms, outcome });
    }
}

#[cfg(test)]
mod tests {
    use super::isqrt;

    #[test]
    fn isqrt_matches_the_standard_one() {
        for n in (0..70_000u32).chain([u32::MAX, u32::MAX - 1, 1 << 31, 65025, 65024]) {
            assert_eq!(isqrt(n), n.isqrt(), "{n}");
        }
        let mut n = 1u32;
        while let Some(m) = n.checked_mul(3) {
            assert_eq!(isqrt(m - 1), (m - 1).isqrt());
            n = m;
        }
    }
}
