//! Property tests: untrusted bytes and odd parameters never panic, and the
//! simulated radio never invents bytes.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use comms::{
    Channel, ChannelLink, CommsConfig, CommsManager, EndpointId, Link, LinkError, RadioParams,
    StickConfig, StickSetup,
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
    fn stick_setup_survives_random_replies(
        replies in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..30), 0..30),
    ) {
        let input = Rc::new(RefCell::new(VecDeque::new()));
        let mut link = Feed(input.clone());
        let cfg = StickConfig { guard_silence: Duration::ZERO, ..StickConfig::new(60) };
        let mut setup = StickSetup::new(cfg).unwrap();
        let mut t = Duration::ZERO;
        for r in replies {
            input.borrow_mut().extend(r);
            t += Duration::from_millis(300);
            if setup.poll(&mut link, t).is_err() {
                break;
            }
        }
    }
}
