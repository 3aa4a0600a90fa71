//! A simulated radio channel: pure, seeded, deterministic, no physics.
//!
//! One [`Channel`] is one shared broadcast medium (one per team): the
//! computer's radio stick and the robots' radios are its endpoints. Whatever
//! one endpoint transmits, every other endpoint hears, each with its own
//! faults:
//!
//! - **Byte timing.** Each transmitter's UART sends 10 bits per byte (start,
//!   8 data, stop) at [`RadioParams::baud`]; bytes queue behind the ones the
//!   same endpoint sent before. A byte reaches a receiver when its last bit
//!   has been sent plus [`RadioParams::latency`].
//! - **Packet loss.** For each receiver, each line (the bytes up to and
//!   including `\n`) is lost as a whole with probability
//!   [`RadioParams::packet_loss`]. The decision is taken at the line's first
//!   byte, so a line split over several `send` calls is still lost whole.
//! - **Byte corruption.** Each delivered byte is replaced by a different
//!   value with probability [`RadioParams::byte_corruption`].
//!
//! All random decisions are drawn at `send` time from one ChaCha RNG seeded
//! with [`RadioParams::seed`], in a fixed order (byte by byte, receivers in
//! id order), so the same sequence of `send` calls gives the same deliveries
//! bit for bit, however and whenever `receive` is called.
//!
//! Not modelled: collisions between endpoints transmitting at the same time
//! (each transmitter is serialised on its own; the loss rate stands in for
//! whatever the radios' own medium access loses).

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};
use std::rc::Rc;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::link::{Link, LinkError};

/// Parameters of a simulated channel. [`Default`] gives the documented
/// defaults: a perfect 115200 baud link with 2 ms latency, seed 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadioParams {
    /// Bits per second of each transmitter's UART; 10 bits per byte on air.
    /// Default 115200. Must be at least 1.
    pub baud: u32,
    /// Fixed delay added to each byte after its transmission. Default 2 ms.
    pub latency: Duration,
    /// Chance, per receiver, that a whole line (bytes up to `\n`) is lost.
    /// Default 0. Must be in `0.0..=1.0`.
    pub packet_loss: f64,
    /// Chance that each delivered byte is replaced by another value.
    /// Default 0. Must be in `0.0..=1.0`.
    pub byte_corruption: f64,
    /// Seed of the channel's random number generator. Default 0.
    pub seed: u64,
}

impl Default for RadioParams {
    fn default() -> Self {
        RadioParams {
            baud: 115_200,
            latency: Duration::from_millis(2),
            packet_loss: 0.0,
            byte_corruption: 0.0,
            seed: 0,
        }
    }
}

/// Why radio parameters were refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RadioParamsError {
    #[error("baud rate must be at least 1, got 0")]
    ZeroBaud,
    #[error("{name} must be a probability in 0..=1, got {value}")]
    NotAProbability { name: &'static str, value: f64 },
    #[error("a channel needs at least one endpoint")]
    NoEndpoints,
}

impl RadioParams {
    /// Check the parameters; [`Channel::try_new`] calls this.
    pub fn validate(&self) -> Result<(), RadioParamsError> {
        if self.baud == 0 {
            return Err(RadioParamsError::ZeroBaud);
        }
        for (name, value) in [
            ("packet_loss", self.packet_loss),
            ("byte_corruption", self.byte_corruption),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(RadioParamsError::NotAProbability { name, value });
            }
        }
        Ok(())
    }

    /// Time one byte (10 bits) occupies a transmitter, rounded up to the
    /// nanosecond.
    pub fn byte_time(&self) -> Duration {
        let baud = u64::from(self.baud.max(1));
        Duration::from_nanos(10_000_000_000u64.div_ceil(baud))
    }

    fn sanitised(mut self) -> Self {
        self.baud = self.baud.max(1);
        let clamp = |p: f64| if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
        self.packet_loss = clamp(self.packet_loss);
        self.byte_corruption = clamp(self.byte_corruption);
        self
    }
}

/// One endpoint (radio) on a [`Channel`]: `0..endpoints`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EndpointId(pub usize);

/// Counters of what the channel did, for tests and figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChannelStats {
    /// Bytes handed to `send`.
    pub bytes_sent: u64,
    /// Byte deliveries scheduled (one per byte per receiver that heard it).
    pub bytes_delivered: u64,
    /// Lines lost (counted once per receiver that lost it).
    pub lines_lost: u64,
    /// Delivered bytes that were corrupted.
    pub bytes_corrupted: u64,
    /// `send` / `receive` calls naming an endpoint that does not exist.
    pub bad_endpoint: u64,
}

