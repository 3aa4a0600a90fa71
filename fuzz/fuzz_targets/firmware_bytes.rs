//! Arbitrary bytes (with a poll after each) into the whole firmware core on
//! the model robot: never panics, the queue stays within capacity.
#![no_main]

use firmware::model::{ModelParams, ModelRobot};
use firmware::{Config, Firmware, QUEUE_CAPACITY};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut fw = Firmware::new(Config::new(b'2'));
    let mut robot = ModelRobot::new(ModelParams::default());
    let mut now = 0u32;
    for &b in data {
        fw.on_byte(b, now, &mut robot);
        // Time jumps by the byte's low bits so long commands can end too.
        now = now.wrapping_add(u32::from(b & 0x0f) * 37);
        robot.advance(1);
        fw.poll(now, &mut robot);
        assert!(fw.queue().len() <= QUEUE_CAPACITY);
    }
});
