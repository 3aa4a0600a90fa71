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
