#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod dataset;
pub mod physics;
pub mod pitch;
pub mod render;
pub mod robot;
pub mod scene;
pub mod simulation;

pub use physics::{Actuators, Grabber, Physics, PhysicsParams, Pose2d, RobotParams};
pub use render::{RenderParams, Renderer, camera_calibration};
pub use robot::SimRobot;
pub use scene::{BallTruth, FrameTruth, RobotTruth, Scene, SceneRobot, random_scene};
pub use simulation::{RulesParams, SimError, SimEvent, SimParams, Simulation};
