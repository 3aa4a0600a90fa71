#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod action;
pub mod actions;
pub mod comms;
pub mod conditions;
pub mod goal;
mod params;
mod planner;
pub mod strategy;
#[cfg(test)]
mod tests;

pub use action::{Action, Check, Ctx, Precondition, With, with};
pub use comms::{Comms, RecordingComms, SendError};
pub use goal::Goal;
pub use params::PlannerParams;
pub use planner::{Decision, Planner, PlannerStats, grabber_effect, program_text};
pub use strategy::{AttackerStrategy, DefenderStrategy, Strategy};
