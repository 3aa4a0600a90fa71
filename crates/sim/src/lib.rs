#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod physics;
pub mod pitch;

pub use physics::{Actuators, Grabber, Physics, PhysicsParams, Pose2d, RobotParams};
