//! Radio stick set-up (REFERENCE.md "Radio"): enter command mode with the
//! guard string, then `ATEE1`, `ATAC`, `ATEK<key>`, `ATID<pan>`,
//! `ATCN<channel>`, `ATAC`, `ATWR`, `ATDN`, each answered `OK`.
//!
//! [`StickSetup`] is a state machine with time as an input, so it runs over
//! any [`Link`] in real or simulated time; [`setup_stick`] drives it with a
//! [`Clock`]. A stick that does not answer in time, or answers something
//! other than `OK`, is an error naming the command it stopped at (the key is
//! never printed).

use std::time::Duration;

use crate::link::{Link, LinkError};

/// Stick settings. [`StickConfig::new`] gives the defaults for a channel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StickConfig {
    /// Sent (without line end) to enter command mode. Default `~~~`, as the
    /// 2016 code did.
    pub guard: String,
    /// AES key, 32 hex digits.
    pub key: String,
    /// PAN ID, 4 hex digits. Default `6810` (spec section 4).
    pub pan_id: String,
    /// Radio channel; group 11 used 60, group 12 used 67.
    pub channel: u8,
    /// Silence kept before the guard string (input is discarded meanwhile),
    /// as AT-command modems need. Default 1 s. This is the usual modem guard
    /// time, not a figure measured on the SRF stick.
    pub guard_silence: Duration,
    /// How long to wait for each `OK`. Default 2 s.
    pub reply_timeout: Duration,
}

/// The default key: all zeros. Configure a real one on the pitch.
pub const DEFAULT_KEY: &str = "00000000000000000000000000000000";

impl StickConfig {
    /// Defaults on `channel`.
    pub fn new(channel: u8) -> Self {
        StickConfig {
            guard: "~~~".into(),
            key: DEFAULT_KEY.into(),
            pan_id: "6810".into(),
            channel,
            guard_silence: Duration::from_secs(1),
            reply_timeout: Duration::from_secs(2),
        }
    }

    /// Check key, PAN ID and guard.
    pub fn validate(&self) -> Result<(), SetupError> {
        if self.key.len() != 32 || !self.key.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(SetupError::BadConfig(format!(
                "key must be 32 hex digits, got {} characters{}",
                self.key.len(),
                if self.key.bytes().all(|b| b.is_ascii_hexdigit()) {
                    ""
                } else {
                    " (not all hex digits)"
                }
            )));
        }
        if self.pan_id.len() != 4 || !self.pan_id.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(SetupError::BadConfig(format!(
                "PAN ID must be 4 hex digits, got {:?}",
                self.pan_id
            )));
        }
        if self.guard.is_empty() || self.guard.bytes().any(|b| b == b'\r' || b == b'\n') {
            return Err(SetupError::BadConfig(
                "guard string must be non-empty and without line ends".into(),
            ));
        }
        Ok(())
    }

    /// The commands in order, as sent (`\r` appended to all but the guard).
    pub fn commands(&self) -> Vec<String> {
        vec![
            self.guard.clone(),
            "ATEE1".into(),
            "ATAC".into(),
            format!("ATEK{}", self.key),
            format!("ATID{}", self.pan_id),
            format!("ATCN{}", self.channel),
            "ATAC".into(),
            "ATWR".into(),
            "ATDN".into(),
        ]
    }
}

/// Why the set-up failed.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("bad stick configuration: {0}")]
    BadConfig(String),
    #[error("radio stick did not answer {command} with OK within {timeout:?}{heard}")]
    NoAnswer {
        /// The command (key redacted).
        command: String,
        timeout: Duration,
        /// What it did say, if anything: `", it said ..."`.
        heard: String,
    },
    #[error("radio stick answered {command} with {reply:?} instead of OK")]
    Refused { command: String, reply: String },
    /// The link's text is in the message, so it is not also the `source()`
    /// (a chain printer would repeat it).
    #[error("radio link failed at {command}: {error}")]
    Link { command: String, error: LinkError },
}

impl SetupError {
    /// The command the set-up stopped at, if it got that far.
    pub fn command(&self) -> Option<&str> {
        match self {
            SetupError::BadConfig(_) => None,
            SetupError::NoAnswer { command, .. }
            | SetupError::Refused { command, .. }
            | SetupError::Link { command, .. } => Some(command),
        }
    }
}

