//! The real serial transport: the radio stick on a serial port (the
//! `serialport` crate, default features off), reconnecting with back-off
//! when the device disappears and comes back.
//!
//! Reads never wait (the port is polled with a zero timeout); writes wait at
//! most [`SerialConfig::write_timeout`]. When the device goes away (hang-up,
//! I/O error, end of file) the port is dropped and every call returns
//! [`LinkError::Disconnected`] until a reopen succeeds; reopen attempts are
//! spaced by a back-off that doubles from [`SerialConfig::reconnect_min`] to
//! [`SerialConfig::reconnect_max`]. Time is the caller's `now`.
//!
//! Bytes written while disconnected are dropped: the radio protocol resends
//! (the comms manager keeps the newest program per robot until acked).

use std::io::{ErrorKind, Read, Write};
use std::time::Duration;

use serialport::SerialPort;

use crate::link::{Link, LinkError};

/// Serial port settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SerialConfig {
    /// Device path, e.g. `/dev/ttyACM0`.
    pub path: String,
    /// Baud rate. Default 115200 (the SRF stick).
    pub baud: u32,
    /// First reconnect back-off. Default 100 ms.
    pub reconnect_min: Duration,
    /// Longest reconnect back-off. Default 2 s.
    pub reconnect_max: Duration,
    /// Longest a write may wait for room in the port's buffer. Default 50 ms.
    pub write_timeout: Duration,
}

impl SerialConfig {
    /// Defaults for the device at `path`.
    pub fn new(path: impl Into<String>) -> Self {
        SerialConfig {
            path: path.into(),
            baud: 115_200,
            reconnect_min: Duration::from_millis(100),
            reconnect_max: Duration::from_secs(2),
            write_timeout: Duration::from_millis(50),
        }
    }
}

/// A [`Link`] over a serial port that reconnects by itself.
pub struct SerialLink {
    config: SerialConfig,
    port: Option<Box<dyn SerialPort>>,
    retry_at: Duration,
    backoff: Duration,
    connects: u64,
    disconnects: u64,
    last_error: Option<String>,
}

impl std::fmt::Debug for SerialLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialLink")
            .field("path", &self.config.path)
            .field("connected", &self.port.is_some())
            .field("connects", &self.connects)
            .field("disconnects", &self.disconnects)
            .finish()
    }
}

impl SerialLink {
    /// Open the port now; an error if it cannot be opened (a missing device
    /// at start-up is most likely a wrong path).
    pub fn open(config: SerialConfig, now: Duration) -> Result<Self, LinkError> {
        let mut link = Self::new_disconnected(config);
        link.try_open(now)?;
        Ok(link)
    }

    /// A link that starts disconnected and keeps trying to open the port
    /// (first attempt at the first read or write).
    pub fn new_disconnected(config: SerialConfig) -> Self {
        SerialLink {
            backoff: config.reconnect_min,
            config,
            port: None,
            retry_at: Duration::ZERO,
            connects: 0,
            disconnects: 0,
            last_error: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &SerialConfig {
        &self.config
    }

    /// Whether the port is open right now.
    pub fn is_connected(&self) -> bool {
        self.port.is_some()
    }

    /// Successful opens so far (1 after the first; each reconnect adds one).
    pub fn connects(&self) -> u64 {
        self.connects
    }

    /// Times the device went away.
    pub fn disconnects(&self) -> u64 {
        self.disconnects
    }

    /// When the next reopen attempt is due while disconnected.
    pub fn retry_at(&self) -> Option<Duration> {
        self.port.is_none().then_some(self.retry_at)
    }

    fn try_open(&mut self, now: Duration) -> Result<(), LinkError> {
        let result = serialport::new(&self.config.path, self.config.baud)
            .timeout(Duration::ZERO)
            .open();
        match result {
            Ok(port) => {
                if self.connects > 0 {
                    tracing::info!("serial {}: reconnected", self.config.path);
                }
                self.port = Some(port);
                self.connects += 1;
                self.backoff = self.config.reconnect_min;
                self.last_error = None;
                Ok(())
            }
            Err(e) => {
                let text = format!("cannot open {}: {e}", self.config.path);
                self.retry_at = now + self.backoff;
                self.backoff = (self.backoff * 2).min(self.config.reconnect_max);
                self.last_error = Some(text.clone());
                Err(LinkError::Disconnected(text))
            }
        }
    }

    /// Make sure a port is open, reopening if the back-off has passed.
    fn ensure_open(&mut self, now: Duration) -> Result<&mut Box<dyn SerialPort>, LinkError> {
        if self.port.is_none() {
            if now < self.retry_at {
                let why = self
                    .last_error
                    .clone()
                    .unwrap_or_else(|| format!("{} is not open", self.config.path));
                return Err(LinkError::Disconnected(why));
            }
            self.try_open(now)?;
        }
        self.port
            .as_mut()
            .ok_or_else(|| LinkError::Disconnected(format!("{} is not open", self.config.path)))
    }

    fn lost(&mut self, now: Duration, why: String) -> LinkError {
        tracing::warn!("serial {}: device lost: {why}", self.config.path);
        self.port = None;
        self.disconnects += 1;
        self.backoff = self.config.reconnect_min;
        self.retry_at = now + self.backoff;
        let text = format!("{} went away: {why}", self.config.path);
        self.last_error = Some(text.clone());
        LinkError::Disconnected(text)
    }
}

impl Link for SerialLink {
    fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError> {
        let timeout = self.config.write_timeout;
        let port = self.ensure_open(now)?;
        let result = port
            .set_timeout(timeout)
            .map_err(std::io::Error::from)
            .and_then(|()| port.write_all(bytes));
        // Back to non-blocking reads whatever happened.
        let _ = port.set_timeout(Duration::ZERO);
        match result {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::TimedOut => Err(LinkError::Io(e)),
            Err(e) => Err(self.lost(now, e.to_string())),
        }
    }

    fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError> {
        if buf.is_empty() {
            return Ok(0);
        }
        let port = self.ensure_open(now)?;
        match port.read(buf) {
            // poll said readable but nothing came: the other end hung up.
            Ok(0) => Err(self.lost(now, "end of file".into())),
            Ok(n) => Ok(n),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(0),
            Err(e) if e.kind() == ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(self.lost(now, e.to_string())),
        }
    }
}
