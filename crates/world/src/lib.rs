#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod geometry;
pub mod kalman;
pub mod predictor;
pub mod state;
mod world;
#[cfg(test)]
mod world_tests;

pub use geometry::{Goal, Pitch, PitchParams, Rect, Side, Vec2, angle_diff, wrap_angle};
pub use predictor::{
    Estimate, Measurement, ObjectId, Predictor, PredictorParams, PredictorStats, TrackStatus,
};
pub use state::{BallState, BallStatus, Grabbers, Player, Possession, RobotId, RobotState};
pub use vision::types::{Role, Team};
pub use world::{World, WorldParams, WorldSnapshot};
