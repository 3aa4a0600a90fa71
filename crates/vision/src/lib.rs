#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod calibration;
pub mod camera;
pub mod lensfit;
pub mod types;

pub use calibration::{Calibration, CalibrationError, ColourName, Geometry, HsvRange};
pub use camera::{CameraModel, Homography};
pub use types::{BallDetection, Detections, RobotDetection, Role, Team};
