//! Ball detection on simulated frames with ground truth: detection rate and
//! position error by distance to the nearest robot, by placement and by how
//! much of the ball the robots leave visible, plus false positives.
//!
//! ```text
//! cargo run --release -p sim --example ball_rate -- [--seeds N] [--scenes K] [--misses M]
//! cargo run --release -p sim --example ball_rate -- --frame FRAME.png [CALIBRATION.toml]
//! ```
//!
//! `--misses M` prints the first M misses and false positives of each
//! variant with the red blobs near the true ball; `--frame` prints what one
//! real frame offers the ball rule (its red and pink blobs, candidates).
//!
//! Per seed (renderer seed = carpet and noise; scene seed the same), `K`
//! scenes of 1 to 4 robots (random poses and grabber openings), the ball
//! placed in one of these ways (in turn):
//! - `free`: anywhere at least 200 mm from every robot centre;
//! - `ring`: 110 to 260 mm from a robot's centre at a random angle, outside
//!   its 180 mm footprint;
//! - `touch`: touching a robot's front (grabber bar), side or back;
//! - `mouth`: between the open grabber arms, in front of the chassis face;
//! - `wall`: touching a wall, or in a corner (robots anywhere);
//! - `scrum`: touching two robots at once (in the mouth or at the front,
//!   side or back of each; their footprints may touch);
//! - `under`: partly or wholly under a robot (not physically possible, but
//!   it gives slivers of ball and hidden balls);
//! - `none`: no ball (every report is a false positive).
//!
//! The ball's visible fraction is measured on noise-free renders: ball
//! pixels (the ball-only render differs from the empty pitch) that the
//! robots leave unchanged. A ball less than 10 % visible is `hidden`.
//! Detection: a ball reported within 15 px of the truth. False positive: a
//! ball reported more than 15 px from the truth, or at all when the ball is
//! hidden or absent.
//!
//! `tests/vision_ball.rs` runs [`measure`] on fewer scenes and holds the
//! rates.

use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim::pitch;
use sim::{RenderParams, Renderer, Scene, SceneRobot};
use vision::{Blob, ColourName, Detector, RgbFrame, Role, Team};

/// A ball reported farther than this from the truth is a false positive.
pub const MATCH_PX: f64 = 15.0;
/// A ball less visible than this is hidden.
pub const HIDDEN_FRACTION: f64 = 0.1;
/// Ball radius, mm (the renderer's and the physics').
const BALL_R: f64 = 24.5;
/// Half the physics footprint of a robot, mm.
const HALF: f64 = 90.0;

/// How the ball was placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Placement {
    Free,
    Ring,
    Touch,
    Mouth,
    Wall,
    Scrum,
    Under,
    None,
}

impl Placement {
    pub const ALL: [Placement; 8] = [
        Placement::Free,
        Placement::Ring,
        Placement::Touch,
        Placement::Mouth,
        Placement::Wall,
        Placement::Scrum,
        Placement::Under,
        Placement::None,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Placement::Free => "free",
            Placement::Ring => "ring",
            Placement::Touch => "touch",
            Placement::Mouth => "mouth",
            Placement::Wall => "wall",
            Placement::Scrum => "scrum",
            Placement::Under => "under",
            Placement::None => "none",
        }
    }
}

/// How the frames or the thresholds are made harder than the renderer's
/// fitted defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub name: &'static str,
    /// Red's hue minimum lowered to this (OpenCV H; the renderer's pink
    /// is H 163, its fitted red range starts at 173): pink dots then pass
    /// red, partly or wholly, as on the real frames.
    pub red_min_h: Option<u16>,
    /// The first robot's centre dot painted over with the plate's colour:
    /// a plate no candidate explains.
    pub paint_centre: bool,
}

pub const VARIANTS: [Variant; 4] = [
    Variant {
        name: "fitted thresholds",
        red_min_h: None,
        paint_centre: false,
    },
    Variant {
        name: "red from H 166 (pink rims pass red)",
        red_min_h: Some(166),
        paint_centre: false,
    },
    Variant {
        name: "red from H 158 (pink dots pass red)",
        red_min_h: Some(158),
        paint_centre: false,
    },
    Variant {
        name: "red from H 158, a centre dot painted out",
        red_min_h: Some(158),
        paint_centre: true,
    },
];

