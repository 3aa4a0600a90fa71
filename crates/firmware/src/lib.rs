#![no_std]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod hardware;
pub use hardware::{Config, Event, GrabberMotion, Hardware, Outcome};
