//! The whole simulation without vision or planner: four robots running the
//! real firmware, commands over the simulated radio every 200 ms per robot,
//! one simulated second per iteration.
//!
//! - `match_loop_1s_30fps`: plus a rendered 640 x 480 frame every 33 ms.
//!   Bar: at least 20x real time (<= 50 ms per iteration).
//! - `sim_no_render_1s`: physics + firmware + radio only (compare with the
//!   `physics` bench's bare rapier figure).

use std::time::Duration;

use comms::{ChannelLink, Link};
use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{DataRepr, DeviceId};
use sim::{SimParams, Simulation};
use vision::Team;

struct Driver {
    links: [ChannelLink; 2],
    k: usize,
    next_cmd_ms: u64,
}

const PROGRAMS: [&[u8]; 4] = [
    &[0x02, 0x90, 0x01],       // move 400
    &[0x03, 0x10, 0x0e],       // spin 60 degrees
    &[0x06, 0x02, 0xc8, 0x00], // open, move 200
    &[0x07, 0x03, 0xf0, 0xf1], // close, spin back
];

impl Driver {
    fn new(sim: &Simulation) -> Self {
        Driver {
            links: [
                sim.computer_link(Team::Yellow),
                sim.computer_link(Team::Blue),
            ],
            k: 0,
            next_cmd_ms: 0,
        }
    }

    fn drive(&mut self, sim: &Simulation) {
        let now = sim.now();
        if (now.as_millis() as u64) < self.next_cmd_ms {
            return;
        }
        self.next_cmd_ms += 100;
        let mut line = [0u8; 64];
        let mut rx = [0u8; 256];
        for link in &mut self.links {
            let id = if self.k % 2 == 0 {
                DeviceId::ROBOT_1
            } else {
                DeviceId::ROBOT_2
            };
            let p = PROGRAMS[(self.k / 2) % PROGRAMS.len()];
            let n = DataRepr {
                target: id,
                source: DeviceId::COMPUTER,
                payload: p,
            }
            .emit(&mut line)
            .unwrap();
            link.write(&line[..n], now).unwrap();
            while link.read(&mut rx, now).unwrap() > 0 {}
        }
        self.k += 1;
    }
}

fn run_second(sim: &mut Simulation, d: &mut Driver, frame: Option<&mut Vec<u8>>) {
    let end = sim.now() + Duration::from_secs(1);
    let mut next_frame = sim.now();
    let mut frame = frame;
    while sim.now() < end {
        d.drive(sim);
        sim.step(Duration::from_millis(2));
        if let Some(f) = frame.as_deref_mut() {
            if sim.now() >= next_frame {
                std::hint::black_box(sim.render_into(f));
                next_frame += Duration::from_micros(33_333);
            }
        }
    }
}

/// A match that does not end during the bench.
fn params() -> SimParams {
    let mut p = SimParams::default();
    p.rules.half_length_s = 1e7;
    p
}

fn bench(c: &mut Criterion) {
    let mut sim = Simulation::new(params()).unwrap();
    let mut d = Driver::new(&sim);
    let mut frame = Vec::new();
    c.bench_function("match_loop_1s_30fps", |b| {
        b.iter(|| run_second(&mut sim, &mut d, Some(&mut frame)))
    });
    let mut sim = Simulation::new(params()).unwrap();
    let mut d = Driver::new(&sim);
    c.bench_function("sim_no_render_1s", |b| {
        b.iter(|| run_second(&mut sim, &mut d, None))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
