//! The reliability scenario of issue 5, shared by the test
//! (`tests/reliability.rs`, which runs the full 10000 programs per mode and
//! asserts on the outcome) and the example that prints the figures
//! (`examples/reliability.rs`, 10000 programs by default, N on request).
//!
//! One simulated radio channel (`comms::sim_radio`) with three endpoints:
//! the computer (a `CommsManager` over a `ChannelLink`) and two robots, each
//! running the real firmware core (`firmware::Firmware`) on the host model
//! robot. Everything runs in simulated time.
//!
//! Program `k` (1-based, unique) is `wait k` plus a move and a spin derived
//! from `k`, sent to a random robot; the wait's argument identifies it. Each
//! robot also feeds its radio bytes through a shadow copy of the robot
//! receiver (the same `protocol::RobotReceiver` the firmware uses), so that
//! when the firmware's program counter goes up we know exactly which payload
//! it accepted, and compare it byte for byte with what the computer sent:
//! - the payload of a program sent to this robot: an execution of it;
//! - the payload of a program sent to the other robot: a wrong-robot execution;
//! - anything else: a corrupted program executed.
#![allow(dead_code)]

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use std::time::Duration;

use comms::{
    Channel, ChannelLink, CommsConfig, CommsManager, CommsStats, EndpointId, Link, RadioParams,
};
use firmware::model::{ModelParams, ModelRobot};
use firmware::{Config, Firmware};
use protocol::{DeviceId, Instruction, Kind, Packet, Program, RobotReceiver, trim_line_end};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub programs: u32,
    pub packet_loss: f64,
    pub byte_corruption: f64,
    pub sequence_numbers: bool,
    pub seed: u64,
    /// Gap between two sends (to either robot), uniform in this range.
    pub gap_min: Duration,
    pub gap_max: Duration,
}

impl Scenario {
    /// The bar: 30 % loss, 1 % byte corruption.
    pub fn bar(programs: u32, sequence_numbers: bool) -> Self {
        Scenario {
            programs,
            packet_loss: 0.3,
            byte_corruption: 0.01,
            sequence_numbers,
            seed: 2016,
            gap_min: Duration::from_millis(20),
            gap_max: Duration::from_millis(400),
        }
    }
}

/// What happened.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    pub sent: [u32; 2],
    /// Distinct programs executed at least once.
    pub executed: [u32; 2],
    /// Extra executions of a program already executed (lost ack, resend).
    pub executed_twice: [u32; 2],
    /// Executions of a program sent to the other robot.
    pub wrong_robot: u32,
    /// Executions of a payload nobody sent.
    pub corrupted_executed: u32,
    /// Frames for this robot with a corrupted payload that nevertheless
    /// passed the receiver's checks (executed or not).
    pub corrupted_accepted: u32,
    /// Last program executed by each robot equals the last one sent to it.
    pub newest_last: [bool; 2],
    pub last_sent: [u32; 2],
    pub last_executed: [u32; 2],
    /// Send-to-ack times of both robots together.
    pub latencies: Vec<Duration>,
    pub stats: CommsStats,
    pub firmware_duplicates_dropped: [u16; 2],
    pub firmware_refused: [u16; 2],
    pub sim_time: Duration,
    pub unacked_at_end: u32,
}

struct SimRobot {
    firmware: Firmware,
    /// The model robot; its serial output goes to the radio.
    body: ModelRobot,
    link: ChannelLink,
    shadow: RobotReceiver,
    last_poll_ms: u32,
}

fn ms(t: Duration) -> u32 {
    t.as_millis() as u32
}

fn program(k: u32, rng: &mut ChaCha8Rng) -> Program {
    let wait = u16::try_from(k).expect("at most 65535 programs");
    Program::from_instructions(&[
        Instruction::Wait(wait),
        Instruction::Move(rng.random_range(-500..=500)),
        Instruction::Spin(rng.random_range(-5400..=5400)),
    ])
    .expect("fits")
}

