//! Streaming receiver: radio bytes in, complete checked frames out.

use crate::packet::{CHECKSUM_LEN, HEADER_LEN, Packet, trim_line_end};
use crate::{DeviceId, Error, base64};

/// Which targets a receiver accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AddressFilter(u8);

impl AddressFilter {
    /// Only frames addressed to `id` (a robot).
    pub const fn only(id: DeviceId) -> Self {
        AddressFilter(id.bit())
    }
    /// Frames for the computer: targets `c`, `d` and `e`.
    pub const fn computer() -> Self {
        AddressFilter(DeviceId::COMPUTER.bit() | DeviceId::DEBUG.bit() | DeviceId::ERROR.bit())
    }
    /// Nothing (a device without a valid id).
    pub const fn none() -> Self {
        AddressFilter(0)
    }
    /// Every target (a sniffer).
    pub const fn any() -> Self {
        AddressFilter(0x1f)
    }
    /// Whether `id` passes.
    pub const fn accepts(self, id: DeviceId) -> bool {
        self.0 & id.bit() != 0
    }
}

/// Counts of frames received and dropped, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ReceiverStats {
    /// Valid data frames handed out.
    pub data: u16,
    /// Valid acks handed out.
    pub acks: u16,
    /// Dropped: fewer than 4 characters (empty lines are ignored, not counted).
    pub too_short: u16,
    /// Dropped: longer than the buffer.
    pub overlong: u16,
    /// Dropped: target or source not a device id.
    pub unknown_device: u16,
    /// Dropped: bad base64 character or length, or malformed ack.
    pub bad_base64: u16,
    /// Dropped: checksum mismatch.
    pub bad_checksum: u16,
    /// Dropped: valid but for another device.
    pub not_for_us: u16,
}

impl ReceiverStats {
    /// Frames dropped for any reason.
    pub fn dropped(&self) -> u32 {
        [
            self.too_short,
            self.overlong,
            self.unknown_device,
            self.bad_base64,
            self.bad_checksum,
            self.not_for_us,
        ]
        .iter()
        .map(|&n| u32::from(n))
        .sum()
    }

    fn count(&mut self, e: Error) {
        let c = match e {
            Error::TooShort => &mut self.too_short,
            Error::Overlong => &mut self.overlong,
            Error::UnknownDevice(_) => &mut self.unknown_device,
            Error::BadChecksum { .. } => &mut self.bad_checksum,
            Error::NotForUs(_) => &mut self.not_for_us,
            _ => &mut self.bad_base64,
        };
        *c = c.saturating_add(1);
    }
}

/// A line-oriented receiver with a buffer of `N` bytes, where `N` counts the
/// whole line up to and including the `\n` (the robot uses 60, the spec's
/// "counting everything up to and including the newline").
///
/// Feed it one byte at a time with [`Receiver::push`]. A line longer than `N`
/// is discarded and the receiver resynchronises at the next `\n`. A missing
/// `\r` before the `\n` is tolerated, so a frame handed out is at most
/// `N - 2` bytes when the line ended in `\r\n` and at most `N - 1`
/// ([`Receiver::max_frame_len`]) when it ended in a bare `\n`. Never panics.
#[derive(Clone, Debug)]
pub struct Receiver<const N: usize> {
    buf: [u8; N],
    len: usize,
    overflowed: bool,
    filter: AddressFilter,
    stats: ReceiverStats,
}

impl<const N: usize> Receiver<N> {
    /// A receiver passing frames whose target `filter` accepts.
    pub const fn new(filter: AddressFilter) -> Self {
        Receiver {
            buf: [0; N],
            len: 0,
            overflowed: false,
            filter,
            stats: ReceiverStats {
                data: 0,
                acks: 0,
                too_short: 0,
                overlong: 0,
                unknown_device: 0,
                bad_base64: 0,
                bad_checksum: 0,
                not_for_us: 0,
            },
        }
    }

    /// The usable capacity: the longest line, line end included.
    pub const fn capacity() -> usize {
        N
    }

    /// The longest frame [`Receiver::push`] hands out: `N - 1` bytes, from
    /// an `N`-byte line ended by a bare `\n` (`N - 2` with `\r\n`).
    pub const fn max_frame_len() -> usize {
        N.saturating_sub(1)
    }

