//! Prints the reliability figures of issue 5: over the simulated radio with
//! 30 % packet loss and 1 % byte corruption, N programs (default 10000) sent
//! to two robots running the real firmware on one channel, with and without
//! the sequence instruction.
//!
//! `cargo run --release -p comms --example reliability [N] [SEED]`

#[path = "../tests/support/reliability.rs"]
mod reliability;

use std::time::Duration;

use comms::quantile;
use reliability::{Scenario, run};

fn ms(d: Option<Duration>) -> String {
    d.map(|d| format!("{:.1} ms", d.as_secs_f64() * 1000.0))
        .unwrap_or_else(|| "-".into())
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u32 = args.next().and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2016);
    for seq in [true, false] {
        let mut s = Scenario::bar(n, seq);
        s.seed = seed;
        let wall = std::time::Instant::now();
        let o = run(&s);
        let wall = wall.elapsed();
        println!(
            "sequence numbers {}: {} programs (robot 1: {}, robot 2: {}), seed {seed}, gaps {:?}..{:?}",
            if seq { "on " } else { "off" },
            n,
            o.sent[0],
            o.sent[1],
            s.gap_min,
            s.gap_max
        );
        println!(
            "  send-to-ack over {} acked programs: p50 {}, p99 {}, max {}",
            o.latencies.len(),
            ms(quantile(&o.latencies, 0.5)),
            ms(quantile(&o.latencies, 0.99)),
            ms(quantile(&o.latencies, 1.0)),
        );
        println!(
            "  executed twice (lost ack, resent): {} + {}; duplicates dropped by firmware: {} + {}",
            o.executed_twice[0],
            o.executed_twice[1],
            o.firmware_duplicates_dropped[0],
            o.firmware_duplicates_dropped[1]
        );
        println!(
            "  distinct programs executed: {} + {}; newest program last on each robot: {:?}; wrong robot: {}; corrupted executed: {}; corrupted frames that passed the checksum: {}",
            o.executed[0],
            o.executed[1],
            o.newest_last,
            o.wrong_robot,
            o.corrupted_executed,
            o.corrupted_accepted
        );
        let st = &o.stats;
        println!(
            "  manager: sent {}, resent {}, acked {}, superseded {}, malformed received {}, unmatched acks {}, seq skipped {}",
            st.sent,
            st.resent,
            st.acked,
            st.superseded,
            st.malformed,
            st.unmatched_acks,
            st.seq_skipped
        );
        println!(
            "  simulated {:.0} s in {:.2} s wall",
            o.sim_time.as_secs_f64(),
            wall.as_secs_f64()
        );
    }
}
