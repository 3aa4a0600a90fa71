#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod link;
pub mod manager;
pub mod serial;
pub mod sim_radio;
pub mod stick;

pub use link::{Link, LinkError};
pub use manager::{
    CommsConfig, CommsError, CommsEvent, CommsManager, CommsStats, MessageKind, RobotLatency,
    quantile,
};
pub use serial::{SerialConfig, SerialLink};
pub use sim_radio::{Channel, ChannelLink, EndpointId, RadioParams};
pub use stick::{Clock, SetupError, StickConfig, StickSetup, setup_stick};
