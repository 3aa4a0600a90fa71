//! Whatever the radio delivers, the core never panics and keeps its queue
//! within capacity.

use firmware::model::{ModelParams, ModelRobot};
use firmware::{Config, Firmware, QUEUE_CAPACITY};
use proptest::prelude::*;
use protocol::{DataRepr, DeviceId};

proptest! {
    #[test]
    fn random_programs_and_timing_never_panic(
        packets in prop::collection::vec(
            (prop::collection::vec(any::<u8>(), 0..=40), 0u32..500),
            1..20,
        ),
        noise in prop::collection::vec(any::<u8>(), 0..100),
    ) {
        let mut fw = Firmware::new(Config::new(b'2'));
        let mut robot = ModelRobot::new(ModelParams::default());
        let mut now = 0u32;
        for &b in &noise {
            fw.on_byte(b, now, &mut robot);
        }
        fw.on_byte(b'\n', now, &mut robot);
        let mut acks = 0;
        for (payload, gap) in &packets {
            let mut line = [0u8; 64];
            let n = DataRepr { target: DeviceId::ROBOT_2, source: DeviceId::COMPUTER, payload }
                .emit(&mut line)
                .unwrap();
            robot.clear_serial();
            for &b in &line[..n] {
                fw.on_byte(b, now, &mut robot);
            }
            // Every valid packet is acked, whatever its program.
            if robot.serial().starts_with(b"c$") {
                acks += 1;
            }
            for _ in 0..*gap {
                now += 1;
                robot.advance(1);
                fw.poll(now, &mut robot);
                prop_assert!(fw.queue().len() <= QUEUE_CAPACITY);
            }
        }
        prop_assert_eq!(acks, packets.len());
    }
}
