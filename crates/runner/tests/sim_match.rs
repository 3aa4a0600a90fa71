//! A short seeded match through the whole chain (render -> vision ->
//! world -> planner -> CommsManager -> sim radio -> firmware -> physics).

use std::time::Duration;

use runner::{Match, MatchConfig, MatchSummary};

/// 30 s of seed 0. Over seeds 0 to 5, every 30 s match had at least one
/// kick; goals come about one a minute, see `a_minute_of_seed_1_has_a_goal`.
fn short_match() -> MatchConfig {
    MatchConfig {
        seed: 0,
        duration: Duration::from_secs(30),
        ..MatchConfig::default()
    }
}

/// Play `config`; returns the summary and every tick without its wall-clock
/// stage times, as JSON lines.
fn play(config: MatchConfig) -> (MatchSummary, Vec<String>) {
    let mut game = Match::new(config).expect("valid config");
    let mut ticks = Vec::new();
    while let Some(report) = game.step_frame() {
        let mut tick = runner::tick::tick_info(&game, &report);
        tick.stats.stages_us.clear();
        ticks.push(serde_json::to_string(&tick).unwrap());
    }
    (game.summary(), ticks)
}

#[test]
fn short_match_scores_acks_every_program_and_is_deterministic() {
    let (a, ticks_a) = play(short_match());

    // It ran to the end at 30 fps.
    assert!((a.sim_seconds - 30.0).abs() < 0.05, "{}", a.sim_seconds);
    assert!((895..=901).contains(&a.frames), "{}", a.frames);
    assert_eq!(ticks_a.len() as u64, a.frames);

    // Shots happen; goals are counted as the simulator scored them.
    assert!(a.kicks.yellow + a.kicks.blue >= 1, "{:?}", a.kicks);
    assert_eq!(
        a.goals.len() as u32,
        a.score.yellow + a.score.blue,
        "{:?}",
        a.goals
    );

    // Every robot's planner ran, at the delays it returned (100 ms to 1 s:
    // between 30 and 300 runs in 30 s).
    for (team, p) in &a.planner {
        for (name, c) in [("attacker", &p.attacker), ("defender", &p.defender)] {
            assert!(
                (25..=260).contains(&c.runs),
                "{team} {name}: {} runs",
                c.runs
            );
            assert!(!c.actions.is_empty(), "{team} {name} never acted");
        }
    }

    // Every program sent was acked or superseded (or is still in flight
    // at the final whistle: at most one per robot).
    let r = &a.radio;
    assert!(r.sent > 100, "{r:?}");
    assert!(r.pending <= 4, "{r:?}");
    assert_eq!(r.sent, r.acked + r.superseded + r.pending, "{r:?}");
    assert_eq!(r.send_errors, 0, "{r:?}");

    // Vision sees the robots.
    assert!(a.vision.robot_detection_rate > 0.95, "{:?}", a.vision);
    assert_eq!(a.vision.errors, 0);

    // Same seed, same match, bit for bit.
    let (b, ticks_b) = play(short_match());
    assert_eq!(a.deterministic_part(), b.deterministic_part());
    assert!(
        ticks_a == ticks_b,
        "ticks differ between two runs of one seed"
    );
}

#[test]
fn a_minute_of_seed_1_has_a_goal() {
    let (s, _) = play(MatchConfig {
        seed: 1,
        duration: Duration::from_secs(60),
        ..MatchConfig::default()
    });
    assert!(
        s.score.yellow + s.score.blue >= 1,
        "{:?} {:?}",
        s.score,
        s.kicks
    );
    let g = &s.goals[0];
    assert!(g.time_s > 0.0 && g.time_s < 60.0, "{g:?}");
    assert!(s.kicks.yellow + s.kicks.blue >= 2, "{:?}", s.kicks);
}

#[test]
fn another_seed_plays_another_match() {
    let short = |seed| MatchConfig {
        seed,
        duration: Duration::from_secs(3),
        ..MatchConfig::default()
    };
    let (a, ta) = play(short(1));
    let (_, tb) = play(short(2));
    assert_eq!(a.frames, 90);
    assert!(ta != tb);
}

#[test]
fn radio_loss_is_survived_by_resending() {
    let (s, _) = play(MatchConfig {
        seed: 3,
        duration: Duration::from_secs(8),
        radio_loss: 0.3,
        ..MatchConfig::default()
    });
    let r = &s.radio;
    assert!(r.lost > 10, "{r:?}");
    assert!(r.resent > 0, "{r:?}");
    assert!(r.acked > r.sent / 3, "{r:?}");
    assert_eq!(r.sent, r.acked + r.superseded + r.pending, "{r:?}");
}

#[test]
fn bad_configs_are_refused_with_the_field_named() {
    let cases: [(MatchConfig, &str); 4] = [
        (
            MatchConfig {
                duration: Duration::ZERO,
                ..MatchConfig::default()
            },
            "duration",
        ),
        (
            MatchConfig {
                radio_loss: 1.0,
                ..MatchConfig::default()
            },
            "radio loss",
        ),
        (
            MatchConfig {
                fps: f64::NAN,
                ..MatchConfig::default()
            },
            "fps",
        ),
        (
            MatchConfig {
                halves: 0,
                ..MatchConfig::default()
            },
            "halves",
        ),
    ];
    for (c, word) in cases {
        let e = Match::new(c).err().expect("refused").to_string();
        assert!(e.contains(word), "{e}");
    }
}
