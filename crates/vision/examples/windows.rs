//! Coarse-to-fine at work on one labelled frame: wall time per detection
//! over N runs (env N, default 2000), the full-resolution windows and how
//! many pixels they cover; COUNT=1 prints coarse blob counts per colour,
//! SHOW=1 every window, PNG=out.png the frame with the windows drawn; `full` as second argument runs one full pass instead.
//! `cargo run --release -p vision --example windows -- pitch1.png [full]`
#[path = "../tests/common/mod.rs"]
mod common;
use vision::{Detector, DetectorParams, RgbFrame};
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let l = common::label(&a[0]);
    let img = common::load(&a[0]);
    let cal = common::calibrate(&l, &img, 2);
    let c2f = a.get(1).is_none_or(|v| v != "full");
    let params = DetectorParams {
        coarse_to_fine: c2f,
        ..DetectorParams::default()
    };
    let mut d = Detector::with_params(&cal, params).unwrap();
    let f = RgbFrame::from_image(&img).unwrap();
    d.detect(f).unwrap();
    let t = std::time::Instant::now();
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    for _ in 0..n {
        std::hint::black_box(d.detect(f).unwrap());
    }
    if std::env::var("COUNT").is_ok() {
        for (i, l) in d.coarse_blobs().iter().enumerate() {
            let n8 = l.iter().filter(|b| b.area >= 8).count();
            let n16 = l.iter().filter(|b| b.area >= 16).count();
            let red_ball = l
                .iter()
                .filter(|b| {
                    b.area >= 15
                        && b.width().min(b.height()) >= 2
                        && b.width().max(b.height()) <= 30
                })
                .count();
            println!(
                "  colour {i}: {} coarse, >=8px {n8}, >=16px {n16}, ball-ish {red_ball}",
                l.len()
            );
        }
    }
    if std::env::var("SHOW").is_ok() {
        for w in d.windows() {
            println!("  window {:?} {}x{}", w, w.2 - w.0 + 1, w.3 - w.1 + 1);
        }
    }
    if let Ok(out) = std::env::var("PNG") {
        // the frame with every window's outline drawn in white
        let mut im = img.clone();
        let (w, h) = (im.width() as usize, im.height() as usize);
        for &(x0, y0, x1, y1) in d.windows() {
            let (x1, y1) = (x1.min(w - 1), y1.min(h - 1));
            for x in x0..=x1 {
                im.put_pixel(x as u32, y0 as u32, image::Rgb([255, 255, 255]));
                im.put_pixel(x as u32, y1 as u32, image::Rgb([255, 255, 255]));
            }
            for y in y0..=y1 {
                im.put_pixel(x0 as u32, y as u32, image::Rgb([255, 255, 255]));
                im.put_pixel(x1 as u32, y as u32, image::Rgb([255, 255, 255]));
            }
        }
        im.save(&out).expect("writing PNG");
    }
    println!(
        "{:.1} us per frame, windows {} fine px {}",
        t.elapsed().as_secs_f64() / n as f64 * 1e6,
        d.windows().len(),
        d.fine_pixels()
    );
}
