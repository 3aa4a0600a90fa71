//! Robustness on the real frames: thresholds clicked on the clean frame,
//! then the frame is damaged (light, noise, JPEG, a missing dot, a blue
//! ball, a white line under a plate, a plate moved to the most distorted
//! corner). Never a panic, never an invented robot, and a robot that is
//! reported with the wrong team, role or position must be a low-confidence
//! one; where evidence is removed the confidence drops.
mod common;

use common::Label;
use vision::colour::ColourLut;
use vision::{Calibration, Detections, Detector, RgbFrame, Role, Team};

/// A reported robot below this confidence is a hint, not an answer.
const HINT: f64 = 0.3;

fn detect(cal: &Calibration, img: &image::RgbImage) -> Detections {
    let mut det = Detector::new(cal).unwrap();
    det.detect(RgbFrame::from_image(img).unwrap()).unwrap()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Every reported robot is a labelled one (team, role, within 3 px and 15
/// degrees) or below [`HINT`]. Returns how many labelled robots were found.
fn no_wrong_answer(l: &Label, d: &Detections, what: &str) -> usize {
    no_wrong_answer_ball_within(l, d, what, 3.0)
}

/// As [`no_wrong_answer`], the ball (when reported) within `ball_px`.
fn no_wrong_answer_ball_within(l: &Label, d: &Detections, what: &str, ball_px: f64) -> usize {
    let mut found = 0;
    for r in &d.robots {
        let ok = l.robots.iter().any(|lr| {
            lr.team == r.team
                && lr.role == r.role
                && dist(lr.centre, r.px) <= 3.0
                && common::angle_err(lr.heading_deg, r.heading_deg) <= 15.0
        });
        if ok {
            found += 1;
        } else {
            assert!(
                r.confidence < HINT,
                "{} {what}: wrong answer {r:?}",
                l.image
            );
        }
    }
    if let (Some(b), Some(lb)) = (&d.ball, l.ball) {
        assert!(
            dist(b.px, lb) <= ball_px,
            "{} {what}: ball at {:?}",
            l.image,
            b.px
        );
    }
    if l.ball.is_none() {
        assert!(d.ball.is_none(), "{} {what}: invented ball", l.image);
    }
    found
}

fn map_pixels(img: &image::RgbImage, f: impl Fn(usize, [u8; 3]) -> [u8; 3]) -> image::RgbImage {
    let mut out = img.clone();
    for (i, p) in out.pixels_mut().enumerate() {
        p.0 = f(i, p.0);
    }
    out
}

fn scaled(img: &image::RgbImage, k: f64) -> image::RgbImage {
    map_pixels(img, |_, p| {
        p.map(|v| (v as f64 * k).round().clamp(0.0, 255.0) as u8)
    })
}

/// Deterministic gaussian noise (xorshift + Box-Muller).
fn jpeg(img: &image::RgbImage, quality: u8) -> image::RgbImage {
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, quality)
        .encode_image(img)
        .unwrap();
    image::load_from_memory(&buf).unwrap().into_rgb8()
}

/// The plate's own colour near `c`: median of the unclassified pixels
/// within 14 px.
fn plate_colour(img: &image::RgbImage, cal: &Calibration, c: [f64; 2]) -> [u8; 3] {
    let lut = ColourLut::new(cal);
    let mut px = Vec::new();
    for y in (c[1] as i64 - 14)..=(c[1] as i64 + 14) {
        for x in (c[0] as i64 - 14)..=(c[0] as i64 + 14) {
            if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
                continue;
            }
            if dist([x as f64, y as f64], c) > 14.0 {
                continue;
            }
            let p = img.get_pixel(x as u32, y as u32).0;
            if lut.classify(p[0], p[1], p[2]) == 0 {
                px.push(p);
            }
        }
    }
    px.sort_by_key(|p| p[0] as u32 + p[1] as u32 + p[2] as u32);
    px[px.len() / 2]
}

fn paint_disc(img: &mut image::RgbImage, c: [f64; 2], r: f64, colour: [u8; 3]) {
    for y in (c[1] - r).floor() as i64..=(c[1] + r).ceil() as i64 {
        for x in (c[0] - r).floor() as i64..=(c[0] + r).ceil() as i64 {
            let inside = x >= 0 && y >= 0 && x < img.width() as i64 && y < img.height() as i64;
            if inside && dist([x as f64, y as f64], c) <= r {
                img.put_pixel(x as u32, y as u32, image::Rgb(colour));
            }
        }
    }
}

fn frames() -> Vec<(Label, image::RgbImage, Calibration)> {
    ["pitch1.png", "bg0.png", "blurred-7501adb.jpg"]
        .into_iter()
        .map(|n| {
            let l = common::label(n);
            let img = common::load(n);
            let cal = common::calibrate(&l, &img, 2);
            (l, img, cal)
        })
        .collect()
}