/// Run `s` to the end (every robot's newest program acked, or 120 s of
/// simulated time after the last send).
pub fn run(s: &Scenario) -> Outcome {
    let params = RadioParams {
        packet_loss: s.packet_loss,
        byte_corruption: s.byte_corruption,
        seed: s.seed,
        ..RadioParams::default()
    };
    let channel = Rc::new(RefCell::new(Channel::new(params, 3)));
    let config = CommsConfig {
        sequence_numbers: s.sequence_numbers,
        seed: s.seed ^ 0x5eed,
        ..CommsConfig::default()
    };
    let mut mgr = CommsManager::new(ChannelLink::new(channel.clone(), EndpointId(0)), config)
        .expect("valid config");
    let ids = [DeviceId::ROBOT_1, DeviceId::ROBOT_2];
    let mut robots: Vec<SimRobot> = ids
        .iter()
        .enumerate()
        .map(|(i, id)| SimRobot {
            firmware: Firmware::new(Config::new(id.as_byte())),
            body: ModelRobot::new(ModelParams::default()),
            link: ChannelLink::new(channel.clone(), EndpointId(i + 1)),
            shadow: RobotReceiver::new(protocol::AddressFilter::only(*id)),
            last_poll_ms: 0,
        })
        .collect();

    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    // payload bytes as sent (seq included) -> (robot index, program number)
    let mut sent_payloads: HashMap<Vec<u8>, (usize, u32)> = HashMap::new();
    let mut out = Outcome::default();
    let mut executions: [HashMap<u32, u32>; 2] = [HashMap::new(), HashMap::new()];
    let mut sent_count = 0u32;
    let mut next_send = Duration::ZERO;
    let mut last_send_at = Duration::ZERO;
    let mut t = Duration::ZERO;
    let step = Duration::from_millis(1);
    let poll_every_ms = 10;
    let mut buf = [0u8; 256];

    loop {
        // 1. The computer: new program when due.
        if sent_count < s.programs && t >= next_send {
            sent_count += 1;
            let r = rng.random_range(0..2usize);
            let p = program(sent_count, &mut rng);
            mgr.send(ids[r], &p, t).expect("valid program");
            // The payload as framed (sequence number included).
            let frame = mgr.pending_frame(ids[r]).expect("just sent").to_vec();
            let packet = Packet::new_checked(trim_line_end(&frame)).expect("valid frame");
            let mut pb = [0u8; 64];
            let payload = packet.decode_payload(&mut pb).expect("valid payload");
            sent_payloads.insert(payload.to_vec(), (r, sent_count));
            out.sent[r] += 1;
            out.last_sent[r] = sent_count;
            last_send_at = t;
            let gap = rng.random_range(s.gap_min.as_micros()..=s.gap_max.as_micros());
            next_send = t + Duration::from_micros(gap as u64);
        }
        let _ = mgr.poll(t);

        // 2. The robots.
        for (i, robot) in robots.iter_mut().enumerate() {
            let now_ms = ms(t);
            loop {
                let n = robot.link.read(&mut buf, t).unwrap_or(0);
                if n == 0 {
                    break;
                }
                for &b in &buf[..n] {
                    let accepted = match robot.shadow.push(b) {
                        Some(Ok(p)) if p.kind() == Kind::Data => {
                            let mut pb = [0u8; 64];
                            p.decode_payload(&mut pb).ok().map(|x| x.to_vec())
                        }
                        _ => None,
                    };
                    if let Some(payload) = &accepted {
                        if sent_payloads.get(payload).is_none_or(|&(r, _)| r != i) {
                            out.corrupted_accepted += 1;
                        }
                    }
                    let before = robot.firmware.stats().programs;
                    robot.firmware.on_byte(b, now_ms, &mut robot.body);
                    if robot.firmware.stats().programs != before {
                        match accepted.as_ref().and_then(|p| sent_payloads.get(p)) {
                            Some(&(r, k)) if r == i => {
                                *executions[i].entry(k).or_insert(0) += 1;
                                out.last_executed[i] = k;
                            }
                            Some(_) => out.wrong_robot += 1,
                            None => out.corrupted_executed += 1,
                        }
                    }
                }
            }
            if now_ms.wrapping_sub(robot.last_poll_ms) >= poll_every_ms {
                let dt = now_ms - robot.last_poll_ms;
                robot.body.advance(dt);
                robot.last_poll_ms = now_ms;
                robot.firmware.poll(now_ms, &mut robot.body);
            }
            let serial = robot.body.serial().to_vec();
            if !serial.is_empty() {
                robot.body.clear_serial();
                let _ = robot.link.write(&serial, t);
            }
        }

        let all_sent = sent_count >= s.programs;
        let settled = all_sent && !ids.iter().any(|&id| mgr.is_pending(id));
        if settled || (all_sent && t > last_send_at + Duration::from_secs(120)) {
            break;
        }

        // 3. Advance time: 1 ms while anything is in flight, else jump.
        let ch = channel.borrow();
        let in_flight = (0..3).any(|e| ch.next_arrival(EndpointId(e)).is_some());
        drop(ch);
        let mut next = t + step;
        if !in_flight {
            let mut candidates = vec![t + Duration::from_millis(u64::from(poll_every_ms))];
            if sent_count < s.programs {
                candidates.push(next_send);
            }
            if let Some(d) = mgr.next_deadline() {
                candidates.push(d);
            }
            let jump = candidates.into_iter().min().unwrap_or(next);
            next = next.max(jump);
        }
        t = next;
    }
    // Let the robots settle their last commands' events (nothing else to do).
    out.sim_time = t;
    for i in 0..2 {
        out.executed[i] = executions[i].len() as u32;
        out.executed_twice[i] = executions[i].values().map(|&n| n - 1).sum();
        out.newest_last[i] = out.sent[i] == 0 || out.last_executed[i] == out.last_sent[i];
        out.firmware_duplicates_dropped[i] = robots[i].firmware.stats().duplicates;
        out.firmware_refused[i] = robots[i].firmware.stats().refused;
        if let Some(l) = mgr.latency(ids[i]) {
            out.latencies.extend_from_slice(&l.samples);
        }
    }
    out.unacked_at_end = ids.iter().filter(|&&id| mgr.is_pending(id)).count() as u32;
    out.stats = mgr.stats().clone();
    out
}
