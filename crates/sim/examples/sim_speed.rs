//! CPU-time friendly run of the match-like loop (60 simulated seconds,
//! four robots on the real firmware, a command every 100 ms per team,
//! frames at 30 fps unless `--no-render`):
//! `perf stat -e task-clock target/release/examples/sim_speed [--no-render]`.
use std::time::{Duration, Instant};

use comms::Link;
use protocol::{DataRepr, DeviceId};
use sim::{SimParams, Simulation};
use vision::Team;

const PROGRAMS: [&[u8]; 4] = [
    &[0x02, 0x90, 0x01],
    &[0x03, 0x10, 0x0e],
    &[0x06, 0x02, 0xc8, 0x00],
    &[0x07, 0x03, 0xf0, 0xf1],
];

fn main() {
    let render = !std::env::args().any(|a| a == "--no-render");
    let mut p = SimParams::default();
    p.rules.half_length_s = 1e7;
    let mut sim = Simulation::new(p).unwrap();
    let mut links = [
        sim.computer_link(Team::Yellow),
        sim.computer_link(Team::Blue),
    ];
    let (mut k, mut next_cmd, mut next_frame) = (0usize, Duration::ZERO, Duration::ZERO);
    let mut frame = Vec::new();
    let (mut line, mut rx) = ([0u8; 64], [0u8; 256]);
    let t = Instant::now();
    while sim.now() < Duration::from_secs(60) {
        let now = sim.now();
        if now >= next_cmd {
            next_cmd += Duration::from_millis(100);
            for link in &mut links {
                let id = if k % 2 == 0 {
                    DeviceId::ROBOT_1
                } else {
                    DeviceId::ROBOT_2
                };
                let payload = PROGRAMS[(k / 2) % PROGRAMS.len()];
                let n = DataRepr {
                    target: id,
                    source: DeviceId::COMPUTER,
                    payload,
                }
                .emit(&mut line)
                .unwrap();
                link.write(&line[..n], now).unwrap();
                while link.read(&mut rx, now).unwrap() > 0 {}
            }
            k += 1;
        }
        sim.step(Duration::from_millis(2));
        if render && sim.now() >= next_frame {
            std::hint::black_box(sim.render_into(&mut frame));
            next_frame += Duration::from_micros(33_333);
        }
    }
    println!(
        "render {render}: 60 s simulated in {:?} wall, score {:?}",
        t.elapsed(),
        sim.score()
    );
}