/// Per (sender, receiver) line state: is the current line being dropped?
#[derive(Clone, Copy, Debug, Default)]
struct LineState {
    in_line: bool,
    lost: bool,
}

#[derive(Debug)]
struct Endpoint {
    /// When this endpoint's transmitter is free again.
    tx_free_at: Duration,
    /// Bytes on their way to this endpoint: (arrival, order, byte).
    inbox: BinaryHeap<Reverse<(Duration, u64, u8)>>,
}

/// One shared broadcast medium. See the module docs for the fault model.
#[derive(Debug)]
pub struct Channel {
    params: RadioParams,
    byte_time: Duration,
    rng: ChaCha8Rng,
    endpoints: Vec<Endpoint>,
    /// `lines[from * n + to]`.
    lines: Vec<LineState>,
    order: u64,
    stats: ChannelStats,
}

impl Channel {
    /// A channel with `endpoints` radios. Out-of-range parameters are
    /// clamped (baud 0 becomes 1, probabilities into `0..=1`, NaN to 0) and a
    /// warning is logged; use [`Channel::try_new`] to refuse them instead.
    pub fn new(params: RadioParams, endpoints: usize) -> Self {
        if let Err(e) = params.validate() {
            tracing::warn!("sim radio: {e}; clamping");
        }
        Self::build(params.sanitised(), endpoints)
    }

    /// Like [`Channel::new`] but refuses bad parameters or zero endpoints.
    pub fn try_new(params: RadioParams, endpoints: usize) -> Result<Self, RadioParamsError> {
        params.validate()?;
        if endpoints == 0 {
            return Err(RadioParamsError::NoEndpoints);
        }
        Ok(Self::build(params, endpoints))
    }

    fn build(params: RadioParams, endpoints: usize) -> Self {
        Channel {
            params,
            byte_time: params.byte_time(),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            endpoints: (0..endpoints)
                .map(|_| Endpoint {
                    tx_free_at: Duration::ZERO,
                    inbox: BinaryHeap::new(),
                })
                .collect(),
            lines: vec![LineState::default(); endpoints * endpoints],
            order: 0,
            stats: ChannelStats::default(),
        }
    }

    /// The parameters in force (after clamping).
    pub fn params(&self) -> &RadioParams {
        &self.params
    }

    /// Number of endpoints.
    pub fn endpoints(&self) -> usize {
        self.endpoints.len()
    }

    /// What the channel has done so far.
    pub fn stats(&self) -> ChannelStats {
        self.stats
    }

    /// `from` transmits at `now`; every other endpoint hears it (radio is
    /// broadcast). The bytes queue behind anything `from` is still sending.
    /// An unknown `from` is ignored (counted in [`ChannelStats::bad_endpoint`]
    /// and logged).
    pub fn send(&mut self, from: EndpointId, bytes: &[u8], now: Duration) {
        let n = self.endpoints.len();
        if from.0 >= n {
            self.stats.bad_endpoint += 1;
            tracing::warn!("sim radio: send from unknown endpoint {}", from.0);
            return;
        }
        let mut t = self.endpoints[from.0].tx_free_at.max(now);
        for &byte in bytes {
            t += self.byte_time;
            let arrival = t + self.params.latency;
            self.stats.bytes_sent += 1;
            for to in 0..n {
                if to == from.0 {
                    continue;
                }
                let line = &mut self.lines[from.0 * n + to];
                if !line.in_line {
                    line.in_line = true;
                    line.lost = self.rng.random::<f64>() < self.params.packet_loss;
                    if line.lost {
                        self.stats.lines_lost += 1;
                    }
                }
                let lost = line.lost;
                if byte == b'\n' {
                    line.in_line = false;
                }
                if lost {
                    continue;
                }
                let mut delivered = byte;
                if self.rng.random::<f64>() < self.params.byte_corruption {
                    // XOR with 1..=255 always gives a different value.
                    delivered ^= self.rng.random_range(1..=255u8);
                    self.stats.bytes_corrupted += 1;
                }
                self.stats.bytes_delivered += 1;
                self.order += 1;
                self.endpoints[to]
                    .inbox
                    .push(Reverse((arrival, self.order, delivered)));
            }
        }
        self.endpoints[from.0].tx_free_at = t;
    }

