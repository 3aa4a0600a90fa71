//! Arbitrary radio bytes into the robot's receiver: it must never panic,
//! everything it hands out must re-check, be at most 59 bytes (a 60-byte
//! line counting its '\n', which may come without '\r') and decode into a
//! `MAX_FRAME_PAYLOAD_LEN` buffer, and after the garbage plus a newline a
//! valid frame must come through.
#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::{AddressFilter, DataRepr, DeviceId, MAX_FRAME_PAYLOAD_LEN, Packet, Receiver};

fuzz_target!(|data: &[u8]| {
    let mut rx = Receiver::<60>::new(AddressFilter::any());
    for &b in data {
        if let Some(Ok(p)) = rx.push(b) {
            let mut out = [0u8; MAX_FRAME_PAYLOAD_LEN];
            assert!(p.decode_payload(&mut out).is_ok());
            let bytes = p.into_inner();
            assert!(bytes.len() <= Receiver::<60>::max_frame_len());
            assert!(bytes.len() <= 59);
            assert!(Packet::new_checked(bytes).is_ok());
        }
    }
    let _ = rx.push(b'\n');
    let payload = [0x03, 0x84, 0x03];
    let mut line = [0u8; 16];
    let n = DataRepr {
        target: DeviceId::ROBOT_2,
        source: DeviceId::COMPUTER,
        payload: &payload,
    }
    .emit(&mut line)
    .unwrap();
    let mut got = 0;
    for &b in &line[..n] {
        if let Some(r) = rx.push(b) {
            let p = r.expect("valid frame after resync");
            let mut out = [0u8; 8];
            assert_eq!(p.decode_payload(&mut out).unwrap(), &payload);
            got += 1;
        }
    }
    assert_eq!(got, 1);
});
