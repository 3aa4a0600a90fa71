//! The robot's hardware as the firmware core sees it.
//!
//! This module is a contract shared by three users: the host model robot
//! (`touchline firmware trace`, tests), the simulator's robots (`sim`) and
//! the ATmega328P binary (`firmware-avr`). Add to it (new `Event` variants,
//! new trait methods *with default bodies*), never change what is here.
//!
//! Rules for implementors (embassy style):
//! - Every method returns quickly; none blocks waiting for the hardware.
//! - The core calls `set_motors`, `set_kicker` and `set_grabbers` whenever
//!   its wish changes and may call them again with the same value.
//! - `encoders` is read at every `poll`; counts are cumulative since boot
//!   and wrap like `i32` (the core uses wrapping differences).

/// What the grabber motor should do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GrabberMotion {
    /// Motor off; the grabbers stay where they are.
    Stop,
    /// Drive the grabbers open.
    Open,
    /// Close slowly (low power: holds the ball without crushing it).
    CloseSlow,
    /// Close quickly (full power).
    CloseFast,
}

/// How a low-level command ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// It ran to its end (time elapsed, or odometry reached its target).
    Done,
    /// A move or spin stopped by its timeout before odometry reached the target.
    TimedOut,
    /// A newer program replaced it while it was interruptible.
    Replaced,
}

/// Something the firmware did; reported through [`Hardware::event`] for
/// traces and debugging. The default implementation ignores it, so it costs
/// nothing on the AVR.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// A low-level command started. `op` is the low-level opcode without the
    /// non-interruptible bit; `arg` its argument (0 for none).
    CommandStarted {
        now_ms: u32,
        op: u8,
        arg: i32,
        interruptible: bool,
    },
    /// The command that was running ended.
    CommandEnded { now_ms: u32, outcome: Outcome },
    /// An ack was written to the serial port; `checksum` is the acked packet's.
    AckSent {
        now_ms: u32,
        target: u8,
        checksum: [u8; 2],
    },
    /// A packet for this robot was acked but its program was refused (queue
    /// full, bad bytecode); an error message went to target `e`.
    ProgramRefused { now_ms: u32 },
    /// A program was recognised as a duplicate (same sequence number as the
    /// last one executed) and dropped after acking.
    DuplicateDropped { now_ms: u32, sequence: u16 },
}

/// The robot's actuators, sensors and radio UART.
pub trait Hardware {
    /// Drive the wheel motors, each in -255..=255; positive turns that wheel
    /// so the robot goes forward. 0 lets the motor coast.
    fn set_motors(&mut self, left: i16, right: i16);

    /// Short both motors (active brake) until the next `set_motors`.
    fn brake(&mut self);

    /// Wheel encoder counts since boot, `[left, right]`, positive forward.
    fn encoders(&mut self) -> [i32; 2];

    /// Kicker solenoid / motor on or off.
    fn set_kicker(&mut self, on: bool);

    /// Grabber motor.
    fn set_grabbers(&mut self, motion: GrabberMotion);

    /// Queue bytes for the radio UART. Must not block for long; bytes that do
    /// not fit may be dropped (the radio protocol resends).
    fn serial_write(&mut self, bytes: &[u8]);

    /// Trace hook; ignored by default.
    fn event(&mut self, _event: Event) {}
}

/// Static facts about the robot the firmware runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    /// Radio device id of this robot: `b'1'` or `b'2'`.
    pub id: u8,
    /// Wheel travel per encoder count, in micrometres (80 mm wheel, 360
    /// counts a turn: about 698).
    pub um_per_tick: u32,
    /// Distance between the wheels' contact points, mm (2016: 150 to 160).
    pub wheel_base_mm: u16,
    /// Honour the sequence instruction (drop a repeated program). `false`
    /// behaves exactly like the 2016 firmware.
    pub dedupe_sequence: bool,
}

impl Config {
    /// Defaults for robot `id` (b'1' or b'2'): the 2016 wheels, dedupe on.
    pub const fn new(id: u8) -> Self {
        Config {
            id,
            um_per_tick: 698,
            wheel_base_mm: 155,
            dedupe_sequence: true,
        }
    }
}