/// One rendered scene and what vision made of it.
#[derive(Clone, Debug)]
pub struct Trial {
    pub seed: u64,
    pub index: usize,
    pub placement: Placement,
    pub scene: Scene,
    /// Truth pixel of the ball.
    pub truth_px: Option<[f64; 2]>,
    /// Distance from the ball's centre to the nearest robot centre, mm.
    pub nearest_mm: f64,
    /// Share of the ball's pixels visible (1 with no robot over it).
    pub visible: f64,
    /// Reported ball pixel.
    pub found_px: Option<[f64; 2]>,
    /// Robots vision reported / robots in the scene.
    pub robots_found: usize,
    /// Red blobs within 30 px of the true ball (for diagnosis).
    pub red_near: Vec<Blob>,
}

impl Trial {
    pub fn error_px(&self) -> Option<f64> {
        match (self.truth_px, self.found_px) {
            (Some(t), Some(f)) => Some(dist(t, f)),
            _ => None,
        }
    }
    pub fn hidden(&self) -> bool {
        self.truth_px.is_none() || self.visible < HIDDEN_FRACTION
    }
    /// Found within [`MATCH_PX`] of a ball that is not hidden.
    pub fn detected(&self) -> bool {
        !self.hidden() && self.error_px().is_some_and(|e| e <= MATCH_PX)
    }
    pub fn false_positive(&self) -> bool {
        self.found_px.is_some() && (self.hidden() || self.error_px().is_none_or(|e| e > MATCH_PX))
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Signed distance from a point (robot frame, mm) to the physics footprint.
fn footprint_sd(u: f64, v: f64) -> f64 {
    let (du, dv) = (u.abs() - HALF, v.abs() - HALF);
    let out = (du.max(0.0).powi(2) + dv.max(0.0).powi(2)).sqrt();
    out + du.max(dv).min(0.0)
}

fn to_pitch(r: &SceneRobot, u: f64, v: f64) -> [f64; 2] {
    let (c, s) = (r.heading.cos(), r.heading.sin());
    [r.mm[0] + u * c - v * s, r.mm[1] + u * s + v * c]
}

fn to_robot(r: &SceneRobot, p: [f64; 2]) -> (f64, f64) {
    let (dx, dy) = (p[0] - r.mm[0], p[1] - r.mm[1]);
    let (c, s) = (r.heading.cos(), r.heading.sin());
    (dx * c + dy * s, -dx * s + dy * c)
}

/// Is the ball at `p` legal: on the floor, not inside any robot (the mouth
/// of a robot with open grabbers excepted)?
fn legal(robots: &[SceneRobot], p: [f64; 2]) -> bool {
    let m = BALL_R + 1.0;
    if p[0] < m || p[1] < m || p[0] > pitch::LENGTH_MM - m || p[1] > pitch::WIDTH_MM - m {
        return false;
    }
    robots.iter().all(|r| {
        let (u, v) = to_robot(r, p);
        footprint_sd(u, v) >= BALL_R + 1.0 || in_mouth(r, u, v)
    })
}

/// Between the open arms, in front of the chassis face (50 mm ahead).
fn in_mouth(r: &SceneRobot, u: f64, v: f64) -> bool {
    r.grabber_opening >= 0.99 && (50.0 + BALL_R + 1.0..=HALF + 10.0).contains(&u) && v.abs() <= 20.0
}

fn random_robots(rng: &mut ChaCha8Rng) -> Vec<SceneRobot> {
    let mut slots: Vec<(Team, Role)> = Team::ALL
        .into_iter()
        .flat_map(|t| Role::ALL.into_iter().map(move |r| (t, r)))
        .collect();
    let n = rng.random_range(1..=4usize);
    for i in 0..n {
        let j = rng.random_range(i..slots.len());
        slots.swap(i, j);
    }
    let mut robots: Vec<SceneRobot> = Vec::new();
    let margin = 130.0;
    for &(team, role) in &slots[..n] {
        for _ in 0..200 {
            let mm = [
                rng.random_range(margin..pitch::LENGTH_MM - margin),
                rng.random_range(margin..pitch::WIDTH_MM - margin),
            ];
            if robots.iter().all(|r| dist(r.mm, mm) >= 260.0) {
                robots.push(SceneRobot {
                    team,
                    role,
                    mm,
                    heading: rng.random_range(0.0..TAU),
                    grabber_opening: if rng.random_bool(0.5) { 1.0 } else { 0.0 },
                });
                break;
            }
        }
    }
    robots
}

/// Robot-frame ball centre touching the robot: front (closed grabbers'
/// bar), side or back, 1-6 mm clear, or in the mouth if its grabbers are
/// open.
fn touch_offset(rng: &mut ChaCha8Rng, r: &SceneRobot) -> (f64, f64) {
    let gap = BALL_R + rng.random_range(1.0..6.0);
    let along = rng.random_range(-HALF..HALF);
    match rng.random_range(0..5) {
        0 => (HALF + gap, along),
        1 => (along, HALF + gap),
        2 => (along, -HALF - gap),
        3 => (-HALF - gap, along),
        _ if r.grabber_opening >= 0.99 => (
            rng.random_range(50.0 + BALL_R + 1.0..HALF + 10.0),
            rng.random_range(-15.0..15.0),
        ),
        _ => (HALF + gap, along),
    }
}

fn touch_point(rng: &mut ChaCha8Rng, r: &SceneRobot) -> [f64; 2] {
    let (u, v) = touch_offset(rng, r);
    to_pitch(r, u, v)
}

/// A scene with the ball placed as `placement` (None if no legal place was
/// found in a few tries).
fn make_scene(rng: &mut ChaCha8Rng, placement: Placement) -> Option<Scene> {
    for _ in 0..50 {
        let mut robots = random_robots(rng);
        let k = rng.random_range(0..robots.len());
        if placement == Placement::Mouth {
            robots[k].grabber_opening = 1.0;
        }
        let r = robots[k];
        let ball = match placement {
            Placement::None => return Some(Scene { robots, ball: None }),
            Placement::Free => [
                rng.random_range(40.0..pitch::LENGTH_MM - 40.0),
                rng.random_range(40.0..pitch::WIDTH_MM - 40.0),
            ],
            Placement::Ring => {
                let d = rng.random_range(110.0..260.0);
                let a = rng.random_range(0.0..TAU);
                to_pitch(&r, d * a.cos(), d * a.sin())
            }
            Placement::Touch => {
                let (u, v) = touch_offset(rng, &r);
                to_pitch(&r, u, v)
            }
            Placement::Under | Placement::Scrum => [0.0, 0.0],
            Placement::Mouth => to_pitch(
                &r,
                rng.random_range(50.0 + BALL_R + 1.0..HALF + 10.0),
                rng.random_range(-15.0..15.0),
            ),
            Placement::Wall => {
                let gap = BALL_R + rng.random_range(1.0..8.0);
                let (l, w) = (pitch::LENGTH_MM, pitch::WIDTH_MM);
                match rng.random_range(0..6) {
                    0 => [rng.random_range(gap..l - gap), gap],
                    1 => [rng.random_range(gap..l - gap), w - gap],
                    2 => [gap, rng.random_range(gap..w - gap)],
                    3 => [l - gap, rng.random_range(gap..w - gap)],
                    _ => {
                        let cx = if rng.random_bool(0.5) { gap } else { l - gap };
                        let cy = if rng.random_bool(0.5) { gap } else { w - gap };
                        [cx, cy]
                    }
                }
            }
        };
        if placement == Placement::Scrum {
            // the ball touching robot k, and a second robot moved to touch it
            let ball = touch_point(rng, &r);
            let j = (k + 1) % robots.len();
            if j == k {
                continue;
            }
            let heading = rng.random_range(0.0..TAU);
            let mut b = SceneRobot {
                heading,
                ..robots[j]
            };
            let (u, v) = touch_offset(rng, &b);
            let (c, sn) = (heading.cos(), heading.sin());
            b.mm = [ball[0] - (u * c - v * sn), ball[1] - (u * sn + v * c)];
            robots[j] = b;
            let overlap = (0..40).any(|i| {
                let t = i as f64 / 40.0 * 4.0;
                let (side, f) = (t.floor() as i32, t.fract() * 2.0 - 1.0);
                let (pu, pv) = match side {
                    0 => (HALF, f * HALF),
                    1 => (-HALF, f * HALF),
                    2 => (f * HALF, HALF),
                    _ => (f * HALF, -HALF),
                };
                let q = to_pitch(&b, pu, pv);
                let (au, av) = to_robot(&r, q);
                footprint_sd(au, av) < 0.0
            });
            let on_floor = robots.iter().all(|o| {
                (130.0..pitch::LENGTH_MM - 130.0).contains(&o.mm[0])
                    && (130.0..pitch::WIDTH_MM - 130.0).contains(&o.mm[1])
            });
            let apart = (0..robots.len()).all(|x| {
                (x + 1..robots.len()).all(|y| {
                    [x, y] == [k.min(j), k.max(j)] || dist(robots[x].mm, robots[y].mm) >= 260.0
                })
            });
            if overlap || !on_floor || !apart || !legal(&robots, ball) {
                continue;
            }
            return Some(Scene {
                robots,
                ball: Some(ball),
            });
        }
        if placement == Placement::Under {
            // not physically possible: the ball partly or wholly under a
            // robot, for slivers and hidden balls
            let ball = to_pitch(
                &r,
                rng.random_range(-60.0..110.0),
                rng.random_range(-110.0..110.0),
            );
            let others = &robots[..k]
                .iter()
                .chain(&robots[k + 1..])
                .copied()
                .collect::<Vec<_>>();
            if !legal(others, ball)
                || footprint_sd(to_robot(&r, ball).0, to_robot(&r, ball).1) > 0.0
            {
                continue;
            }
            return Some(Scene {
                robots,
                ball: Some(ball),
            });
        }
        if !legal(&robots, ball) {
            continue;
        }
        if placement == Placement::Free && robots.iter().any(|r| dist(r.mm, ball) < 200.0) {
            continue;
        }
        if placement == Placement::Mouth {
            let (u, v) = to_robot(&r, ball);
            if !in_mouth(&r, u, v) {
                continue;
            }
        }
        return Some(Scene {
            robots,
            ball: Some(ball),
        });
    }
    None
}

fn paint_disc(rgb: &mut [u8], w: usize, h: usize, c: [f64; 2], r: f64, col: [f32; 3]) {
    for y in 0..h {
        for x in 0..w {
            if dist([x as f64, y as f64], c) <= r {
                let o = (y * w + x) * 3;
                for k in 0..3 {
                    rgb[o + k] = col[k] as u8;
                }
            }
        }
    }
}

/// Share of the ball's pixels not covered by a robot (noise-free renders).
fn visible_fraction(clean: &mut Renderer, scene: &Scene) -> f64 {
    let Some(b) = scene.ball else { return 0.0 };
    let bg = clean.background().to_vec();
    let (ball_only, _) = clean.render(&Scene {
        robots: Vec::new(),
        ball: Some(b),
    });
    let (full, _) = clean.render(scene);
    let (mut ball, mut seen) = (0usize, 0usize);
    for i in 0..bg.len() / 3 {
        let o = i * 3;
        let diff: i32 = (0..3)
            .map(|k| (ball_only[o + k] as i32 - bg[o + k] as i32).abs())
            .sum();
        if diff > 30 {
            ball += 1;
            if full[o..o + 3] == ball_only[o..o + 3] {
                seen += 1;
            }
        }
    }
    if ball == 0 {
        0.0
    } else {
        seen as f64 / ball as f64
    }
}

/// Render `scenes_per_seed` scenes for each seed and detect the ball in
/// each (the default renderer, its calibration, the default detector).
pub fn measure(seeds: &[u64], scenes_per_seed: usize, variant: Variant) -> Vec<Trial> {
    let mut trials = Vec::new();
    for &seed in seeds {
        let params = RenderParams {
            seed,
            ..RenderParams::default()
        };
        let mut noisy = Renderer::new(params.clone()).expect("renderer");
        let mut clean = Renderer::new(RenderParams {
            noise_sigma: 0.0,
            ..params
        })
        .expect("renderer");
        let mut cal = noisy.calibration().clone();
        if let Some(h) = variant.red_min_h {
            let mut red = cal.colour(ColourName::Red);
            red.min[0] = h;
            cal.colours.insert(ColourName::Red, red);
        }
        let mut det = Detector::new(&cal).expect("detector");
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xba11);
        let (w, h) = (
            noisy.params().width as usize,
            noisy.params().height as usize,
        );
        for index in 0..scenes_per_seed {
            let placement = Placement::ALL[index % Placement::ALL.len()];
            let Some(scene) = make_scene(&mut rng, placement) else {
                continue;
            };
            let (mut rgb, truth) = noisy.render(&scene);
            if variant.paint_centre {
                if let Some(t) = truth.robots.first() {
                    paint_disc(&mut rgb, w, h, t.px, 7.0, sim::render::palette::PLATE);
                }
            }
            let d = det
                .detect(RgbFrame::new_checked(w, h, &rgb).expect("frame"))
                .expect("detect");
            let nearest_mm = scene.ball.map_or(f64::INFINITY, |b| {
                scene
                    .robots
                    .iter()
                    .map(|r| dist(r.mm, b))
                    .fold(f64::INFINITY, f64::min)
            });
            let visible = visible_fraction(&mut clean, &scene);
            let robots_found = truth
                .robots
                .iter()
                .filter(|t| {
                    d.robots
                        .iter()
                        .any(|r| r.team == t.team && r.role == t.role && dist(r.px, t.px) < 3.0)
                })
                .count();
            let red_near = truth.ball.as_ref().map_or(Vec::new(), |b| {
                det.blobs()[ColourName::Red as usize]
                    .iter()
                    .filter(|o| dist([o.cx, o.cy], b.px) < 30.0)
                    .copied()
                    .collect()
            });
            trials.push(Trial {
                red_near,
                seed,
                index,
                placement,
                truth_px: truth.ball.as_ref().map(|b| b.px),
                nearest_mm,
                visible,
                found_px: d.ball.as_ref().map(|b| b.px),
                robots_found,
                scene,
            });
        }
    }
    trials
}

/// Detection figures of a group of trials.
#[derive(Clone, Debug, Default)]
pub struct Rate {
    /// Balls not hidden.
    pub balls: usize,
    pub detected: usize,
    pub false_positives: usize,
    /// Trials (including hidden and absent balls).
    pub trials: usize,
    pub errors: Vec<f64>,
}

impl Rate {
    pub fn of<'a>(trials: impl IntoIterator<Item = &'a Trial>) -> Rate {
        let mut r = Rate::default();
        for t in trials {
            r.trials += 1;
            if !t.hidden() {
                r.balls += 1;
            }
            if t.detected() {
                r.detected += 1;
                r.errors.extend(t.error_px());
            }
            if t.false_positive() {
                r.false_positives += 1;
            }
        }
        r.errors.sort_by(f64::total_cmp);
        r
    }
    pub fn rate(&self) -> f64 {
        if self.balls == 0 {
            1.0
        } else {
            self.detected as f64 / self.balls as f64
        }
    }
    pub fn mean_error(&self) -> f64 {
        if self.errors.is_empty() {
            0.0
        } else {
            self.errors.iter().sum::<f64>() / self.errors.len() as f64
        }
    }
    pub fn max_error(&self) -> f64 {
        self.errors.last().copied().unwrap_or(0.0)
    }
    pub fn p95_error(&self) -> f64 {
        if self.errors.is_empty() {
            return 0.0;
        }
        let i = ((self.errors.len() as f64 * 0.95).ceil() as usize).clamp(1, self.errors.len());
        self.errors[i - 1]
    }
}

