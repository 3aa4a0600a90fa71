//! A short seeded match through the whole chain (render -> vision ->
//! world -> planner -> CommsManager -> sim radio -> firmware -> physics).

use std::time::Duration;

use runner::{Match, MatchConfig, MatchSummary};

/// 30 s of seed 0. Over seeds 0 to 5, every 30 s match had at least one
/// kick; goals come about one in two minutes, see
/// `six_minutes_over_six_seeds_have_goals`.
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

    // Vision sees the robots whose plates are in view (99.75% measured);
    // robots pushing face to face overlap plates (the physics' chassis
    // ends 50 mm ahead of the centre, the plate 67.5 mm), and a plate with
    // a dot under another robot is counted apart: 410 of 3600 robot-frames
    // here, 51% of them found (93.5% found of all robots).
    assert!(a.vision.robot_detection_rate > 0.99, "{:?}", a.vision);
    let all = 4.0 * a.frames as f64;
    assert!(
        (a.vision.robots_hidden as f64) < 0.15 * all,
        "{:?}",
        a.vision
    );
    assert!(a.vision.all_robot_detection_rate > 0.9, "{:?}", a.vision);
    assert_eq!(a.vision.errors, 0);

    // Same seed, same match, bit for bit.
    let (b, ticks_b) = play(short_match());
    assert_eq!(a.deterministic_part(), b.deterministic_part());
    assert!(
        ticks_a == ticks_b,
        "ticks differ between two runs of one seed"
    );
}

/// Seeds 0 to 5, a minute each: goals happen. One seed's minute is too
/// chaotic to hold a goal to (measured with the vision of c0c4d8d: seeds
/// 0, 2 and 3 scored one goal each, 1, 4 and 5 none, so about one goal in
/// two minutes, and 8 to 17 kicks a match); six minutes with fewer than one
/// goal would be a real change (p = e^-3 = 5% at that rate).
#[test]
fn six_minutes_over_six_seeds_have_goals() {
    let summaries: Vec<MatchSummary> = std::thread::scope(|scope| {
        let games: Vec<_> = (0..6)
            .map(|seed| {
                scope.spawn(move || {
                    play(MatchConfig {
                        seed,
                        duration: Duration::from_secs(60),
                        ..MatchConfig::default()
                    })
                    .0
                })
            })
            .collect();
        games.into_iter().map(|g| g.join().unwrap()).collect()
    });
    let goals: Vec<_> = summaries.iter().flat_map(|s| s.goals.iter()).collect();
    assert!(
        !goals.is_empty(),
        "{:?}",
        summaries
            .iter()
            .map(|s| (s.seed, &s.score, &s.kicks))
            .collect::<Vec<_>>()
    );
    for g in &goals {
        assert!(g.time_s > 0.0 && g.time_s < 60.0, "{g:?}");
    }
    for s in &summaries {
        assert!(
            s.kicks.yellow + s.kicks.blue >= 2,
            "{}: {:?}",
            s.seed,
            s.kicks
        );
        assert_eq!(s.goals.len() as u32, s.score.yellow + s.score.blue);
    }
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
