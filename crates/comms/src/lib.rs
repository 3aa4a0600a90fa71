#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod link;
pub mod manager;
pub mod sim_radio;

pub use link::{Link, LinkError};
pub use manager::{
    CommsConfig, CommsError, CommsEvent, CommsManager, CommsStats, MessageKind, RobotLatency,
    quantile,
};
pub use sim_radio::{Channel, ChannelLink, EndpointId, RadioParams};
