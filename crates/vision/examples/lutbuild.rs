//! Time of one colour-table build (a new light step of the lighting
//! compensation builds one): 20 compensated tables of pitch1's clicked
//! thresholds at gains 0.6 to 1.36, min / median / max.
//! `cargo run --release -p vision --example lutbuild`
#[path = "../tests/common/mod.rs"]
mod common;
fn main() {
    let l = common::label("pitch1.png");
    let img = common::load("pitch1.png");
    let cal = common::calibrate(&l, &img, 2);
    let ranges = vision::ColourName::ALL.map(|c| cal.colour(c));
    let mut t = Vec::new();
    for i in 0..20 {
        let g = 0.6 + 0.04 * i as f64;
        let t0 = std::time::Instant::now();
        let lut = vision::colour::ColourLut::compensated(ranges, [g, g * 1.05, g * 0.95]);
        std::hint::black_box(&lut);
        t.push(t0.elapsed().as_secs_f64() * 1000.0);
    }
    t.sort_by(|a, b| a.total_cmp(b));
    println!(
        "table build: min {:.1} ms median {:.1} ms max {:.1} ms",
        t[0], t[10], t[19]
    );
}