/// Distance buckets (nearest robot centre), mm.
pub const BUCKETS: [(f64, f64); 6] = [
    (0.0, 100.0),
    (100.0, 125.0),
    (125.0, 150.0),
    (150.0, 200.0),
    (200.0, 300.0),
    (300.0, f64::INFINITY),
];

/// Visible-fraction buckets.
pub const VISIBLE: [(f64, f64); 5] = [
    (0.0, HIDDEN_FRACTION),
    (HIDDEN_FRACTION, 0.5),
    (0.5, 0.8),
    (0.8, 0.999),
    (0.999, 1.01),
];

fn line(name: &str, r: &Rate) -> String {
    format!(
        "{name:<16} {:>5} {:>5} {:>6.1}% {:>6} {:>6.2} {:>6.2} {:>6.2}",
        r.trials,
        r.balls,
        100.0 * r.rate(),
        r.false_positives,
        r.mean_error(),
        r.p95_error(),
        r.max_error()
    )
}

pub fn report(trials: &[Trial]) -> String {
    let mut out = String::new();
    let head = format!(
        "{:<16} {:>5} {:>5} {:>7} {:>6} {:>6} {:>6} {:>6}\n",
        "group", "scenes", "balls", "found", "FP", "mean", "p95", "max"
    );
    out += "by nearest robot centre (mm):\n";
    out += &head;
    for (lo, hi) in BUCKETS {
        let r = Rate::of(
            trials
                .iter()
                .filter(|t| t.truth_px.is_some() && t.nearest_mm >= lo && t.nearest_mm < hi),
        );
        out += &line(&format!("{lo:.0}-{hi:.0}"), &r);
        out += "\n";
    }
    out += "by placement:\n";
    out += &head;
    let mut by: BTreeMap<Placement, Vec<&Trial>> = BTreeMap::new();
    for t in trials {
        by.entry(t.placement).or_default().push(t);
    }
    for (p, ts) in &by {
        out += &line(p.name(), &Rate::of(ts.iter().copied()));
        out += "\n";
    }
    out += "by visible fraction of the ball:\n";
    out += &head;
    for (lo, hi) in VISIBLE {
        let r = Rate::of(
            trials
                .iter()
                .filter(|t| t.truth_px.is_some() && t.visible >= lo && t.visible < hi),
        );
        out += &line(&format!("{lo:.2}-{:.2}", hi.min(1.0)), &r);
        out += "\n";
    }
    let all = Rate::of(trials);
    out += &line("all", &all);
    out += "\n";
    let clear = Rate::of(
        trials
            .iter()
            .filter(|t| t.truth_px.is_some() && t.nearest_mm > 150.0),
    );
    out += &line("> 150 mm", &clear);
    out += "\n";
    let near = Rate::of(
        trials
            .iter()
            .filter(|t| t.truth_px.is_some() && t.nearest_mm <= 150.0 && t.visible >= 0.8),
    );
    out += &line("<=150, vis>=0.8", &near);
    out += "\n";
    out
}

