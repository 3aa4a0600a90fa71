//! Physics alone: 4 robots driving about and a ball, one simulated second
//! per iteration. Bar: at least 1000x real time (<= 1 ms per iteration).

use criterion::{Criterion, criterion_group, criterion_main};
use sim::{Actuators, Physics, PhysicsParams, Pose2d};

fn setup() -> Physics {
    let mut p = Physics::new(PhysicsParams::default(), 7).unwrap();
    let starts = [
        ([600.0, 700.0], 0.3),
        ([600.0, 1500.0], -0.3),
        ([2400.0, 700.0], 2.8),
        ([2400.0, 1500.0], 3.4),
    ];
    for (i, (mm, h)) in starts.into_iter().enumerate() {
        let r = p.add_robot(Pose2d { mm, heading: h });
        let m = [200 - 20 * i as i16, 160 + 25 * i as i16];
        p.set_actuators(
            r,
            Actuators {
                motors: m,
                ..Default::default()
            },
        );
    }
    p.place_ball([1500.0, 1100.0], [900.0, 400.0]);
    p
}

fn bench(c: &mut Criterion) {
    let mut p = setup();
    let steps = (1.0 / p.params().dt).round() as usize;
    c.bench_function("physics_1s_4_robots_ball", |b| {
        b.iter(|| {
            for _ in 0..steps {
                p.step();
            }
            if p.steps() % (steps as u64 * 20) == 0 {
                p = setup();
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
