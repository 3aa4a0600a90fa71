//! Test support: a fake radio stick on the master side of a pseudo-terminal.
//!
//! The code under test opens the pty's slave path as a serial port (the real
//! serial code path). The fake stick thread answers the AT set-up commands
//! with `OK`, then, after `ATDN` (or straight away in data mode), passes the
//! radio bytes to a [`Robot`] and writes back what the robot sends.
//!
//! Shared by comms' and touchline's tests (`#[path]`-included); real time
//! is fine here, this is a test harness, not library code.
#![allow(dead_code)]

use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::fcntl::{FcntlArg, FdFlag, OFlag, fcntl};
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};

/// The robot on the far side of the stick.
pub trait Robot: Send + 'static {
    /// One radio byte from the computer; append any reply to `out`.
    fn on_byte(&mut self, byte: u8, now_ms: u32, out: &mut Vec<u8>);
    /// Called about every millisecond.
    fn poll(&mut self, _now_ms: u32, _out: &mut Vec<u8>) {}
}

/// Acks every valid packet for `id` (an echo/ack responder) and records the
/// payloads it received.
pub struct AckRobot {
    pub rx: protocol::Receiver<60>,
    pub received: Arc<Mutex<Vec<Vec<u8>>>>,
}

impl AckRobot {
    pub fn new(id: protocol::DeviceId) -> (Self, Arc<Mutex<Vec<Vec<u8>>>>) {
        let received = Arc::new(Mutex::new(Vec::new()));
        (
            AckRobot {
                rx: protocol::Receiver::new(protocol::AddressFilter::only(id)),
                received: received.clone(),
            },
            received,
        )
    }
}

impl Robot for AckRobot {
    fn on_byte(&mut self, byte: u8, _now_ms: u32, out: &mut Vec<u8>) {
        if let Some(Ok(p)) = self.rx.push(byte) {
            if let Some(ack) = protocol::AckRepr::for_packet(&p) {
                out.extend_from_slice(&ack.to_bytes());
            }
            let mut buf = [0u8; 64];
            if let Ok(payload) = p.decode_payload(&mut buf) {
                self.received.lock().unwrap().push(payload.to_vec());
            }
        }
    }
}

/// Records every byte the computer sends over the radio and answers
/// nothing (to check what a listener writes back, e.g. its acks).
pub struct RecordingRobot {
    pub bytes: Arc<Mutex<Vec<u8>>>,
}

impl RecordingRobot {
    pub fn new() -> (Self, Arc<Mutex<Vec<u8>>>) {
        let bytes = Arc::new(Mutex::new(Vec::new()));
        (
            RecordingRobot {
                bytes: bytes.clone(),
            },
            bytes,
        )
    }
}

impl Robot for RecordingRobot {
    fn on_byte(&mut self, byte: u8, _now_ms: u32, _out: &mut Vec<u8>) {
        self.bytes.lock().unwrap().push(byte);
    }
}

/// What a [`FirmwareRobot`] did, shared with the test.
#[derive(Clone, Debug, Default)]
pub struct FirmwareLog {
    pub programs: u16,
    pub duplicates: u16,
    /// `(op, arg)` of every low-level command that started.
    pub commands: Vec<(u8, i32)>,
}

/// The commands that started, into the shared log.
struct CommandLog(Arc<Mutex<FirmwareLog>>);

impl Extend<firmware::Event> for CommandLog {
    fn extend<I: IntoIterator<Item = firmware::Event>>(&mut self, events: I) {
        let mut log = self.0.lock().unwrap();
        for e in events {
            if let firmware::Event::CommandStarted { op, arg, .. } = e {
                log.commands.push((op, arg));
            }
        }
    }
}

type LoggingModel = firmware::model::Recorded<firmware::model::ModelRobot, CommandLog>;

/// A robot running the real firmware core on the host model robot.
pub struct FirmwareRobot {
    firmware: firmware::Firmware,
    hw: LoggingModel,
    last_ms: u32,
}

impl FirmwareRobot {
    pub fn new(id: protocol::DeviceId) -> (Self, Arc<Mutex<FirmwareLog>>) {
        let log = Arc::new(Mutex::new(FirmwareLog::default()));
        (
            FirmwareRobot {
                firmware: firmware::Firmware::new(firmware::Config::new(id.as_byte())),
                hw: firmware::model::Recorded {
                    hw: firmware::model::ModelRobot::new(Default::default()),
                    events: CommandLog(log.clone()),
                },
                last_ms: 0,
            },
            log,
        )
    }

    fn flush(&mut self, out: &mut Vec<u8>) {
        out.extend_from_slice(self.hw.hw.serial());
        self.hw.hw.clear_serial();
        let s = self.firmware.stats();
        let mut log = self.hw.events.0.lock().unwrap();
        log.programs = s.programs;
        log.duplicates = s.duplicates;
    }
}

impl Robot for FirmwareRobot {
    fn on_byte(&mut self, byte: u8, now_ms: u32, out: &mut Vec<u8>) {
        self.firmware.on_byte(byte, now_ms, &mut self.hw);
        self.flush(out);
    }
    fn poll(&mut self, now_ms: u32, out: &mut Vec<u8>) {
        self.hw.hw.advance(now_ms.saturating_sub(self.last_ms));
        self.last_ms = now_ms;
        self.firmware.poll(now_ms, &mut self.hw);
        self.flush(out);
    }
}

