//! Whatever the radio delivers, the core never panics, accounts for every
//! valid packet (run, refused with an error frame that names the problem, or
//! dropped as a resend), and leaves every actuator off when it has nothing
//! left to do.

use firmware::compile::expansion_len;
use firmware::model::{ModelParams, ModelRobot};
use firmware::{Config, Firmware, GrabberMotion, QUEUE_CAPACITY, error_code};
use proptest::prelude::*;
use protocol::{
    DataRepr, DeviceId, Error, Instruction, Instructions, MAX_FRAME_PAYLOAD_LEN, Packet,
    trim_line_end,
};

/// The payloads of the error frames (target `e`) in `serial`.
fn error_frames(serial: &[u8]) -> Vec<Vec<u8>> {
    serial
        .split(|&b| b == b'\n')
        .filter(|l| l.first() == Some(&b'e'))
        .map(|l| {
            let p = Packet::new_checked(trim_line_end(l)).expect("error frames are valid");
            let mut out = [0u8; 8];
            p.decode_payload(&mut out).unwrap().to_vec()
        })
        .collect()
}

/// Random payloads, mostly made of real instructions so that programs run
/// (and fill the queue) rather than only being refused.
fn payload() -> impl Strategy<Value = Vec<u8>> {
    let op = prop::sample::select(vec![0x00u8, 0x01, 0x02, 0x03, 0x04, 0x06, 0x07, 0x09, 0x0e]);
    let instr = (op, any::<[u8; 2]>(), 0u8..20).prop_map(|(op, arg, noise)| {
        if noise == 0 {
            // A byte that may be no opcode at all.
            vec![arg[0]]
        } else {
            let len = match op {
                0x06 | 0x07 => 0,
                0x09 => 1,
                // Short times and distances, so that programs end in the test.
                _ => 2,
            };
            let mut v = vec![op];
            v.extend(&[arg[0] % 120, 0][..len]);
            v
        }
    });
    prop::collection::vec(instr, 0..20).prop_map(|parts| {
        let mut v: Vec<u8> = parts.concat();
        v.truncate(MAX_FRAME_PAYLOAD_LEN);
        v
    })
}

proptest! {
    #[test]
    fn every_valid_packet_is_run_or_refused_with_its_reason(
        packets in prop::collection::vec((payload(), any::<bool>(), 0u32..400), 1..20),
        noise in prop::collection::vec(any::<u8>(), 0..100),
    ) {
        let mut fw = Firmware::new(Config::new(b'2'));
        let mut robot = ModelRobot::new(ModelParams::default());
        let mut now = 0u32;
        for &b in &noise {
            fw.on_byte(b, now, &mut robot);
        }
        fw.on_byte(b'\n', now, &mut robot);
        for (payload, bare_newline, gap) in &packets {
            let mut line = [0u8; 80];
            let mut n = DataRepr { target: DeviceId::ROBOT_2, source: DeviceId::COMPUTER, payload }
                .emit(&mut line)
                .unwrap();
            // A 41-byte payload fits the 60 bytes only with a bare '\n'.
            if *bare_newline || payload.len() > protocol::MAX_PROGRAM_LEN {
                line[n - 2] = b'\n';
                n -= 1;
            }
            prop_assert!(n <= 60);
            robot.clear_serial();
            let before = *fw.stats();
            let keep = fw.queue().first_interruptible();
            for &b in &line[..n] {
                fw.on_byte(b, now, &mut robot);
            }
            // Acked, whatever the program.
            prop_assert!(robot.serial().starts_with(b"c$"));
            let after = *fw.stats();
            let (ran, refused, dup) = (
                after.programs - before.programs,
                after.refused - before.refused,
                after.duplicates - before.duplicates,
            );
            prop_assert_eq!(ran + refused + dup, 1, "one outcome per packet");
            let decoded: Vec<Result<Instruction, Error>> = Instructions::new(payload).collect();
            let first_error = decoded.iter().find_map(|r| r.err());
            let needed: usize = decoded.iter().flatten().map(|&i| expansion_len(i)).sum();
            let errors = error_frames(robot.serial());
            if refused == 1 {
                prop_assert_eq!(errors.len(), 1);
                let e = &errors[0];
                match first_error {
                    Some(Error::UnknownOpcode { offset, opcode }) => {
                        prop_assert_eq!(e, &vec![error_code::UNKNOWN_OPCODE, offset, opcode]);
                    }
                    Some(Error::TruncatedArgument { offset, opcode }) => {
                        prop_assert_eq!(e, &vec![error_code::TRUNCATED_ARGUMENT, offset, opcode]);
                    }
                    Some(other) => prop_assert!(false, "unexpected decode error {other:?}"),
                    None => {
                        let free = QUEUE_CAPACITY - keep;
                        prop_assert!(needed > free);
                        prop_assert_eq!(
                            e,
                            &vec![error_code::QUEUE_FULL, needed.min(255) as u8, free as u8]
                        );
                    }
                }
            } else {
                prop_assert!(errors.is_empty(), "no error frame for a program that ran");
                prop_assert_eq!(first_error, None);
                if ran == 1 {
                    // The new program replaced everything interruptible; some
                    // commands may have ended at once (speed, wait 0).
                    prop_assert!(fw.queue().len() <= keep + needed);
                }
            }
            for _ in 0..*gap {
                now += 1;
                robot.advance(1);
                fw.poll(now, &mut robot);
                if fw.queue().is_empty() {
                    prop_assert!(!robot.kicker(), "kicker on with nothing queued");
                    prop_assert_eq!(robot.grabbers(), GrabberMotion::Stop);
                    prop_assert!(robot.braking() || robot.motors() == [0, 0]);
                }
            }
        }
    }
}
