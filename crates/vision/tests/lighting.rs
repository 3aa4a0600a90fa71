//! Lighting compensation on the real frames (`vision::adapt`): colours
//! clicked on the clean frame (2 clicks per colour at the labels), the
//! floor reference taken from that frame, then the frame darkened,
//! brightened or given a colour cast. Before: the same thresholds without
//! the reference (no compensation, as calibration files without
//! `[lighting]` behave). After: with it. A robot is right when its team and
//! role are the label's, its centre within 1.5 px and heading within 8
//! degrees; nothing may be invented (every reported robot is a labelled one
//! within 3 px and 15 degrees, a reported ball within 5 px of the labelled
//! one, nothing at all on the empty pitch); with compensation the ball is
//! found within the 2 px under every light.
//!
//! `cargo test -p vision --release --test lighting -- --nocapture` prints
//! the table.
mod common;

use std::time::Instant;

use common::Label;
use vision::adapt::{Lighting, floor_colour, floor_reference};
use vision::colour::ColourLut;
use vision::detect::FrameGeometry;
use vision::{Calibration, Detections, Detector, RgbFrame};

const FRAMES: [&str; 4] = ["pitch1.png", "bg0.png", "bg1.png", "blurred-7501adb.jpg"];

/// A change of light: per-channel factors (R, G, B), and sensor noise
/// added after it (sigma, 0 for none).
#[derive(Clone, Copy, Debug)]
struct Light {
    name: &'static str,
    rgb: [f64; 3],
    noise: f64,
}

const LIGHTS: [Light; 8] = [
    Light {
        name: "x0.55",
        rgb: [0.55; 3],
        noise: 0.0,
    },
    Light {
        name: "x0.7",
        rgb: [0.7; 3],
        noise: 0.0,
    },
    Light {
        name: "x1.2",
        rgb: [1.2; 3],
        noise: 0.0,
    },
    Light {
        name: "x1.35",
        rgb: [1.35; 3],
        noise: 0.0,
    },
    // warm (tungsten-like) and cool (daylight-like) casts
    Light {
        name: "warm",
        rgb: [1.12, 1.0, 0.8],
        noise: 0.0,
    },
    Light {
        name: "cool",
        rgb: [0.85, 0.97, 1.15],
        noise: 0.0,
    },
    // dimmed and cast together
    Light {
        name: "x0.6 warm",
        rgb: [0.7, 0.6, 0.5],
        noise: 0.0,
    },
    // a dark frame is a noisy frame: same sensor noise, less signal
    Light {
        name: "x0.55+noise",
        rgb: [0.55; 3],
        noise: 3.0,
    },
];

