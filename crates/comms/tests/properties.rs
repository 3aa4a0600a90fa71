//! Property tests: untrusted bytes and odd parameters never panic, the
//! simulated radio never invents bytes, and the stick set-up ends done or
//! failed in a way that the replies it was given explain.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use comms::stick::Progress;
use comms::{
    Channel, ChannelLink, CommsConfig, CommsManager, EndpointId, Link, LinkError, RadioParams,
    SetupError, StickConfig, StickSetup,
};
use proptest::prelude::*;
use protocol::{DeviceId, Instruction, Program};

/// Plays back bytes; swallows writes.
#[derive(Default)]
struct Feed(Rc<RefCell<VecDeque<u8>>>);

impl Link for Feed {
    fn write(&mut self, _bytes: &[u8], _now: Duration) -> Result<(), LinkError> {
        Ok(())
    }
    fn read(&mut self, buf: &mut [u8], _now: Duration) -> Result<usize, LinkError> {
        let mut q = self.0.borrow_mut();
        let n = buf.len().min(q.len());
        for (slot, b) in buf.iter_mut().zip(q.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

proptest! {
    #[test]
    fn manager_survives_random_input(
        chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..80), 0..20),
        seq in any::<bool>(),
    ) {
        let input = Rc::new(RefCell::new(VecDeque::new()));
        let config = CommsConfig { sequence_numbers: seq, ..CommsConfig::default() };
        let mut m = CommsManager::new(Feed(input.clone()), config).unwrap();
        let p = Program::from_instructions(&[Instruction::Move(1)]).unwrap();
        m.send(DeviceId::ROBOT_1, &p, Duration::ZERO).unwrap();
        let mut t = Duration::ZERO;
        for c in chunks {
            input.borrow_mut().extend(c);
            t += Duration::from_millis(37);
            m.poll(t).unwrap();
            let _ = m.drain_events().count();
        }
        let s = m.stats();
        prop_assert!(s.acked <= 1);
        prop_assert_eq!(s.sent, 1);
    }

    #[test]
    fn channel_never_invents_bytes(
        loss in 0.0f64..=1.0,
        corruption in 0.0f64..=1.0,
        baud in 1u32..1_000_000,
        seed in any::<u64>(),
        sends in proptest::collection::vec((0usize..4, proptest::collection::vec(any::<u8>(), 0..40), 0u64..50), 0..30),
    ) {
        let params = RadioParams { baud, packet_loss: loss, byte_corruption: corruption, seed, ..RadioParams::default() };
        let ch = Rc::new(RefCell::new(Channel::new(params, 3)));
        let mut links: Vec<ChannelLink> = (0..3).map(|i| ChannelLink::new(ch.clone(), EndpointId(i))).collect();
        let mut t = Duration::ZERO;
        let mut sent = 0usize;
        for (from, bytes, dt) in sends {
            t += Duration::from_millis(dt);
            if from < 3 {
                links[from].write(&bytes, t).unwrap();
                sent += bytes.len();
            } else {
                // an endpoint that does not exist: ignored, never a panic
                ch.borrow_mut().send(EndpointId(from), &bytes, t);
            }
        }
        let end = t + Duration::from_secs(1_000);
        let mut got = 0usize;
        let mut buf = [0u8; 64];
        for l in &mut links {
            loop {
                let n = l.read(&mut buf, end).unwrap();
                if n == 0 { break; }
                got += n;
            }
        }
        // each byte reaches at most the two other endpoints
        prop_assert!(got <= 2 * sent);
        prop_assert_eq!(got as u64, ch.borrow().stats().bytes_delivered);
    }

    #[test]
    fn stick_setup_ends_in_a_state_its_input_explains(
        replies in proptest::collection::vec(reply(), 0..30),
    ) {
        let input = Rc::new(RefCell::new(VecDeque::new()));
        let written = Rc::new(RefCell::new(Vec::new()));
        let mut link = Recorder { input: input.clone(), written: written.clone() };
        let cfg = StickConfig { guard_silence: Duration::ZERO, ..StickConfig::new(60) };
        let expected: Vec<Vec<u8>> = cfg
            .commands()
            .into_iter()
            .enumerate()
            .map(|(i, c)| if i == 0 { c.into_bytes() } else { format!("{c}\r").into_bytes() })
            .collect();
        let timeout = cfg.reply_timeout;
        let mut setup = StickSetup::new(cfg).unwrap();
        let mut t = Duration::ZERO;
        let mut outcome = None;
        // The first poll discards what is already there (the guard silence).
        let heard: Vec<u8> = replies.iter().skip(1).flatten().copied().collect();
        for r in &replies {
            input.borrow_mut().extend(r);
            t += Duration::from_millis(300);
            match setup.poll(&mut link, t) {
                Ok(Progress::Pending { .. }) => {}
                other => {
                    outcome = Some(other);
                    break;
                }
            }
        }
        // Without more input it must come to an end: each poll a reply
        // time-out apart either times the command out or takes an OK still
        // queued and sends the next of the 9 commands.
        let outcome = match outcome {
            Some(o) => o,
            None => {
                let mut last = Ok(Progress::Pending { next: t });
                for _ in 0..=expected.len() + 1 {
                    last = setup.poll(&mut link, t);
                    if !matches!(last, Ok(Progress::Pending { .. })) {
                        break;
                    }
                    t += timeout;
                }
                last
            }
        };
        let written = written.borrow();
        // What it sent is the command sequence, in order, as far as it got.
        prop_assert!(!written.is_empty(), "the guard is always sent");
        prop_assert!(written.len() <= expected.len());
        prop_assert_eq!(&written[..], &expected[..written.len()]);
        let oks = heard.windows(2).filter(|w| w == b"OK").count();
        match &outcome {
            Ok(Progress::Done) => {
                prop_assert_eq!(written.len(), expected.len());
                prop_assert!(oks >= expected.len(), "done on {oks} OKs");
                prop_assert_eq!(setup.poll(&mut link, t + timeout).ok(), Some(Progress::Done));
            }
            Ok(Progress::Pending { .. }) => prop_assert!(false, "still pending after the time-out"),
            Err(SetupError::Refused { reply, .. }) => {
                prop_assert!(reply.starts_with("ERR"));
                prop_assert!(heard.windows(3).any(|w| w == b"ERR"));
            }
            Err(SetupError::NoAnswer { command, .. }) => {
                // Stuck at the last command sent, each earlier one answered.
                let last = String::from_utf8_lossy(&expected[written.len() - 1]).trim_end().to_string();
                let last = if last.starts_with("ATEK") { "ATEK<key>".to_string() } else { last };
                prop_assert_eq!(command, &last);
                prop_assert!(oks >= written.len() - 1);
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
        if outcome.is_err() {
            // A failed set-up stays failed.
            prop_assert!(setup.poll(&mut link, t + timeout).is_err());
        }
    }
}

/// One chunk of what a stick might say: mostly OK, sometimes an error or
/// noise (which may hold line ends of its own).
fn reply() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        6 => Just(b"OK\r".to_vec()),
        2 => Just(b"\r\n OK \n".to_vec()),
        1 => Just(b"ERR 3\r".to_vec()),
        3 => proptest::collection::vec(any::<u8>(), 0..30),
    ]
}

/// Plays back bytes and records every write.
struct Recorder {
    input: Rc<RefCell<VecDeque<u8>>>,
    written: Rc<RefCell<Vec<Vec<u8>>>>,
}

impl Link for Recorder {
    fn write(&mut self, bytes: &[u8], _now: Duration) -> Result<(), LinkError> {
        self.written.borrow_mut().push(bytes.to_vec());
        Ok(())
    }
    fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError> {
        Feed(self.input.clone()).read(buf, now)
    }
}