/// A command as shown to people: the key replaced by `<key>`.
fn shown(command: &str) -> String {
    if command.starts_with("ATEK") {
        "ATEK<key>".into()
    } else {
        command.to_string()
    }
}

/// Progress of [`StickSetup::poll`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Still going; call again (no earlier than the given time is useful).
    Pending { next: Duration },
    /// Every command was answered `OK`.
    Done,
}

#[derive(Clone, Debug)]
enum State {
    NotStarted,
    Silence { until: Duration },
    Awaiting { step: usize, deadline: Duration },
    Done,
    Failed,
}

/// The set-up as a state machine over a link, with time as an input.
#[derive(Clone, Debug)]
pub struct StickSetup {
    config: StickConfig,
    commands: Vec<String>,
    state: State,
    line: Vec<u8>,
    heard: Vec<String>,
}

/// Longest reply line kept (a stick talking nonsense cannot grow memory).
const MAX_LINE: usize = 128;

impl StickSetup {
    /// Validates the configuration.
    pub fn new(config: StickConfig) -> Result<Self, SetupError> {
        config.validate()?;
        Ok(StickSetup {
            commands: config.commands(),
            config,
            state: State::NotStarted,
            line: Vec::new(),
            heard: Vec::new(),
        })
    }

    /// The command being waited for (key redacted), if any.
    pub fn current_command(&self) -> Option<String> {
        match self.state {
            State::Awaiting { step, .. } => self.commands.get(step).map(|c| shown(c)),
            _ => None,
        }
    }

    fn send(&mut self, link: &mut impl Link, step: usize, now: Duration) -> Result<(), SetupError> {
        let command = self.commands.get(step).cloned().unwrap_or_default();
        let mut bytes = command.clone().into_bytes();
        if step > 0 {
            bytes.push(b'\r');
        }
        self.heard.clear();
        self.line.clear();
        link.write(&bytes, now).map_err(|error| SetupError::Link {
            command: shown(&command),
            error,
        })?;
        self.state = State::Awaiting {
            step,
            deadline: now + self.config.reply_timeout,
        };
        Ok(())
    }

    /// Advance: read replies, send the next command, check time-outs.
    pub fn poll(&mut self, link: &mut impl Link, now: Duration) -> Result<Progress, SetupError> {
        let result = self.poll_inner(link, now);
        if result.is_err() {
            self.state = State::Failed;
        }
        result
    }

    fn poll_inner(&mut self, link: &mut impl Link, now: Duration) -> Result<Progress, SetupError> {
        loop {
            match self.state.clone() {
                State::NotStarted => {
                    self.state = State::Silence {
                        until: now + self.config.guard_silence,
                    };
                }
                State::Silence { until } => {
                    // Discard whatever the stick passes on meanwhile.
                    let mut buf = [0u8; 256];
                    while link.read(&mut buf, now).map_err(|error| SetupError::Link {
                        command: shown(&self.commands[0]),
                        error,
                    })? > 0
                    {}
                    if now < until {
                        return Ok(Progress::Pending { next: until });
                    }
                    self.send(link, 0, now)?;
                }
                State::Awaiting { step, deadline } => {
                    let command = shown(&self.commands[step]);
                    let mut buf = [0u8; 64];
                    let mut ok = false;
                    'read: loop {
                        let n = link.read(&mut buf, now).map_err(|error| SetupError::Link {
                            command: command.clone(),
                            error,
                        })?;
                        if n == 0 {
                            break;
                        }
                        for &b in &buf[..n] {
                            if b == b'\r' || b == b'\n' {
                                let reply = String::from_utf8_lossy(&self.line).trim().to_string();
                                self.line.clear();
                                if reply.is_empty() {
                                    continue;
                                }
                                if reply == "OK" {
                                    ok = true;
                                    break 'read;
                                }
                                if reply.starts_with("ERR") {
                                    return Err(SetupError::Refused { command, reply });
                                }
                                // Radio traffic or chatter: remember, go on.
                                if self.heard.len() < 4 {
                                    self.heard.push(reply);
                                }
                            } else if self.line.len() < MAX_LINE {
                                self.line.push(b);
                            }
                        }
                    }
                    if ok {
                        if step + 1 == self.commands.len() {
                            self.state = State::Done;
                            return Ok(Progress::Done);
                        }
                        self.send(link, step + 1, now)?;
                        continue;
                    }
                    if now >= deadline {
                        let mut heard = self.heard.clone();
                        if !self.line.is_empty() {
                            heard.push(String::from_utf8_lossy(&self.line).into_owned());
                        }
                        return Err(SetupError::NoAnswer {
                            command,
                            timeout: self.config.reply_timeout,
                            heard: if heard.is_empty() {
                                " (no reply at all)".into()
                            } else {
                                format!(", it said {heard:?}")
                            },
                        });
                    }
                    return Ok(Progress::Pending { next: deadline });
                }
                State::Done => return Ok(Progress::Done),
                State::Failed => {
                    return Err(SetupError::BadConfig(
                        "set-up already failed; start a new one".into(),
                    ));
                }
            }
        }
    }
}

