//! Goals and kicks of simulated matches over several seeds.
//!
//! ```text
//! cargo run --release -p runner --example goal_seeds -- [FIRST_SEED] [LAST_SEED] [SECONDS]
//! ```

use std::time::Duration;

use runner::{Match, MatchConfig};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let first: u64 = a.first().map_or(0, |s| s.parse().unwrap());
    let last: u64 = a.get(1).map_or(5, |s| s.parse().unwrap());
    let secs: f64 = a.get(2).map_or(60.0, |s| s.parse().unwrap());
    let mut total = 0;
    for seed in first..=last {
        let mut game = Match::new(MatchConfig {
            seed,
            duration: Duration::from_secs_f64(secs),
            ..MatchConfig::default()
        })
        .expect("config");
        while game.step_frame().is_some() {}
        let s = game.summary();
        total += s.goals.len();
        println!(
            "seed {seed}: {} goals at {:?} s, kicks {:?}, robot rate {:.4}",
            s.goals.len(),
            s.goals.iter().map(|g| g.time_s).collect::<Vec<_>>(),
            s.kicks,
            s.vision.robot_detection_rate
        );
    }
    println!("{total} goals in {} matches of {secs} s", last - first + 1);
}