    /// Append to `out` the bytes that have reached `to` by `now`, in arrival
    /// order. An unknown `to` receives nothing (counted and logged).
    pub fn receive(&mut self, to: EndpointId, now: Duration, out: &mut Vec<u8>) {
        let Some(ep) = self.endpoints.get_mut(to.0) else {
            self.stats.bad_endpoint += 1;
            tracing::warn!("sim radio: receive at unknown endpoint {}", to.0);
            return;
        };
        while let Some(Reverse((arrival, _, byte))) = ep.inbox.peek().copied() {
            if arrival > now {
                break;
            }
            ep.inbox.pop();
            out.push(byte);
        }
    }

    /// When the next byte will reach `to`, if any is on its way (for
    /// event-driven simulation loops).
    pub fn next_arrival(&self, to: EndpointId) -> Option<Duration> {
        self.endpoints
            .get(to.0)?
            .inbox
            .peek()
            .map(|Reverse((t, _, _))| *t)
    }

    /// When `from`'s transmitter will have sent everything queued so far.
    pub fn tx_idle_at(&self, from: EndpointId) -> Option<Duration> {
        self.endpoints.get(from.0).map(|e| e.tx_free_at)
    }
}

/// A [`Link`] over a shared [`Channel`] for one endpoint.
///
/// Several links (and the simulator's robots) share one channel through
/// `Rc<RefCell<Channel>>`; this is single-threaded by design, like the
/// simulation loop.
#[derive(Debug)]
pub struct ChannelLink {
    channel: Rc<RefCell<Channel>>,
    id: EndpointId,
    pending: VecDeque<u8>,
    scratch: Vec<u8>,
}

impl ChannelLink {
    /// The link of endpoint `id` on `channel`.
    pub fn new(channel: Rc<RefCell<Channel>>, id: EndpointId) -> Self {
        ChannelLink {
            channel,
            id,
            pending: VecDeque::new(),
            scratch: Vec::new(),
        }
    }

    /// This link's endpoint.
    pub fn id(&self) -> EndpointId {
        self.id
    }

    /// The shared channel.
    pub fn channel(&self) -> &Rc<RefCell<Channel>> {
        &self.channel
    }

    fn busy() -> LinkError {
        LinkError::Disconnected("sim radio channel is already borrowed".into())
    }
}

