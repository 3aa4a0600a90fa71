//! Detection types: what vision reports for one frame.
//!
//! Contract shared with `world` (predictor input), `sim` (ground truth is
//! written in the same terms) and the `touchline vision detect` JSON.
//! Conventions:
//! - `px`: raw (distorted) image pixel, x right, y down, pixel centres at
//!   integer coordinates.
//! - `heading_deg`: on screen, counter-clockwise from the image +x axis,
//!   image-up = 90, in [0, 360).
//! - `pitch_mm`: pitch millimetres, origin at the pitch floor's bottom-left
//!   corner (as seen in the image), x to the right, y up (towards the top of
//!   the image), see [`crate::calibration::PitchConfig`].

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Team {
    Yellow,
    Blue,
}

impl Team {
    pub const ALL: [Team; 2] = [Team::Yellow, Team::Blue];
    pub fn other(self) -> Team {
        match self {
            Team::Yellow => Team::Blue,
            Team::Blue => Team::Yellow,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Team::Yellow => "yellow",
            Team::Blue => "blue",
        }
    }
}

/// Teammate colour: "pink" has three pink corner dots and one green,
/// "green" the reverse. In 2016 pink was the attacker, green the defender.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Pink,
    Green,
}

impl Role {
    pub const ALL: [Role; 2] = [Role::Pink, Role::Green];
    pub fn name(self) -> &'static str {
        match self {
            Role::Pink => "pink",
            Role::Green => "green",
        }
    }
}

/// One robot plate found in a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotDetection {
    pub team: Team,
    pub role: Role,
    /// Raw pixel position of the plate's centre dot.
    pub px: [f64; 2],
    /// On-screen heading, degrees, [0, 360).
    pub heading_deg: f64,
    /// Position on the pitch, mm.
    pub pitch_mm: [f64; 2],
    /// 0 (guess) to 1 (certain).
    pub confidence: f64,
}

/// The ball found in a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallDetection {
    /// Raw pixel position of the ball's centre.
    pub px: [f64; 2],
    /// Position on the pitch, mm.
    pub pitch_mm: [f64; 2],
    /// 0 (guess) to 1 (certain): how round the red blob is and how near
    /// its size is to the ball's; lower for a ball partly hidden or in
    /// poor light.
    #[serde(default = "certain")]
    pub confidence: f64,
}

/// The confidence of a ball read from data written before it had one.
fn certain() -> f64 {
    1.0
}

/// Everything found in one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Detections {
    pub robots: Vec<RobotDetection>,
    pub ball: Option<BallDetection>,
}
