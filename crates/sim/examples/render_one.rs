//! Render one random scene with four robots to a PNG and print its truth:
//! `cargo run -p sim --example render_one -- SEED OUT.png`.
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = match args.get(1).map(|s| s.parse()) {
        None => 1,
        Some(Ok(s)) => s,
        Some(Err(e)) => {
            eprintln!("SEED: {e}");
            std::process::exit(2);
        }
    };
    let out = args.get(2).cloned().unwrap_or_else(|| "frame.png".into());
    let mut r = sim::Renderer::new(sim::RenderParams::default()).expect("default renderer");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut scene = sim::random_scene(&mut rng);
    while scene.robots.len() < 4 {
        scene = sim::random_scene(&mut rng);
    }
    let (rgb, truth) = r.render(&scene);
    let png = sim::render::encode_png(&rgb, 640, 480).expect("PNG");
    if let Err(e) = std::fs::write(&out, png) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!("{truth:?}");
}
