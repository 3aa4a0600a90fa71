#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod calib;
pub mod imaging;
pub mod message;
pub mod player;
pub mod server;
pub mod source;
pub mod vision_adapter;

pub use message::{BallState, Clock, Control, RobotState, Score, Stats, Status, TickInfo};
pub use server::{App, WebError};
pub use source::{
    Capabilities, Frame, FrameSource, LiveFeed, LiveSource, ReplaySource, SourceError,
    StillImageSource, Tick, live_feed,
};
