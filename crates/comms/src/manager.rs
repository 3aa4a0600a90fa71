//! The comms manager: the computer's end of the radio protocol (spec
//! section 4, REFERENCE.md "Radio").
//!
//! - [`CommsManager::send`] frames a program for a robot, transmits it and
//!   keeps it until the robot acks it. Only the newest unacked packet per
//!   robot is ever resent: a newer program supersedes the older one, which is
//!   never sent again. Resends follow a random back-off (0.1 to 1.0 s by
//!   default, as in 2016).
//! - Acks are matched to packets by the echoed checksum.
//! - Robot-to-computer frames (targets `c`, `d`, `e`) are acked and handed
//!   to the caller as [`CommsEvent::Message`]; debug and error messages also
//!   go to the `tracing` log.
//! - Optionally (on by default) each program gets a `seq N` instruction in
//!   front, so that a firmware that honours it drops the duplicate it would
//!   otherwise execute again when an ack is lost and the packet is resent.
//!
//! Time is an input everywhere (`now`), so the manager runs in simulated
//! time in the simulator and in real time on the pitch. Call
//! [`CommsManager::poll`] often (every few ms in real time, or at least at
//! [`CommsManager::next_deadline`] in simulation).

use std::collections::VecDeque;
use std::time::Duration;

use protocol::{
    AckRepr, AddressFilter, DataRepr, DeviceId, Instruction, Kind, MAX_PROGRAM_LEN, Program,
    Receiver,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::link::{Link, LinkError};

/// How many bytes of a frame the computer's receiver accepts (the
/// receiver's maximum; robots send at most 60).
const RX_CAPACITY: usize = 255;
/// Events kept for the caller before the oldest are dropped.
const MAX_EVENTS: usize = 4096;
/// How long a checksum sent to any robot is remembered, so that a new packet
/// (with sequence numbers on) can avoid reusing it while a stale ack for it
/// may still be in flight.
const CHECKSUM_MEMORY: Duration = Duration::from_secs(3);
/// Sequence numbers tried for a checksum nobody else uses before giving up
/// (only reachable when thousands of programs are sent within
/// `CHECKSUM_MEMORY`).
const MAX_SEQ_ATTEMPTS: u32 = 64;
/// Reads per `poll` at most (256 bytes each: far more than 115200 baud
/// delivers between two polls).
const MAX_READS_PER_POLL: usize = 64;

/// Manager settings. [`Default`] gives the 2016 behaviour plus sequence
/// numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommsConfig {
    /// Shortest random back-off before a resend. Default 100 ms.
    pub resend_min: Duration,
    /// Longest random back-off before a resend. Default 1000 ms.
    pub resend_max: Duration,
    /// Prepend `seq N` to every program (beyond 2016, wire compatible).
    /// Default `true`; `false` for strict 2016 behaviour.
    pub sequence_numbers: bool,
    /// First sequence number used for each robot. Default 1. The firmware
    /// drops a program whose number equals the last one it executed, so a
    /// process that restarts while the robots keep running should start
    /// somewhere else (the CLI derives it from the clock).
    pub first_sequence: u16,
    /// Seed of the back-off RNG. Default 0.
    pub seed: u64,
}

impl Default for CommsConfig {
    fn default() -> Self {
        CommsConfig {
            resend_min: Duration::from_millis(100),
            resend_max: Duration::from_millis(1000),
            sequence_numbers: true,
            first_sequence: 1,
            seed: 0,
        }
    }
}

impl CommsConfig {
    /// Strict 2016 behaviour: no sequence instruction.
    pub fn strict_2016() -> Self {
        CommsConfig {
            sequence_numbers: false,
            ..Self::default()
        }
    }
}

/// Why a program could not be sent.
#[derive(Debug, thiserror::Error)]
pub enum CommsError {
    /// Programs go to robots (`1`, `2`) only.
    #[error("{0} is not a robot (programs go to 1 or 2)")]
    NotARobot(DeviceId),
    /// With the sequence instruction the program has 3 bytes less room.
    #[error("program is {len} bytes; at most {max} fit in one robot frame{why}")]
    ProgramTooLong {
        len: usize,
        max: usize,
        why: &'static str,
    },
    /// Encoding failed (cannot happen for a valid `Program`; reported, not
    /// panicked on).
    #[error("could not encode the packet: {0}")]
    Encode(protocol::Error),
    /// The resend back-off range is empty or inverted.
    #[error("resend back-off must satisfy 0 < min <= max, got {min:?}..{max:?}")]
    BadBackoff { min: Duration, max: Duration },
}