fn lit(img: &image::RgbImage, light: Light, seed: u64) -> image::RgbImage {
    let mut gauss = common::gaussian_rng(seed);
    let mut out = img.clone();
    for p in out.pixels_mut() {
        for (k, v) in p.0.iter_mut().enumerate() {
            let mut x = *v as f64 * light.rgb[k];
            if light.noise > 0.0 {
                x += light.noise * gauss();
            }
            *v = x.round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Robots right (team, role, 1.5 px, 8 degrees) and the wrong answers.
fn judge(l: &Label, d: &Detections) -> (usize, Vec<String>) {
    let s = common::score(l, d);
    let right = s
        .robots
        .iter()
        .filter(|r| {
            r.centre_err.is_some_and(|e| e <= 1.5) && r.heading_err.is_some_and(|e| e <= 8.0)
        })
        .count();
    let mut wrong = Vec::new();
    for r in &d.robots {
        let ok = l.robots.iter().any(|lr| {
            lr.team == r.team
                && lr.role == r.role
                && dist(lr.centre, r.px) <= 3.0
                && common::angle_err(lr.heading_deg, r.heading_deg) <= 15.0
        });
        if !ok {
            wrong.push(format!("robot {r:?}"));
        }
    }
    match (&d.ball, l.ball) {
        (Some(b), Some(lb)) if dist(b.px, lb) > 5.0 => wrong.push(format!("ball {:?}", b.px)),
        (Some(b), None) => wrong.push(format!("ball {:?}", b.px)),
        _ => {}
    }
    (right, wrong)
}

fn detect(cal: &Calibration, img: &image::RgbImage) -> Detections {
    let mut det = Detector::new(cal).unwrap();
    det.detect(RgbFrame::from_image(img).unwrap()).unwrap()
}

/// Clicked thresholds with (`after`) and without (`before`) the reference.
fn calibrations(l: &Label, img: &image::RgbImage) -> (Calibration, Calibration) {
    let before = common::calibrate(l, img, 2);
    let mut after = before.clone();
    after.lighting.floor_rgb =
        Some(floor_reference(&after, RgbFrame::from_image(img).unwrap()).unwrap());
    (before, after)
}

type Row = (String, &'static str, usize, usize, usize, usize);

/// Per frame and light: (frame, light, labelled robots, right on the clean
/// frame, right before, right after), and every wrong answer after
/// compensation.
fn table() -> (Vec<Row>, Vec<String>) {
    let mut rows = Vec::new();
    let mut wrong_after = Vec::new();
    for (i, name) in FRAMES.into_iter().enumerate() {
        let l = common::label(name);
        let img = common::load(name);
        let (before, after) = calibrations(&l, &img);
        // compensation must not change the clean frame
        let (clean, w) = judge(&l, &detect(&after, &img));
        assert!(w.is_empty(), "{name} clean: {w:?}");
        assert_eq!(clean, judge(&l, &detect(&before, &img)).0, "{name} clean");
        for light in LIGHTS {
            let m = lit(&img, light, 7 + i as u64);
            let (b, _) = judge(&l, &detect(&before, &m));
            let d = detect(&after, &m);
            let (a, w) = judge(&l, &d);
            // the ball, compensated, is held to the 2 px bar
            match (&d.ball, l.ball) {
                (Some(b), Some(lb)) if dist(b.px, lb) <= 2.0 => {}
                (b, lb) => wrong_after.push(format!(
                    "{name} {}: ball {:?}, label {lb:?} (2 px bar)",
                    light.name,
                    b.as_ref().map(|b| b.px)
                )),
            }
            if a < clean {
                let sc = common::score(&l, &d);
                eprintln!(
                    "{name} {}: {:?}",
                    light.name,
                    sc.robots
                        .iter()
                        .map(|r| (r.team, r.role, r.centre_err, r.heading_err, r.confidence))
                        .collect::<Vec<_>>()
                );
            }
            for w in w {
                wrong_after.push(format!("{name} {}: {w}", light.name));
            }
            rows.push((name.to_string(), light.name, l.robots.len(), clean, b, a));
        }
    }
    (rows, wrong_after)
}

#[test]
fn compensation_finds_the_robots_under_other_light_and_invents_nothing() {
    let (rows, wrong) = table();
    eprintln!("frame                 light         robots  before  after");
    let (mut tb, mut ta, mut tn) = (0, 0, 0);
    for (f, light, n, _, b, a) in &rows {
        eprintln!("{f:<21} {light:<13} {n:>6}  {b:>6}  {a:>5}");
        tb += b;
        ta += a;
        tn += n;
    }
    eprintln!("total: {tb}/{tn} right before, {ta}/{tn} after");
    assert!(
        wrong.is_empty(),
        "wrong answers with compensation: {wrong:#?}"
    );
    for (f, light, n, clean, b, a) in &rows {
        // compensation loses no robot the thresholds found alone (but for
        // one that is not right on the clean frame either: the blurred
        // frame's yellow plate, 1.77 px off its label, lands within the
        // bar on some darkened frames by chance)
        assert!(
            a >= b.min(clean),
            "{f} {light}: {a} right after, {b} before"
        );
        // darkening and casts: everything right on the clean frame, but
        // for the blurred frame's yellow plate (on the centre-line cross,
        // weak on the clean frame too): lost at x0.55, 1.52 px at x0.6 warm
        if !light.starts_with("x1.") {
            let need = if f.starts_with("blurred") {
                clean - 1
            } else {
                *clean
            };
            assert!(
                *a >= need,
                "{f} {light}: {a}/{n} right after, {clean} clean"
            );
        }
    }
    // 99/104 measured when this test was written (before: 51/104)
    assert!(ta * 100 >= tn * 93, "{ta}/{tn} right after compensation");
}

/// The empty pitch, thresholds and reference from each labelled frame,
/// darkened and brightened: no robot and no ball.
#[test]
fn the_empty_pitch_stays_empty_under_any_light() {
    let empty = common::load("empty-pitch303.png");
    for name in FRAMES {
        let l = common::label(name);
        let img = common::load(name);
        let (before, after) = calibrations(&l, &img);
        for light in LIGHTS {
            let d = detect(&after, &lit(&empty, light, 3));
            if std::env::var_os("LIGHTING_DEBUG").is_some() {
                let b = detect(&before, &lit(&empty, light, 3));
                let mut det = Detector::new(&after).unwrap();
                let m = lit(&empty, light, 3);
                let fr = RgbFrame::from_image(&m).unwrap();
                det.detect(fr).unwrap();
                let fg = FrameGeometry::new(&after, 640, 480, 120.0).unwrap();
                eprintln!(
                    "{name} {}: before {} {:?} after {} {:?} floor {:?} ref {:?}",
                    light.name,
                    b.robots.len(),
                    b.ball.map(|b| b.px),
                    d.robots.len(),
                    d.ball.as_ref().map(|b| b.px),
                    floor_colour(fr, &fg.rows),
                    after.lighting.floor_rgb
                );
                if d.ball.is_some() {
                    for y in (229..243).step_by(2) {
                        let row: Vec<_> = (468..486)
                            .step_by(2)
                            .map(|x| empty.get_pixel(x, y).0)
                            .collect();
                        eprintln!("{row:?}");
                    }
                    eprintln!("{:?}", after.colours);
                }
                continue;
            }
            assert!(
                d.robots.is_empty() && d.ball.is_none(),
                "empty pitch, colours of {name}, {}: {d:?}",
                light.name
            );
        }
    }
}

/// The gains measured on the real frames follow the light, and a steady
/// light builds one table once; the measurement is cheap.
#[test]
fn gains_follow_the_light_and_tables_are_cached() {
    let l = common::label("pitch1.png");
    let img = common::load("pitch1.png");
    let (_, cal) = calibrations(&l, &img);
    let fg = FrameGeometry::new(&cal, 640, 480, 120.0).unwrap();
    let base = ColourLut::new(&cal);
    let mut lighting = Lighting::new(&cal);
    for light in LIGHTS.iter().filter(|l| l.noise == 0.0) {
        let m = lit(&img, *light, 1);
        let g = lighting.measure(RgbFrame::from_image(&m).unwrap(), &fg.rows);
        for k in 0..3 {
            // the 1.2 and 1.35 frames clip part of the floor's brightest tiles
            assert!(
                (g[k] / light.rgb[k] - 1.0).abs() < 0.03,
                "{}: gains {g:?}",
                light.name
            );
        }
    }
    let dark = lit(&img, LIGHTS[0], 1);
    let frame = RgbFrame::from_image(&dark).unwrap();
    let before = lighting.builds();
    let mut times = Vec::new();
    for _ in 0..50 {
        let t = Instant::now();
        let g = lighting.measure(frame, &fg.rows);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        lighting.lut(&base, g);
    }
    assert!(
        lighting.builds() <= before + 1,
        "a steady light rebuilt the table"
    );
    times.sort_by(f64::total_cmp);
    let t0 = Instant::now();
    std::hint::black_box(ColourLut::new(&cal));
    let base_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let n = 5;
    for i in 0..n {
        std::hint::black_box(ColourLut::compensated(
            *base.ranges(),
            [0.5 + 0.01 * i as f64; 3],
        ));
    }
    eprintln!(
        "floor measurement: median {:.1} us over 50 frames; one table build {:.2} ms (base table {base_ms:.2} ms)",
        times[times.len() / 2],
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    // whole detection of the darkened frame, steady light (the table is
    // built on the first frame only), against the same without reference
    let (no_ref, _) = calibrations(&l, &img);
    let clean = RgbFrame::from_image(&img).unwrap();
    for (what, c, frame) in [
        ("x0.55 compensated", &cal, frame),
        ("x0.55 no reference", &no_ref, frame),
        ("clean, reference", &cal, clean),
        ("clean, no reference", &no_ref, clean),
    ] {
        let mut det = Detector::new(c).unwrap();
        det.detect(frame).unwrap();
        let mut t: Vec<f64> = (0..30)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(det.detect(frame).unwrap());
                t.elapsed().as_secs_f64() * 1e6
            })
            .collect();
        t.sort_by(f64::total_cmp);
        eprintln!(
            "detect pitch1 {what}: median {:.0} us over 30 frames",
            t[15]
        );
    }
    let f = floor_colour(frame, &fg.rows).unwrap();
    assert!(f.iter().all(|v| (20.0..120.0).contains(v)), "{f:?}");
}
