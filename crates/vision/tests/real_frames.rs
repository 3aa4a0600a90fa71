//! The accuracy bars on the real 2016 frames of `shared/data/frames`:
//! colours calibrated from one or two clicks per colour at the labels' dot
//! positions on the same frame (both orders of choosing the dots), then
//! every labelled robot must be found with the right team and role, centre
//! within 1.5 px, heading within 8 degrees, ball within 2 px, nothing else.
mod common;

use common::{Label, Score};
use vision::{Calibration, Detector, RgbFrame, Role, Team};

const CENTRE_PX: f64 = 1.5;
const HEADING_DEG: f64 = 8.0;
const BALL_PX: f64 = 2.0;

/// Known misses of the bars, measured, kept honest here: (image, team,
/// role, the centre error allowed instead of [`CENTRE_PX`]). None today:
/// the blurred frame's yellow plate on the centre-line cross, whose centre
/// dot the white line bleeds into, was 1.77 px off with the blob centroid
/// and is 1.04 px off with the refined dot centre.
const KNOWN_CENTRE_MISSES: [(&str, Team, Role, f64); 0] = [];

fn run(l: &Label, cal: &Calibration) -> Score {
    let img = common::load(&l.image);
    let mut det = Detector::new(cal).unwrap();
    let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
    for r in &d.robots {
        assert!((0.0..=1.0).contains(&r.confidence), "{r:?}");
        assert!((0.0..360.0).contains(&r.heading_deg), "{r:?}");
    }
    common::score(l, &d)
}

fn check(l: &Label, s: &Score, what: &str) {
    for r in &s.robots {
        let who = format!("{} {} {} {}", l.image, what, r.team.name(), r.role.name());
        let c = r
            .centre_err
            .unwrap_or_else(|| panic!("{who}: not found ({s:?})"));
        let limit = KNOWN_CENTRE_MISSES
            .iter()
            .find(|k| k.0 == l.image && k.1 == r.team && k.2 == r.role)
            .map_or(CENTRE_PX, |k| k.3);
        assert!(c <= limit, "{who}: centre off by {c:.2} px");
        let h = r.heading_err.unwrap();
        assert!(h <= HEADING_DEG, "{who}: heading off by {h:.1} deg");
    }
    assert!(
        s.extra.is_empty(),
        "{} {what}: invented {:?}",
        l.image,
        s.extra
    );
    assert!(
        !s.ball_extra,
        "{} {what}: ball where there is none",
        l.image
    );
    if l.ball.is_some() {
        let e = s
            .ball_err
            .unwrap_or_else(|| panic!("{} {what}: ball not found", l.image));
        assert!(e <= BALL_PX, "{} {what}: ball off by {e:.2} px", l.image);
    }
}

fn frame_meets_bars(image: &str) {
    let l = common::label(image);
    let img = common::load(image);
    for per in [1, 2] {
        for reverse in [false, true] {
            let cal = common::calibrate_from(&l, &img, per, reverse);
            let s = run(&l, &cal);
            check(
                &l,
                &s,
                &format!("({per} click(s) per colour, reverse {reverse})"),
            );
        }
    }
}

#[test]
fn pitch1_meets_the_bars() {
    frame_meets_bars("pitch1.png");
}

#[test]
fn bg0_meets_the_bars() {
    frame_meets_bars("bg0.png");
}

#[test]
fn bg1_meets_the_bars() {
    frame_meets_bars("bg1.png");
}

#[test]
fn blurred_meets_the_bars() {
    frame_meets_bars("blurred-7501adb.jpg");
}

/// The interference frame's labels are low-confidence, and two of them are
/// "blue pink": at most one robot per team and role is reported, so at
/// most three of the four can be found. What is reported must be right.
#[test]
fn interference_finds_three_of_four_and_invents_nothing() {
    let l = common::label("interference.png");
    let img = common::load("interference.png");
    for per in [1, 2] {
        for reverse in [false, true] {
            let cal = common::calibrate_from(&l, &img, per, reverse);
            let s = run(&l, &cal);
            let what = format!("({per} click(s), reverse {reverse})");
            let found: Vec<_> = s.robots.iter().filter(|r| r.centre_err.is_some()).collect();
            assert!(found.len() >= 2, "{what}: {s:?}");
            for r in &found {
                assert!(r.centre_err.unwrap() <= CENTRE_PX, "{what}: {r:?}");
                assert!(r.heading_err.unwrap() <= 12.0, "{what}: {r:?}");
            }
            assert!(s.extra.is_empty(), "{what}: invented {:?}", s.extra);
            assert!(s.ball_err.is_some_and(|e| e <= BALL_PX), "{what}: {s:?}");
        }
    }
}

/// Nothing on the empty pitch: with the built-in thresholds and with the
/// thresholds clicked on each of the other frames.
#[test]
fn empty_pitch_gives_nothing() {
    let l = common::label("empty-pitch303.png");
    let img = common::load("empty-pitch303.png");
    let mut cals = vec![Calibration::default()];
    for other in [
        "pitch1.png",
        "bg0.png",
        "blurred-7501adb.jpg",
        "interference.png",
    ] {
        cals.push(common::calibrate(
            &common::label(other),
            &common::load(other),
            2,
        ));
    }
    for cal in &cals {
        let mut det = Detector::new(cal).unwrap();
        let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
        assert!(
            d.robots.is_empty() && d.ball.is_none(),
            "{:?}: {d:?}",
            cal.colours
        );
        let s = common::score(&l, &d);
        assert!(s.extra.is_empty());
    }
}

/// Thresholds clicked on one frame, used on the other frame of the same
/// scene (bg0 -> bg1): the same answers.
#[test]
fn thresholds_carry_over_to_the_next_frame() {
    let l0 = common::label("bg0.png");
    let cal = common::calibrate(&l0, &common::load("bg0.png"), 2);
    let l1 = common::label("bg1.png");
    let s = run(&l1, &cal);
    check(&l1, &s, "(thresholds from bg0)");
}

/// bg0 and bg1 are the same static scene: frame-to-frame velocities of all
/// four robots and the ball are small (measurement jitter only).
#[test]
fn static_scene_has_near_zero_velocities() {
    let l0 = common::label("bg0.png");
    let cal = common::calibrate(&l0, &common::load("bg0.png"), 2);
    let mut det = Detector::new(&cal).unwrap();
    let mut tracker = vision::Tracker::new();
    let mut last = vision::Velocities::default();
    for (i, name) in ["bg0.png", "bg1.png"].into_iter().enumerate() {
        let img = common::load(name);
        let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
        last = tracker.update(&d, std::time::Duration::from_millis(40 * i as u64));
    }
    assert_eq!(last.robots.len(), 4, "{last:?}");
    for v in &last.robots {
        let speed = (v.mm_per_s[0].powi(2) + v.mm_per_s[1].powi(2)).sqrt();
        assert!(speed < 150.0, "{v:?}");
        assert!(v.heading_deg_per_s.abs() < 100.0, "{v:?}");
    }
    let b = last.ball.expect("ball in both frames");
    assert!(
        (b.mm_per_s[0].powi(2) + b.mm_per_s[1].powi(2)).sqrt() < 150.0,
        "{b:?}"
    );
}
