//! One 640 x 480 frame with four robots and the ball. Bar: <= 2 ms median.

use criterion::{Criterion, criterion_group, criterion_main};
use sim::{RenderParams, Renderer, Scene, SceneRobot};
use vision::{Role, Team};

fn bench(c: &mut Criterion) {
    let mut r = Renderer::new(RenderParams::default()).unwrap();
    let robot = |team, role, mm, h| SceneRobot {
        team,
        role,
        mm,
        heading: h,
        grabber_opening: 1.0,
    };
    let scene = Scene {
        robots: vec![
            robot(Team::Yellow, Role::Pink, [400.0, 300.0], 0.2),
            robot(Team::Yellow, Role::Green, [1500.0, 1100.0], 1.7),
            robot(Team::Blue, Role::Pink, [2700.0, 1950.0], 3.5),
            robot(Team::Blue, Role::Green, [2000.0, 600.0], 5.2),
        ],
        ball: Some([1000.0, 1500.0]),
    };
    let mut out = Vec::new();
    c.bench_function("render_640x480_4_robots_ball", |b| {
        b.iter(|| r.render_into(&scene, &mut out))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