/// Print one frame's detections, red and pink blobs and plate candidates
/// (`--frame`): what the ball rule had to choose from.
fn inspect_frame(png: &str, cal: Option<&String>) {
    let fail = |e: String| -> ! {
        eprintln!("{e}");
        std::process::exit(1)
    };
    let img = vision::load_rgb(std::path::Path::new(png)).unwrap_or_else(|e| fail(e.to_string()));
    let cal = match cal {
        Some(p) => vision::Calibration::load(std::path::Path::new(p))
            .unwrap_or_else(|e| fail(e.to_string())),
        None => vision::Calibration::default(),
    };
    let mut det = Detector::new(&cal).unwrap_or_else(|e| fail(e.to_string()));
    let frame = RgbFrame::from_image(&img).unwrap_or_else(|e| fail(e.to_string()));
    let d = det.detect(frame).unwrap_or_else(|e| fail(e.to_string()));
    println!("ball {:?}", d.ball);
    for r in &d.robots {
        println!(
            "robot {:?} {:?} {:?} conf {:.2}",
            r.team, r.role, r.px, r.confidence
        );
    }
    let fg = det
        .frame_geometry(img.width() as usize, img.height() as usize)
        .unwrap_or_else(|e| fail(e.to_string()))
        .clone();
    for c in [ColourName::Red, ColourName::Pink] {
        for o in det.blobs()[c as usize].iter().filter(|o| o.area >= 5) {
            let p = img.get_pixel(o.cx.round() as u32, o.cy.round() as u32);
            println!(
                "{c:?} ({:.1}, {:.1}) area {} {}x{} fill {:.2} rgb {:?} on pitch {}",
                o.cx,
                o.cy,
                o.area,
                o.width(),
                o.height(),
                o.fill(),
                p.0,
                fg.on_pitch([o.cx, o.cy]),
            );
        }
    }
    for c in det.candidates() {
        println!(
            "candidate {:?} {:?} ({:.1}, {:.1}) odd {:?} conf {:.2}",
            c.team, c.role, c.centre.cx, c.centre.cy, c.odd_px, c.confidence
        );
    }
}

