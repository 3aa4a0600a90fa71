//! Identities and per-object state.

use serde::{Deserialize, Serialize};
use vision::types::{Role, Team};

use crate::geometry::Vec2;
use crate::predictor::TrackStatus;

/// A robot: its team's plate colour and its teammate colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct RobotId {
    pub team: Team,
    pub role: Role,
}

/// A robot's job in its team.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Player {
    Attacker,
    Defender,
}

impl Player {
    pub const ALL: [Player; 2] = [Player::Attacker, Player::Defender];

    pub fn other(self) -> Player {
        match self {
            Player::Attacker => Player::Defender,
            Player::Defender => Player::Attacker,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Player::Attacker => "attacker",
            Player::Defender => "defender",
        }
    }
}

/// Who has the ball (spec table 5's rows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Possession {
    OurAttacker,
    OurDefender,
    TheirAttacker,
    TheirDefender,
    Free,
}

impl Possession {
    /// The possession value for `player` of our team (`ours`) or theirs.
    pub fn of(ours: bool, player: Player) -> Possession {
        match (ours, player) {
            (true, Player::Attacker) => Possession::OurAttacker,
            (true, Player::Defender) => Possession::OurDefender,
            (false, Player::Attacker) => Possession::TheirAttacker,
            (false, Player::Defender) => Possession::TheirDefender,
        }
    }
}

/// A robot's estimated state (pitch frame, already extrapolated by the
/// predictor's latency).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    pub id: RobotId,
    pub pos: Vec2,
    /// Radians CCW from +x.
    pub heading: f64,
    /// mm/s.
    pub vel: Vec2,
    /// rad/s CCW.
    pub angular_vel: f64,
    pub status: TrackStatus,
}

impl RobotState {
    /// A robot standing still at `pos`, facing `heading` (tests, set-ups).
    pub fn at(id: RobotId, pos: Vec2, heading: f64) -> Self {
        RobotState {
            id,
            pos,
            heading,
            vel: Vec2::ZERO,
            angular_vel: 0.0,
            status: TrackStatus::Seen,
        }
    }
}

/// Where the ball's estimate comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BallStatus {
    /// Measured in the latest frame, or predicted through a short gap.
    Tracked { track: TrackStatus },
    /// Hidden in this robot's grabbers: follows the holder.
    Held { by: RobotId },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallState {
    pub pos: Vec2,
    /// mm/s.
    pub vel: Vec2,
    pub status: BallStatus,
}

impl BallState {
    /// A ball at `pos` moving at `vel` (tests, set-ups).
    pub fn at(pos: Vec2, vel: Vec2) -> Self {
        BallState {
            pos,
            vel,
            status: BallStatus::Tracked {
                track: TrackStatus::Seen,
            },
        }
    }
}

/// What we believe our robot's grabbers are doing: the last grabber
/// command our planner sent (a kick leaves them open).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grabbers {
    /// No grabber command sent yet.
    #[default]
    Unknown,
    Open,
    Closed,
}
