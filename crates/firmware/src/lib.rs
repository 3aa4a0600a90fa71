#![no_std]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod command;
pub mod compile;
pub mod hardware;
mod machine;
pub mod model;

pub use command::{Command, Queue};
pub use hardware::{Config, Event, GrabberMotion, Hardware, Outcome};
pub use machine::{Firmware, QUEUE_CAPACITY, Stats, drive, error_code};
