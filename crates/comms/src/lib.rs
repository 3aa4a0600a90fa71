#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod link;
pub mod sim_radio;

pub use link::{Link, LinkError};
pub use sim_radio::{Channel, ChannelLink, EndpointId, RadioParams};
