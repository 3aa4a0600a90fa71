//! Score the detector on the labelled real frames (colours from clicks at
//! the labels): `cargo run -p vision --example evaluate [-- CLICKS_PER_COLOUR]`.
#[path = "../tests/common/mod.rs"]
mod common;

use vision::{Detector, RgbFrame};

/// Default parameters, with the smoothing of env SMOOTH (none, vertical).
fn params_from_env() -> vision::DetectorParams {
    let mut params = vision::DetectorParams::default();
    match std::env::var("SMOOTH").as_deref() {
        Ok("none") => params.smoothing = vision::Smoothing::None,
        Ok("vertical") => params.smoothing = vision::Smoothing::Vertical,
        _ => {}
    }
    params
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("all") {
        all_choices();
        return;
    }
    let per: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2);
    for l in common::labels() {
        let img = common::load(&l.image);
        let cal = common::calibrate_from(&l, &img, per, std::env::var("REVERSE").is_ok());
        let mut det = Detector::with_params(&cal, params_from_env()).unwrap();
        let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
        let s = common::score(&l, &d);
        println!(
            "== {} ({}x{}){}",
            l.image,
            l.width,
            l.height,
            if l.hard { " [hard]" } else { "" }
        );
        for r in &s.robots {
            match (r.centre_err, r.heading_err) {
                (Some(c), Some(h)) => println!(
                    "  {} {}: centre {:.2} px, heading {:.1} deg, conf {:.2} (label {})",
                    r.team.name(),
                    r.role.name(),
                    c,
                    h,
                    r.confidence.unwrap(),
                    r.label_confidence
                ),
                _ => println!(
                    "  {} {}: MISSING (label {})",
                    r.team.name(),
                    r.role.name(),
                    r.label_confidence
                ),
            }
        }
        for e in &s.extra {
            println!("  EXTRA {e}");
        }
        match (s.ball_err, s.ball_missing, s.ball_extra) {
            (Some(e), _, _) => println!(
                "  ball {:.2} px, conf {:.2}",
                e,
                d.ball.as_ref().map_or(0.0, |b| b.confidence)
            ),
            (None, true, true) => println!("  ball WRONG at {:?}", d.ball.as_ref().map(|b| b.px)),
            (None, true, false) => println!("  ball MISSING"),
            (None, false, true) => println!("  ball EXTRA at {:?}", d.ball.as_ref().map(|b| b.px)),
            _ => println!("  no ball (correct)"),
        }
        if std::env::var("BLOBS").is_ok() {
            for r in &l.robots {
                println!("   label {:?} {:?} at {:?}", r.team, r.role, r.centre);
                for bl in det.blobs().iter().flatten() {
                    let d = ((bl.cx - r.centre[0]).powi(2) + (bl.cy - r.centre[1]).powi(2)).sqrt();
                    if d < 25.0 {
                        println!(
                            "     {:?} ({:.1},{:.1}) a={} {}x{} fill {:.2} d={:.1}",
                            bl.colour,
                            bl.cx,
                            bl.cy,
                            bl.area,
                            bl.width(),
                            bl.height(),
                            bl.fill(),
                            d
                        );
                    }
                }
            }
            for bl in det.blobs()[0].iter().take(6) {
                println!(
                    "     red ({:.1},{:.1}) a={} {}x{} fill {:.2}",
                    bl.cx,
                    bl.cy,
                    bl.area,
                    bl.width(),
                    bl.height(),
                    bl.fill()
                );
            }
            for (c, f) in &cal.colours {
                println!("   thr {:?} {:?}-{:?}", c, f.min, f.max);
            }
        }
        if std::env::var("VERBOSE").is_ok() {
            for c in det.candidates() {
                println!(
                    "   cand {:?} {:?} c=({:.1},{:.1}) a={} dots={} odd={:?} h={:.1} conf={:.2}",
                    c.team,
                    c.role,
                    c.centre.cx,
                    c.centre.cy,
                    c.centre.area,
                    c.role_dots.len(),
                    c.odd_dot.map(|b| (b.cx, b.cy, b.area)),
                    c.heading_deg,
                    c.confidence
                );
            }
        }
    }
}

/// `evaluate all`: every click choice of the tests (1 or 2 clicks per
/// colour, both orders), one line per labelled robot and choice, then the
/// worst centre and heading errors over the normal and the hard frames.
fn all_choices() {
    let mut worst: [(f64, String); 4] = std::array::from_fn(|_| (0.0, String::new()));
    for l in common::labels() {
        let img = common::load(&l.image);
        println!(
            "== {} ({}x{}){}",
            l.image,
            l.width,
            l.height,
            if l.hard { " [hard]" } else { "" }
        );
        for per in [1, 2] {
            for reverse in [false, true] {
                let cal = common::calibrate_from(&l, &img, per, reverse);
                let mut det = Detector::with_params(&cal, params_from_env()).unwrap();
                let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
                let s = common::score(&l, &d);
                let choice = format!("{per}{}", if reverse { "r" } else { "f" });
                let mut line = format!("  {choice}:");
                for (r, lr) in s.robots.iter().zip(&l.robots) {
                    let who = format!("{}{}", &r.team.name()[..1], &r.role.name()[..1]);
                    match (r.centre_err, r.heading_err, r.confidence) {
                        (Some(c), Some(h), Some(k)) => {
                            line += &format!(" {who} {c:.2}/{h:.1}/{k:.2}");
                            let base = if l.hard { 2 } else { 0 };
                            let tag = format!("{} {who} {choice}", l.image);
                            if c > worst[base].0 {
                                worst[base] = (c, tag.clone());
                            }
                            if h > worst[base + 1].0 {
                                worst[base + 1] = (h, tag);
                            }
                        }
                        _ => line += &format!(" {who} MISSING"),
                    }
                    if std::env::var("DOTS").is_ok() {
                        dots(&det, lr);
                    }
                }
                for e in &s.extra {
                    line += &format!(" EXTRA {e}");
                }
                println!("{line}");
            }
        }
    }
    println!(
        "worst normal: centre {:.2} px ({}), heading {:.1} deg ({})",
        worst[0].0, worst[0].1, worst[1].0, worst[1].1
    );
    println!(
        "worst hard: centre {:.2} px ({}), heading {:.1} deg ({})",
        worst[2].0, worst[2].1, worst[3].0, worst[3].1
    );
}

/// The candidate nearest a labelled robot: its dots against the label's.
fn dots(det: &Detector, lr: &common::LabelRobot) {
    let d = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let Some(c) = det
        .candidates()
        .iter()
        .filter(|c| c.team == lr.team && c.role == lr.role)
        .min_by(|a, b| {
            d([a.centre.cx, a.centre.cy], lr.centre)
                .total_cmp(&d([b.centre.cx, b.centre.cy], lr.centre))
        })
    else {
        return;
    };
    let e = |p: [f64; 2], q: [f64; 2]| format!("({:+.2},{:+.2})", p[0] - q[0], p[1] - q[1]);
    let mut s = format!(
        "      centre {} a={} odd {}",
        e([c.centre.cx, c.centre.cy], lr.centre),
        c.centre.area,
        e(c.odd_px, lr.odd_dot)
    );
    for b in &c.role_dots {
        let p = [b.cx, b.cy];
        let near = lr
            .other_dots
            .iter()
            .min_by(|a, b| d(**a, p).total_cmp(&d(**b, p)))
            .unwrap();
        s += &format!(" {}", e(p, *near));
    }
    println!("{s} conf {:.2}", c.confidence);
}
