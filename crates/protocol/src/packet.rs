//! Data frames `<target><source><data><checksum>` and acks
//! `<target>$<checksum>`, as a zero-copy view ([`Packet`]) and plain
//! representations ([`Repr`], [`DataRepr`], [`AckRepr`]).
//!
//! The view covers one line *without* its `\r\n`; [`trim_line_end`] removes
//! it. Emitting writes the whole wire line, `\r\n` included.

use crate::base64;
use crate::checksum::checksum;
use crate::{DeviceId, Error, Result};

/// The byte that marks an ack in the source position; it is not a base64
/// character, so no data frame can have it there.
pub const ACK_MARKER: u8 = b'$';
/// Bytes before the data: target and source.
pub const HEADER_LEN: usize = 2;
/// Checksum characters.
pub const CHECKSUM_LEN: usize = 2;
/// The line end on the wire.
pub const LINE_END: &[u8; 2] = b"\r\n";
/// Framing bytes around the base64 data of a data frame, line end included.
pub const FRAMING_LEN: usize = HEADER_LEN + CHECKSUM_LEN + LINE_END.len();
/// Length of an ack on the wire, line end included.
pub const ACK_WIRE_LEN: usize = 4 + LINE_END.len();

/// `line` without a trailing `"\r\n"` (or a lone `'\n'` or `'\r'`).
pub fn trim_line_end(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// What a frame is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    Data,
    Ack,
}

/// A read-only view of one frame (without line end).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Packet<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> Packet<T> {
    /// Wrap without checking. Accessors never panic, but return meaningless
    /// values for invalid input; use [`Packet::new_checked`] for untrusted bytes.
    pub const fn new_unchecked(buffer: T) -> Self {
        Packet { buffer }
    }

    /// Wrap and validate everything: length, device ids, base64 alphabet and
    /// length, ack shape, checksum.
    pub fn new_checked(buffer: T) -> Result<Self> {
        let p = Packet { buffer };
        p.check()?;
        Ok(p)
    }

    /// The validation of [`Packet::new_checked`].
    pub fn check(&self) -> Result<()> {
        let b = self.buffer.as_ref();
        if b.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(Error::TooShort);
        }
        DeviceId::new(b[0])?;
        if b[1] == ACK_MARKER {
            if b.len() != 4 {
                return Err(Error::MalformedAck);
            }
            for (i, &c) in b.iter().enumerate().skip(2) {
                if base64::value_of(c).is_none() {
                    return Err(Error::InvalidBase64 { index: i, byte: c });
                }
            }
            return Ok(());
        }
        DeviceId::new(b[1])?;
        let covered = &b[..b.len() - CHECKSUM_LEN];
        let data = &covered[HEADER_LEN..];
        // The alphabet first (a stray character is the more useful error than
        // the length it causes): `checksum` rejects non-base64 characters
        // with their index in the frame, then the two checksum characters.
        let expected = checksum(covered)?;
        let found = self.checksum();
        if let Some((i, &c)) = found
            .iter()
            .enumerate()
            .find(|(_, c)| base64::value_of(**c).is_none())
        {
            return Err(Error::InvalidBase64 {
                index: covered.len() + i,
                byte: c,
            });
        }
        if data.len() % 4 == 1 {
            return Err(Error::InvalidBase64Length);
        }
        if expected != found {
            return Err(Error::BadChecksum { expected, found });
        }
        Ok(())
    }

    /// The underlying buffer.
    pub fn into_inner(self) -> T {
        self.buffer
    }

    fn byte(&self, i: usize) -> u8 {
        self.buffer.as_ref().get(i).copied().unwrap_or(0)
    }

    /// Data frame or ack.
    pub fn kind(&self) -> Kind {
        if self.byte(1) == ACK_MARKER {
            Kind::Ack
        } else {
            Kind::Data
        }
    }

    /// The target byte.
    pub fn target_byte(&self) -> u8 {
        self.byte(0)
    }

    /// The target id (`None` only for an unchecked invalid frame).
    pub fn target(&self) -> Option<DeviceId> {
        DeviceId::new(self.byte(0)).ok()
    }

    /// The source id; `None` for an ack (acks carry no source).
    pub fn source(&self) -> Option<DeviceId> {
        match self.kind() {
            Kind::Ack => None,
            Kind::Data => DeviceId::new(self.byte(1)).ok(),
        }
    }

    /// The base64 data characters (empty for an ack).
    pub fn data(&self) -> &[u8] {
        let b = self.buffer.as_ref();
        match self.kind() {
            Kind::Ack => &[],
            Kind::Data => b
                .get(HEADER_LEN..b.len().saturating_sub(CHECKSUM_LEN))
                .unwrap_or(&[]),
        }
    }

    /// The two checksum characters (for an ack: the acked frame's).
    pub fn checksum(&self) -> [u8; 2] {
        let n = self.buffer.as_ref().len();
        [self.byte(n.wrapping_sub(2)), self.byte(n.wrapping_sub(1))]
    }

    /// Decoded payload length.
    pub fn payload_len(&self) -> usize {
        base64::decoded_len(self.data().len())
    }

    /// Decode the payload into `out`; returns the filled part.
    pub fn decode_payload<'a>(&self, out: &'a mut [u8]) -> Result<&'a [u8]> {
        let n = base64::decode(self.data(), out)?;
        Ok(&out[..n])
    }
}

