//! Shared by the real-frame tests, benches and the `evaluate` example:
//! the labelled frames of `shared/data/frames`, calibration from clicks at
//! labelled positions, and scoring of detections against labels.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use vision::click::{Click, fit_clicks};
use vision::{Calibration, ColourName, Detections, RgbFrame, Role, Team};

/// `shared/data`, beside the repository clone.
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

pub fn frames_dir() -> PathBuf {
    data_dir().join("frames")
}

#[derive(Clone, Debug)]
pub struct LabelRobot {
    pub team: Team,
    pub role: Role,
    pub centre: [f64; 2],
    pub odd_dot: [f64; 2],
    pub other_dots: Vec<[f64; 2]>,
    pub heading_deg: f64,
    pub confidence: String,
}

#[derive(Clone, Debug)]
pub struct Label {
    pub image: String,
    pub width: usize,
    pub height: usize,
    pub robots: Vec<LabelRobot>,
    pub ball: Option<[f64; 2]>,
    pub hard: bool,
}

fn pt(v: &serde_json::Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

pub fn labels() -> Vec<Label> {
    let path = frames_dir().join("labels.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("labelled frames needed at {}: {e}", path.display()));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|f| Label {
            image: f["image"].as_str().unwrap().to_string(),
            width: f["width"].as_u64().unwrap() as usize,
            height: f["height"].as_u64().unwrap() as usize,
            robots: f["robots"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| LabelRobot {
                    team: if r["team"] == "yellow" {
                        Team::Yellow
                    } else {
                        Team::Blue
                    },
                    role: if r["role"] == "pink" {
                        Role::Pink
                    } else {
                        Role::Green
                    },
                    centre: pt(&r["centre"]),
                    odd_dot: pt(&r["odd_dot"]),
                    other_dots: r["other_dots"].as_array().unwrap().iter().map(pt).collect(),
                    heading_deg: r["heading_deg"].as_f64().unwrap(),
                    confidence: r["confidence"].as_str().unwrap_or("").to_string(),
                })
                .collect(),
            ball: f["ball"].as_array().map(|_| pt(&f["ball"])),
            hard: f["hard"].as_bool().unwrap_or(false),
        })
        .collect()
}

pub fn label(image: &str) -> Label {
    let all = labels();
    let names: Vec<String> = all.iter().map(|l| l.image.clone()).collect();
    all.into_iter()
        .find(|l| l.image == image)
        .unwrap_or_else(|| {
            panic!(
                "{image}: not a labelled frame of {} (give one of {names:?}, by name)",
                frames_dir().display()
            )
        })
}

pub fn load(image: &str) -> image::RgbImage {
    vision::load_rgb(&frames_dir().join(image)).unwrap()
}

/// Labelled positions of each colour, in label order: team centres, the
/// pink and green dots, the ball.
pub fn colour_points(l: &Label) -> Vec<(ColourName, [f64; 2])> {
    let mut v = Vec::new();
    for r in &l.robots {
        let team = match r.team {
            Team::Yellow => ColourName::Yellow,
            Team::Blue => ColourName::Blue,
        };
        v.push((team, r.centre));
    }
    for r in &l.robots {
        let (odd, same) = match r.role {
            Role::Pink => (ColourName::Green, ColourName::Pink),
            Role::Green => (ColourName::Pink, ColourName::Green),
        };
        v.push((odd, r.odd_dot));
        for d in &r.other_dots {
            v.push((same, *d));
        }
    }
    if let Some(b) = l.ball {
        v.push((ColourName::Red, b));
    }
    v
}

/// Up to `per_colour` clicks per colour at the labels' positions.
pub fn clicks_for(l: &Label, per_colour: usize) -> Vec<Click> {
    clicks_from(l, per_colour, false)
}

/// As [`clicks_for`], taking the positions from the last label backwards
/// when `reverse` (another choice of clicked dots).
pub fn clicks_from(l: &Label, per_colour: usize, reverse: bool) -> Vec<Click> {
    let mut out: Vec<Click> = Vec::new();
    let mut pts = colour_points(l);
    if reverse {
        pts.reverse();
    }
    for (c, p) in pts {
        if out.iter().filter(|k| k.colour == c).count() < per_colour {
            out.push(Click {
                colour: c,
                x: p[0].round() as i64,
                y: p[1].round() as i64,
            });
        }
    }
    out
}

