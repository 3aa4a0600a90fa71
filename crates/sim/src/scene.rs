//! What the camera sees at one instant (robots and ball), its ground truth,
//! and random legal scenes for `touchline sim render`.

use rand::Rng;
use serde::{Deserialize, Serialize};
use vision::{Role, Team};

use crate::pitch;

/// One robot in a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneRobot {
    pub team: Team,
    pub role: Role,
    /// Centre (plate centre), pitch mm.
    pub mm: [f64; 2],
    /// Heading, radians, pitch frame (counter-clockwise from +x).
    pub heading: f64,
    /// Grabber opening, 0 closed to 1 open (drawn as the arms' spread).
    pub grabber_opening: f32,
}

/// Everything the renderer draws besides the static pitch.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub robots: Vec<SceneRobot>,
    /// Ball centre, pitch mm; `None`: no ball on the pitch.
    pub ball: Option<[f64; 2]>,
}

/// Ground truth of one robot, in the terms of `touchline vision detect`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotTruth {
    pub team: Team,
    pub role: Role,
    /// Raw image pixel of the plate's centre dot (pixel centres at integers).
    pub px: [f64; 2],
    /// On-screen heading: angle(odd dot -> centre dot) + the plate's heading
    /// offset, counter-clockwise from image +x with image-up = 90, [0, 360).
    pub heading_deg: f64,
    /// Pitch mm.
    pub pitch_mm: [f64; 2],
}

/// Ground truth of the ball.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallTruth {
    pub px: [f64; 2],
    pub pitch_mm: [f64; 2],
}

/// Ground truth of one frame (one element of `truth.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Image file name (set by whoever writes the frame; empty otherwise).
    #[serde(default)]
    pub image: String,
    pub robots: Vec<RobotTruth>,
    pub ball: Option<BallTruth>,
}

/// Minimum distance between two robot centres in a random scene, mm (a
/// 180 mm square's diagonal is 255 mm).
pub const ROBOT_CLEARANCE_MM: f64 = 260.0;
/// Minimum distance of the ball centre from a robot centre, mm.
pub const BALL_CLEARANCE_MM: f64 = 160.0;

/// A random legal scene: 0 to 4 robots (at most one per team and role), no
/// overlaps, all inside the pitch; a ball with probability 0.8.
pub fn random_scene(rng: &mut impl Rng) -> Scene {
    let mut slots: Vec<(Team, Role)> = Team::ALL
        .into_iter()
        .flat_map(|t| Role::ALL.into_iter().map(move |r| (t, r)))
        .collect();
    let n = rng.random_range(0..=4usize);
    // partial Fisher-Yates: the first n slots
    for i in 0..n {
        let j = rng.random_range(i..slots.len());
        slots.swap(i, j);
    }
    let mut scene = Scene::default();
    let margin = 130.0; // half diagonal of the chassis, plus a little
    for &(team, role) in &slots[..n] {
        for _attempt in 0..200 {
            let mm = [
                rng.random_range(margin..pitch::LENGTH_MM - margin),
                rng.random_range(margin..pitch::WIDTH_MM - margin),
            ];
            if scene
                .robots
                .iter()
                .all(|r| dist(r.mm, mm) >= ROBOT_CLEARANCE_MM)
            {
                scene.robots.push(SceneRobot {
                    team,
                    role,
                    mm,
                    heading: rng.random_range(0.0..std::f64::consts::TAU),
                    grabber_opening: if rng.random_bool(0.5) { 1.0 } else { 0.0 },
                });
                break;
            }
        }
    }
    if rng.random_bool(0.8) {
        let m = 40.0;
        for _attempt in 0..200 {
            let mm = [
                rng.random_range(m..pitch::LENGTH_MM - m),
                rng.random_range(m..pitch::WIDTH_MM - m),
            ];
            if scene
                .robots
                .iter()
                .all(|r| dist(r.mm, mm) >= BALL_CLEARANCE_MM)
            {
                scene.ball = Some(mm);
                break;
            }
        }
    }
    scene
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn random_scenes_are_legal_and_varied() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut counts = [0usize; 5];
        let mut balls = 0;
        for _ in 0..300 {
            let s = random_scene(&mut rng);
            counts[s.robots.len()] += 1;
            for (i, a) in s.robots.iter().enumerate() {
                assert!(pitch::on_floor(a.mm, 127.0), "{a:?}");
                for b in &s.robots[i + 1..] {
                    assert!(dist(a.mm, b.mm) >= ROBOT_CLEARANCE_MM);
                    assert!((a.team, a.role) != (b.team, b.role));
                }
            }
            if let Some(b) = s.ball {
                balls += 1;
                assert!(pitch::on_floor(b, 24.5));
                assert!(s.robots.iter().all(|r| dist(r.mm, b) >= BALL_CLEARANCE_MM));
            }
        }
        assert!(counts.iter().all(|&c| c > 20), "{counts:?}");
        assert!((180..290).contains(&balls), "{balls}");
    }
}