/// What kind of robot-to-computer message arrived (its target).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MessageKind {
    /// Target `c`: data for the computer.
    Data,
    /// Target `d`: a debug message.
    Debug,
    /// Target `e`: an error message.
    Error,
}

/// Something the caller should know about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CommsEvent {
    /// The newest program sent to `robot` was acked.
    Acked {
        robot: DeviceId,
        /// Its sequence number, if sequence numbers are on.
        sequence: Option<u16>,
        /// From the first transmission to the ack's arrival.
        round_trip: Duration,
        /// How many times it was resent before the ack came.
        resends: u32,
    },
    /// A robot sent the computer a message (it has been acked).
    Message {
        from: DeviceId,
        kind: MessageKind,
        payload: Vec<u8>,
    },
}

/// Counters. All monotonic.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CommsStats {
    /// Programs transmitted for the first time.
    pub sent: u64,
    /// Retransmissions.
    pub resent: u64,
    /// Programs acked.
    pub acked: u64,
    /// Unacked programs replaced by a newer one for the same robot.
    pub superseded: u64,
    /// Lines received that were not valid frames (bad checksum, base64,
    /// device id, too long...).
    pub malformed: u64,
    /// Valid frames addressed to a robot (another sender's traffic).
    pub not_for_us: u64,
    /// Valid acks that matched no pending packet (late, duplicate, or for a
    /// superseded packet).
    pub unmatched_acks: u64,
    /// Robot-to-computer messages received (and acked).
    pub messages: u64,
    /// Events dropped because the caller did not collect them.
    pub events_dropped: u64,
    /// Link write or read failures.
    pub link_errors: u64,
    /// Sequence numbers skipped so that a new packet's checksum differs from
    /// recently used ones (acks carry only the checksum).
    pub seq_skipped: u64,
}

/// Send-to-ack times of one robot.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RobotLatency {
    pub robot: Option<DeviceId>,
    /// Every acked program's time from first send to ack, in ack order.
    pub samples: Vec<Duration>,
}

impl RobotLatency {
    /// The `q` quantile (0..=1, nearest rank) of the samples; `None` if none.
    pub fn quantile(&self, q: f64) -> Option<Duration> {
        quantile(&self.samples, q)
    }
}

/// Nearest-rank quantile of `samples` (`q` clamped to 0..=1; NaN counts as
/// 0); `None` for no samples.
pub fn quantile(samples: &[Duration], q: f64) -> Option<Duration> {
    if samples.is_empty() {
        return None;
    }
    let q = if q.is_nan() { 0.0 } else { q.clamp(0.0, 1.0) };
    let mut v = samples.to_vec();
    v.sort_unstable();
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1])
}

#[derive(Clone, Debug)]
struct Pending {
    frame: Vec<u8>,
    checksum: [u8; 2],
    sequence: Option<u16>,
    first_sent: Duration,
    next_resend: Duration,
    resends: u32,
}

#[derive(Clone, Debug)]
struct RobotState {
    id: DeviceId,
    pending: Option<Pending>,
    next_seq: u16,
    latency: RobotLatency,
}

/// The computer's side of the radio protocol over a [`Link`].
pub struct CommsManager<L: Link> {
    link: L,
    config: CommsConfig,
    rng: ChaCha8Rng,
    robots: [RobotState; 2],
    rx: Receiver<RX_CAPACITY>,
    events: VecDeque<CommsEvent>,
    stats: CommsStats,
    recent_checksums: VecDeque<(Duration, [u8; 2])>,
    last_link_error: Option<String>,
}

