//! Overhead camera renderer: frames that look like the 2016 camera's.
//!
//! The camera is the 2016 lens (the default [`vision::Calibration`]'s
//! `CameraModel`, intrinsics scaled to the frame size) above the pitch
//! centre. Pitch mm map to raw pixels through the vision contract itself:
//! [`camera_calibration`] chooses `corners_px` by projecting the floor's
//! corners through an ideal top-down view (about 5 mm/px at 640 x 480) and
//! distorting them, and every pixel position the renderer uses comes from
//! `vision::Geometry::new(&calibration)`, so vision maps the frames back
//! exactly.
//!
//! Speed: the static pitch (carpet, lines, wood, goals; already distorted,
//! 2 x 2 supersampled) is rendered once. Per frame the renderer copies it,
//! draws robots and ball only inside their raw-pixel bounding boxes using a
//! precomputed raw-pixel -> pitch-mm map, and adds noise from a precomputed
//! table at a random offset.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vision::calibration::{Calibration, CameraConfig, PitchConfig};
use vision::{ColourName, Geometry, HsvRange, Role, Team};

use crate::pitch;
use crate::scene::{BallTruth, FrameTruth, RobotTruth, Scene};

/// Renderer options. Every field documents its default and effect.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderParams {
    /// Frame width, px. Default `640`. The 2016 intrinsics are scaled by
    /// `width / 640`.
    pub width: u32,
    /// Frame height, px. Default `480`; intrinsics scaled by `height / 480`.
    pub height: u32,
    /// Standard deviation of the per-channel Gaussian noise, 8-bit levels.
    /// Default `4.0` (the real frames are noisy); 0 turns noise off.
    pub noise_sigma: f32,
    /// Overall brightness factor. Default `1.0`; 0.55 is "-45%".
    pub brightness: f32,
    /// Per-channel gain [r, g, b] (colour cast). Default `[1.0, 1.0, 1.0]`.
    pub colour_cast: [f32; 3],
    /// Seed for the carpet's tile shades and the noise table. Default `0`.
    pub seed: u64,
    /// Plate heading offset, degrees: heading = angle(odd dot -> centre) +
    /// offset, screen convention. Default `45` (the spec); the corner dots
    /// are placed so that this holds.
    pub heading_offset_deg: f64,
    /// Carpet tile side, mm. Default `250`.
    pub tile_mm: f64,
    /// Draw the robot chassis and grabber arms under the plate. Default `true`.
    pub draw_chassis: bool,
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams {
            width: 640,
            height: 480,
            noise_sigma: 4.0,
            brightness: 1.0,
            colour_cast: [1.0, 1.0, 1.0],
            seed: 0,
            heading_offset_deg: 45.0,
            tile_mm: 250.0,
            draw_chassis: true,
        }
    }
}

impl RenderParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(64..=4096).contains(&self.width) || !(48..=4096).contains(&self.height) {
            return Err(format!(
                "frame size {}x{} out of range (64..=4096 x 48..=4096)",
                self.width, self.height
            ));
        }
        if !(self.noise_sigma.is_finite() && (0.0..=60.0).contains(&self.noise_sigma)) {
            return Err(format!("noise_sigma = {} must be 0..=60", self.noise_sigma));
        }
        if !(self.brightness.is_finite() && (0.0..=4.0).contains(&self.brightness)) {
            return Err(format!("brightness = {} must be 0..=4", self.brightness));
        }
        if self
            .colour_cast
            .iter()
            .any(|c| !(c.is_finite() && (0.0..=4.0).contains(c)))
        {
            return Err(format!(
                "colour_cast = {:?}: each gain must be 0..=4",
                self.colour_cast
            ));
        }
        if !self.heading_offset_deg.is_finite() {
            return Err("heading_offset_deg must be finite".into());
        }
        if !(self.tile_mm.is_finite() && (20.0..=2000.0).contains(&self.tile_mm)) {
            return Err(format!("tile_mm = {} must be 20..=2000", self.tile_mm));
        }
        Ok(())
    }
}

