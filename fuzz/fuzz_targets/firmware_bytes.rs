//! Arbitrary bytes (with a poll after each) into the whole firmware core on
//! the model robot: never panics, never refuses a frame with error code 04
//! (every frame the receiver hands out must decode), and every error frame
//! it writes is a valid frame to `e` with a three-byte payload.
#![no_main]

use firmware::model::{ModelParams, ModelRobot};
use firmware::{Config, Firmware, error_code};
use libfuzzer_sys::fuzz_target;
use protocol::{DeviceId, Packet, trim_line_end};

fuzz_target!(|data: &[u8]| {
    let mut fw = Firmware::new(Config::new(b'2'));
    let mut robot = ModelRobot::new(ModelParams::default());
    let mut now = 0u32;
    for &b in data {
        robot.clear_serial();
        fw.on_byte(b, now, &mut robot);
        for line in robot.serial().split(|&c| c == b'\n') {
            if line.first() == Some(&b'e') {
                let p = Packet::new_checked(trim_line_end(line)).expect("valid error frame");
                assert_eq!(p.source(), Some(DeviceId::ROBOT_2));
                let mut out = [0u8; 8];
                let payload = p.decode_payload(&mut out).expect("decodes");
                assert_eq!(payload.len(), 3);
                assert_ne!(payload[0], error_code::BAD_PAYLOAD);
            }
        }
        // Time jumps by the byte's low bits so long commands can end too.
        now = now.wrapping_add(u32::from(b & 0x0f) * 37);
        robot.advance(1);
        fw.poll(now, &mut robot);
    }
});