impl Link for ChannelLink {
    fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError> {
        let mut ch = self.channel.try_borrow_mut().map_err(|_| Self::busy())?;
        if self.id.0 >= ch.endpoints() {
            return Err(LinkError::Disconnected(format!(
                "endpoint {} is not on this channel ({} endpoints)",
                self.id.0,
                ch.endpoints()
            )));
        }
        ch.send(self.id, bytes, now);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError> {
        {
            let mut ch = self.channel.try_borrow_mut().map_err(|_| Self::busy())?;
            if self.id.0 >= ch.endpoints() {
                return Err(LinkError::Disconnected(format!(
                    "endpoint {} is not on this channel ({} endpoints)",
                    self.id.0,
                    ch.endpoints()
                )));
            }
            self.scratch.clear();
            ch.receive(self.id, now, &mut self.scratch);
        }
        self.pending.extend(self.scratch.iter().copied());
        let n = buf.len().min(self.pending.len());
        for (slot, byte) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    fn perfect() -> RadioParams {
        RadioParams {
            latency: Duration::ZERO,
            ..RadioParams::default()
        }
    }

    fn drain(ch: &mut Channel, to: usize, now: Duration) -> Vec<u8> {
        let mut v = Vec::new();
        ch.receive(EndpointId(to), now, &mut v);
        v
    }

    #[test]
    fn defaults_are_as_documented() {
        let p = RadioParams::default();
        assert_eq!(p.baud, 115_200);
        assert_eq!(p.latency, 2 * MS);
        assert_eq!(p.packet_loss, 0.0);
        assert_eq!(p.byte_corruption, 0.0);
        // 10 bits at 115200 baud: 86.806 us
        assert_eq!(p.byte_time(), Duration::from_nanos(86_806));
    }

    #[test]
    fn broadcast_reaches_everyone_but_the_sender() {
        let mut ch = Channel::new(RadioParams::default(), 3);
        ch.send(EndpointId(0), b"2cAB\r\n", Duration::ZERO);
        let late = Duration::from_secs(1);
        assert_eq!(drain(&mut ch, 1, late), b"2cAB\r\n");
        assert_eq!(drain(&mut ch, 2, late), b"2cAB\r\n");
        assert!(drain(&mut ch, 0, late).is_empty());
        // Delivered once only.
        assert!(drain(&mut ch, 1, late).is_empty());
    }

    #[test]
    fn bytes_arrive_at_baud_rate_plus_latency() {
        let params = RadioParams {
            baud: 1000, // 10 ms a byte
            latency: 5 * MS,
            ..RadioParams::default()
        };
        let mut ch = Channel::new(params, 2);
        ch.send(EndpointId(0), b"abc", 100 * MS);
        // first byte done at 110 ms, +5 ms latency
        assert!(drain(&mut ch, 1, 114 * MS).is_empty());
        assert_eq!(drain(&mut ch, 1, 115 * MS), b"a");
        assert_eq!(ch.next_arrival(EndpointId(1)), Some(125 * MS));
        assert_eq!(drain(&mut ch, 1, 134 * MS), b"b");
        assert_eq!(drain(&mut ch, 1, 135 * MS), b"c");
        assert_eq!(ch.next_arrival(EndpointId(1)), None);
        assert_eq!(ch.tx_idle_at(EndpointId(0)), Some(130 * MS));
    }

    #[test]
    fn a_busy_transmitter_queues_bytes() {
        let params = RadioParams {
            baud: 1000,
            ..perfect()
        };
        let mut ch = Channel::new(params, 2);
        ch.send(EndpointId(0), b"ab", Duration::ZERO); // busy until 20 ms
        ch.send(EndpointId(0), b"c", 5 * MS); // starts at 20 ms, done at 30
        assert_eq!(drain(&mut ch, 1, 29 * MS), b"ab");
        assert_eq!(drain(&mut ch, 1, 30 * MS), b"c");
    }

    #[test]
    fn two_senders_interleave_by_arrival_time() {
        let params = RadioParams {
            baud: 1000,
            ..perfect()
        };
        let mut ch = Channel::new(params, 3);
        ch.send(EndpointId(0), b"ace", Duration::ZERO); // 10, 20, 30 ms
        ch.send(EndpointId(1), b"bd", 5 * MS); // 15, 25 ms
        assert_eq!(drain(&mut ch, 2, Duration::from_secs(1)), b"abcde");
    }

    #[test]
    fn total_loss_drops_everything_and_counts_lines() {
        let params = RadioParams {
            packet_loss: 1.0,
            ..perfect()
        };
        let mut ch = Channel::new(params, 3);
        ch.send(EndpointId(0), b"one\ntwo\n", Duration::ZERO);
        assert!(drain(&mut ch, 1, Duration::from_secs(1)).is_empty());
        assert!(drain(&mut ch, 2, Duration::from_secs(1)).is_empty());
        assert_eq!(ch.stats().lines_lost, 4);
    }

    #[test]
    fn lines_are_lost_whole_even_when_split_over_sends() {
        let params = RadioParams {
            packet_loss: 0.5,
            seed: 7,
            ..perfect()
        };
        let mut ch = Channel::new(params, 2);
        let mut t = Duration::ZERO;
        for _ in 0..500 {
            // each line sent in three pieces
            for piece in [&b"2cAB"[..], b"CD", b"\r\n"] {
                ch.send(EndpointId(0), piece, t);
                t += MS;
            }
        }
        let got = drain(&mut ch, 1, t + Duration::from_secs(1));
        assert_eq!(got.len() % 8, 0);
        for line in got.chunks(8) {
            assert_eq!(line, b"2cABCD\r\n");
        }
        let kept = got.len() / 8;
        assert_eq!(kept as u64 + ch.stats().lines_lost, 500);
        assert!((150..350).contains(&kept), "kept {kept} of 500");
    }

    #[test]
    fn loss_is_decided_per_receiver() {
        let params = RadioParams {
            packet_loss: 0.5,
            seed: 3,
            ..perfect()
        };
        let mut ch = Channel::new(params, 3);
        for i in 0..200u32 {
            ch.send(EndpointId(0), b"x\n", i * MS);
        }
        let a = drain(&mut ch, 1, Duration::from_secs(10));
        let b = drain(&mut ch, 2, Duration::from_secs(10));
        // Same lengths would be a coincidence; the point is independence.
        assert_ne!(a.len(), 0);
        assert_ne!(b.len(), 0);
        assert_ne!(a.len(), 400);
        assert_ne!(b.len(), 400);
        assert_ne!(a.len(), b.len());
    }

    #[test]
    fn corruption_always_changes_the_byte() {
        let params = RadioParams {
            byte_corruption: 1.0,
            ..perfect()
        };
        let mut ch = Channel::new(params, 2);
        let sent: Vec<u8> = (0..=255u8).collect();
        ch.send(EndpointId(0), &sent, Duration::ZERO);
        let got = drain(&mut ch, 1, Duration::from_secs(1));
        assert_eq!(got.len(), sent.len());
        assert!(sent.iter().zip(&got).all(|(a, b)| a != b));
        assert_eq!(ch.stats().bytes_corrupted, 256);
    }

    #[test]
    fn corruption_rate_is_roughly_as_asked() {
        let params = RadioParams {
            byte_corruption: 0.01,
            seed: 11,
            ..perfect()
        };
        let mut ch = Channel::new(params, 2);
        let sent = vec![b'A'; 100_000];
        ch.send(EndpointId(0), &sent, Duration::ZERO);
        let got = drain(&mut ch, 1, Duration::from_secs(100));
        let bad = got.iter().filter(|&&b| b != b'A').count();
        assert!((800..1200).contains(&bad), "{bad} corrupted of 100000");
    }

    fn run(seed: u64, receive_often: bool) -> Vec<u8> {
        let params = RadioParams {
            packet_loss: 0.3,
            byte_corruption: 0.05,
            seed,
            ..RadioParams::default()
        };
        let mut ch = Channel::new(params, 3);
        let mut out = Vec::new();
        for i in 0..300u32 {
            ch.send(EndpointId((i % 2) as usize), b"1cAAAA\r\n", i * MS);
            if receive_often {
                ch.receive(EndpointId(2), i * MS, &mut out);
            }
        }
        ch.receive(EndpointId(2), Duration::from_secs(5), &mut out);
        out
    }

    #[test]
    fn same_seed_same_bytes_regardless_of_receive_calls() {
        assert_eq!(run(42, false), run(42, true));
        assert_ne!(run(42, false), run(43, false));
    }

    #[test]
    fn bad_params_are_refused_or_clamped() {
        let bad = RadioParams {
            baud: 0,
            ..RadioParams::default()
        };
        assert_eq!(
            Channel::try_new(bad, 2).unwrap_err(),
            RadioParamsError::ZeroBaud
        );
        let bad = RadioParams {
            packet_loss: 1.5,
            ..RadioParams::default()
        };
        assert!(matches!(
            Channel::try_new(bad, 2),
            Err(RadioParamsError::NotAProbability {
                name: "packet_loss",
                ..
            })
        ));
        let nan = RadioParams {
            byte_corruption: f64::NAN,
            ..RadioParams::default()
        };
        assert!(Channel::try_new(nan, 2).is_err());
        assert_eq!(Channel::new(nan, 2).params().byte_corruption, 0.0);
        assert_eq!(Channel::new(bad, 2).params().packet_loss, 1.0);
        assert!(matches!(
            Channel::try_new(RadioParams::default(), 0),
            Err(RadioParamsError::NoEndpoints)
        ));
    }

    #[test]
    fn unknown_endpoints_do_not_panic() {
        let mut ch = Channel::new(RadioParams::default(), 2);
        ch.send(EndpointId(5), b"x", Duration::ZERO);
        let mut out = Vec::new();
        ch.receive(EndpointId(9), Duration::ZERO, &mut out);
        assert!(out.is_empty());
        assert_eq!(ch.stats().bad_endpoint, 2);
        assert_eq!(ch.next_arrival(EndpointId(9)), None);
    }

    #[test]
    fn channel_links_talk_through_the_channel() {
        let ch = Rc::new(RefCell::new(Channel::new(perfect(), 2)));
        let mut a = ChannelLink::new(ch.clone(), EndpointId(0));
        let mut b = ChannelLink::new(ch.clone(), EndpointId(1));
        a.write(b"hello\n", Duration::ZERO).unwrap();
        let mut buf = [0u8; 4];
        // nothing before the bytes have been transmitted
        assert_eq!(b.read(&mut buf, Duration::ZERO).unwrap(), 0);
        let later = Duration::from_millis(10);
        assert_eq!(b.read(&mut buf, later).unwrap(), 4);
        assert_eq!(&buf, b"hell");
        assert_eq!(b.read(&mut buf, later).unwrap(), 2);
        assert_eq!(&buf[..2], b"o\n");
        assert_eq!(a.read(&mut buf, later).unwrap(), 0);
    }

    #[test]
    fn a_link_off_the_channel_is_an_error() {
        let ch = Rc::new(RefCell::new(Channel::new(perfect(), 2)));
        let mut c = ChannelLink::new(ch, EndpointId(2));
        assert!(matches!(
            c.write(b"x", Duration::ZERO),
            Err(LinkError::Disconnected(_))
        ));
        let mut buf = [0u8; 1];
        assert!(c.read(&mut buf, Duration::ZERO).is_err());
    }
}