/// Base colours (before brightness and colour cast), sRGB 0..255.
pub mod palette {
    pub const CARPET: [f32; 3] = [76.0, 72.0, 62.0];
    pub const LINE: [f32; 3] = [182.0, 184.0, 186.0];
    pub const WOOD: [f32; 3] = [150.0, 112.0, 60.0];
    pub const WOOD_FACE: [f32; 3] = [112.0, 84.0, 46.0];
    pub const ROOM_FLOOR: [f32; 3] = [62.0, 60.0, 56.0];
    pub const GOAL_FLOOR: [f32; 3] = [58.0, 56.0, 52.0];
    pub const CHASSIS: [f32; 3] = [42.0, 42.0, 45.0];
    pub const PLATE: [f32; 3] = [34.0, 86.0, 42.0];
    pub const YELLOW: [f32; 3] = [222.0, 214.0, 60.0];
    pub const BLUE: [f32; 3] = [45.0, 135.0, 210.0];
    pub const PINK: [f32; 3] = [232.0, 88.0, 168.0];
    pub const GREEN: [f32; 3] = [110.0, 212.0, 62.0];
    pub const BALL: [f32; 3] = [205.0, 32.0, 28.0];
}

/// Plate geometry (REFERENCE.md), mm.
pub mod plate {
    /// Side of the dark green square plate.
    pub const SIDE_MM: f64 = 135.0;
    /// Centre dot diameter.
    pub const CENTRE_DOT_MM: f64 = 50.0;
    /// Corner dot diameter.
    pub const CORNER_DOT_MM: f64 = 45.0;
    /// Distance of the corner dots' centres from the plate centre.
    pub const CORNER_DIST_MM: f64 = 55.0;
}