fn mean_conf(d: &Detections) -> f64 {
    d.robots.iter().map(|r| r.confidence).sum::<f64>() / d.robots.len().max(1) as f64
}

#[test]
fn brightness_changes_give_no_wrong_answer() {
    for (l, img, cal) in frames() {
        let clean = no_wrong_answer(&l, &detect(&cal, &img), "clean");
        assert_eq!(clean, l.robots.len());
        for k in [0.55, 1.35] {
            let d = detect(&cal, &scaled(&img, k));
            // darkened, only the lit side of the ball passes its V minimum
            // (blurred frame: 4 px off at x0.55)
            let found = no_wrong_answer_ball_within(&l, &d, &format!("brightness x{k}"), 5.0);
            eprintln!(
                "{} brightness x{k}: {found}/{} robots, ball {:?} label {:?}",
                l.image,
                l.robots.len(),
                d.ball,
                l.ball
            );
        }
    }
}

#[test]
fn gaussian_noise_gives_no_wrong_answer() {
    for (l, img, cal) in frames() {
        for (sigma, seed) in [(8.0, 1), (16.0, 2), (30.0, 3)] {
            let d = detect(&cal, &common::noisy(&img, sigma, seed));
            let found = no_wrong_answer(&l, &d, &format!("noise sigma {sigma}"));
            eprintln!(
                "{} noise {sigma}: {found}/{} robots, mean conf {:.2}",
                l.image,
                l.robots.len(),
                mean_conf(&d)
            );
            if sigma <= 8.0 {
                assert_eq!(found, l.robots.len(), "{} noise {sigma}: {d:?}", l.image);
            }
        }
    }
}

#[test]
fn jpeg_artefacts_give_no_wrong_answer() {
    for (l, img, cal) in frames() {
        for q in [60, 30, 10] {
            let d = detect(&cal, &jpeg(&img, q));
            let found = no_wrong_answer(&l, &d, &format!("jpeg q{q}"));
            eprintln!("{} jpeg q{q}: {found}/{} robots", l.image, l.robots.len());
            if q >= 60 {
                assert_eq!(found, l.robots.len(), "{} jpeg q{q}: {d:?}", l.image);
            }
        }
    }
}

/// Painting out one corner dot, each of the four of each plate in turn:
/// every robot still reported is a labelled one with its heading within
/// the 8 degree bar (no low-confidence escape: a wrong heading must not be
/// reported at all), and the damaged robot, if reported, has clearly lower
/// confidence than before.
#[test]
fn a_missing_corner_dot_lowers_confidence() {
    for (l, img, cal) in frames() {
        let base = detect(&cal, &img);
        for (i, lr) in l.robots.iter().enumerate() {
            let before = base
                .robots
                .iter()
                .find(|r| r.team == lr.team && r.role == lr.role)
                .unwrap()
                .confidence;
            let corners = [
                ("odd dot", lr.odd_dot),
                ("role dot 0", lr.other_dots[0]),
                ("role dot 1", lr.other_dots[1]),
                ("role dot 2", lr.other_dots[2]),
            ];
            for (which, dot) in corners {
                let mut m = img.clone();
                let colour = plate_colour(&img, &cal, lr.centre);
                paint_disc(&mut m, dot, 6.5, colour);
                let d = detect(&cal, &m);
                let what = format!("{} robot {i} without its {which}", l.image);
                for r in &d.robots {
                    let label = l
                        .robots
                        .iter()
                        .find(|o| {
                            o.team == r.team && o.role == r.role && dist(o.centre, r.px) <= 3.0
                        })
                        .unwrap_or_else(|| panic!("{what}: invented {r:?}"));
                    let e = common::angle_err(label.heading_deg, r.heading_deg);
                    assert!(e <= 8.0, "{what}: heading off by {e:.1} deg: {r:?}");
                }
                let damaged = d
                    .robots
                    .iter()
                    .find(|r| r.team == lr.team && r.role == lr.role);
                eprintln!(
                    "{what}: {}",
                    damaged.map_or("not reported".to_string(), |r| format!(
                        "confidence {:.2} (was {before:.2})",
                        r.confidence
                    ))
                );
                if let Some(r) = damaged {
                    assert!(
                        r.confidence <= 0.75 * before,
                        "{what}: confidence {:.2} (was {before:.2})",
                        r.confidence
                    );
                }
            }
        }
    }
}

