use core::fmt;

/// Everything that can be wrong with bytes on the wire or a program.
///
/// Small and `Copy` so that the firmware can keep one around; the payloads say
/// *where* the problem is, so that host tools can name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Error {
    /// Fewer bytes than the smallest valid frame (4 characters before `\r\n`).
    TooShort,
    /// A line longer than the receiver's buffer; it was discarded up to the
    /// next newline.
    Overlong,
    /// A target or source byte that is not one of `1`, `2`, `c`, `d`, `e`.
    UnknownDevice(u8),
    /// A character that is not in the standard base64 alphabet, at this index
    /// of the frame.
    InvalidBase64 { index: usize, byte: u8 },
    /// A data field of `4k + 1` characters: no encoder produces it (one
    /// character holds only 6 bits, less than a byte).
    InvalidBase64Length,
    /// The two checksum characters do not match the frame's contents.
    BadChecksum { expected: [u8; 2], found: [u8; 2] },
    /// An ack must be exactly `<target>$<checksum>`.
    MalformedAck,
    /// Valid frame, but addressed to a device this receiver does not serve.
    NotForUs(u8),
    /// The caller's output buffer is too small for what was to be written.
    BufferTooSmall,
    /// A byte at this offset of the program is not a known opcode.
    UnknownOpcode { offset: u8, opcode: u8 },
    /// The instruction at this offset needs more argument bytes than remain.
    TruncatedArgument { offset: u8, opcode: u8 },
    /// The program is `len` bytes; at most `max` fit in one robot frame.
    ProgramTooLong { len: usize, max: usize },
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

fn ch(b: u8) -> char {
    if b.is_ascii_graphic() { b as char } else { '?' }
}

/// For `{:?}`: ASCII as itself (so a control character shows escaped, e.g.
/// `'\r'`), anything else as `'?'` (the hex code is printed beside it).
fn quoted(b: u8) -> char {
    if b.is_ascii() { b as char } else { '?' }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::TooShort => {
                f.write_str("frame too short (need at least 4 characters before CR LF)")
            }
            Error::Overlong => f.write_str("frame longer than the receive buffer"),
            Error::UnknownDevice(b) => write!(
                f,
                "unknown device id {:?} (0x{b:02x}); expected one of 1, 2, c, d, e",
                quoted(b)
            ),
            Error::InvalidBase64 { index, byte } => write!(
                f,
                "invalid base64 character {:?} (0x{byte:02x}) at index {index}",
                quoted(byte)
            ),
            Error::InvalidBase64Length => {
                f.write_str("invalid base64 length (4k+1 characters cannot encode whole bytes)")
            }
            Error::BadChecksum { expected, found } => write!(
                f,
                "bad checksum: frame says {}{}, contents give {}{}",
                ch(found[0]),
                ch(found[1]),
                ch(expected[0]),
                ch(expected[1])
            ),
            Error::MalformedAck => f.write_str("malformed ack (expected <target>$<checksum>)"),
            Error::NotForUs(b) => {
                write!(f, "frame addressed to {:?}, not to this device", quoted(b))
            }
            Error::BufferTooSmall => f.write_str("output buffer too small"),
            Error::UnknownOpcode { offset, opcode } => {
                write!(f, "unknown opcode 0x{opcode:02x} at byte {offset}")
            }
            Error::TruncatedArgument { offset, opcode } => write!(
                f,
                "truncated argument: opcode 0x{opcode:02x} at byte {offset} needs more bytes"
            ),
            Error::ProgramTooLong { len, max } => write!(
                f,
                "program is {len} bytes; at most {max} fit in one 60-byte robot frame"
            ),
        }
    }
}

impl core::error::Error for Error {}
