//! The high-level instruction set (spec table 4.1) and [`Program`].

use core::fmt;

use crate::base64;
use crate::packet::FRAMING_LEN;
use crate::{Error, Result};

/// The robot's receive buffer, line end included (spec section 4).
pub const ROBOT_BUFFER_LEN: usize = 60;

/// The longest program (in bytes) whose frame fits the robot's buffer:
/// 60 - 6 framing bytes leave 54 base64 characters, which carry
/// 54 * 6 / 8 = 40 whole bytes.
pub const MAX_PROGRAM_LEN: usize = base64::decoded_len(ROBOT_BUFFER_LEN - FRAMING_LEN);

/// Most instructions a program can hold (every instruction is at least one
/// byte).
pub const MAX_INSTRUCTIONS: usize = MAX_PROGRAM_LEN;

/// Opcodes on the wire.
pub mod opcode {
    pub const WAIT: u8 = 0x00;
    pub const BRAKE: u8 = 0x01;
    pub const MOVE: u8 = 0x02;
    pub const SPIN: u8 = 0x03;
    pub const KICK: u8 = 0x04;
    pub const OPEN_GRABBERS: u8 = 0x06;
    pub const CLOSE_GRABBERS: u8 = 0x07;
    pub const SPEED: u8 = 0x09;
    /// Beyond 2016: the program's sequence number (see the crate README).
    pub const SEQ: u8 = 0x0E;
}

/// One high-level instruction. Times in ms, distances in mm, angles in
/// arc-minutes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Instruction {
    /// Wait for the given time.
    Wait(u16),
    /// Brake for the given time.
    Brake(u16),
    /// Move by this distance; positive is forward (the spec's "right").
    Move(i16),
    /// Spin by this angle; positive is clockwise.
    Spin(i16),
    /// Kick for the given time.
    Kick(u16),
    /// Open the grabbers.
    OpenGrabbers,
    /// Close the grabbers.
    CloseGrabbers,
    /// Set the global speed modifier (255 = full).
    Speed(u8),
    /// Sequence number of this program (beyond 2016).
    Seq(u16),
}

impl Instruction {
    /// The opcode byte.
    pub const fn opcode(&self) -> u8 {
        match self {
            Instruction::Wait(_) => opcode::WAIT,
            Instruction::Brake(_) => opcode::BRAKE,
            Instruction::Move(_) => opcode::MOVE,
            Instruction::Spin(_) => opcode::SPIN,
            Instruction::Kick(_) => opcode::KICK,
            Instruction::OpenGrabbers => opcode::OPEN_GRABBERS,
            Instruction::CloseGrabbers => opcode::CLOSE_GRABBERS,
            Instruction::Speed(_) => opcode::SPEED,
            Instruction::Seq(_) => opcode::SEQ,
        }
    }

    /// Argument bytes that follow `opcode`, or `None` for an unknown opcode.
    pub const fn arg_len(opcode: u8) -> Option<usize> {
        match opcode {
            opcode::WAIT
            | opcode::BRAKE
            | opcode::MOVE
            | opcode::SPIN
            | opcode::KICK
            | opcode::SEQ => Some(2),
            opcode::SPEED => Some(1),
            opcode::OPEN_GRABBERS | opcode::CLOSE_GRABBERS => Some(0),
            _ => None,
        }
    }

    /// Encoded length, opcode included.
    pub const fn encoded_len(&self) -> usize {
        match Self::arg_len(self.opcode()) {
            Some(n) => 1 + n,
            None => 1,
        }
    }

    /// Decode the instruction at the start of `bytes`; returns it and its
    /// length. `offset` is where `bytes` starts in the program (for errors).
    pub fn decode(bytes: &[u8], offset: usize) -> Result<(Instruction, usize)> {
        let off = offset.min(255) as u8;
        let &op = bytes.first().ok_or(Error::TruncatedArgument {
            offset: off,
            opcode: 0,
        })?;
        let n = Self::arg_len(op).ok_or(Error::UnknownOpcode {
            offset: off,
            opcode: op,
        })?;
        let arg = bytes.get(1..1 + n).ok_or(Error::TruncatedArgument {
            offset: off,
            opcode: op,
        })?;
        let u16_arg = || u16::from_le_bytes([arg[0], arg[1]]);
        let i = match op {
            opcode::WAIT => Instruction::Wait(u16_arg()),
            opcode::BRAKE => Instruction::Brake(u16_arg()),
            opcode::MOVE => Instruction::Move(u16_arg() as i16),
            opcode::SPIN => Instruction::Spin(u16_arg() as i16),
            opcode::KICK => Instruction::Kick(u16_arg()),
            opcode::SEQ => Instruction::Seq(u16_arg()),
            opcode::SPEED => Instruction::Speed(arg[0]),
            opcode::OPEN_GRABBERS => Instruction::OpenGrabbers,
            _ => Instruction::CloseGrabbers,
        };
        Ok((i, 1 + n))
    }

