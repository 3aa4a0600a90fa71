//! Coarse-to-fine segmentation (classify 2 x 4 cells first, then full
//! resolution only around team-colour and red blobs) must give the same
//! detections as one full-resolution pass over the whole crop: on every
//! labelled real frame, with thresholds from one or two clicks per colour
//! (taken from the first labels or the last),
//! clean and degraded (noise, darker, brighter, colour cast), and on frames
//! with plates and balls drawn at random places.
mod common;

use vision::{Calibration, Detections, Detector, DetectorParams, RgbFrame};

fn detect(cal: &Calibration, img: &image::RgbImage, coarse_to_fine: bool) -> Detections {
    let params = DetectorParams {
        coarse_to_fine,
        ..DetectorParams::default()
    };
    let mut d = Detector::with_params(cal, params).unwrap();
    d.detect(RgbFrame::from_image(img).unwrap()).unwrap()
}

fn same(a: &Detections, b: &Detections) -> Result<(), String> {
    if a.robots.len() != b.robots.len() {
        return Err(format!("robots {:?} vs {:?}", a.robots, b.robots));
    }
    for (x, y) in a.robots.iter().zip(&b.robots) {
        let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-9;
        if x.team != y.team
            || x.role != y.role
            || !close(x.px, y.px)
            || (x.heading_deg - y.heading_deg).abs() > 1e-9
            || (x.confidence - y.confidence).abs() > 1e-9
        {
            return Err(format!("robot {x:?} vs {y:?}"));
        }
    }
    match (&a.ball, &b.ball) {
        (None, None) => Ok(()),
        (Some(x), Some(y)) if (x.px[0] - y.px[0]).abs() + (x.px[1] - y.px[1]).abs() < 1e-9 => {
            Ok(())
        }
        _ => Err(format!("ball {:?} vs {:?}", a.ball, b.ball)),
    }
}

fn map(img: &image::RgbImage, f: impl Fn([u8; 3]) -> [u8; 3]) -> image::RgbImage {
    let mut out = img.clone();
    for p in out.pixels_mut() {
        p.0 = f(p.0);
    }
    out
}

fn variants(img: &image::RgbImage) -> Vec<(String, image::RgbImage)> {
    let scale = |k: f64| map(img, |p| p.map(|v| (v as f64 * k).round().min(255.0) as u8));
    vec![
        ("clean".into(), img.clone()),
        ("noise 8".into(), common::noisy(img, 8.0, 1)),
        ("noise 20".into(), common::noisy(img, 20.0, 2)),
        ("x0.7".into(), scale(0.7)),
        ("x1.3".into(), scale(1.3)),
        (
            "warm cast".into(),
            map(img, |[r, g, b]| {
                [r.saturating_add(25), g, (b as f64 * 0.85) as u8]
            }),
        ),
    ]
}