/// The default calibration with colours set from clicks on the frame.
pub fn calibrate(l: &Label, img: &image::RgbImage, per_colour: usize) -> Calibration {
    calibrate_from(l, img, per_colour, false)
}

pub fn calibrate_from(
    l: &Label,
    img: &image::RgbImage,
    per_colour: usize,
    reverse: bool,
) -> Calibration {
    let frame = RgbFrame::from_image(img).unwrap();
    let fits = fit_clicks(&frame, &clicks_from(l, per_colour, reverse)).unwrap();
    let mut cal = Calibration::default();
    for (c, f) in fits {
        cal.colours.insert(c, f.range);
    }
    cal
}

#[derive(Clone, Debug)]
pub struct RobotScore {
    pub team: Team,
    pub role: Role,
    /// None: not found with the right team and role.
    pub centre_err: Option<f64>,
    pub heading_err: Option<f64>,
    pub confidence: Option<f64>,
    pub label_confidence: String,
}

#[derive(Clone, Debug)]
pub struct Score {
    pub robots: Vec<RobotScore>,
    /// Detections matching no label.
    pub extra: Vec<String>,
    pub ball_err: Option<f64>,
    pub ball_missing: bool,
    pub ball_extra: bool,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

pub fn angle_err(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// Match detections to labels: same team and role within 8 px.
pub fn score(l: &Label, d: &Detections) -> Score {
    let mut used = vec![false; d.robots.len()];
    let mut robots = Vec::new();
    for lr in &l.robots {
        let m = d
            .robots
            .iter()
            .enumerate()
            .filter(|(i, r)| !used[*i] && r.team == lr.team && r.role == lr.role)
            .map(|(i, r)| (i, dist(r.px, lr.centre)))
            .filter(|&(_, e)| e < 8.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let (centre_err, heading_err, confidence) = match m {
            Some((i, e)) => {
                used[i] = true;
                (
                    Some(e),
                    Some(angle_err(d.robots[i].heading_deg, lr.heading_deg)),
                    Some(d.robots[i].confidence),
                )
            }
            None => (None, None, None),
        };
        robots.push(RobotScore {
            team: lr.team,
            role: lr.role,
            centre_err,
            heading_err,
            confidence,
            label_confidence: lr.confidence.clone(),
        });
    }
    let extra = d
        .robots
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(r, _)| {
            format!(
                "{} {} at ({:.1}, {:.1}) conf {:.2}",
                r.team.name(),
                r.role.name(),
                r.px[0],
                r.px[1],
                r.confidence
            )
        })
        .collect();
    let (ball_err, ball_missing, ball_extra) = match (l.ball, &d.ball) {
        (Some(lb), Some(db)) => {
            let e = dist(lb, db.px);
            if e < 8.0 {
                (Some(e), false, false)
            } else {
                (None, true, true)
            }
        }
        (Some(_), None) => (None, true, false),
        (None, Some(_)) => (None, false, true),
        (None, None) => (None, false, false),
    };
    Score {
        robots,
        extra,
        ball_err,
        ball_missing,
        ball_extra,
    }
}

/// Uniform numbers in [0, 1) from a seeded xorshift (deterministic tests).
pub fn uniform_rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Standard normal numbers (Box-Muller over [`uniform_rng`]).
pub fn gaussian_rng(seed: u64) -> impl FnMut() -> f64 {
    let mut next = uniform_rng(seed);
    move || {
        let (u1, u2) = (next().max(1e-12), next());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The frame with gaussian noise of `sigma` added to every channel.
pub fn noisy(img: &image::RgbImage, sigma: f64, seed: u64) -> image::RgbImage {
    let mut n = gaussian_rng(seed);
    let mut out = img.clone();
    for p in out.pixels_mut() {
        for v in p.0.iter_mut() {
            *v = (*v as f64 + sigma * n()).round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}
