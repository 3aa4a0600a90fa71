//! Arbitrary bytes as a program: decoding must never panic, and whatever
//! decodes must encode back to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::{Instructions, MAX_PROGRAM_LEN, Program};

fuzz_target!(|data: &[u8]| {
    // The iterator has no length limit: exercise it on everything.
    for item in Instructions::new(data) {
        let _ = item;
    }
    match Program::decode(data) {
        Ok(p) => {
            let mut out = [0u8; MAX_PROGRAM_LEN];
            let n = p.encode(&mut out).unwrap();
            assert_eq!(&out[..n], data);
        }
        Err(_) => {}
    }
});