impl<L: Link> CommsManager<L> {
    /// A manager talking over `link`; refuses an empty or inverted back-off.
    pub fn new(link: L, config: CommsConfig) -> Result<Self, CommsError> {
        if config.resend_min.is_zero() || config.resend_min > config.resend_max {
            return Err(CommsError::BadBackoff {
                min: config.resend_min,
                max: config.resend_max,
            });
        }
        let robot = |id| RobotState {
            id,
            pending: None,
            next_seq: config.first_sequence,
            latency: RobotLatency {
                robot: Some(id),
                samples: Vec::new(),
            },
        };
        Ok(CommsManager {
            link,
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            robots: [robot(DeviceId::ROBOT_1), robot(DeviceId::ROBOT_2)],
            rx: Receiver::new(AddressFilter::computer()),
            events: VecDeque::new(),
            stats: CommsStats::default(),
            recent_checksums: VecDeque::new(),
            last_link_error: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CommsConfig {
        &self.config
    }

    /// The link (e.g. to inspect a serial link's state).
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The link, mutably.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// Counters so far.
    pub fn stats(&self) -> &CommsStats {
        &self.stats
    }

    /// Send-to-ack times of `robot` (`None` for a non-robot id).
    pub fn latency(&self, robot: DeviceId) -> Option<&RobotLatency> {
        self.robot(robot).map(|r| &r.latency)
    }

    /// The last link error seen (kept until the next successful write).
    pub fn last_link_error(&self) -> Option<&str> {
        self.last_link_error.as_deref()
    }

    /// Whether `robot` has a program waiting for its ack.
    pub fn is_pending(&self, robot: DeviceId) -> bool {
        self.robot(robot).is_some_and(|r| r.pending.is_some())
    }

    /// How many times the pending program of `robot` has been resent.
    pub fn pending_resends(&self, robot: DeviceId) -> Option<u32> {
        self.robot(robot)?.pending.as_ref().map(|p| p.resends)
    }

    /// The wire line (with `\r\n`) of the program pending for `robot`.
    pub fn pending_frame(&self, robot: DeviceId) -> Option<&[u8]> {
        self.robot(robot)?
            .pending
            .as_ref()
            .map(|p| p.frame.as_slice())
    }

    /// The earliest time a resend is due, if any packet is pending.
    pub fn next_deadline(&self) -> Option<Duration> {
        self.robots
            .iter()
            .filter_map(|r| r.pending.as_ref().map(|p| p.next_resend))
            .min()
    }

    /// Take the events that happened since the last call.
    pub fn drain_events(&mut self) -> std::collections::vec_deque::Drain<'_, CommsEvent> {
        self.events.drain(..)
    }

    fn robot(&self, id: DeviceId) -> Option<&RobotState> {
        self.robots.iter().find(|r| r.id == id)
    }

    fn robot_index(id: DeviceId) -> Option<usize> {
        match id {
            DeviceId::ROBOT_1 => Some(0),
            DeviceId::ROBOT_2 => Some(1),
            _ => None,
        }
    }

    fn push_event(&mut self, e: CommsEvent) {
        if self.events.len() >= MAX_EVENTS {
            self.events.pop_front();
            self.stats.events_dropped += 1;
        }
        self.events.push_back(e);
    }

    fn backoff(&mut self) -> Duration {
        let (min, max) = (self.config.resend_min, self.config.resend_max);
        if min >= max {
            return min;
        }
        let span = (max - min).as_nanos() as u64;
        min + Duration::from_nanos(self.rng.random_range(0..=span))
    }

    fn write(&mut self, bytes: &[u8], now: Duration) {
        match self.link.write(bytes, now) {
            Ok(()) => self.last_link_error = None,
            Err(e) => self.link_error(&e),
        }
    }

    fn link_error(&mut self, e: &LinkError) {
        self.stats.link_errors += 1;
        let text = e.to_string();
        if self.last_link_error.as_deref() != Some(text.as_str()) {
            tracing::warn!("radio link: {text}");
        }
        self.last_link_error = Some(text);
    }

    /// Frame `program` for `robot`, transmit it at `now` and keep it until
    /// acked, replacing (superseding) any older unacked program for that
    /// robot. A link failure does not lose the program: it stays pending and
    /// is resent after the back-off (see [`CommsManager::last_link_error`]).
    pub fn send(
        &mut self,
        robot: DeviceId,
        program: &Program,
        now: Duration,
    ) -> Result<(), CommsError> {
        let idx = Self::robot_index(robot).ok_or(CommsError::NotARobot(robot))?;
        // The caller's own `seq` (if any) is replaced by ours.
        let body: &[Instruction] = match program.instructions().first() {
            Some(Instruction::Seq(_)) if self.config.sequence_numbers => {
                &program.instructions()[1..]
            }
            _ => program.instructions(),
        };
        let body_len: usize = body.iter().map(Instruction::encoded_len).sum();
        let seq_len = Instruction::Seq(0).encoded_len();
        if self.config.sequence_numbers && body_len + seq_len > MAX_PROGRAM_LEN {
            return Err(CommsError::ProgramTooLong {
                len: body_len,
                max: MAX_PROGRAM_LEN - seq_len,
                why: " together with the sequence instruction",
            });
        }
        self.forget_old_checksums(now);

        let mut bytes = [0u8; MAX_PROGRAM_LEN];
        let mut attempts = 0;
        let (frame, checksum, sequence) = loop {
            attempts += 1;
            let mut n = 0;
            let sequence = if self.config.sequence_numbers {
                let s = self.robots[idx].next_seq;
                self.robots[idx].next_seq = s.wrapping_add(1);
                n += Instruction::Seq(s)
                    .encode(&mut bytes)
                    .map_err(CommsError::Encode)?;
                Some(s)
            } else {
                None
            };
            for i in body {
                n += i
                    .encode(bytes.get_mut(n..).unwrap_or(&mut []))
                    .map_err(CommsError::Encode)?;
            }
            let repr = DataRepr {
                target: robot,
                source: DeviceId::COMPUTER,
                payload: &bytes[..n],
            };
            let mut frame = vec![0u8; repr.buffer_len()];
            repr.emit(&mut frame).map_err(CommsError::Encode)?;
            let checksum = repr.checksum();
            // Acks carry only the checksum. With sequence numbers we can
            // pick one whose checksum no other pending or recent packet has,
            // so an ack can never be credited to the wrong packet.
            let clash = self.checksum_in_use(checksum, idx);
            if !(clash && self.config.sequence_numbers) || attempts >= MAX_SEQ_ATTEMPTS {
                break (frame, checksum, sequence);
            }
            self.stats.seq_skipped += 1;
        };

        if self.robots[idx].pending.take().is_some() {
            self.stats.superseded += 1;
        }
        self.write(&frame, now);
        self.stats.sent += 1;
        self.recent_checksums.push_back((now, checksum));
        let next_resend = now + self.backoff();
        self.robots[idx].pending = Some(Pending {
            frame,
            checksum,
            sequence,
            first_sent: now,
            next_resend,
            resends: 0,
        });
        Ok(())
    }

    fn forget_old_checksums(&mut self, now: Duration) {
        while let Some(&(t, _)) = self.recent_checksums.front() {
            if now.saturating_sub(t) <= CHECKSUM_MEMORY {
                break;
            }
            self.recent_checksums.pop_front();
        }
    }

    fn checksum_in_use(&self, sum: [u8; 2], idx: usize) -> bool {
        let other_pending = self
            .robots
            .iter()
            .enumerate()
            .any(|(i, r)| i != idx && r.pending.as_ref().is_some_and(|p| p.checksum == sum));
        other_pending || self.recent_checksums.iter().any(|&(_, c)| c == sum)
    }

    /// Read what the link has, handle acks and robot messages, and resend
    /// what is due. Returns the link's read error, if any (the manager keeps
    /// working; call again later).
    pub fn poll(&mut self, now: Duration) -> Result<(), LinkError> {
        let mut result = Ok(());
        let mut buf = [0u8; 256];
        // Bounded: a link that never runs dry cannot stall the caller.
        for _ in 0..MAX_READS_PER_POLL {
            match self.link.read(&mut buf, now) {
                Ok(0) => break,
                Ok(n) => {
                    for &b in &buf[..n] {
                        self.on_byte(b, now);
                    }
                }
                Err(e) => {
                    self.link_error(&e);
                    result = Err(e);
                    break;
                }
            }
        }
        self.resend_due(now);
        result
    }

    fn resend_due(&mut self, now: Duration) {
        for idx in 0..self.robots.len() {
            let due = self.robots[idx]
                .pending
                .as_ref()
                .is_some_and(|p| p.next_resend <= now);
            if !due {
                continue;
            }
            let backoff = self.backoff();
            let Some(p) = self.robots[idx].pending.as_mut() else {
                continue;
            };
            p.resends += 1;
            p.next_resend = now + backoff;
            let frame = p.frame.clone();
            self.stats.resent += 1;
            self.write(&frame, now);
        }
    }

    fn on_byte(&mut self, byte: u8, now: Duration) {
        enum Got {
            Ack([u8; 2]),
            Message(DeviceId, DeviceId, Vec<u8>, AckRepr),
            Malformed,
            NotForUs,
        }
        let got = match self.rx.push(byte) {
            None => return,
            Some(Err(protocol::Error::NotForUs(_))) => Got::NotForUs,
            Some(Err(_)) => Got::Malformed,
            Some(Ok(p)) => match p.kind() {
                Kind::Ack => Got::Ack(p.checksum()),
                Kind::Data => {
                    let mut payload = [0u8; RX_CAPACITY];
                    match DataRepr::parse(&p, &mut payload) {
                        Ok(d) => Got::Message(d.target, d.source, d.payload.to_vec(), d.ack()),
                        Err(_) => Got::Malformed,
                    }
                }
            },
        };
        match got {
            Got::Malformed => self.stats.malformed += 1,
            Got::NotForUs => self.stats.not_for_us += 1,
            Got::Ack(sum) => self.on_ack(sum, now),
            Got::Message(target, from, payload, ack) => {
                self.write(&ack.to_bytes(), now);
                self.stats.messages += 1;
                let kind = match target {
                    DeviceId::DEBUG => MessageKind::Debug,
                    DeviceId::ERROR => MessageKind::Error,
                    _ => MessageKind::Data,
                };
                match kind {
                    MessageKind::Debug => {
                        tracing::debug!("robot {from} debug: {}", String::from_utf8_lossy(&payload))
                    }
                    MessageKind::Error => {
                        tracing::warn!("robot {from} error: {}", String::from_utf8_lossy(&payload))
                    }
                    MessageKind::Data => {}
                }
                self.push_event(CommsEvent::Message {
                    from,
                    kind,
                    payload,
                });
            }
        }
    }

    fn on_ack(&mut self, sum: [u8; 2], now: Duration) {
        let Some(idx) = self
            .robots
            .iter()
            .position(|r| r.pending.as_ref().is_some_and(|p| p.checksum == sum))
        else {
            self.stats.unmatched_acks += 1;
            return;
        };
        let Some(p) = self.robots[idx].pending.take() else {
            return;
        };
        let round_trip = now.saturating_sub(p.first_sent);
        self.stats.acked += 1;
        self.robots[idx].latency.samples.push(round_trip);
        let robot = self.robots[idx].id;
        self.push_event(CommsEvent::Acked {
            robot,
            sequence: p.sequence,
            round_trip,
            resends: p.resends,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{Packet, trim_line_end};
    use std::cell::RefCell;
    use std::rc::Rc;

    type Log = Rc<RefCell<Vec<(Duration, Vec<u8>)>>>;

    /// A link that records writes and plays back scripted input.
    #[derive(Clone, Default)]
    struct Script {
        written: Log,
        input: Rc<RefCell<VecDeque<u8>>>,
        fail_writes: Rc<RefCell<bool>>,
        fail_reads: Rc<RefCell<bool>>,
    }

    impl Link for Script {
        fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError> {
            if *self.fail_writes.borrow() {
                return Err(LinkError::Disconnected("unplugged".into()));
            }
            self.written.borrow_mut().push((now, bytes.to_vec()));
            Ok(())
        }
        fn read(&mut self, buf: &mut [u8], _now: Duration) -> Result<usize, LinkError> {
            if *self.fail_reads.borrow() {
                return Err(LinkError::Io(std::io::Error::other("read failed")));
            }
            let mut input = self.input.borrow_mut();
            let n = buf.len().min(input.len());
            for (slot, b) in buf.iter_mut().zip(input.drain(..n)) {
                *slot = b;
            }
            Ok(n)
        }
    }

    impl Script {
        fn frames(&self) -> Vec<Vec<u8>> {
            self.written
                .borrow()
                .iter()
                .map(|(_, f)| f.clone())
                .collect()
        }
        fn feed(&self, bytes: &[u8]) {
            self.input.borrow_mut().extend(bytes.iter().copied());
        }
    }

    const MS: Duration = Duration::from_millis(1);

    fn prog(items: &[Instruction]) -> Program {
        Program::from_instructions(items).unwrap()
    }

    fn payload_of(frame: &[u8]) -> Vec<u8> {
        let p = Packet::new_checked(trim_line_end(frame)).unwrap();
        let mut buf = [0u8; 64];
        p.decode_payload(&mut buf).unwrap().to_vec()
    }

    fn ack_for(frame: &[u8]) -> Vec<u8> {
        let p = Packet::new_checked(trim_line_end(frame)).unwrap();
        AckRepr::for_packet(&p).unwrap().to_bytes().to_vec()
    }

    fn manager(config: CommsConfig) -> (CommsManager<Script>, Script) {
        let link = Script::default();
        (CommsManager::new(link.clone(), config).unwrap(), link)
    }

    #[test]
    fn strict_2016_frames_the_program_as_is() {
        let (mut m, link) = manager(CommsConfig::strict_2016());
        m.send(DeviceId::ROBOT_2, &prog(&[Instruction::Spin(900)]), MS)
            .unwrap();
        assert_eq!(link.frames(), vec![b"2cA4QDmn\r\n".to_vec()]);
        assert!(m.is_pending(DeviceId::ROBOT_2));
        assert_eq!(m.stats().sent, 1);
    }

    #[test]
    fn sequence_numbers_prefix_each_program() {
        let (mut m, link) = manager(CommsConfig::default());
        let p = prog(&[Instruction::Move(300)]);
        m.send(DeviceId::ROBOT_1, &p, MS).unwrap();
        m.send(DeviceId::ROBOT_1, &p, 2 * MS).unwrap();
        let f = link.frames();
        let a = Program::decode(&payload_of(&f[0])).unwrap();
        let b = Program::decode(&payload_of(&f[1])).unwrap();
        assert_eq!(
            a.instructions(),
            &[Instruction::Seq(1), Instruction::Move(300)]
        );
        assert_eq!(a.sequence(), Some(1));
        assert!(b.sequence().unwrap() > 1);
        assert_eq!(&b.instructions()[1..], &[Instruction::Move(300)]);
        let (mut m, link) = manager(CommsConfig {
            first_sequence: 40000,
            ..CommsConfig::default()
        });
        m.send(DeviceId::ROBOT_2, &p, MS).unwrap();
        let c = Program::decode(&payload_of(&link.frames()[0])).unwrap();
        assert_eq!(c.sequence(), Some(40000));
    }

    #[test]
    fn acks_are_matched_by_checksum_and_timed() {
        let (mut m, link) = manager(CommsConfig::default());
        m.send(DeviceId::ROBOT_1, &prog(&[Instruction::Kick(200)]), 10 * MS)
            .unwrap();
        m.send(DeviceId::ROBOT_2, &prog(&[Instruction::Move(5)]), 10 * MS)
            .unwrap();
        let f = link.frames();
        // An ack with some other checksum matches nothing.
        link.feed(b"c$zz\r\n");
        m.poll(20 * MS).unwrap();
        assert_eq!(m.stats().unmatched_acks, 1);
        link.feed(&ack_for(&f[1]));
        m.poll(25 * MS).unwrap();
        assert!(m.is_pending(DeviceId::ROBOT_1));
        assert!(!m.is_pending(DeviceId::ROBOT_2));
        let ev: Vec<_> = m.drain_events().collect();
        assert_eq!(
            ev,
            vec![CommsEvent::Acked {
                robot: DeviceId::ROBOT_2,
                sequence: Some(1),
                round_trip: 15 * MS,
                resends: 0
            }]
        );
        assert_eq!(m.latency(DeviceId::ROBOT_2).unwrap().samples, vec![15 * MS]);
        // A second copy of the same ack is unmatched now.
        link.feed(&ack_for(&f[1]));
        m.poll(26 * MS).unwrap();
        assert_eq!(m.stats().unmatched_acks, 2);
        assert_eq!(m.stats().acked, 1);
    }

    #[test]
    fn resends_after_backoff_until_acked() {
        let config = CommsConfig {
            resend_min: 100 * MS,
            resend_max: 1000 * MS,
            ..CommsConfig::default()
        };
        let (mut m, link) = manager(config);
        m.send(
            DeviceId::ROBOT_1,
            &prog(&[Instruction::Wait(1)]),
            Duration::ZERO,
        )
        .unwrap();
        let first = m.next_deadline().unwrap();
        assert!((100 * MS..=1000 * MS).contains(&first), "{first:?}");
        m.poll(first - MS).unwrap();
        assert_eq!(link.frames().len(), 1);
        m.poll(first).unwrap();
        assert_eq!(link.frames().len(), 2);
        assert_eq!(link.frames()[0], link.frames()[1]);
        let second = m.next_deadline().unwrap();
        assert!((first + 100 * MS..=first + 1000 * MS).contains(&second));
        // Back-offs are random: over many resends they spread over the range.
        let mut t = second;
        let mut gaps = Vec::new();
        for _ in 0..200 {
            m.poll(t).unwrap();
            let next = m.next_deadline().unwrap();
            gaps.push(next - t);
            t = next;
        }
        let lo = gaps.iter().min().unwrap();
        let hi = gaps.iter().max().unwrap();
        assert!(*lo >= 100 * MS && *lo < 200 * MS, "{lo:?}");
        assert!(*hi <= 1000 * MS && *hi > 900 * MS, "{hi:?}");
        // one resend at `first`, then one per loop iteration
        assert_eq!(m.stats().resent, 201);
        link.feed(&ack_for(&link.frames()[0]));
        m.poll(t + MS).unwrap();
        assert_eq!(m.next_deadline(), None);
        let ev: Vec<_> = m.drain_events().collect();
        assert!(matches!(ev[0], CommsEvent::Acked { resends: 201, .. }));
    }

    #[test]
    fn a_newer_program_supersedes_the_older_which_is_never_resent() {
        let (mut m, link) = manager(CommsConfig::strict_2016());
        m.send(
            DeviceId::ROBOT_1,
            &prog(&[Instruction::Move(1)]),
            Duration::ZERO,
        )
        .unwrap();
        m.send(DeviceId::ROBOT_1, &prog(&[Instruction::Move(2)]), MS)
            .unwrap();
        assert_eq!(m.stats().superseded, 1);
        let old = link.frames()[0].clone();
        let new = link.frames()[1].clone();
        for s in 1..20 {
            m.poll(Duration::from_secs(s)).unwrap();
        }
        let resent = &link.frames()[2..];
        assert!(!resent.is_empty());
        assert!(resent.iter().all(|f| *f == new));
        // An ack of the superseded packet does not ack the new one.
        link.feed(&ack_for(&old));
        m.poll(Duration::from_secs(30)).unwrap();
        assert!(m.is_pending(DeviceId::ROBOT_1));
        assert_eq!(m.stats().unmatched_acks, 1);
    }

    #[test]
    fn robot_messages_are_acked_and_handed_over() {
        let (mut m, link) = manager(CommsConfig::default());
        let mut line = [0u8; 64];
        for (target, text) in [
            (DeviceId::ERROR, &b"queue full"[..]),
            (DeviceId::DEBUG, b"hi"),
            (DeviceId::COMPUTER, b"\x01\x02"),
        ] {
            let repr = DataRepr {
                target,
                source: DeviceId::ROBOT_2,
                payload: text,
            };
            let n = repr.emit(&mut line).unwrap();
            link.feed(&line[..n]);
        }
        link.feed(b"2cgarbage\r\n1c\r\n");
        m.poll(MS).unwrap();
        let written = link.frames();
        assert_eq!(written.len(), 3);
        for w in &written {
            assert!(w.starts_with(b"2$"), "{w:?}");
        }
        let ev: Vec<_> = m.drain_events().collect();
        assert_eq!(ev.len(), 3);
        assert_eq!(
            ev[0],
            CommsEvent::Message {
                from: DeviceId::ROBOT_2,
                kind: MessageKind::Error,
                payload: b"queue full".to_vec()
            }
        );
        assert!(matches!(
            ev[1],
            CommsEvent::Message {
                kind: MessageKind::Debug,
                ..
            }
        ));
        assert!(matches!(
            ev[2],
            CommsEvent::Message {
                kind: MessageKind::Data,
                ..
            }
        ));
        assert_eq!(m.stats().messages, 3);
        // "2cgarbage" is for a robot: bad checksum first -> malformed.
        assert_eq!(m.stats().malformed, 2);
    }

    #[test]
    fn bad_input_is_a_clear_error() {
        let (mut m, _) = manager(CommsConfig::default());
        let e = m.send(DeviceId::COMPUTER, &Program::new(), MS).unwrap_err();
        assert_eq!(e.to_string(), "c is not a robot (programs go to 1 or 2)");
        // 13 moves = 39 bytes: fits alone, not with the 3-byte seq.
        let long = prog(&[Instruction::Move(1); 13]);
        let e = m.send(DeviceId::ROBOT_1, &long, MS).unwrap_err();
        assert!(matches!(
            e,
            CommsError::ProgramTooLong {
                len: 39,
                max: 37,
                ..
            }
        ));
        let (mut strict, _) = manager(CommsConfig::strict_2016());
        strict.send(DeviceId::ROBOT_1, &long, MS).unwrap();
        let bad = CommsConfig {
            resend_min: 2 * MS,
            resend_max: MS,
            ..CommsConfig::default()
        };
        assert!(CommsManager::new(Script::default(), bad).is_err());
    }

    #[test]
    fn a_failed_write_keeps_the_program_pending() {
        let (mut m, link) = manager(CommsConfig::default());
        *link.fail_writes.borrow_mut() = true;
        m.send(DeviceId::ROBOT_1, &prog(&[Instruction::Wait(5)]), MS)
            .unwrap();
        assert!(m.last_link_error().unwrap().contains("unplugged"));
        assert!(m.is_pending(DeviceId::ROBOT_1));
        *link.fail_writes.borrow_mut() = false;
        m.poll(Duration::from_secs(2)).unwrap();
        assert_eq!(link.frames().len(), 1);
        assert_eq!(m.last_link_error(), None);
        assert_eq!(m.stats().link_errors, 1);
    }

    #[test]
    fn a_failed_read_is_returned_and_resends_go_on() {
        let (mut m, link) = manager(CommsConfig::default());
        m.send(DeviceId::ROBOT_2, &prog(&[Instruction::Wait(5)]), MS)
            .unwrap();
        *link.fail_reads.borrow_mut() = true;
        let e = m.poll(Duration::from_secs(2)).unwrap_err();
        assert!(matches!(e, LinkError::Io(_)), "{e}");
        assert_eq!(m.stats().link_errors, 1);
        // The resend still went out.
        assert_eq!(link.frames().len(), 2);
    }

    #[test]
    fn sequence_numbers_avoid_checksum_clashes() {
        // Random programs to both robots, 100 a second: among 300 random
        // 12-bit checksums some would repeat (birthday), but with sequence
        // numbers no two packets sent within 3 s share a checksum.
        let (mut m, link) = manager(CommsConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for i in 0..1000u32 {
            let robot = if i % 2 == 0 {
                DeviceId::ROBOT_1
            } else {
                DeviceId::ROBOT_2
            };
            let p = prog(&[
                Instruction::Move(rng.random()),
                Instruction::Spin(rng.random()),
            ]);
            m.send(robot, &p, i * 10 * MS).unwrap();
        }
        let sums: Vec<[u8; 2]> = link
            .frames()
            .iter()
            .map(|f| Packet::new_checked(trim_line_end(f)).unwrap().checksum())
            .collect();
        // Any 300 consecutive sends (3 s) have distinct checksums.
        for w in sums.windows(300) {
            let mut v = w.to_vec();
            v.sort_unstable();
            v.dedup();
            assert_eq!(v.len(), 300);
        }
        assert!(m.stats().seq_skipped > 0);
    }

    #[test]
    fn quantiles_use_nearest_rank() {
        let v: Vec<Duration> = (1..=100).map(|i| i * MS).collect();
        assert_eq!(quantile(&v, 0.5), Some(50 * MS));
        assert_eq!(quantile(&v, 0.99), Some(99 * MS));
        assert_eq!(quantile(&v, 1.0), Some(100 * MS));
        assert_eq!(quantile(&v, 0.0), Some(MS));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