/// A data frame: who to, who from, the binary payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DataRepr<'a> {
    pub target: DeviceId,
    pub source: DeviceId,
    pub payload: &'a [u8],
}

/// An ack: `target` is the acked frame's source, `checksum` its checksum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AckRepr {
    pub target: DeviceId,
    pub checksum: [u8; 2],
}

/// Either kind of frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Repr<'a> {
    Data(DataRepr<'a>),
    Ack(AckRepr),
}

impl<'a> DataRepr<'a> {
    /// Parse a data frame, decoding its payload into `payload_buf`.
    pub fn parse<T: AsRef<[u8]>>(
        packet: &Packet<T>,
        payload_buf: &'a mut [u8],
    ) -> Result<DataRepr<'a>> {
        packet.check()?;
        if packet.kind() != Kind::Data {
            return Err(Error::MalformedAck);
        }
        let target = DeviceId::new(packet.target_byte())?;
        let source = DeviceId::new(packet.byte(1))?;
        let payload = packet.decode_payload(payload_buf)?;
        Ok(DataRepr {
            target,
            source,
            payload,
        })
    }

    /// Bytes [`DataRepr::emit`] writes, line end included.
    pub const fn buffer_len(&self) -> usize {
        FRAMING_LEN + base64::encoded_len(self.payload.len())
    }

    /// Write the wire line (with `\r\n`) into `out`; returns its length.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize> {
        let n = self.buffer_len();
        let out = out.get_mut(..n).ok_or(Error::BufferTooSmall)?;
        out[0] = self.target.as_byte();
        out[1] = self.source.as_byte();
        let d = base64::encode(self.payload, &mut out[HEADER_LEN..])?;
        let end = HEADER_LEN + d;
        let sum = checksum(&out[..end])?;
        out[end..end + 2].copy_from_slice(&sum);
        out[end + 2..end + 4].copy_from_slice(LINE_END);
        Ok(n)
    }

    /// The ack the receiver of this frame sends back.
    pub fn ack(&self) -> AckRepr {
        AckRepr {
            target: self.source,
            checksum: self.checksum(),
        }
    }

    /// The checksum characters this frame carries.
    pub fn checksum(&self) -> [u8; 2] {
        // Stream the checksum over header + base64 without a buffer.
        let mut sums = [0u8; 2];
        let mut i = 0usize;
        let mut add = |c: u8| {
            sums[i % 2] ^= base64::value_of(c).unwrap_or(0);
            i += 1;
        };
        add(self.target.as_byte());
        add(self.source.as_byte());
        let mut chunk = [0u8; 4];
        for part in self.payload.chunks(3) {
            let n = base64::encode(part, &mut chunk).unwrap_or(0);
            chunk[..n].iter().for_each(|&c| add(c));
        }
        [base64::char_of(sums[0]), base64::char_of(sums[1])]
    }
}

impl AckRepr {
    /// The ack for a checked data frame; `None` for an ack (acks are never
    /// acked) or an invalid frame.
    pub fn for_packet<T: AsRef<[u8]>>(packet: &Packet<T>) -> Option<AckRepr> {
        if packet.check().is_err() || packet.kind() != Kind::Data {
            return None;
        }
        Some(AckRepr {
            target: packet.source()?,
            checksum: packet.checksum(),
        })
    }

    /// Parse a checked ack.
    pub fn parse<T: AsRef<[u8]>>(packet: &Packet<T>) -> Result<AckRepr> {
        packet.check()?;
        if packet.kind() != Kind::Ack {
            return Err(Error::MalformedAck);
        }
        Ok(AckRepr {
            target: DeviceId::new(packet.target_byte())?,
            checksum: packet.checksum(),
        })
    }

    /// Bytes [`AckRepr::emit`] writes, line end included.
    pub const fn buffer_len(&self) -> usize {
        ACK_WIRE_LEN
    }