/// The calibration of the simulated camera for a `width` x `height` frame:
/// the 2016 lens scaled to the frame, the pitch corners where the renderer
/// draws them, the plate offset, and colour thresholds fitted to the
/// renderer's palette (see [`palette_thresholds`]).
pub fn camera_calibration(params: &RenderParams) -> Result<Calibration, String> {
    params.validate()?;
    let base = CameraConfig::default();
    let (sx, sy) = (params.width as f64 / 640.0, params.height as f64 / 480.0);
    let camera = CameraConfig {
        width: params.width,
        height: params.height,
        fx: base.fx * sx,
        fy: base.fy * sy,
        cx: base.cx * sx,
        cy: base.cy * sy,
        distortion: base.distortion,
    };
    let model = vision::CameraModel::from_config(&camera);
    let (w, h) = (params.width as f64, params.height as f64);
    let (mx, my) = (0.004 * w, 0.004 * h);
    let corners_for = |k: f64| {
        let ideal = |mm: [f64; 2]| {
            [
                camera.cx + (mm[0] - pitch::CENTRE_MM[0]) * k,
                camera.cy - (mm[1] - pitch::CENTRE_MM[1]) * k,
            ]
        };
        let (l, wd) = (pitch::LENGTH_MM, pitch::WIDTH_MM);
        [[0.0, wd], [l, wd], [l, 0.0], [0.0, 0.0]].map(|c| model.distort_px(ideal(c)))
    };
    // the outline of everything the camera should see (goal frames at the
    // short ends, the wooden wall along the long sides) must fit the frame
    let fits = |k: f64| {
        let ideal = |mm: [f64; 2]| {
            [
                camera.cx + (mm[0] - pitch::CENTRE_MM[0]) * k,
                camera.cy - (mm[1] - pitch::CENTRE_MM[1]) * k,
            ]
        };
        let x0 = -pitch::GOAL_DEPTH_MM - 30.0;
        let x1 = pitch::LENGTH_MM - x0;
        let y0 = -pitch::WALL_VISIBLE_MM;
        let y1 = pitch::WIDTH_MM - y0;
        (0..=40).all(|i| {
            let t = i as f64 / 40.0;
            [
                [x0 + (x1 - x0) * t, y0],
                [x0 + (x1 - x0) * t, y1],
                [x0, y0 + (y1 - y0) * t],
                [x1, y0 + (y1 - y0) * t],
            ]
            .iter()
            .all(|&mm| {
                let p = model.distort_px(ideal(mm));
                p[0] >= mx && p[0] <= w - 1.0 - mx && p[1] >= my && p[1] <= h - 1.0 - my
            })
        })
    };
    // largest scale (px per mm) whose distorted floor corners keep the margins
    let (mut lo, mut hi) = (0.01, 2.0 * w / pitch::LENGTH_MM);
    if !fits(lo) {
        return Err("frame too small for the pitch".into());
    }
    for _ in 0..60 {
        let mid = (lo + hi) / 2.0;
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let corners = corners_for(lo);
    let mut cal = Calibration {
        camera,
        pitch: PitchConfig {
            size_mm: [pitch::LENGTH_MM, pitch::WIDTH_MM],
            corners_px: Some(corners),
        },
        ..Calibration::default()
    };
    cal.plate.heading_offset_deg = params.heading_offset_deg;
    cal.colours = palette_thresholds(params).into_iter().collect();
    cal.validate()?;
    Ok(cal)
}

/// RGB (0..255) to OpenCV-scale HSV (H 0..180, S and V 0..255).
pub fn rgb_to_hsv(c: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = c.map(|v| v.clamp(0.0, 255.0));
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let s = if max > 0.0 { d / max * 255.0 } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    [h / 2.0, s, max]
}

fn adjust(c: [f32; 3], p: &RenderParams) -> [f32; 3] {
    [0, 1, 2].map(|k| (c[k] * p.brightness * p.colour_cast[k]).clamp(0.0, 255.0))
}

/// HSV thresholds for the five colours, fitted to the palette after
/// brightness and colour cast: hue +- 10 (less where two colours are close,
/// so ranges never overlap), S and V from 55% of the colour's own up to 255.
pub fn palette_thresholds(p: &RenderParams) -> Vec<(ColourName, HsvRange)> {
    let colours = [
        (ColourName::Red, palette::BALL),
        (ColourName::Yellow, palette::YELLOW),
        (ColourName::Blue, palette::BLUE),
        (ColourName::Pink, palette::PINK),
        (ColourName::Green, palette::GREEN),
    ];
    let hsv: Vec<[f32; 3]> = colours
        .iter()
        .map(|(_, c)| rgb_to_hsv(adjust(*c, p)))
        .collect();
    // saturated background colours the ranges must also keep clear of
    let others: Vec<f32> = [palette::WOOD, palette::WOOD_FACE, palette::PLATE]
        .iter()
        .map(|c| rgb_to_hsv(adjust(*c, p))[0])
        .collect();
    let hue_gap = |a: f32, b: f32| {
        let d = (a - b).abs();
        d.min(180.0 - d)
    };
    colours
        .iter()
        .enumerate()
        .map(|(i, (name, _))| {
            let [h, s, v] = hsv[i];
            let nearest = (0..colours.len())
                .filter(|&j| j != i)
                .map(|j| hue_gap(h, hsv[j][0]))
                .chain(others.iter().map(|&o| hue_gap(h, o)))
                .fold(f32::MAX, f32::min);
            let margin = (nearest / 2.0 - 1.0).clamp(2.0, 10.0);
            let (mut lo, mut hi) = (h - margin, h + margin);
            if lo < 0.0 {
                lo += 180.0;
                hi += 180.0;
            }
            if hi < 180.0 || lo >= 180.0 {
                lo = lo.rem_euclid(180.0);
                hi = lo + 2.0 * margin;
            }
            let range = HsvRange {
                min: [
                    lo.floor() as u16,
                    (s * 0.55).max(40.0).floor() as u16,
                    (v * 0.55).max(50.0).floor() as u16,
                ],
                max: [hi.ceil() as u16, 255, 255],
            };
            (*name, range)
        })
        .collect()
}

/// An RGB frame, 8 bits per channel, row-major, no padding.
pub type Rgb = Vec<u8>;

/// The renderer for one camera; reuse it for every frame.
pub struct Renderer {
    params: RenderParams,
    calibration: Calibration,
    geometry: Geometry,
    /// Static pitch, RGB, noise-free.
    background: Vec<u8>,
    /// Raw pixel centre -> pitch mm.
    map: Vec<[f32; 2]>,
    /// Nominal pitch mm per pixel (for edge softness).
    mm_per_px: f32,
    noise: Vec<i8>,
    rng: ChaCha8Rng,
    colours: Colours,
}

#[derive(Clone, Copy)]
struct Colours {
    chassis: [f32; 3],
    plate: [f32; 3],
    yellow: [f32; 3],
    blue: [f32; 3],
    pink: [f32; 3],
    green: [f32; 3],
    ball: [f32; 3],
}

impl Renderer {
    pub fn new(params: RenderParams) -> Result<Self, String> {
        let calibration = camera_calibration(&params)?;
        let geometry = Geometry::new(&calibration)?;
        let (w, h) = (params.width as usize, params.height as usize);
        let mut map = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let q = geometry.px_to_pitch([x as f64, y as f64]);
                map.push([q[0] as f32, q[1] as f32]);
            }
        }
        let mm_per_px = geometry.mm_per_px([w as f64 / 2.0, h as f64 / 2.0])[0] as f32;
        let background = render_background(&params, &map, mm_per_px);
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0x006e_6f69_7365);
        let noise = if params.noise_sigma > 0.0 {
            let n = Normal::new(0.0f32, params.noise_sigma).expect("finite sigma");
            (0..w * h * 3 + NOISE_SLACK)
                .map(|_| n.sample(&mut rng).round().clamp(-127.0, 127.0) as i8)
                .collect()
        } else {
            Vec::new()
        };
        let c = |v| adjust(v, &params);
        let colours = Colours {
            chassis: c(palette::CHASSIS),
            plate: c(palette::PLATE),
            yellow: c(palette::YELLOW),
            blue: c(palette::BLUE),
            pink: c(palette::PINK),
            green: c(palette::GREEN),
            ball: c(palette::BALL),
        };
        Ok(Renderer {
            params,
            calibration,
            geometry,
            background,
            map,
            mm_per_px,
            noise,
            rng,
            colours,
        })
    }

    pub fn params(&self) -> &RenderParams {
        &self.params
    }

    /// The calibration that maps this renderer's frames back to the pitch.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The noise-free empty pitch.
    pub fn background(&self) -> &[u8] {
        &self.background
    }

    /// Render `scene` into `out` (resized to width * height * 3) and return
    /// its ground truth.
    pub fn render_into(&mut self, scene: &Scene, out: &mut Rgb) -> FrameTruth {
        out.clear();
        out.extend_from_slice(&self.background);
        let mut truth = FrameTruth::default();
        // the ball first: a robot's plate (on top of the robot) hides the
        // part of a held ball under it
        if let Some(b) = scene.ball {
            self.draw_ball(b, out);
            truth.ball = Some(BallTruth {
                px: self.geometry.pitch_to_px(b),
                pitch_mm: b,
            });
        }
        // every chassis under every plate: plates are on top of the
        // robots, so arms reaching under a neighbour's plate do not hide
        // it. A robot that no other comes near is drawn in one pass.
        let chassis = self.params.draw_chassis;
        let near: Vec<bool> = scene
            .robots
            .iter()
            .enumerate()
            .map(|(i, a)| {
                chassis
                    && scene.robots.iter().enumerate().any(|(j, b)| {
                        j != i
                            && (a.mm[0] - b.mm[0]).abs() < 2.0 * DRAW_REACH_MM
                            && (a.mm[1] - b.mm[1]).abs() < 2.0 * DRAW_REACH_MM
                    })
            })
            .collect();
        for (r, _) in scene.robots.iter().zip(&near).filter(|(_, n)| **n) {
            self.draw_robot(r, Layer::Chassis, out);
        }
        for (r, &near) in scene.robots.iter().zip(&near) {
            let layer = if chassis && !near {
                Layer::Both
            } else {
                Layer::Plate
            };
            self.draw_robot(r, layer, out);
            truth.robots.push(self.robot_truth(r));
        }
        if !self.noise.is_empty() {
            let off = self.rng.random_range(0..NOISE_SLACK);
            let noise = &self.noise[off..off + out.len()];
            for (p, &n) in out.iter_mut().zip(noise) {
                *p = p.saturating_add_signed(n);
            }
        }
        truth
    }

    /// Render `scene` into a new frame.
    pub fn render(&mut self, scene: &Scene) -> (Rgb, FrameTruth) {
        let mut out = Vec::with_capacity(self.background.len());
        let t = self.render_into(scene, &mut out);
        (out, t)
    }

    fn robot_truth(&self, r: &crate::scene::SceneRobot) -> RobotTruth {
        let centre = self.geometry.pitch_to_px(r.mm);
        let odd = self
            .geometry
            .pitch_to_px(dot_mm(r.mm, r.heading, ODD_DOT_ANGLE));
        let a = (-(centre[1] - odd[1]))
            .atan2(centre[0] - odd[0])
            .to_degrees();
        RobotTruth {
            team: r.team,
            role: r.role,
            px: centre,
            heading_deg: wrap_deg(a + self.params.heading_offset_deg),
            pitch_mm: r.mm,
        }
    }

    /// Raw-pixel box covering a square of half-side `half_mm` round `mm`.
    fn bbox(&self, mm: [f64; 2], half_mm: f64) -> Option<(usize, usize, usize, usize)> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for dx in [-1.0, 0.0, 1.0] {
            for dy in [-1.0, 0.0, 1.0] {
                let p = self
                    .geometry
                    .pitch_to_px([mm[0] + dx * half_mm, mm[1] + dy * half_mm]);
                x0 = x0.min(p[0]);
                y0 = y0.min(p[1]);
                x1 = x1.max(p[0]);
                y1 = y1.max(p[1]);
            }
        }
        let (w, h) = (self.params.width as f64, self.params.height as f64);
        let x0 = (x0 - 2.0).floor().max(0.0);
        let y0 = (y0 - 2.0).floor().max(0.0);
        let x1 = (x1 + 2.0).ceil().min(w - 1.0);
        let y1 = (y1 + 2.0).ceil().min(h - 1.0);
        (x0 <= x1 && y0 <= y1 && x1.is_finite() && y1.is_finite()).then_some((
            x0 as usize,
            y0 as usize,
            x1 as usize,
            y1 as usize,
        ))
    }

    fn draw_robot(&self, r: &crate::scene::SceneRobot, layer: Layer, out: &mut [u8]) {
        let Some((x0, y0, x1, y1)) = self.bbox(r.mm, DRAW_REACH_MM) else {
            return;
        };
        let c = &self.colours;
        let team = match r.team {
            Team::Yellow => c.yellow,
            Team::Blue => c.blue,
        };
        let (many, odd) = match r.role {
            Role::Pink => (c.pink, c.green),
            Role::Green => (c.green, c.pink),
        };
        let (fx, fy) = (r.heading.cos() as f32, r.heading.sin() as f32);
        let (cx, cy) = (r.mm[0] as f32, r.mm[1] as f32);
        // edges soft over 1.5 px: the real camera is a little blurred
        let px = self.mm_per_px * 1.5;
        let cov = |sd: f32| (0.5 - sd / px).clamp(0.0, 1.0);
        let half_plate = (plate::SIDE_MM / 2.0) as f32;
        let rc = (plate::CENTRE_DOT_MM / 2.0) as f32;
        let rd = (plate::CORNER_DOT_MM / 2.0) as f32;
        let dots: [([f32; 2], [f32; 3]); 4] = [0, 1, 2, 3].map(|k| {
            let ang = ODD_DOT_ANGLE + k as f64 * std::f64::consts::FRAC_PI_2;
            let d = (plate::CORNER_DIST_MM) as f32;
            let (s, co) = (ang.sin() as f32, ang.cos() as f32);
            ([d * co, d * s], if k == 0 { odd } else { many })
        });
        let arm_spread = 0.6 + 0.4 * r.grabber_opening.clamp(0.0, 1.0);
        let w = self.params.width as usize;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                let [qx, qy] = self.map[i];
                let (dx, dy) = (qx - cx, qy - cy);
                // robot frame: u forward, v left
                let u = dx * fx + dy * fy;
                let v = -dx * fy + dy * fx;
                let o = i * 3;
                let mut col = [out[o] as f32, out[o + 1] as f32, out[o + 2] as f32];
                let mut any = false;
                if layer != Layer::Plate {
                    // chassis (mostly under the plate), grabber arms in front
                    // (the physics' chassis: 90 mm behind to 50 mm ahead of the centre)
                    let body = sd_box(u + 20.0, v, 70.0, 72.0);
                    let arm_v = 80.0 * arm_spread;
                    let arm = sd_box(u - 70.0, v.abs() - arm_v, 20.0, 8.0);
                    let a = cov(body.min(arm));
                    if a > 0.0 {
                        blend(&mut col, c.chassis, a);
                        any = true;
                    }
                }
                let a = if layer == Layer::Chassis {
                    0.0
                } else {
                    cov(sd_box(u, v, half_plate, half_plate))
                };
                if a > 0.0 {
                    blend(&mut col, c.plate, a);
                    any = true;
                    let a = cov((u * u + v * v).sqrt() - rc);
                    if a > 0.0 {
                        blend(&mut col, team, a);
                    }
                    for (p, dc) in &dots {
                        let (du, dv) = (u - p[0], v - p[1]);
                        let a = cov((du * du + dv * dv).sqrt() - rd);
                        if a > 0.0 {
                            blend(&mut col, *dc, a);
                        }
                    }
                }
                if any {
                    out[o] = col[0].round() as u8;
                    out[o + 1] = col[1].round() as u8;
                    out[o + 2] = col[2].round() as u8;
                }
            }
        }
    }

    fn draw_ball(&self, b: [f64; 2], out: &mut [u8]) {
        let Some((x0, y0, x1, y1)) = self.bbox(b, 35.0) else {
            return;
        };
        let r = 24.5f32;
        let (bx, by) = (b[0] as f32, b[1] as f32);
        let px = self.mm_per_px;
        let w = self.params.width as usize;
        let base = self.colours.ball;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                let [qx, qy] = self.map[i];
                let (dx, dy) = (qx - bx, qy - by);
                let d = (dx * dx + dy * dy).sqrt();
                let a = (0.5 - (d - r) / px).clamp(0.0, 1.0);
                if a <= 0.0 {
                    continue;
                }
                // shading: lit from the top left, darker at the rim
                let lx = (-dx - dy * 0.0) / r;
                let ly = dy / r;
                let rim = (d / r).min(1.0);
                let shade = 0.85 + 0.2 * (lx * 0.5 + ly * 0.5) - 0.2 * rim * rim;
                let col = base.map(|c| (c * shade).clamp(0.0, 255.0));
                let o = i * 3;
                let mut cur = [out[o] as f32, out[o + 1] as f32, out[o + 2] as f32];
                blend(&mut cur, col, a);
                out[o] = cur[0].round() as u8;
                out[o + 1] = cur[1].round() as u8;
                out[o + 2] = cur[2].round() as u8;
            }
        }
    }
}

