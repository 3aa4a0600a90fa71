use core::fmt;

use crate::{Error, Result};

/// A radio device id: one ASCII character on the wire.
///
/// Only the five ids of the spec can be constructed, so code holding a
/// `DeviceId` never has to re-check it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DeviceId(u8);

impl DeviceId {
    /// The group 11 robot.
    pub const ROBOT_1: DeviceId = DeviceId(b'1');
    /// The group 12 robot.
    pub const ROBOT_2: DeviceId = DeviceId(b'2');
    /// The computer.
    pub const COMPUTER: DeviceId = DeviceId(b'c');
    /// Debug messages from a robot to the computer.
    pub const DEBUG: DeviceId = DeviceId(b'd');
    /// Error messages from a robot to the computer.
    pub const ERROR: DeviceId = DeviceId(b'e');

    /// All valid ids.
    pub const ALL: [DeviceId; 5] = [
        Self::ROBOT_1,
        Self::ROBOT_2,
        Self::COMPUTER,
        Self::DEBUG,
        Self::ERROR,
    ];

    /// The id for a wire byte, or [`Error::UnknownDevice`].
    pub const fn new(byte: u8) -> Result<DeviceId> {
        match byte {
            b'1' | b'2' | b'c' | b'd' | b'e' => Ok(DeviceId(byte)),
            _ => Err(Error::UnknownDevice(byte)),
        }
    }

    /// The wire byte.
    pub const fn as_byte(self) -> u8 {
        self.0
    }

    /// True for the ids that name the computer (`c`, `d`, `e`).
    pub const fn is_computer(self) -> bool {
        matches!(self.0, b'c' | b'd' | b'e')
    }

    /// Bit for this id in an [`crate::AddressFilter`].
    pub(crate) const fn bit(self) -> u8 {
        match self.0 {
            b'1' => 1,
            b'2' => 2,
            b'c' => 4,
            b'd' => 8,
            _ => 16,
        }
    }
}

impl TryFrom<u8> for DeviceId {
    type Error = Error;
    fn try_from(byte: u8) -> Result<Self> {
        DeviceId::new(byte)
    }
}

impl fmt::Display for DeviceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0 as char)
    }
}