    /// Write the wire line (with `\r\n`) into `out`; returns its length.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize> {
        let out = out.get_mut(..ACK_WIRE_LEN).ok_or(Error::BufferTooSmall)?;
        out[0] = self.target.as_byte();
        out[1] = ACK_MARKER;
        out[2..4].copy_from_slice(&self.checksum);
        out[4..6].copy_from_slice(LINE_END);
        Ok(ACK_WIRE_LEN)
    }

    /// The wire line as a fixed array.
    pub fn to_bytes(&self) -> [u8; ACK_WIRE_LEN] {
        let mut out = [0u8; ACK_WIRE_LEN];
        // Cannot fail: the array has exactly the length needed.
        let _ = self.emit(&mut out);
        out
    }
}

impl<'a> Repr<'a> {
    /// Parse either kind; a data payload is decoded into `payload_buf`.
    pub fn parse<T: AsRef<[u8]>>(packet: &Packet<T>, payload_buf: &'a mut [u8]) -> Result<Self> {
        match packet.kind() {
            Kind::Ack => AckRepr::parse(packet).map(Repr::Ack),
            Kind::Data => DataRepr::parse(packet, payload_buf).map(Repr::Data),
        }
    }

    /// Bytes [`Repr::emit`] writes.
    pub const fn buffer_len(&self) -> usize {
        match self {
            Repr::Data(d) => d.buffer_len(),
            Repr::Ack(a) => a.buffer_len(),
        }
    }