/// A blue ball instead of the red one: no ball, and its blue blob is no robot.
#[test]
fn a_blue_ball_is_not_the_ball_nor_a_robot() {
    for (l, img, cal) in frames() {
        let b = l.ball.unwrap();
        let mut m = img.clone();
        for y in (b[1] - 9.0) as u32..=(b[1] + 9.0) as u32 {
            for x in (b[0] - 9.0) as u32..=(b[0] + 9.0) as u32 {
                let p = m.get_pixel(x, y).0;
                // swap red and blue where the pixel is reddish
                if p[0] > p[2] + 30 && p[0] > p[1] + 30 {
                    m.put_pixel(x, y, image::Rgb([p[2], p[1], p[0]]));
                }
            }
        }
        let d = detect(&cal, &m);
        assert!(d.ball.is_none(), "{}: {:?}", l.image, d.ball);
        let found = no_wrong_answer(
            &Label {
                ball: None,
                ..l.clone()
            },
            &d,
            "blue ball",
        );
        assert_eq!(found, l.robots.len(), "{}", l.image);
    }
}

/// Half of the ball hidden (painted over with the floor's colour, from
/// each of four sides in turn): the ball, if still reported, is reported
/// with clearly lower confidence than the whole one, and nothing else
/// changes.
#[test]
fn a_half_hidden_ball_has_lower_confidence() {
    for (l, img, cal) in frames() {
        let b = l.ball.unwrap();
        let whole = detect(&cal, &img).ball.expect("the whole ball");
        assert!(whole.confidence >= 0.4, "{}: {whole:?}", l.image);
        let floor = plate_colour(&img, &cal, [b[0], b[1] + 14.0]);
        for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let mut m = img.clone();
            for y in (b[1] - 10.0) as u32..=(b[1] + 10.0) as u32 {
                for x in (b[0] - 10.0) as u32..=(b[0] + 10.0) as u32 {
                    let (rx, ry) = (x as f64 - whole.px[0], y as f64 - whole.px[1]);
                    if rx * dx + ry * dy >= 0.0 && rx.hypot(ry) <= 10.0 {
                        m.put_pixel(x, y, image::Rgb(floor));
                    }
                }
            }
            let d = detect(&cal, &m);
            let what = format!("ball hidden on side ({dx}, {dy})");
            let found = no_wrong_answer_ball_within(&l, &d, &what, 6.0);
            assert_eq!(found, l.robots.len(), "{} {what}", l.image);
            eprintln!("{} {what}: {:?}", l.image, d.ball);
            if let Some(half) = &d.ball {
                assert!(
                    half.confidence < 0.6 && whole.confidence - half.confidence >= 0.4,
                    "{} {what}: {half:?}, whole {whole:?}",
                    l.image
                );
            }
        }
    }
}

/// A white pitch line running under a plate (visible up to the plate's
/// edge on both sides): the robot is still found right.
#[test]
fn a_white_line_under_a_plate_changes_nothing() {
    for (l, img, cal) in frames() {
        for (i, lr) in l.robots.iter().enumerate() {
            let mut m = img.clone();
            let c = lr.centre;
            for y in 0..m.height() {
                for x in (c[0] as i64 - 2)..=(c[0] as i64 + 2) {
                    if x < 0 || x >= m.width() as i64 {
                        continue;
                    }
                    // the plate (about 14 px each side of its centre) covers it
                    if (y as f64 - c[1]).abs() <= 14.0 {
                        continue;
                    }
                    m.put_pixel(x as u32, y, image::Rgb([205, 210, 220]));
                }
            }
            let d = detect(&cal, &m);
            let found = no_wrong_answer(&l, &d, &format!("line under robot {i}"));
            assert_eq!(
                found,
                l.robots.len(),
                "{} line under robot {i}: {d:?}",
                l.image
            );
        }
    }
}

