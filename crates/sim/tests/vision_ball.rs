//! The ball detector on simulated frames with ground truth (the
//! `ball_rate` example's measurement on fewer scenes): a ball beside a
//! robot (in its mouth, touching its front, side or back) is found like a
//! free one, at the walls and in the corners too; pink dots that pass the
//! red thresholds, slivers of a ball under a robot and plates whose centre
//! dot is not seen are never taken for the ball.
//!
//! Measured when written (3 seeds x 112 scenes per variant): in each of
//! the first three variants all 260 balls at least half visible found,
//! within 1.6 px; no false positive in any variant.
//! The rule before (commit aa2400c) fails the first three tests: the
//! `ball_rate` example (seeds 0-5) measured it finding no ball within 150 mm
//! of a robot centre and 91 % of those farther.

#[path = "../examples/ball_rate.rs"]
#[allow(dead_code)]
mod ball_rate;

use ball_rate::{Placement, Rate, Trial, VARIANTS, Variant, measure, report};

const SEEDS: [u64; 3] = [11, 12, 13];
const SCENES: usize = 112;

fn run(v: Variant) -> Vec<Trial> {
    let trials = measure(&SEEDS, SCENES, v);
    eprintln!("== {}\n{}", v.name, report(&trials));
    assert!(
        trials.len() >= SEEDS.len() * SCENES * 9 / 10,
        "{}",
        trials.len()
    );
    trials
}

fn rate(trials: &[Trial], keep: impl Fn(&Trial) -> bool) -> Rate {
    let r = Rate::of(trials.iter().filter(|t| keep(t)));
    assert!(r.balls >= 20, "too few balls to judge: {r:?}");
    r
}

fn no_false_positives(v: Variant, trials: &[Trial]) {
    let fp: Vec<_> = trials
        .iter()
        .filter(|t| t.false_positive())
        .map(|t| (t.seed, t.index, t.placement, t.truth_px, t.found_px))
        .collect();
    assert!(fp.is_empty(), "{}: false positives {fp:?}", v.name);
    // the frames with no ball or a hidden one were there to be wrong about
    let empty = trials.iter().filter(|t| t.hidden()).count();
    assert!(
        empty >= 50,
        "{}: only {empty} frames without a visible ball",
        v.name
    );
}

/// Balls beside robots and in the open, with the renderer's thresholds
/// and with red thresholds that pink dots pass (wholly or their rims).
fn holds_the_rates(v: Variant) {
    let trials = run(v);
    let w = v.name;
    let near = rate(&trials, |t| {
        t.truth_px.is_some() && t.nearest_mm <= 150.0 && t.visible >= 0.8
    });
    assert!(near.rate() >= 0.97, "{w}: within 150 mm, visible: {near:?}");
    let clear = rate(&trials, |t| t.truth_px.is_some() && t.nearest_mm > 150.0);
    assert!(clear.rate() >= 0.98, "{w}: beyond 150 mm: {clear:?}");
    for p in [
        Placement::Touch,
        Placement::Mouth,
        Placement::Wall,
        Placement::Free,
    ] {
        let r = rate(&trials, |t| t.placement == p && t.visible >= 0.5);
        assert!(r.rate() >= 0.95, "{w}: {}: {r:?}", p.name());
    }
    let part = rate(&trials, |t| {
        t.truth_px.is_some() && (0.5..0.8).contains(&t.visible)
    });
    assert!(part.rate() >= 0.9, "{w}: 50-80 % visible: {part:?}");
    let seen = rate(&trials, |t| t.truth_px.is_some() && t.visible >= 0.5);
    assert!(
        seen.p95_error() <= 2.0 && seen.max_error() <= 3.0,
        "{w}: position error p95 {:.2} max {:.2} px",
        seen.p95_error(),
        seen.max_error()
    );
    no_false_positives(v, &trials);
}

#[test]
fn balls_beside_robots_are_found_with_fitted_thresholds() {
    holds_the_rates(VARIANTS[0]);
}

#[test]
fn balls_beside_robots_are_found_when_pink_rims_pass_red() {
    holds_the_rates(VARIANTS[1]);
}

#[test]
fn balls_beside_robots_are_found_when_pink_dots_pass_red() {
    holds_the_rates(VARIANTS[2]);
}

/// A plate whose centre dot is not seen has no candidate: its dots, pink
/// ones passing red, must not be the ball. (A ball beside such a robot is
/// not found either: measured, not held.)
#[test]
fn dots_of_a_plate_without_its_centre_are_not_the_ball() {
    let v = VARIANTS[3];
    let trials = run(v);
    no_false_positives(v, &trials);
    let clear = rate(&trials, |t| t.truth_px.is_some() && t.nearest_mm > 300.0);
    assert!(clear.rate() >= 0.98, "beyond 300 mm: {clear:?}");
}
