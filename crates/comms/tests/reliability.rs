//! The reliability bar of issue 5 over the simulated radio (30 % packet
//! loss, 1 % byte corruption, two robots running the real firmware on one
//! channel), in simulated time: the full 10000 programs per mode (about
//! 0.1 s each even in the dev profile). The figures:
//! `cargo run --release -p comms --example reliability [N] [SEED]`.

mod support;

use support::reliability::{Outcome, Scenario, run};

fn check(o: &Outcome, programs: u32) {
    assert_eq!(o.sent[0] + o.sent[1], programs);
    assert!(o.sent[0] > 0 && o.sent[1] > 0);
    assert_eq!(o.unacked_at_end, 0, "{o:?}");
    assert_eq!(o.newest_last, [true, true], "{o:?}");
    assert_eq!(o.wrong_robot, 0);
    assert_eq!(o.corrupted_executed, 0);
    assert!(!o.latencies.is_empty());
    // The faults really happened.
    assert!(o.stats.resent > 0 && o.stats.malformed > 0 && o.stats.superseded > 0);
}

#[test]
fn bar_with_sequence_numbers() {
    let n = 10_000;
    let o = run(&Scenario::bar(n, true));
    check(&o, n);
    assert_eq!(o.executed_twice, [0, 0], "{o:?}");
    assert!(o.firmware_duplicates_dropped.iter().sum::<u16>() > 0);
}

#[test]
fn bar_without_sequence_numbers_executes_some_twice() {
    let n = 10_000;
    let o = run(&Scenario::bar(n, false));
    check(&o, n);
    // Strict 2016: a lost ack makes the robot run the same program again.
    assert!(o.executed_twice.iter().sum::<u32>() > 0, "{o:?}");
    assert_eq!(o.firmware_duplicates_dropped, [0, 0]);
}

#[test]
fn same_seed_same_outcome() {
    let a = run(&Scenario::bar(300, true));
    let b = run(&Scenario::bar(300, true));
    assert_eq!(a.latencies, b.latencies);
    assert_eq!(a.stats, b.stats);
}

#[test]
fn bar_holds_for_other_seeds() {
    for seed in 1..=4 {
        for seq in [true, false] {
            let mut s = Scenario::bar(10_000, seq);
            s.seed = seed;
            let o = run(&s);
            check(&o, 10_000);
            if seq {
                assert_eq!(o.executed_twice, [0, 0], "seed {seed}");
            }
        }
    }
}