#[test]
fn coarse_to_fine_matches_a_full_pass_on_the_real_frames() {
    let mut failures = Vec::new();
    let mut compared = 0;
    let mut found = 0;
    for l in common::labels() {
        let img = common::load(&l.image);
        let sources: Vec<vision::Calibration> = if l.robots.is_empty() {
            let p = common::label("pitch1.png");
            vec![
                Calibration::default(),
                common::calibrate(&p, &common::load("pitch1.png"), 2),
            ]
        } else {
            // clicks at the labels in order and from the last label back
            vec![
                common::calibrate(&l, &img, 1),
                common::calibrate(&l, &img, 2),
                common::calibrate_from(&l, &img, 1, true),
                common::calibrate_from(&l, &img, 2, true),
            ]
        };
        for cal in &sources {
            for (what, v) in variants(&img) {
                let (a, b) = (detect(cal, &v, true), detect(cal, &v, false));
                compared += 1;
                found += b.robots.len() + b.ball.is_some() as usize;
                if let Err(e) = same(&a, &b) {
                    failures.push(format!("{} {what}: {e}", l.image));
                }
            }
        }
    }
    assert!(compared >= 60, "{compared}");
    // the comparison is about something: most frames have detections
    assert!(found >= 100, "only {found} detections compared");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn coarse_to_fine_matches_a_full_pass_on_drawn_plates() {
    // plates and balls drawn at pseudo-random places on the empty pitch
    let l = common::label("pitch1.png");
    let cal = common::calibrate(&l, &common::load("pitch1.png"), 2);
    let base = common::load("empty-pitch303.png");
    let mut next = common::uniform_rng(12345);
    let colour =
        |img: &image::RgbImage, x: f64, y: f64| *img.get_pixel(x.round() as u32, y.round() as u32);
    let src = common::load("pitch1.png");
    // sample real dot colours from pitch1's labels
    let yellow = colour(&src, l.robots[2].centre[0], l.robots[2].centre[1]);
    let blue = colour(&src, l.robots[1].centre[0], l.robots[1].centre[1]);
    let pink = colour(
        &src,
        l.robots[2].other_dots[0][0],
        l.robots[2].other_dots[0][1],
    );
    let green = colour(&src, l.robots[2].odd_dot[0], l.robots[2].odd_dot[1]);
    let ball = l.ball.map(|b| colour(&src, b[0], b[1])).unwrap();
    let mut failures = Vec::new();
    let mut robots_seen = 0;
    for trial in 0..40 {
        let mut img = base.clone();
        let disc = |img: &mut image::RgbImage, c: [f64; 2], r: f64, px: image::Rgb<u8>| {
            for y in (c[1] - r).floor() as i64..=(c[1] + r).ceil() as i64 {
                for x in (c[0] - r).floor() as i64..=(c[0] + r).ceil() as i64 {
                    let inside = (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) <= r * r;
                    if inside && x >= 0 && y >= 0 && x < 640 && y < 480 {
                        img.put_pixel(x as u32, y as u32, px);
                    }
                }
            }
        };
        for k in 0..3 {
            let c = [40.0 + next() * 560.0, 40.0 + next() * 400.0];
            let a = next() * std::f64::consts::TAU;
            disc(&mut img, c, 5.0, if k % 2 == 0 { yellow } else { blue });
            for j in 0..4 {
                let t = a + j as f64 * std::f64::consts::FRAC_PI_2;
                let d = [c[0] + 11.0 * t.cos(), c[1] + 11.0 * t.sin()];
                let odd = (j == 0) ^ (k == 1);
                disc(&mut img, d, 3.8, if odd { green } else { pink });
            }
        }
        let b = [30.0 + next() * 580.0, 30.0 + next() * 420.0];
        disc(&mut img, b, 5.0, ball);
        let img = common::noisy(&img, 4.0 + trial as f64 * 0.3, trial);
        let (x, y) = (detect(&cal, &img, true), detect(&cal, &img, false));
        robots_seen += y.robots.len();
        if let Err(e) = same(&x, &y) {
            failures.push(format!("trial {trial}: {e}"));
        }
    }
    assert!(
        robots_seen >= 60,
        "only {robots_seen} robots drawn were found"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_ball_search_classifies_the_reach_of_the_red_blobs_it_gets_to_only() {
    // coarse to fine, the reach of the group-of-dots rule is classified
    // around a red blob only when the search gets to it: largest first,
    // until one is the ball
    let l = common::label("pitch1.png");
    let src = common::load("pitch1.png");
    let cal = common::calibrate(&l, &src, 2);
    let ball = l.ball.unwrap();
    let red = *src.get_pixel(ball[0].round() as u32, ball[1].round() as u32);
    let disc = |img: &mut image::RgbImage, c: [f64; 2], r: f64| {
        for y in (c[1] - r).floor() as u32..=(c[1] + r).ceil() as u32 {
            for x in (c[0] - r).floor() as u32..=(c[0] + r).ceil() as u32 {
                if (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) <= r * r {
                    img.put_pixel(x, y, red);
                }
            }
        }
    };
    // a large red blob (a, first in the search) and a smaller one (b)
    let (a, b) = ([200.0, 240.0], [450.0, 250.0]);
    // a pixel 30 px from b, beyond its own window (its box and 8 px) but
    // within the reach of the rule (2.8 dot spacings and 8 px, 38.8 px)
    let beside_b = (b[0] as usize + 30, b[1] as usize);
    let covered = |d: &Detector, (x, y): (usize, usize)| {
        d.windows()
            .iter()
            .any(|w| w.0 <= x && x <= w.2 && w.1 <= y && y <= w.3)
    };
    for grouped in [false, true] {
        let mut img = common::load("empty-pitch303.png");
        disc(&mut img, a, 6.0);
        disc(&mut img, b, 5.0);
        if grouped {
            // two dots of a size like a's beside it: a is one of a group
            // of dots (a plate whose centre was not seen), not the ball
            disc(&mut img, [a[0] - 16.0, a[1]], 3.8);
            disc(&mut img, [a[0], a[1] + 16.0], 3.8);
        }
        let img = common::noisy(&img, 3.0, 7);
        let mut d = Detector::new(&cal).unwrap();
        let found = d.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
        let want = if grouped { b } else { a };
        let got = found.ball.as_ref().map(|x| x.px);
        assert!(
            got.is_some_and(|p| (p[0] - want[0]).abs() < 1.0 && (p[1] - want[1]).abs() < 1.0),
            "grouped {grouped}: ball {got:?}, want {want:?}"
        );
        // b's reach is classified only when a is not the ball
        assert_eq!(covered(&d, beside_b), grouped, "grouped {grouped}");
        let full = detect(&cal, &img, false);
        same(&found, &full).unwrap_or_else(|e| panic!("grouped {grouped}: {e}"));
    }
}