/// How the stick behaves.
pub struct StickBehaviour {
    pub guard: String,
    /// Answer this many commands (guard included) with OK, then go silent.
    pub answer: usize,
    /// Start in data mode (no set-up expected).
    pub data_mode: bool,
    /// Bytes written to the computer as soon as data mode starts.
    pub greeting: Vec<u8>,
}

impl Default for StickBehaviour {
    fn default() -> Self {
        StickBehaviour {
            guard: "~~~".into(),
            answer: usize::MAX,
            data_mode: false,
            greeting: Vec::new(),
        }
    }
}

/// A running fake stick.
pub struct FakeStick {
    /// The path to open as a serial port.
    pub path: PathBuf,
    /// Commands received, in order (guard first).
    pub commands: Arc<Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    _slave: OwnedFd,
}

/// A pty pair whose slave is in raw mode.
pub fn raw_pty() -> (File, OwnedFd, PathBuf) {
    let pty = nix::pty::openpty(None, None).expect("openpty");
    let mut t = tcgetattr(pty.slave.as_fd()).expect("tcgetattr");
    cfmakeraw(&mut t);
    tcsetattr(pty.slave.as_fd(), SetArg::TCSANOW, &t).expect("tcsetattr");
    let flags = fcntl(pty.master.as_fd(), FcntlArg::F_GETFL).expect("getfl");
    fcntl(
        pty.master.as_fd(),
        FcntlArg::F_SETFL(OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK),
    )
    .expect("setfl");
    // Close-on-exec (openpty does not set it): a binary under test started
    // with `Command` must not inherit the master, or closing ours would not
    // hang the pty up (`unplug` would go unnoticed by the child).
    for fd in [pty.master.as_fd(), pty.slave.as_fd()] {
        fcntl(fd, FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC)).expect("setfd");
    }
    use std::os::fd::AsRawFd;
    let path =
        std::fs::read_link(format!("/proc/self/fd/{}", pty.slave.as_raw_fd())).expect("slave path");
    (File::from(pty.master), pty.slave, path)
}

impl FakeStick {
    pub fn start(behaviour: StickBehaviour, robot: impl Robot) -> FakeStick {
        let (master, slave, path) = raw_pty();
        let stop = Arc::new(AtomicBool::new(false));
        let commands = Arc::new(Mutex::new(Vec::new()));
        let thread = {
            let stop = stop.clone();
            let commands = commands.clone();
            std::thread::spawn(move || run(master, behaviour, robot, stop, commands))
        };
        FakeStick {
            path,
            commands,
            stop,
            thread: Some(thread),
            _slave: slave,
        }
    }

    /// Stop the thread and close the master: the device "disappears".
    pub fn unplug(mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for FakeStick {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    mut master: File,
    b: StickBehaviour,
    mut robot: impl Robot,
    stop: Arc<AtomicBool>,
    commands: Arc<Mutex<Vec<String>>>,
) {
    let start = Instant::now();
    let mut data_mode = b.data_mode;
    let mut answered = 0usize;
    let mut line: Vec<u8> = Vec::new();
    let mut in_command_mode = false;
    let mut out = Vec::new();
    if data_mode {
        out.extend_from_slice(&b.greeting);
    }
    let mut buf = [0u8; 256];
    while !stop.load(Ordering::SeqCst) {
        let now_ms = start.elapsed().as_millis() as u32;
        match master.read(&mut buf) {
            Ok(n) => {
                for &byte in &buf[..n] {
                    if data_mode {
                        robot.on_byte(byte, now_ms, &mut out);
                        continue;
                    }
                    line.push(byte);
                    let text = String::from_utf8_lossy(&line).into_owned();
                    let cmd = if !in_command_mode && text.ends_with(&b.guard) {
                        Some(b.guard.clone())
                    } else if in_command_mode && byte == b'\r' {
                        Some(text.trim_end_matches('\r').to_string())
                    } else {
                        None
                    };
                    let Some(cmd) = cmd else { continue };
                    line.clear();
                    commands.lock().unwrap().push(cmd.clone());
                    if answered < b.answer {
                        answered += 1;
                        out.extend_from_slice(b"OK\r");
                        if cmd == b.guard {
                            in_command_mode = true;
                        }
                        if cmd == "ATDN" {
                            data_mode = true;
                            out.extend_from_slice(&b.greeting);
                        }
                    }
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {}
            // EIO: nobody has the slave open right now.
            Err(_) => {}
        }
        if data_mode {
            robot.poll(now_ms, &mut out);
        }
        if !out.is_empty() {
            match master.write(&out) {
                Ok(n) => {
                    out.drain(..n);
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(_) => out.clear(),
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Real time for the code under test (test harness only).
pub struct RealClock(pub Instant);

impl RealClock {
    pub fn new() -> Self {
        RealClock(Instant::now())
    }
}

impl comms::Clock for RealClock {
    fn now(&mut self) -> Duration {
        self.0.elapsed()
    }
    fn sleep(&mut self, d: Duration) {
        std::thread::sleep(d);
    }
}
