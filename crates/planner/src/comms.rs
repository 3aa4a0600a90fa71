//! The planner's view of the radio: one call, `send(robot, program)`.
//!
//! The planner does not depend on the comms crate: the runner implements
//! [`Comms`] for the real `CommsManager` with a small adapter (which also
//! passes the current time).

use protocol::{DeviceId, Program};

/// Why a send failed (the adapter's error, as text).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SendError(pub String);

impl std::fmt::Display for SendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SendError {}

/// Where actions send their programs.
pub trait Comms {
    /// Send `program` to `robot`. Rules: called at most once per action
    /// (the planner enforces it); the newest program for a robot
    /// supersedes older ones.
    fn send(&mut self, robot: DeviceId, program: &Program) -> Result<(), SendError>;
}

/// A [`Comms`] that records what was sent (tests, dry runs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingComms {
    pub sent: Vec<(DeviceId, Program)>,
}

impl Comms for RecordingComms {
    fn send(&mut self, robot: DeviceId, program: &Program) -> Result<(), SendError> {
        self.sent.push((robot, *program));
        Ok(())
    }
}

/// Lets one call through and refuses the rest: the spec's "no more than
/// one call should be made to this object in any given action".
pub(crate) struct OneShot<'a> {
    pub inner: &'a mut dyn Comms,
    pub calls: u32,
}

impl Comms for OneShot<'_> {
    fn send(&mut self, robot: DeviceId, program: &Program) -> Result<(), SendError> {
        self.calls += 1;
        if self.calls > 1 {
            return Err(SendError(format!(
                "an action may send at most one program per run (call {})",
                self.calls
            )));
        }
        self.inner.send(robot, program)
    }
}