/// Where time comes from for the blocking helpers: real time in the binary,
/// simulated time in tests.
pub trait Clock {
    /// Time since an arbitrary epoch.
    fn now(&mut self) -> Duration;
    /// Let `d` pass.
    fn sleep(&mut self, d: Duration);
}

/// Run the whole set-up, polling every `step` (e.g. 2 ms) until done.
pub fn setup_stick(
    link: &mut impl Link,
    config: StickConfig,
    clock: &mut impl Clock,
    step: Duration,
) -> Result<(), SetupError> {
    let mut setup = StickSetup::new(config)?;
    loop {
        let now = clock.now();
        match setup.poll(link, now)? {
            Progress::Done => return Ok(()),
            Progress::Pending { next } => clock.sleep(
                step.min(next.saturating_sub(now))
                    .max(Duration::from_micros(100)),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    /// A fake stick in simulated time: answers each command line after
    /// `delay`, with `reply(command)`.
    struct FakeStick<F: FnMut(&str) -> Option<String>> {
        reply: F,
        pending: VecDeque<(Duration, u8)>,
        line: Vec<u8>,
        got: Vec<String>,
        delay: Duration,
        guard: String,
    }

    impl<F: FnMut(&str) -> Option<String>> Link for FakeStick<F> {
        fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError> {
            for &b in bytes {
                self.line.push(b);
                let text = String::from_utf8_lossy(&self.line).to_string();
                let complete = b == b'\r' || text == self.guard;
                if complete {
                    let cmd = text.trim_end_matches('\r').to_string();
                    self.line.clear();
                    self.got.push(cmd.clone());
                    if let Some(r) = (self.reply)(&cmd) {
                        for c in r.bytes() {
                            self.pending.push_back((now + self.delay, c));
                        }
                    }
                }
            }
            Ok(())
        }
        fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError> {
            let mut n = 0;
            while n < buf.len() && self.pending.front().is_some_and(|(t, _)| *t <= now) {
                buf[n] = self.pending.pop_front().map(|(_, b)| b).unwrap_or(0);
                n += 1;
            }
            Ok(n)
        }
    }

    struct SimClock(Duration);
    impl Clock for SimClock {
        fn now(&mut self) -> Duration {
            self.0
        }
        fn sleep(&mut self, d: Duration) {
            self.0 += d;
        }
    }

    fn stick<F: FnMut(&str) -> Option<String>>(reply: F) -> FakeStick<F> {
        FakeStick {
            reply,
            pending: VecDeque::new(),
            line: Vec::new(),
            got: Vec::new(),
            delay: Duration::from_millis(20),
            guard: "~~~".into(),
        }
    }

    #[test]
    fn sends_the_reference_sequence() {
        let mut s = stick(|_| Some("OK\r".into()));
        let mut cfg = StickConfig::new(60);
        cfg.key = "0123456789abcdef0123456789ABCDEF".into();
        let mut clock = SimClock(Duration::from_secs(5));
        setup_stick(&mut s, cfg, &mut clock, Duration::from_millis(2)).unwrap();
        assert_eq!(
            s.got,
            vec![
                "~~~",
                "ATEE1",
                "ATAC",
                "ATEK0123456789abcdef0123456789ABCDEF",
                "ATID6810",
                "ATCN60",
                "ATAC",
                "ATWR",
                "ATDN"
            ]
        );
        // 1 s of guard silence plus 9 replies of about 20 ms each.
        let took = clock.0 - Duration::from_secs(5);
        assert!(took >= Duration::from_millis(1180), "{took:?}");
        assert!(took < Duration::from_millis(1300), "{took:?}");
    }

    #[test]
    fn a_silent_stick_names_the_command() {
        // Answers the guard and ATEE1, then nothing.
        let mut s = stick(|c| (c == "~~~" || c == "ATEE1").then(|| "OK\r\n".into()));
        let mut clock = SimClock(Duration::ZERO);
        let e = setup_stick(
            &mut s,
            StickConfig::new(67),
            &mut clock,
            Duration::from_millis(5),
        )
        .unwrap_err();
        assert_eq!(e.command(), Some("ATAC"));
        assert_eq!(
            e.to_string(),
            "radio stick did not answer ATAC with OK within 2s (no reply at all)"
        );
    }

    #[test]
    fn the_key_is_never_shown() {
        let mut s = stick(|c| (!c.starts_with("ATEK")).then(|| "OK\r".into()));
        let mut cfg = StickConfig::new(1);
        cfg.key = "ffffffffffffffffffffffffffffffff".into();
        let mut clock = SimClock(Duration::ZERO);
        let e = setup_stick(&mut s, cfg, &mut clock, Duration::from_millis(5)).unwrap_err();
        assert_eq!(e.command(), Some("ATEK<key>"));
        assert!(!e.to_string().contains("ffff"));
    }

    #[test]
    fn an_error_reply_and_chatter_are_reported() {
        let mut s = stick(|c| match c {
            "ATID6810" => Some("ERR\r".into()),
            "ATEE1" => Some("2cA4QDmn\r\nOK\r".into()),
            _ => Some("OK\r".into()),
        });
        let mut clock = SimClock(Duration::ZERO);
        let e = setup_stick(
            &mut s,
            StickConfig::new(60),
            &mut clock,
            Duration::from_millis(5),
        )
        .unwrap_err();
        assert!(
            matches!(&e, SetupError::Refused { command, reply } if command == "ATID6810" && reply == "ERR")
        );
        let mut s = stick(|c| (c == "~~~").then(|| "hello\r".into()));
        let e = setup_stick(
            &mut s,
            StickConfig::new(60),
            &mut clock,
            Duration::from_millis(5),
        )
        .unwrap_err();
        assert_eq!(e.command(), Some("~~~"));
        assert!(e.to_string().contains("it said [\"hello\"]"), "{e}");
    }

    #[test]
    fn custom_guard_and_bad_config() {
        let mut s = stick(|_| Some("OK\r".into()));
        s.guard = "+++".into();
        let mut cfg = StickConfig::new(60);
        cfg.guard = "+++".into();
        let mut clock = SimClock(Duration::ZERO);
        setup_stick(&mut s, cfg, &mut clock, Duration::from_millis(2)).unwrap();
        assert_eq!(s.got[0], "+++");

        let mut cfg = StickConfig::new(60);
        cfg.key = "123".into();
        let e = StickSetup::new(cfg).unwrap_err();
        assert!(e.to_string().contains("key must be 32 hex digits"), "{e}");
        let mut cfg = StickConfig::new(60);
        cfg.pan_id = "68100".into();
        assert!(StickSetup::new(cfg).is_err());
        let mut cfg = StickConfig::new(60);
        cfg.guard = String::new();
        assert!(StickSetup::new(cfg).is_err());
    }

    /// What the link said appears once in a printed error chain: in the
    /// message, not again as a `source()` (a chain printer prints both).
    #[test]
    fn link_errors_say_the_os_error_once() {
        use std::error::Error as _;
        let os = std::io::Error::from(std::io::ErrorKind::TimedOut);
        let os_text = os.to_string();
        let e = SetupError::Link {
            command: "ATDN".into(),
            error: LinkError::from(os),
        };
        assert_eq!(
            e.to_string(),
            format!("radio link failed at ATDN: link i/o error: {os_text}")
        );
        // the whole chain, as an error printer walks it
        let mut chain = e.to_string();
        let mut cause = e.source();
        while let Some(c) = cause {
            chain = format!("{chain}: {c}");
            cause = c.source();
        }
        assert_eq!(chain.matches(&os_text).count(), 1, "{chain}");
    }
}