const NOISE_SLACK: usize = 4096;

/// What of a robot [`Renderer::draw_robot`] draws: the chassis and grabber
/// arms, the plate on top, or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layer {
    Chassis,
    Plate,
    Both,
}

/// How far from its centre a robot is drawn, mm (its box's half side;
/// arms and the soft edge are within it).
const DRAW_REACH_MM: f64 = 135.0;

/// Degrees into [0, 360) (`rem_euclid` alone can round up to 360.0).
fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w >= 360.0 { 0.0 } else { w }
}

/// Angle of the odd corner dot from the plate centre, relative to the
/// robot's heading: heading = angle(odd -> centre) + 45 puts it at +135.
const ODD_DOT_ANGLE: f64 = 3.0 * std::f64::consts::FRAC_PI_4;

fn dot_mm(centre: [f64; 2], heading: f64, rel: f64) -> [f64; 2] {
    let a = heading + rel;
    [
        centre[0] + plate::CORNER_DIST_MM * a.cos(),
        centre[1] + plate::CORNER_DIST_MM * a.sin(),
    ]
}

fn sd_box(u: f32, v: f32, hu: f32, hv: f32) -> f32 {
    (u.abs() - hu).max(v.abs() - hv)
}

fn blend(col: &mut [f32; 3], c: [f32; 3], a: f32) {
    for k in 0..3 {
        col[k] += (c[k] - col[k]) * a;
    }
}

