// Three audited uses, all in `segment.rs`: calling the AVX2 versions of the
// segmenter's two hot passes where the CPU has AVX2 (checked at run time),
// and the SSE2 move masks of run-length encoding (SSE2 is every x86-64
// CPU's baseline).
#![deny(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod adapt;
mod ball;
pub mod calibration;
pub mod camera;
pub mod click;
pub mod colour;
pub mod detect;
pub mod frame;
pub mod lensfit;
pub mod plate;
pub mod segment;
pub mod tracker;
pub mod types;

pub use calibration::{Calibration, CalibrationError, ColourName, Geometry, HsvRange};
pub use camera::{CameraModel, Homography};
pub use detect::{Detector, DetectorParams};
pub use frame::{RgbFrame, VisionError, load_rgb};
pub use plate::PlateCandidate;
pub use segment::{Blob, Smoothing};
pub use tracker::{Tracker, Velocities};
pub use types::{BallDetection, Detections, RobotDetection, Role, Team};
