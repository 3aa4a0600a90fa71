//! Receive + parse + compile throughput on the host: whole radio packets fed
//! byte by byte into `Firmware::on_byte` (receiver, checksum, base64, ack,
//! program decode, compile into the queue, start of the first command).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use firmware::{Config, Firmware, GrabberMotion, Hardware};
use protocol::{DataRepr, DeviceId, Instruction, Program};
use std::hint::black_box;

/// Hardware that does nothing, so only the core is measured.
struct NullHw;

impl Hardware for NullHw {
    fn set_motors(&mut self, _: i16, _: i16) {}
    fn brake(&mut self) {}
    fn encoders(&mut self) -> [i32; 2] {
        [0, 0]
    }
    fn set_kicker(&mut self, _: bool) {}
    fn set_grabbers(&mut self, _: GrabberMotion) {}
    fn serial_write(&mut self, bytes: &[u8]) {
        black_box(bytes);
    }
}

/// 100 packets of typical programs (the CLI contract's example and shorter
/// ones), each starting with an interruptible command so the queue never
/// fills.
fn stream() -> (Vec<u8>, usize) {
    let programs: [&[Instruction]; 4] = [
        &[
            Instruction::Spin(900),
            Instruction::Move(300),
            Instruction::Kick(200),
            Instruction::OpenGrabbers,
            Instruction::CloseGrabbers,
            Instruction::Speed(200),
            Instruction::Wait(100),
            Instruction::Brake(50),
        ],
        &[Instruction::Seq(1), Instruction::Move(-250)],
        &[
            Instruction::Spin(-2700),
            Instruction::Move(800),
            Instruction::OpenGrabbers,
        ],
        &[Instruction::Wait(10), Instruction::Kick(300)],
    ];
    let mut out = Vec::new();
    for k in 0..100 {
        let mut items = programs[k % programs.len()].to_vec();
        // Distinct sequence numbers: nothing is dropped as a duplicate.
        if let Some(Instruction::Seq(n)) = items.first_mut() {
            *n = k as u16;
        }
        let p = Program::from_instructions(&items).unwrap();
        let mut bytes = [0u8; 40];
        let n = p.encode(&mut bytes).unwrap();
        let mut line = [0u8; 64];
        let m = DataRepr {
            target: DeviceId::ROBOT_2,
            source: DeviceId::COMPUTER,
            payload: &bytes[..n],
        }
        .emit(&mut line)
        .unwrap();
        out.extend_from_slice(&line[..m]);
    }
    (out, 100)
}

fn bench(c: &mut Criterion) {
    let (bytes, packets) = stream();
    // Every packet must really be accepted and compiled, or the figure lies.
    let mut fw = Firmware::new(Config::new(b'2'));
    for (i, &byte) in bytes.iter().enumerate() {
        fw.on_byte(byte, i as u32, &mut NullHw);
    }
    assert_eq!(usize::from(fw.stats().programs), packets);
    assert_eq!(fw.receiver_stats().dropped(), 0);
    let mut g = c.benchmark_group("receive_parse_compile");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function(format!("{packets}_packets_{}_bytes", bytes.len()), |b| {
        b.iter(|| {
            let mut fw = Firmware::new(Config::new(b'2'));
            let mut hw = NullHw;
            for (i, &byte) in bytes.iter().enumerate() {
                fw.on_byte(byte, i as u32, &mut hw);
            }
            black_box(fw.stats().programs)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