    /// Write this instruction to the start of `out`; returns its length.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize> {
        let n = self.encoded_len();
        let out = out.get_mut(..n).ok_or(Error::BufferTooSmall)?;
        out[0] = self.opcode();
        match *self {
            Instruction::Wait(v)
            | Instruction::Brake(v)
            | Instruction::Kick(v)
            | Instruction::Seq(v) => out[1..3].copy_from_slice(&v.to_le_bytes()),
            Instruction::Move(v) | Instruction::Spin(v) => {
                out[1..3].copy_from_slice(&v.to_le_bytes())
            }
            Instruction::Speed(v) => out[1] = v,
            Instruction::OpenGrabbers | Instruction::CloseGrabbers => {}
        }
        Ok(n)
    }

    /// The assembler mnemonic (`touchline bytecode asm`).
    pub const fn mnemonic(&self) -> &'static str {
        match self {
            Instruction::Wait(_) => "wait",
            Instruction::Brake(_) => "brake",
            Instruction::Move(_) => "move",
            Instruction::Spin(_) => "spin",
            Instruction::Kick(_) => "kick",
            Instruction::OpenGrabbers => "open",
            Instruction::CloseGrabbers => "close",
            Instruction::Speed(_) => "speed",
            Instruction::Seq(_) => "seq",
        }
    }
}

/// Text form: `spin 900`, `open`, ...
impl fmt::Display for Instruction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.mnemonic();
        match *self {
            Instruction::Wait(v)
            | Instruction::Brake(v)
            | Instruction::Kick(v)
            | Instruction::Seq(v) => write!(f, "{m} {v}"),
            Instruction::Move(v) | Instruction::Spin(v) => write!(f, "{m} {v}"),
            Instruction::Speed(v) => write!(f, "{m} {v}"),
            Instruction::OpenGrabbers | Instruction::CloseGrabbers => f.write_str(m),
        }
    }
}

/// Iterate over the instructions of encoded program bytes; stops after the
/// first error.
#[derive(Clone, Debug)]
pub struct Instructions<'a> {
    bytes: &'a [u8],
    offset: usize,
    failed: bool,
}

impl<'a> Instructions<'a> {
    /// Iterate `bytes` (no length limit is applied here).
    pub const fn new(bytes: &'a [u8]) -> Self {
        Instructions {
            bytes,
            offset: 0,
            failed: false,
        }
    }
}

impl Iterator for Instructions<'_> {
    type Item = Result<Instruction>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let rest = self.bytes.get(self.offset..).filter(|r| !r.is_empty())?;
        match Instruction::decode(rest, self.offset) {
            Ok((i, n)) => {
                self.offset += n;
                Some(Ok(i))
            }
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

/// A program that fits one robot frame: at most [`MAX_PROGRAM_LEN`] bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Program {
    items: [Instruction; MAX_INSTRUCTIONS],
    len: u8,
    bytes: u8,
}

impl Default for Program {
    fn default() -> Self {
        Self::new()
    }
}

impl Program {
    /// The empty program (on the robot: cancel everything interruptible).
    pub const fn new() -> Self {
        Program {
            items: [Instruction::Wait(0); MAX_INSTRUCTIONS],
            len: 0,
            bytes: 0,
        }
    }

    /// Append; hands the instruction back if the program would no longer fit
    /// in a robot frame.
    pub fn try_push(&mut self, i: Instruction) -> core::result::Result<(), Instruction> {
        let bytes = usize::from(self.bytes) + i.encoded_len();
        if bytes > MAX_PROGRAM_LEN || usize::from(self.len) >= MAX_INSTRUCTIONS {
            return Err(i);
        }
        self.items[usize::from(self.len)] = i;
        self.len += 1;
        self.bytes = bytes as u8;
        Ok(())
    }

    /// Build from a slice; [`Error::ProgramTooLong`] if it does not fit.
    pub fn from_instructions(items: &[Instruction]) -> Result<Self> {
        let mut p = Program::new();
        for &i in items {
            if p.try_push(i).is_err() {
                let len = items.iter().map(Instruction::encoded_len).sum();
                return Err(Error::ProgramTooLong {
                    len,
                    max: MAX_PROGRAM_LEN,
                });
            }
        }
        Ok(p)
    }

