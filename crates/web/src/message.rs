//! The per-frame message the pages consume, and the control messages they
//! send back. This is the contract between a match source (the runner, a
//! replay file) and the web UI; `crates/web/README.md` documents it as JSON.
//!
//! Every field a producer may not know is optional (`Option` or empty
//! `Vec`), so a replay written by an older runner still plays.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use vision::{Detections, Role, Team};

/// One tick (one camera frame) of a match, live or replayed. Serialised as
/// a websocket text message with `"type": "tick"`, and as one line of a
/// replay file (`"type"` optional there).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TickInfo {
    /// Frame index, from 0, increasing by one per camera frame.
    pub frame: u64,
    /// Source time, ms: simulated time in a match or replay, time since
    /// start for a camera.
    pub time_ms: f64,
    /// Frame size in raw pixels (also when no image is attached).
    pub width: u32,
    pub height: u32,
    /// Pitch floor size, mm (`[3000, 2200]` if unknown).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_size_mm: Option<[f64; 2]>,
    /// Set by the server: an image for this frame follows as a binary
    /// message (see the README).
    pub has_image: bool,
    /// Replay files only: an image file for this frame, relative to the
    /// replay file's directory. Never sent to the page.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    pub score: Score,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clock: Option<Clock>,
    /// What vision saw in this frame (raw pixels and pitch mm).
    pub detections: Detections,
    /// The world model's robots (smoothed, predicted), with decisions.
    pub robots: Vec<RobotState>,
    /// The world model's ball.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ball: Option<BallState>,
    pub stats: Stats,
    /// Human-readable things that happened at this tick ("goal: yellow").
    pub events: Vec<String>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Score {
    pub yellow: u32,
    pub blue: u32,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Clock {
    /// Match time played, s.
    pub elapsed_s: f64,
    /// Match length, s, if known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// 1 or 2, if the match has halves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half: Option<u8>,
}

/// A robot as the world model tracks it, plus what the planner decided.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Radio device id (`"1"`, `"2"`) or any short label.
    pub id: String,
    pub team: Team,
    pub role: Role,
    /// Position, pitch mm.
    pub pitch_mm: [f64; 2],
    /// Heading in the pitch frame, degrees counter-clockwise from +x.
    pub heading_deg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_mm_s: Option<[f64; 2]>,
    /// Not seen for too long: position is a guess.
    #[serde(default)]
    pub lost: bool,
    /// Is this one of ours (driven by Touchline)?
    #[serde(default = "yes")]
    pub ours: bool,
    /// Current planner goal and action, e.g. "Score" / "Kick".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action: Option<String>,
    /// The last program sent to the robot, human-readable (disassembly).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub program: Option<String>,
    /// Raw pixel position. Filled in by the server from `pitch_mm` and the
    /// calibration when the producer leaves it out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub px: Option<[f64; 2]>,
    /// On-screen heading (vision convention). Filled in like `px`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_px_deg: Option<f64>,
}

fn yes() -> bool {
    true
}

/// The ball as the world model tracks it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BallState {
    pub pitch_mm: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_mm_s: Option<[f64; 2]>,
    /// Predicted future positions, pitch mm, nearest first.
    pub predicted_mm: Vec<[f64; 2]>,
    /// Held in a robot's grabbers (hidden from the camera, not gone).
    pub held: bool,
    pub lost: bool,
    /// Filled in by the server like [`RobotState::px`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub px: Option<[f64; 2]>,
    pub predicted_px: Vec<[f64; 2]>,
}

/// Timing figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Stats {
    /// Frame rate of the source (frames per second of source time or wall
    /// time, as the source measures it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    /// Frames per wall-clock second the server is publishing; set by the
    /// server.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub display_fps: Option<f64>,
    /// Time per pipeline stage for this frame, microseconds. Usual keys:
    /// `vision`, `predictor`, `planner`, `radio`.
    pub stages_us: BTreeMap<String, f64>,
}

/// What the page may send over the websocket (and `POST /api/control`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "cmd", rename_all = "lowercase")]
pub enum Control {
    Play,
    Pause,
    /// Pause and advance exactly one frame.
    Step,
    /// Playback speed, 0.05 to 20 (1 = real time).
    Speed {
        value: f64,
    },
    /// Jump to a frame (replays only), then pause.
    Seek {
        frame: u64,
    },
}

impl Control {
    pub const MIN_SPEED: f64 = 0.05;
    pub const MAX_SPEED: f64 = 20.0;

    /// Parse a page's message; the error says what was wrong.
    pub fn parse(text: &str) -> Result<Control, String> {
        let c: Control =
            serde_json::from_str(text).map_err(|e| format!("bad control message: {e}"))?;
        if let Control::Speed { value } = c {
            if !(Self::MIN_SPEED..=Self::MAX_SPEED).contains(&value) {
                return Err(format!(
                    "speed {value} out of range {}..{}",
                    Self::MIN_SPEED,
                    Self::MAX_SPEED
                ));
            }
        }
        Ok(c)
    }
}

/// Player state, sent as `"type": "status"` whenever it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// "match", "replay", "image", "live", or "none".
    pub source: String,
    /// File or description of the source.
    pub name: String,
    pub paused: bool,
    pub speed: f64,
    pub can_pause: bool,
    pub can_seek: bool,
    /// Number of frames, if known (replays).
    pub frames: Option<u64>,
    /// The source has no more frames.
    pub ended: bool,
    /// The source failed; the message says why.
    pub error: Option<String>,
}

impl Default for Status {
    fn default() -> Self {
        Status {
            source: "none".into(),
            name: String::new(),
            paused: false,
            speed: 1.0,
            can_pause: false,
            can_seek: false,
            frames: None,
            ended: false,
            error: None,
        }
    }
}

/// Wrap a payload with its `"type"` tag for the websocket.
pub fn tagged<T: Serialize>(kind: &str, payload: &T) -> String {
    let mut v = serde_json::to_value(payload).unwrap_or(serde_json::Value::Null);
    if let serde_json::Value::Object(map) = &mut v {
        map.insert("type".into(), serde_json::Value::String(kind.into()));
    }
    v.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_replay_line_parses_with_defaults() {
        let t: TickInfo = serde_json::from_str(r#"{"frame": 3, "time_ms": 120}"#).unwrap();
        assert_eq!(t.frame, 3);
        assert_eq!(t.score, Score::default());
        assert!(t.robots.is_empty() && t.ball.is_none());
    }

    #[test]
    fn robot_state_roundtrips_and_defaults_ours() {
        let r: RobotState = serde_json::from_str(
            r#"{"id":"1","team":"yellow","role":"pink","pitch_mm":[1,2],"heading_deg":90}"#,
        )
        .unwrap();
        assert!(r.ours && !r.lost && r.px.is_none());
        let back: RobotState = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn control_messages_parse_and_bad_ones_say_why() {
        assert_eq!(Control::parse(r#"{"cmd":"pause"}"#), Ok(Control::Pause));
        assert_eq!(
            Control::parse(r#"{"cmd":"speed","value":2}"#),
            Ok(Control::Speed { value: 2.0 })
        );
        assert!(
            Control::parse(r#"{"cmd":"speed","value":0}"#)
                .unwrap_err()
                .contains("out of range")
        );
        assert!(Control::parse("{nope").unwrap_err().contains("bad control"));
        assert!(Control::parse(r#"{"cmd":"fly"}"#).is_err());
    }

    #[test]
    fn tagged_adds_type() {
        let s = tagged("status", &Status::default());
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["type"], "status");
        assert_eq!(v["source"], "none");
    }
}