    /// Write the wire line (with `\r\n`).
    pub fn emit(&self, out: &mut [u8]) -> Result<usize> {
        match self {
            Repr::Data(d) => d.emit(out),
            Repr::Ack(a) => a.emit(out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emit_then_parse_data() {
        let repr = DataRepr {
            target: DeviceId::ROBOT_2,
            source: DeviceId::COMPUTER,
            payload: &[0x03, 0x84, 0x03],
        };
        let mut line = [0u8; 64];
        let n = repr.emit(&mut line).unwrap();
        assert_eq!(&line[..n], b"2cA4QDmn\r\n");
        let p = Packet::new_checked(trim_line_end(&line[..n])).unwrap();
        assert_eq!(p.kind(), Kind::Data);
        assert_eq!(p.target(), Some(DeviceId::ROBOT_2));
        assert_eq!(p.source(), Some(DeviceId::COMPUTER));
        assert_eq!(p.data(), b"A4QD");
        let mut buf = [0u8; 8];
        assert_eq!(DataRepr::parse(&p, &mut buf).unwrap(), repr);
        assert_eq!(p.checksum(), repr.checksum());
    }

    #[test]
    fn ack_echoes_checksum_and_goes_to_source() {
        let p = Packet::new_checked(&b"2cA4QDmn"[..]).unwrap();
        let ack = AckRepr::for_packet(&p).unwrap();
        assert_eq!(ack.target, DeviceId::COMPUTER);
        assert_eq!(&ack.to_bytes(), b"c$mn\r\n");
        let a = Packet::new_checked(&b"c$mn"[..]).unwrap();
        assert_eq!(a.kind(), Kind::Ack);
        assert_eq!(a.source(), None);
        assert_eq!(AckRepr::parse(&a).unwrap(), ack);
        // Acks are never acked.
        assert_eq!(AckRepr::for_packet(&a), None);
    }

    #[test]
    fn empty_payload_is_valid() {
        let repr = DataRepr {
            target: DeviceId::ROBOT_1,
            source: DeviceId::COMPUTER,
            payload: &[],
        };
        let mut line = [0u8; 8];
        let n = repr.emit(&mut line).unwrap();
        assert_eq!(n, 6);
        let p = Packet::new_checked(trim_line_end(&line[..n])).unwrap();
        assert_eq!(p.payload_len(), 0);
    }

    #[test]
    fn errors_name_the_problem() {
        assert_eq!(Packet::new_checked(&b"2cA"[..]), Err(Error::TooShort));
        assert_eq!(
            Packet::new_checked(&b"xcAAAA"[..]),
            Err(Error::UnknownDevice(b'x'))
        );
        assert_eq!(
            Packet::new_checked(&b"2c=AAA"[..]),
            Err(Error::InvalidBase64 {
                index: 2,
                byte: b'='
            })
        );
        assert!(matches!(
            Packet::new_checked(&b"2cA4QDmm"[..]),
            Err(Error::BadChecksum {
                found: [b'm', b'm'],
                ..
            })
        ));
        assert_eq!(Packet::new_checked(&b"c$mnx"[..]), Err(Error::MalformedAck));
        assert_eq!(
            Packet::new_checked(&b"2cAAAAAAA"[..]),
            Err(Error::InvalidBase64Length)
        );
    }

    #[test]
    fn unchecked_accessors_read_what_is_there() {
        // (bytes, kind, target byte, target, source, data, checksum, decoded)
        type Case = (
            &'static [u8],
            Kind,
            u8,
            Option<DeviceId>,
            Option<DeviceId>,
            &'static [u8],
            [u8; 2],
            Result<&'static [u8]>,
        );
        let cases: [Case; 7] = [
            // Missing bytes read as 0; nothing to decode.
            (b"", Kind::Data, 0, None, None, b"", [0, 0], Ok(b"")),
            (
                b"2",
                Kind::Data,
                b'2',
                Some(DeviceId::ROBOT_2),
                None,
                b"",
                [0, b'2'],
                Ok(b""),
            ),
            (b"$", Kind::Data, b'$', None, None, b"", [0, b'$'], Ok(b"")),
            // An ack has no source and no data, whatever its length.
            (
                b"2$",
                Kind::Ack,
                b'2',
                Some(DeviceId::ROBOT_2),
                None,
                b"",
                *b"2$",
                Ok(b""),
            ),
            (
                b"c$mnxyz",
                Kind::Ack,
                b'c',
                Some(DeviceId::COMPUTER),
                None,
                b"",
                *b"yz",
                Ok(b""),
            ),
            // Data between the header and the last two bytes, decoded as is.
            (
                b"\xff\xff\xff",
                Kind::Data,
                0xff,
                None,
                None,
                b"",
                [0xff, 0xff],
                Ok(b""),
            ),
            (
                b"2cZm9v!!",
                Kind::Data,
                b'2',
                Some(DeviceId::ROBOT_2),
                Some(DeviceId::COMPUTER),
                b"Zm9v",
                *b"!!",
                Ok(b"foo"),
            ),
        ];
        for (b, kind, target_byte, target, source, data, sum, decoded) in cases {
            let p = Packet::new_unchecked(b);
            assert_eq!(p.kind(), kind, "{b:?}");
            assert_eq!(p.target_byte(), target_byte, "{b:?}");
            assert_eq!(p.target(), target, "{b:?}");
            assert_eq!(p.source(), source, "{b:?}");
            assert_eq!(p.data(), data, "{b:?}");
            assert_eq!(p.checksum(), sum, "{b:?}");
            assert_eq!(p.payload_len(), base64::decoded_len(data.len()), "{b:?}");
            let mut out = [0u8; 4];
            assert_eq!(p.decode_payload(&mut out), decoded, "{b:?}");
            assert!(p.check().is_err(), "{b:?} is not a valid frame");
        }
        // Invalid data is reported by decoding, with its index in the data.
        let p = Packet::new_unchecked(&b"2cZ\rm9AA"[..]);
        let mut out = [0u8; 4];
        assert_eq!(
            p.decode_payload(&mut out),
            Err(Error::InvalidBase64 {
                index: 1,
                byte: b'\r'
            })
        );
    }

    #[test]
    fn error_index_is_not_capped_at_255() {
        // "2c" + 300 x 'A' + "=AAA" + "AA": the '=' is at index 302.
        let mut frame = b"2c".to_vec();
        frame.extend([b'A'; 300]);
        frame.extend(b"=AAAAA");
        assert_eq!(
            Packet::new_checked(&frame[..]),
            Err(Error::InvalidBase64 {
                index: 302,
                byte: b'='
            })
        );
        assert_eq!(
            crate::checksum(&frame[..frame.len() - 2]),
            Err(Error::InvalidBase64 {
                index: 302,
                byte: b'='
            })
        );
        // A bad checksum character after a long frame: its real index too.
        let mut frame = b"2c".to_vec();
        frame.extend([b'A'; 300]);
        frame.extend(b"A=");
        assert_eq!(
            Packet::new_checked(&frame[..]),
            Err(Error::InvalidBase64 {
                index: 303,
                byte: b'='
            })
        );
    }

    #[test]
    fn alphabet_is_checked_before_length() {
        // "A4\rQD" is 5 data characters (4k + 1) with a CR in it: the CR is
        // the error to name, at its index in the frame.
        assert_eq!(
            Packet::new_checked(&b"2cA4\rQDmn"[..]),
            Err(Error::InvalidBase64 {
                index: 4,
                byte: b'\r'
            })
        );
        // A bad checksum character beats the length too.
        assert_eq!(
            Packet::new_checked(&b"2cAAAAA\r="[..]),
            Err(Error::InvalidBase64 {
                index: 7,
                byte: b'\r'
            })
        );
        // With a clean alphabet the length is still refused.
        assert_eq!(
            Packet::new_checked(&b"2cAAAAAmn"[..]),
            Err(Error::InvalidBase64Length)
        );
    }

    #[test]
    fn trims_line_ends() {
        assert_eq!(trim_line_end(b"ab\r\n"), b"ab");
        assert_eq!(trim_line_end(b"ab\n"), b"ab");
        assert_eq!(trim_line_end(b"ab"), b"ab");
    }
}
