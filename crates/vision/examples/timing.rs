//! Rough per-stage timing on one frame (criterion benches are the
//! reference): `cargo run --release -p vision --example timing -- IMAGE`.
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;
use vision::colour::ColourLut;
use vision::segment::Segmenter;
use vision::{Detector, DetectorParams, RgbFrame};

/// This thread's CPU time (user + system), seconds, from /proc (10 ms
/// ticks): on a loaded machine it is the cost on one core, which wall time
/// is not.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // fields after the command: state is index 0, utime 11, stime 12
    (ticks(11) + ticks(12)) / 100.0
}

fn measure(n: usize, mut f: impl FnMut()) -> (f64, f64) {
    let (t, c) = (Instant::now(), cpu_s());
    for _ in 0..n {
        f();
    }
    (
        t.elapsed().as_secs_f64() / n as f64 * 1e6,
        (cpu_s() - c) / n as f64 * 1e6,
    )
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or("pitch1.png".into());
    let l = common::label(&name);
    let img = common::load(&name);
    let cal = common::calibrate(&l, &img, 2);
    let frame = RgbFrame::from_image(&img).unwrap();
    let (w, h) = (frame.width(), frame.height());
    let mut det = Detector::new(&cal).unwrap();
    det.detect(frame).unwrap();
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let (wall, cpu) = measure(n, || {
        std::hint::black_box(det.detect(frame).unwrap());
    });
    println!("detect: wall {wall:.1} us, cpu {cpu:.1} us per frame");
    let lut = ColourLut::new(&cal);
    let rows = det.frame_geometry(w, h).unwrap().rows.clone();
    let mut seg = Segmenter::new();
    for sm in [
        vision::Smoothing::None,
        vision::Smoothing::Vertical,
        vision::Smoothing::Binomial3x3,
    ] {
        let (wall, cpu) = measure(n, || seg.segment(frame.data(), w, h, &rows, &lut, sm, 5));
        println!(
            "segment {sm:?}: wall {wall:.1} us, cpu {cpu:.1} us, {} runs",
            vision::ColourName::ALL
                .iter()
                .map(|&c| seg.colour_runs(c).len())
                .sum::<usize>()
        );
    }
    let mut d2 = Detector::with_params(
        &cal,
        DetectorParams {
            resegment: false,
            ..Default::default()
        },
    )
    .unwrap();
    let (wall, cpu) = measure(n, || {
        std::hint::black_box(d2.detect(frame).unwrap());
    });
    println!("detect without re-segmentation: wall {wall:.1} us, cpu {cpu:.1} us");
    println!("candidates: {}", det.candidates().len());
}
