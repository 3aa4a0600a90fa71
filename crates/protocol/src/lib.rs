#![no_std]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod base64;
mod bytecode;
mod checksum;
mod device;
mod error;
pub mod packet;
mod receiver;

pub use bytecode::{
    Instruction, Instructions, MAX_INSTRUCTIONS, MAX_PROGRAM_LEN, Program, ROBOT_BUFFER_LEN, opcode,
};
pub use checksum::checksum;
pub use device::DeviceId;
pub use error::{Error, Result};
pub use packet::{AckRepr, DataRepr, Kind, Packet, Repr, trim_line_end};
pub use receiver::{AddressFilter, Receiver, ReceiverStats};

/// The robot's receiver: 60 bytes, line end included (spec section 4).
pub type RobotReceiver = Receiver<ROBOT_BUFFER_LEN>;

/// The largest payload of a frame the robot's receiver hands out: 41 bytes,
/// from a 60-byte line ended by a bare `\n` (59 characters, 55 of them
/// base64). One more than [`MAX_PROGRAM_LEN`], which assumes the `\r\n` that
/// every emitter here writes; the firmware sizes its payload buffer with
/// this, so that no frame its receiver accepts fails to decode.
pub const MAX_FRAME_PAYLOAD_LEN: usize = RobotReceiver::max_payload_len();
