#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod bench;
pub mod live;
pub mod pitch;
pub mod replay;
pub mod sim_match;
pub mod stats;
pub mod team;
pub mod tick;

pub use live::LiveMatch;
pub use sim_match::{FrameReport, Match, MatchConfig};
pub use stats::MatchSummary;
pub use team::{CommsAdapter, TeamConfig, TeamController, device_of};

/// What can go wrong setting up or running the loop.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// A setting is out of range; the message names it.
    #[error("{0}")]
    Config(String),
    /// Reading frames, files or devices failed.
    #[error("{0}")]
    Io(String),
}
