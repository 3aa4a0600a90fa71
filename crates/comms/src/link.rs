//! A byte link to the radio: the real serial port or the simulated radio.
//!
//! Contract shared with `sim` and the `touchline` glue. Time is an input
//! (`now`: time since an arbitrary epoch chosen by the caller), so the same
//! code runs in simulated time and in real time.

use std::time::Duration;

/// Why a link could not carry bytes. The message includes the underlying
/// error's text, so `source()` does not also return it (an error chain
/// printer would print it twice).
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The device is gone (unplugged, closed); a reconnecting link may come back.
    #[error("link disconnected: {0}")]
    Disconnected(String),
    #[error("link i/o error: {0}")]
    Io(std::io::Error),
}

impl From<std::io::Error> for LinkError {
    fn from(e: std::io::Error) -> Self {
        LinkError::Io(e)
    }
}

/// A bidirectional byte pipe to the radio.
pub trait Link {
    /// Queue `bytes` for transmission at time `now`. Never blocks for long.
    fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError>;

    /// Copy bytes that have arrived by `now` into `buf`; returns how many
    /// (0 when none). Never blocks for long.
    fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError>;
}

impl<L: Link + ?Sized> Link for Box<L> {
    fn write(&mut self, bytes: &[u8], now: Duration) -> Result<(), LinkError> {
        (**self).write(bytes, now)
    }
    fn read(&mut self, buf: &mut [u8], now: Duration) -> Result<usize, LinkError> {
        (**self).read(buf, now)
    }
}
