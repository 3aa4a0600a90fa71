//! Full detection (decoded RGB buffer in, detections out) on the real
//! frames, colours calibrated from clicks at the labels; also 1280 x 960
//! (upscaled) to see how the cost grows with resolution.
//! `cargo bench -p vision --bench detect`
#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vision::{Detector, DetectorParams, RgbFrame, Smoothing};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("detect");
    for name in [
        "pitch1.png",
        "blurred-7501adb.jpg",
        "interference.png",
        "empty-pitch303.png",
    ] {
        let l = common::label(name);
        let img = common::load(name);
        let cal = if l.robots.is_empty() {
            common::calibrate(&common::label("pitch1.png"), &common::load("pitch1.png"), 2)
        } else {
            common::calibrate(&l, &img, 2)
        };
        let mut det = Detector::new(&cal).unwrap();
        let frame = RgbFrame::from_image(&img).unwrap();
        det.detect(frame).unwrap();
        g.bench_function(format!("640x480/{name}"), |b| {
            b.iter(|| black_box(det.detect(black_box(frame)).unwrap()))
        });
        if name == "pitch1.png" {
            for (label, sm) in [
                ("no-smoothing", Smoothing::None),
                ("vertical", Smoothing::Vertical),
            ] {
                let params = DetectorParams {
                    smoothing: sm,
                    ..DetectorParams::default()
                };
                let mut d2 = Detector::with_params(&cal, params).unwrap();
                d2.detect(frame).unwrap();
                g.bench_function(format!("640x480/{name}/{label}"), |b| {
                    b.iter(|| black_box(d2.detect(black_box(frame)).unwrap()))
                });
            }
            let big =
                image::imageops::resize(&img, 1280, 960, image::imageops::FilterType::Triangle);
            let frame = RgbFrame::from_image(&big).unwrap();
            det.detect(frame).unwrap();
            g.bench_function(format!("1280x960/{name}"), |b| {
                b.iter(|| black_box(det.detect(black_box(frame)).unwrap()))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
