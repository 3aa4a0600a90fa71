//! Print the blobs and plate candidates near a point (a debugging aid):
//! `cargo run -p vision --example blobs -- CAL.toml IMAGE X,Y [RADIUS]`.
use vision::{Calibration, Detector, RgbFrame};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 3 {
        eprintln!("usage: blobs CAL.toml IMAGE X,Y [RADIUS]");
        std::process::exit(2);
    }
    let cal = Calibration::load(std::path::Path::new(&a[0])).unwrap_or_else(|e| panic!("{e}"));
    let mut img = vision::load_rgb(std::path::Path::new(&a[1])).unwrap_or_else(|e| panic!("{e}"));
    // BRIGHTNESS=0.55: scale the frame first (robustness checks)
    if let Some(k) = std::env::var("BRIGHTNESS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
    {
        for p in img.pixels_mut() {
            p.0 = p.0.map(|v| (v as f64 * k).round().clamp(0.0, 255.0) as u8);
        }
    }
    let (x, y) = a[2].split_once(',').expect("X,Y");
    let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
    let r: f64 = a.get(3).and_then(|v| v.parse().ok()).unwrap_or(25.0);
    let mut det = Detector::new(&cal).unwrap();
    let d = det.detect(RgbFrame::from_image(&img).unwrap()).unwrap();
    for b in det.blobs().iter().flatten() {
        if ((b.cx - x).powi(2) + (b.cy - y).powi(2)).sqrt() < r {
            println!(
                "{:?} ({:.1},{:.1}) area {} {}x{} fill {:.2}",
                b.colour,
                b.cx,
                b.cy,
                b.area,
                b.width(),
                b.height(),
                b.fill()
            );
        }
    }
    for c in det.candidates() {
        println!(
            "cand {:?} {:?} ({:.1},{:.1}) dots {} odd {:?} heading {:.1} conf {:.2}",
            c.team,
            c.role,
            c.centre.cx,
            c.centre.cy,
            c.role_dots.len(),
            c.odd_dot.map(|b| (b.cx, b.cy)),
            c.heading_deg,
            c.confidence
        );
    }
    println!("{}", serde_json::to_string(&d).unwrap());
}
