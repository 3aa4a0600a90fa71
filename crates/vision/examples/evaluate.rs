//! Score the detector on the labelled real frames (colours from clicks at
//! the labels): `cargo run -p vision --example evaluate [-- CLICKS_PER_COLOUR]`.
#[path = "../tests/common/mod.rs"]
mod common;

use vision::{Detector, RgbFrame};

fn main() {
    let per: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2);
    for l in common::labels() {
        let img = common::load(&l.image);
        let cal = common::calibrate_from(&l, &img, per, std::env::var("REVERSE").is_ok());
        let mut params = vision::DetectorParams::default();
        match std::env::var("SMOOTH").as_deref() {
            Ok("none") => params.smoothing = vision::Smoothing::None,
            Ok("vertical") => params.smoothing = vision::Smoothing::Vertical,
            _ => {}
        }
        let mut det = Detector::with_params(&cal, params).unwrap();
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
            (Some(e), _, _) => println!("  ball {:.2} px", e),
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

#[allow(dead_code)]
fn unused() {}