    /// The instructions.
    pub fn instructions(&self) -> &[Instruction] {
        self.items.get(..usize::from(self.len)).unwrap_or(&[])
    }

    /// Number of instructions.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True for the empty program.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Encoded length in bytes.
    pub fn encoded_len(&self) -> usize {
        usize::from(self.bytes)
    }

    /// The sequence number if the first instruction is `seq`.
    pub fn sequence(&self) -> Option<u16> {
        match self.instructions().first() {
            Some(Instruction::Seq(n)) => Some(*n),
            _ => None,
        }
    }

    /// Write the program bytes into `out`; returns their length.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize> {
        let mut o = 0;
        for i in self.instructions() {
            o += i.encode(out.get_mut(o..).ok_or(Error::BufferTooSmall)?)?;
        }
        Ok(o)
    }

    /// Decode program bytes; errors for an unknown opcode, a truncated
    /// argument, or more than [`MAX_PROGRAM_LEN`] bytes.
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        if bytes.len() > MAX_PROGRAM_LEN {
            return Err(Error::ProgramTooLong {
                len: bytes.len(),
                max: MAX_PROGRAM_LEN,
            });
        }
        let mut p = Program::new();
        for i in Instructions::new(bytes) {
            // Cannot be full: each instruction takes at least one of the
            // at most MAX_PROGRAM_LEN bytes.
            let _ = p.try_push(i?);
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_program_len_fits_exactly() {
        assert_eq!(MAX_PROGRAM_LEN, 40);
        assert_eq!(base64::encoded_len(MAX_PROGRAM_LEN) + FRAMING_LEN, 60);
        assert!(base64::encoded_len(MAX_PROGRAM_LEN + 1) + FRAMING_LEN > 60);
    }

    #[test]
    fn encodes_little_endian() {
        let p = Program::from_instructions(&[
            Instruction::Spin(900),
            Instruction::Move(-300),
            Instruction::Kick(200),
            Instruction::OpenGrabbers,
            Instruction::CloseGrabbers,
            Instruction::Speed(200),
            Instruction::Wait(100),
            Instruction::Brake(50),
            Instruction::Seq(0x1234),
        ])
        .unwrap();
        let mut out = [0u8; 40];
        let n = p.encode(&mut out).unwrap();
        assert_eq!(
            &out[..n],
            &[
                0x03, 0x84, 0x03, 0x02, 0xd4, 0xfe, 0x04, 0xc8, 0x00, 0x06, 0x07, 0x09, 200, 0x00,
                100, 0, 0x01, 50, 0, 0x0e, 0x34, 0x12
            ]
        );
        assert_eq!(Program::decode(&out[..n]).unwrap(), p);
        assert_eq!(p.encoded_len(), n);
    }

    #[test]
    fn decode_errors() {
        assert_eq!(
            Program::decode(&[0x06, 0x05]),
            Err(Error::UnknownOpcode {
                offset: 1,
                opcode: 0x05
            })
        );
        assert_eq!(
            Program::decode(&[0x06, 0x02, 0x01]),
            Err(Error::TruncatedArgument {
                offset: 1,
                opcode: 0x02
            })
        );
        assert_eq!(
            Program::decode(&[0x06; 41]),
            Err(Error::ProgramTooLong { len: 41, max: 40 })
        );
        assert_eq!(Program::decode(&[]).unwrap().len(), 0);
    }

    #[test]
    fn refuses_programs_longer_than_a_frame() {
        let mut p = Program::new();
        for _ in 0..13 {
            p.try_push(Instruction::Wait(1)).unwrap();
        }
        assert_eq!(p.encoded_len(), 39);
        assert_eq!(p.try_push(Instruction::Wait(2)), Err(Instruction::Wait(2)));
        p.try_push(Instruction::OpenGrabbers).unwrap();
        assert_eq!(p.encoded_len(), 40);
        assert_eq!(
            Program::from_instructions(&[Instruction::Kick(1); 14]),
            Err(Error::ProgramTooLong { len: 42, max: 40 })
        );
    }

    #[test]
    fn text_form() {
        use core::fmt::Write;
        struct S([u8; 32], usize);
        impl Write for S {
            fn write_str(&mut self, s: &str) -> fmt::Result {
                self.0[self.1..self.1 + s.len()].copy_from_slice(s.as_bytes());
                self.1 += s.len();
                Ok(())
            }
        }
        let mut s = S([0; 32], 0);
        write!(s, "{} {}", Instruction::Spin(-5), Instruction::OpenGrabbers).unwrap();
        assert_eq!(&s.0[..s.1], b"spin -5 open");
    }
}