/// Small deterministic hash -> [0, 1).
fn hash01(seed: u64, a: i64, b: i64) -> f32 {
    let mut z = seed
        ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// Colour of the static world at pitch point `q` (mm).
fn static_colour(p: &RenderParams, q: [f64; 2], line_soft: f64) -> [f32; 3] {
    let (l, w) = (pitch::LENGTH_MM, pitch::WIDTH_MM);
    let (x, y) = (q[0], q[1]);
    let (gy0, gy1) = pitch::goal_mouth_y();
    let seed = p.seed;
    if (0.0..=l).contains(&x) && (0.0..=w).contains(&y) {
        // carpet: tiles of slightly different shades, fine pile texture
        let t = p.tile_mm;
        let (tx, ty) = ((x / t).floor() as i64, (y / t).floor() as i64);
        let tile = hash01(seed, tx, ty);
        let mut shade = (tile - 0.5) * 16.0;
        if hash01(seed ^ 0x55, tx, ty) < 0.12 {
            shade += 18.0; // the odd lighter tile
        }
        let pile = (hash01(
            seed ^ 0xAA,
            (x / 6.0).floor() as i64,
            (y / 6.0).floor() as i64,
        ) - 0.5)
            * 16.0;
        let mut c = palette::CARPET.map(|v| v + shade + pile);
        // white lines
        let lw = pitch::LINE_WIDTH_MM;
        let hb = pitch::BOX_WIDTH_MM / 2.0;
        let (by0, by1) = (w / 2.0 - hb, w / 2.0 + hb);
        let bd = pitch::BOX_DEPTH_MM;
        let mut d = f64::MAX; // distance outside the nearest line band
        let band = |v: f64, centre: f64| (v - centre).abs() - lw / 2.0;
        d = d.min(band(x, lw / 2.0)).min(band(x, l - lw / 2.0));
        d = d.min(band(y, lw / 2.0)).min(band(y, w - lw / 2.0));
        d = d.min(band(x, l / 2.0)).min(band(y, w / 2.0));
        let seg = |along: f64, a0: f64, a1: f64, dist: f64| {
            let out = (a0 - along).max(along - a1);
            if out > 0.0 { dist.max(out) } else { dist }
        };
        for (xa, xb, inner_x) in [(0.0, bd, bd), (l - bd, l, l - bd)] {
            // box side parallel to the goal line
            d = d.min(seg(y, by0 - lw / 2.0, by1 + lw / 2.0, band(x, inner_x)));
            // box sides along the pitch
            d = d.min(seg(x, xa, xb, band(y, by0)));
            d = d.min(seg(x, xa, xb, band(y, by1)));
        }
        let a = (0.5 - d / line_soft).clamp(0.0, 1.0) as f32;
        if a > 0.0 {
            blend(&mut c, palette::LINE, a);
        }
        return adjust(c, p);
    }
    let grain = (hash01(
        seed ^ 0x77,
        (x / 40.0).floor() as i64,
        (y / 3.0).floor() as i64,
    ) - 0.5)
        * 14.0;
    let out_x = (-x).max(x - l).max(0.0);
    let out_y = (-y).max(y - w).max(0.0);
    let gd = pitch::GOAL_DEPTH_MM;
    // goal pockets
    if (gy0..=gy1).contains(&y) && out_y == 0.0 && out_x <= gd {
        return adjust(palette::GOAL_FLOOR.map(|v| v + grain * 0.3), p);
    }
    let goal_frame = (gy0 - 25.0..=gy1 + 25.0).contains(&y) && out_x <= gd + 25.0;
    let dist_out = out_x.max(out_y);
    if goal_frame || dist_out <= pitch::WALL_VISIBLE_MM {
        // the wall's inner face (seen at an angle) is darker than its top
        let c = if dist_out < 25.0 && !goal_frame {
            palette::WOOD_FACE
        } else {
            palette::WOOD
        };
        return adjust(c.map(|v| v + grain), p);
    }
    adjust(palette::ROOM_FLOOR.map(|v| v + grain * 0.5), p)
}

fn render_background(p: &RenderParams, map: &[[f32; 2]], mm_per_px: f32) -> Vec<u8> {
    let (w, h) = (p.width as usize, p.height as usize);
    let mut out = Vec::with_capacity(w * h * 3);
    // line edges soft over about one pixel, like the real (slightly blurred) camera
    let soft = mm_per_px as f64 * 1.2;
    // 2 x 2 supersampling; sub-pixel positions interpolated from the
    // pixel-centre map (the lens is smooth at this scale)
    let at = |x: usize, y: usize| {
        let q = map[y.min(h - 1) * w + x.min(w - 1)];
        [q[0] as f64, q[1] as f64]
    };
    for y in 0..h {
        for x in 0..w {
            let c = at(x, y);
            let dx = {
                let (a, b) = (at(x.saturating_sub(1), y), at(x + 1, y));
                let n = ((x + 1).min(w - 1) - x.saturating_sub(1)).max(1) as f64;
                [(b[0] - a[0]) / n, (b[1] - a[1]) / n]
            };
            let dy = {
                let (a, b) = (at(x, y.saturating_sub(1)), at(x, y + 1));
                let n = ((y + 1).min(h - 1) - y.saturating_sub(1)).max(1) as f64;
                [(b[0] - a[0]) / n, (b[1] - a[1]) / n]
            };
            let mut acc = [0.0f32; 3];
            for (sx, sy) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                let q = [
                    c[0] + sx * dx[0] + sy * dy[0],
                    c[1] + sx * dx[1] + sy * dy[1],
                ];
                let col = static_colour(p, q, soft);
                for k in 0..3 {
                    acc[k] += col[k] * 0.25;
                }
            }
            out.extend(acc.map(|v| v.round().clamp(0.0, 255.0) as u8));
        }
    }
    out
}

/// Encode an RGB frame as PNG.
pub fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(buf)
}