/// A plate taken from the middle of pitch1 and drawn near the top-left
/// image corner as the lens would show it there (through the camera
/// model): found with the right team and role where it was drawn.
#[test]
fn a_plate_at_the_distorted_corner_is_found() {
    // bg0: the pitch floor fills the frame, so its corners are the image's
    let l = common::label("bg0.png");
    let img = common::load("bg0.png");
    let cal = common::calibrate(&l, &img, 2);
    let mut det = Detector::new(&cal).unwrap();
    let g = det
        .frame_geometry(img.width() as usize, img.height() as usize)
        .unwrap();
    let cam = g.geometry.camera;
    let (w, h) = (img.width() as i64, img.height() as i64);
    let src = l
        .robots
        .iter()
        .find(|r| r.team == Team::Yellow && r.role == Role::Pink)
        .unwrap();
    // the source plate is covered with carpet (one robot per team and role)
    let mut base = img.clone();
    let carpet = {
        let mut px: Vec<[u8; 3]> = Vec::new();
        for a in 0..36 {
            let t = a as f64 * std::f64::consts::PI / 18.0;
            let (x, y) = (
                src.centre[0] + 24.0 * t.cos(),
                src.centre[1] + 24.0 * t.sin(),
            );
            px.push(img.get_pixel(x as u32, y as u32).0);
        }
        px.sort_by_key(|p| p[0] as u32 + p[1] as u32 + p[2] as u32);
        px[px.len() / 2]
    };
    paint_disc(&mut base, src.centre, 17.0, carpet);
    for target in [[30.0, 28.0], [553.0, 28.0], [553.0, 418.0], [60.0, 418.0]] {
        let mut m = base.clone();
        let us = cam.undistort_px(src.centre);
        let ut = cam.undistort_px(target);
        for y in (target[1] as i64 - 22)..=(target[1] as i64 + 22) {
            for x in (target[0] as i64 - 22)..=(target[0] as i64 + 22) {
                if x < 0 || y < 0 || x >= w || y >= h {
                    continue;
                }
                let u = cam.undistort_px([x as f64, y as f64]);
                // same offset from the plate centre in the ideal image
                let ideal = [us[0] + u[0] - ut[0], us[1] + u[1] - ut[1]];
                let s = cam.distort_px(ideal);
                if dist(s, src.centre) > 17.0 {
                    continue;
                }
                let (sx, sy) = (s[0].round() as u32, s[1].round() as u32);
                m.put_pixel(x as u32, y as u32, *img.get_pixel(sx, sy));
            }
        }
        if std::env::var_os("VISION_DUMP").is_some() {
            m.save(format!("/tmp/corner-{}-{}.png", target[0], target[1]))
                .unwrap();
        }
        let d = det.detect(RgbFrame::from_image(&m).unwrap()).unwrap();
        let r = d
            .robots
            .iter()
            .find(|r| dist(r.px, target) < 4.0)
            .unwrap_or_else(|| panic!("no plate at {target:?}: {d:?}"));
        assert_eq!((r.team, r.role), (Team::Yellow, Role::Pink), "{r:?}");
        assert!(dist(r.px, target) <= 1.5, "{r:?} vs {target:?}");
        // the lens turns the plate a little near the corner; the heading
        // stays within the bar of the source's
        assert!(
            common::angle_err(r.heading_deg, src.heading_deg) <= 8.0,
            "{r:?}"
        );
        assert!(r.pitch_mm[0].is_finite() && r.pitch_mm[1].is_finite());
    }
}

/// Pitch cropping: with the pitch outline excluding a robot, it is not
/// reported; everything reported lies inside the outline.
#[test]
fn nothing_is_reported_outside_the_pitch_outline() {
    let l = common::label("pitch1.png");
    let img = common::load("pitch1.png");
    let mut cal = common::calibrate(&l, &img, 2);
    // an outline that leaves out the top-left blue plate at (60, 34)
    cal.pitch.corners_px = Some([[120.0, 60.0], [630.0, 60.0], [630.0, 470.0], [120.0, 470.0]]);
    let d = detect(&cal, &img);
    assert!(
        d.robots.iter().all(|r| r.px[0] > 100.0 && r.px[1] > 50.0),
        "{d:?}"
    );
    assert_eq!(d.robots.len(), 2, "{d:?}");
    for r in &d.robots {
        assert!(r.pitch_mm[0] >= 0.0 && r.pitch_mm[1] >= 0.0, "{r:?}");
        assert!(r.pitch_mm[0] <= 3000.0 && r.pitch_mm[1] <= 2200.0, "{r:?}");
    }
    // and an outline leaving out the ball
    cal.pitch.corners_px = Some([[10.0, 10.0], [630.0, 10.0], [630.0, 300.0], [10.0, 300.0]]);
    let d = detect(&cal, &img);
    assert!(d.ball.is_none(), "{d:?}");
}

/// Junk frames: uniform, random, tiny, one pixel: no panic, nothing found.
#[test]
fn junk_frames_do_not_panic() {
    let cal = Calibration::default();
    let mut det = Detector::new(&cal).unwrap();
    for (w, h) in [(1, 1), (2, 3), (7, 5), (640, 480), (41, 1000)] {
        for fill in [0u8, 128, 255] {
            let data = vec![fill; w * h * 3];
            // a 1 x 1 frame cannot hold the pitch outline: an error, not a panic
            match det.detect_rgb(w, h, &data) {
                Ok(d) => assert!(d.robots.is_empty() && d.ball.is_none()),
                Err(e) => assert!((w, h) == (1, 1) && e.to_string().contains("corners"), "{e}"),
            }
        }
        // random colours everywhere: whatever is reported is only a hint
        let noise = common::noisy(&image::RgbImage::new(w as u32, h as u32), 120.0, 9);
        if let Ok(d) = det.detect_rgb(w, h, noise.as_raw()) {
            assert!(d.robots.iter().all(|r| r.confidence < HINT), "{d:?}");
        }
    }
    assert!(det.detect_rgb(10, 10, &[0; 299]).is_err());
}
