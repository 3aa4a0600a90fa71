//! Instruction-count friendly physics run (the bench's scene, 60 simulated
//! seconds): `perf stat -e instructions:u target/release/examples/physics_speed`.
use sim::{Actuators, Physics, PhysicsParams, Pose2d};
fn main() {
    let ccd = std::env::args().any(|a| a == "--ccd");
    let params = PhysicsParams {
        ccd,
        ..PhysicsParams::default()
    };
    let mut p = Physics::new(params, 7).unwrap();
    let starts = [
        ([600.0, 700.0], 0.3),
        ([600.0, 1500.0], -0.3),
        ([2400.0, 700.0], 2.8),
        ([2400.0, 1500.0], 3.4),
    ];
    for (i, (mm, h)) in starts.into_iter().enumerate() {
        let r = p.add_robot(Pose2d { mm, heading: h });
        p.set_actuators(
            r,
            Actuators {
                motors: [200 - 20 * i as i16, 160 + 25 * i as i16],
                ..Default::default()
            },
        );
    }
    p.place_ball([1500.0, 1100.0], [900.0, 400.0]);
    let t = std::time::Instant::now();
    for _ in 0..6000 {
        p.step();
    }
    println!(
        "ccd {ccd}: 60 s simulated in {:?}; ball {:?}",
        t.elapsed(),
        p.ball_mm()
    );
}
