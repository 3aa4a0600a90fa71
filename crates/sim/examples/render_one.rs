//! Render one random scene to a PNG: `cargo run -p sim --example render_one -- SEED OUT.png`.
use rand::SeedableRng;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let out = args.get(2).cloned().unwrap_or_else(|| "frame.png".into());
    let mut r = sim::Renderer::new(sim::RenderParams::default()).expect("renderer");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut scene = sim::random_scene(&mut rng);
    while scene.robots.len() < 4 {
        scene = sim::random_scene(&mut rng);
    }
    let (rgb, truth) = r.render(&scene);
    std::fs::write(&out, sim::render::encode_png(&rgb, 640, 480).expect("png")).expect("write");
    println!("{truth:?}");
    println!("corners {:?}", r.calibration().pitch.corners_px);
    for (x, y) in (182usize..200).map(|x| (x, 200usize)) {
        let i = (y * 640 + x) * 3;
        println!("bg {x},{y}: {:?}", &r.background()[i..i + 3]);
    }
}
#[allow(dead_code)]
fn dbg() {}
