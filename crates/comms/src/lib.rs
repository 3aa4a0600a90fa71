#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod link;
pub use link::{Link, LinkError};