#[allow(dead_code)]
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--frame") {
        match (args.get(1), args.len()) {
            (Some(png), 2 | 3) => inspect_frame(png, args.get(2)),
            _ => {
                eprintln!("usage: ball_rate --frame FRAME.png [CALIBRATION.toml]");
                std::process::exit(2);
            }
        }
        return;
    }
    let mut seeds = 6u64;
    let mut scenes = 300usize;
    let mut misses = 0usize;
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).and_then(|s| s.parse::<u64>().ok());
        match (args[i].as_str(), v) {
            ("--seeds", Some(v)) => seeds = v,
            ("--scenes", Some(v)) => scenes = v as usize,
            ("--misses", Some(v)) => misses = v as usize,
            _ => {
                eprintln!("usage: ball_rate [--seeds N] [--scenes K] [--misses M]");
                std::process::exit(2);
            }
        }
        i += 2;
    }
    let seeds: Vec<u64> = (0..seeds).collect();
    for variant in VARIANTS {
        let t0 = std::time::Instant::now();
        let trials = measure(&seeds, scenes, variant);
        println!("== {}", variant.name);
        print!("{}", report(&trials));
        println!(
            "{} scenes, seeds 0..{}, {:.1} s",
            trials.len(),
            seeds.len(),
            t0.elapsed().as_secs_f64()
        );
        let mut shown = 0;
        for t in &trials {
            if shown >= misses {
                break;
            }
            let missed = !t.hidden() && !t.detected();
            if missed || t.false_positive() {
                shown += 1;
                println!(
                    "{} seed {} #{} {}: truth {:?} found {:?} nearest {:.0} mm visible {:.2} robots {}/{}",
                    if missed { "MISS" } else { "FP" },
                    t.seed,
                    t.index,
                    t.placement.name(),
                    t.truth_px.map(|p| [p[0].round(), p[1].round()]),
                    t.found_px.map(|p| [p[0].round(), p[1].round()]),
                    t.nearest_mm,
                    t.visible,
                    t.robots_found,
                    t.scene.robots.len()
                );
                for o in &t.red_near {
                    println!(
                        "    red blob ({:.1}, {:.1}) area {} {}x{} fill {:.2}",
                        o.cx,
                        o.cy,
                        o.area,
                        o.width(),
                        o.height(),
                        o.fill()
                    );
                }
                if let Some(b) = t.scene.ball {
                    for r in &t.scene.robots {
                        let (u, v) = to_robot(r, b);
                        if dist(r.mm, b) < 300.0 {
                            println!(
                                "    robot {:?} {:?}: ball at u {u:.0} v {v:.0} mm, grabbers {:.0}, heading {:.0} deg",
                                r.team,
                                r.role,
                                r.grabber_opening,
                                (r.heading * 180.0 / PI).rem_euclid(360.0)
                            );
                        }
                    }
                }
            }
        }
    }
}