    /// The largest payload of a data frame [`Receiver::push`] hands out:
    /// what the base64 characters of [`Receiver::max_frame_len`] carry (41
    /// bytes for `N = 60`). A payload buffer of this size never makes
    /// [`Packet::decode_payload`] fail on a frame from this receiver.
    pub const fn max_payload_len() -> usize {
        base64::decoded_len(Self::max_frame_len().saturating_sub(HEADER_LEN + CHECKSUM_LEN))
    }

    /// Counters so far.
    pub fn stats(&self) -> &ReceiverStats {
        &self.stats
    }

    /// Forget a partial line (e.g. after a UART error).
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflowed = false;
    }

    /// Take one byte. Returns `None` while a line is incomplete (or was an
    /// empty line), `Some(Ok(frame))` for a checked frame for us, and
    /// `Some(Err(e))` when a complete line was dropped (also counted).
    pub fn push(&mut self, byte: u8) -> Option<Result<Packet<&[u8]>, Error>> {
        if byte != b'\n' {
            if self.overflowed {
                return None;
            }
            // Room must remain for the '\n' itself.
            if self.len + 1 >= N {
                self.overflowed = true;
                return None;
            }
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
            return None;
        }
        let len = self.len;
        let overflowed = self.overflowed;
        self.reset();
        if overflowed {
            self.stats.count(Error::Overlong);
            return Some(Err(Error::Overlong));
        }
        let line = trim_line_end(self.buf.get(..len).unwrap_or(&[]));
        if line.is_empty() {
            return None;
        }
        let result = Packet::new_checked(line).and_then(|p| match p.target() {
            Some(t) if self.filter.accepts(t) => Ok(p),
            _ => Err(Error::NotForUs(p.target_byte())),
        });
        match result {
            Ok(p) => {
                let c = match p.kind() {
                    crate::Kind::Data => &mut self.stats.data,
                    crate::Kind::Ack => &mut self.stats.acks,
                };
                *c = c.saturating_add(1);
                Some(Ok(p))
            }
            Err(e) => {
                self.stats.count(e);
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DataRepr;

    fn feed<const N: usize>(rx: &mut Receiver<N>, bytes: &[u8]) -> (usize, Option<Error>) {
        let mut ok = 0;
        let mut last_err = None;
        for &b in bytes {
            match rx.push(b) {
                Some(Ok(_)) => ok += 1,
                Some(Err(e)) => last_err = Some(e),
                None => {}
            }
        }
        (ok, last_err)
    }

    fn frame(payload: &[u8], out: &mut [u8]) -> usize {
        DataRepr {
            target: DeviceId::ROBOT_2,
            source: DeviceId::COMPUTER,
            payload,
        }
        .emit(out)
        .unwrap()
    }

    #[test]
    fn receives_a_frame() {
        let mut rx = Receiver::<60>::new(AddressFilter::only(DeviceId::ROBOT_2));
        let mut line = [0u8; 64];
        let n = frame(&[1, 2, 3], &mut line);
        for &b in &line[..n - 1] {
            assert!(rx.push(b).is_none());
        }
        let p = rx.push(b'\n').unwrap().unwrap();
        let mut out = [0u8; 8];
        assert_eq!(p.decode_payload(&mut out).unwrap(), &[1, 2, 3]);
        assert_eq!(rx.stats().data, 1);
    }

    #[test]
    fn capacity_counts_the_newline() {
        // 40 payload bytes -> 54 base64 chars -> 60 bytes on the wire: fits.
        let mut rx = Receiver::<60>::new(AddressFilter::only(DeviceId::ROBOT_2));
        let mut line = [0u8; 80];
        let n = frame(&[7; 40], &mut line);
        assert_eq!(n, 60);
        assert_eq!(feed(&mut rx, &line[..n]), (1, None));
        // 41 bytes -> 55 chars -> 61 on the wire: discarded, counted.
        let n = frame(&[7; 41], &mut line);
        assert_eq!(n, 61);
        assert_eq!(feed(&mut rx, &line[..n]), (0, Some(Error::Overlong)));
        assert_eq!(rx.stats().overlong, 1);
        // And the receiver is in sync again.
        let n = frame(&[7; 3], &mut line);
        assert_eq!(feed(&mut rx, &line[..n]), (1, None));
    }

    #[test]
    fn a_bare_newline_leaves_room_for_one_more_character() {
        // The spec counts everything up to and including the newline: 59
        // characters and a bare '\n' are 60 bytes, so the frame is taken.
        assert_eq!(Receiver::<60>::max_frame_len(), 59);
        assert_eq!(Receiver::<60>::max_payload_len(), 41);
        let mut rx = Receiver::<60>::new(AddressFilter::only(DeviceId::ROBOT_2));
        let mut line = [0u8; 80];
        let n = frame(&[7; 41], &mut line);
        assert_eq!(n, 61);
        line[n - 2] = b'\n';
        let mut got = 0;
        for &b in &line[..n - 1] {
            if let Some(r) = rx.push(b) {
                let p = r.unwrap();
                assert_eq!(p.into_inner().len(), 59);
                let mut out = [0u8; Receiver::<60>::max_payload_len()];
                assert_eq!(p.decode_payload(&mut out).unwrap(), &[7; 41]);
                got += 1;
            }
        }
        assert_eq!(got, 1);
        // One character more is 61 bytes with the bare '\n': discarded.
        let n = frame(&[7; 42], &mut line);
        line[n - 2] = b'\n';
        assert_eq!(feed(&mut rx, &line[..n - 1]), (0, Some(Error::Overlong)));
        // And 59 characters with "\r\n" are 61 bytes: discarded too.
        let n = frame(&[7; 41], &mut line);
        assert_eq!(feed(&mut rx, &line[..n]), (0, Some(Error::Overlong)));
    }

    #[test]
    fn max_lengths_of_small_receivers() {
        assert_eq!(Receiver::<0>::max_frame_len(), 0);
        assert_eq!(Receiver::<0>::max_payload_len(), 0);
        assert_eq!(Receiver::<5>::max_payload_len(), 0);
        // 64: 63 - 4 = 59 characters, 4k + 3: 44 bytes.
        assert_eq!(Receiver::<64>::max_payload_len(), 44);
    }

    #[test]
    fn large_receivers_take_long_frames() {
        let mut rx = Receiver::<400>::new(AddressFilter::only(DeviceId::ROBOT_2));
        let mut line = [0u8; 400];
        let n = frame(&[1; 280], &mut line);
        assert!(n > 255);
        assert_eq!(feed(&mut rx, &line[..n]), (1, None));
    }

    #[test]
    fn drops_and_counts_by_kind() {
        let mut rx = Receiver::<60>::new(AddressFilter::only(DeviceId::ROBOT_2));
        feed(&mut rx, b"2c\r\n");
        feed(&mut rx, b"xcAAAA\r\n");
        feed(&mut rx, b"2c=AAA\r\n");
        feed(&mut rx, b"2cA4QDmm\r\n");
        feed(&mut rx, b"\r\n\n");
        let s = *rx.stats();
        assert_eq!(
            (s.too_short, s.unknown_device, s.bad_base64, s.bad_checksum),
            (1, 1, 1, 1)
        );
        // Robot 1's frame has a wrong checksum for its contents too; build a
        // valid one for the not-for-us count.
        let mut line = [0u8; 64];
        let n = DataRepr {
            target: DeviceId::ROBOT_1,
            source: DeviceId::COMPUTER,
            payload: &[9],
        }
        .emit(&mut line)
        .unwrap();
        assert_eq!(feed(&mut rx, &line[..n]), (0, Some(Error::NotForUs(b'1'))));
        assert_eq!(rx.stats().not_for_us, 1);
        assert_eq!(rx.stats().data, 0);
    }

    #[test]
    fn computer_filter_takes_c_d_e() {
        let f = AddressFilter::computer();
        assert!(f.accepts(DeviceId::COMPUTER) && f.accepts(DeviceId::DEBUG));
        assert!(f.accepts(DeviceId::ERROR) && !f.accepts(DeviceId::ROBOT_1));
        let mut rx = Receiver::<64>::new(f);
        assert_eq!(feed(&mut rx, b"c$mn\r\n"), (1, None));
        assert_eq!(rx.stats().acks, 1);
    }
}
