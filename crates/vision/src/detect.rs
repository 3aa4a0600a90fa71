//! The detector: RGB frame in, [`Detections`] out.
//!
//! Stages: pitch crop (rows of the frame inside the pitch outline plus a
//! margin), smoothing + lookup-table classification + run-length encoding +
//! connected components ([`crate::segment`]), then plates and ball.

use std::collections::HashMap;

use crate::calibration::{Calibration, ColourName, Geometry, HsvRange};
use crate::colour::ColourLut;
use crate::colour::rgb_to_hsv;
use crate::frame::{RgbFrame, VisionError};
use crate::segment::{Blob, Segmenter, Smoothing};
use crate::types::{BallDetection, Detections, RobotDetection, Role, Team};

/// Tuning of the detector. Sizes are in pixels of a 640 x 480 frame and are
/// scaled with the frame (linear sizes by `sqrt(w * h / (640 * 480))`,
/// areas by its square).
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorParams {
    /// Smoothing before classification. Default 3 x 3 binomial.
    pub smoothing: Smoothing,
    /// Side of the square window around a team-colour blob searched for
    /// marker dots (spec: 40).
    pub window_px: f64,
    /// Expected distance from the centre dot to a corner dot (about 55 mm,
    /// 11 px at 640 x 480). Markers are accepted from 0.4 to 1.9 times this.
    pub dot_distance_px: f64,
    /// Team-colour (centre dot) blob area range. Default 12..=400.
    pub centre_area: (f64, f64),
    /// Marker (pink/green dot) blob area range. Default 5..=300.
    pub marker_area: (f64, f64),
    /// Ball blob area range. Default 30..=500 (a 49 mm ball is about 10 px
    /// across, 80 px of area; blurred or smeared frames make it larger,
    /// the lens smaller near the corners).
    pub ball_area: (f64, f64),
    /// Shortest bounding-box side of a ball, px. Default 5 (red fringes of
    /// walls and lines are 1 to 4 px thin).
    pub ball_min_side_px: f64,
    /// Robots below this confidence are not reported. Default 0.15.
    pub min_confidence: f64,
    /// Re-segment a plate's window with stricter thresholds when its marker
    /// dots merged into one blob (blur, a line under the plate). Default on.
    pub resegment: bool,
    /// At most this many windows are re-segmented per frame (largest centre
    /// blobs first, windows with at least one dot), bounding the cost on
    /// noisy frames. Default 4.
    pub max_resegment: usize,
    /// Largest bounding-box side of a centre dot, marker or ball. Default 26.
    pub max_blob_side_px: f64,
    /// Frame area classified beyond the pitch outline, mm (so that dots of
    /// a plate at the wall are whole). Detections themselves must lie inside
    /// the outline. Default 120.
    pub pitch_margin_mm: f64,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            smoothing: Smoothing::Binomial3x3,
            window_px: 40.0,
            dot_distance_px: 11.0,
            centre_area: (12.0, 400.0),
            marker_area: (5.0, 300.0),
            ball_area: (30.0, 500.0),
            ball_min_side_px: 5.0,
            min_confidence: 0.15,
            resegment: true,
            max_resegment: 4,
            max_blob_side_px: 26.0,
            pitch_margin_mm: 120.0,
        }
    }
}

/// Crop and pixel -> pitch map for one frame size.
#[derive(Clone, Debug)]
pub struct FrameGeometry {
    pub geometry: Geometry,
    /// Per row, the classified x range `x_start..x_end`.
    pub rows: Vec<(u16, u16)>,
    pub size_mm: [f64; 2],
}

impl FrameGeometry {
    /// The calibration describes a camera of `camera.width x camera.height`;
    /// a frame of another size is taken as the same view resampled, so the
    /// camera matrix and explicit pitch corners are scaled per axis.
    pub fn new(
        cal: &Calibration,
        width: usize,
        height: usize,
        margin_mm: f64,
    ) -> Result<Self, VisionError> {
        let mut c = cal.clone();
        let (sx, sy) = (
            width as f64 / cal.camera.width as f64,
            height as f64 / cal.camera.height as f64,
        );
        if (sx, sy) != (1.0, 1.0) {
            c.camera.width = width as u32;
            c.camera.height = height as u32;
            c.camera.fx *= sx;
            c.camera.cx *= sx;
            c.camera.fy *= sy;
            c.camera.cy *= sy;
            if let Some(cs) = c.pitch.corners_px.as_mut() {
                for p in cs.iter_mut() {
                    p[0] *= sx;
                    p[1] *= sy;
                }
            }
        }
        let geometry = Geometry::new(&c).map_err(VisionError::Calibration)?;
        let size_mm = c.pitch.size_mm;
        let inside = |x: usize, y: usize| {
            let p = geometry.px_to_pitch([x as f64, y as f64]);
            p[0] >= -margin_mm
                && p[1] >= -margin_mm
                && p[0] <= size_mm[0] + margin_mm
                && p[1] <= size_mm[1] + margin_mm
        };
        let step = 4usize;
        let mut rows = Vec::with_capacity(height);
        for y in 0..height {
            let samples: Vec<usize> = (0..width).step_by(step).chain([width - 1]).collect();
            let first = samples.iter().position(|&x| inside(x, y));
            let range = match first {
                None => (0u16, 0u16),
                Some(i) => {
                    let j = samples.iter().rposition(|&x| inside(x, y)).unwrap_or(i);
                    let mut a = samples[i];
                    while a > 0 && inside(a - 1, y) {
                        a -= 1;
                    }
                    let mut b = samples[j];
                    while b + 1 < width && inside(b + 1, y) {
                        b += 1;
                    }
                    (a as u16, (b + 1) as u16)
                }
            };
            rows.push(range);
        }
        Ok(FrameGeometry {
            geometry,
            rows,
            size_mm,
        })
    }

    /// Is the raw pixel on the pitch floor (inside the corners' outline)?
    pub fn on_pitch(&self, px: [f64; 2]) -> bool {
        let p = self.geometry.px_to_pitch(px);
        p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= self.size_mm[0] && p[1] <= self.size_mm[1]
    }
}

/// A robot candidate considered by the detector (exposed for diagnostics).
#[derive(Clone, Debug, PartialEq)]
pub struct PlateCandidate {
    pub team: Team,
    pub role: Role,
    pub centre: Blob,
    /// Role-coloured dots (three on a whole plate).
    pub role_dots: Vec<Blob>,
    /// The odd dot; `None` when it was not seen and its place was inferred.
    pub odd_dot: Option<Blob>,
    /// Where the heading was taken from (the odd dot, or its inferred place).
    pub odd_px: [f64; 2],
    pub heading_deg: f64,
    pub confidence: f64,
}

/// The detector. Keeps its lookup table, per-size crop and scratch buffers
/// between frames; [`Detector::set_calibration`] rebuilds what changed.
#[derive(Debug)]
pub struct Detector {
    cal: Calibration,
    params: DetectorParams,
    lut: ColourLut,
    geometries: HashMap<(usize, usize), FrameGeometry>,
    seg: Segmenter,
    candidates: Vec<PlateCandidate>,
}

/// Screen angle (counter-clockwise from +x, image up = 90) of the vector
/// from `from` to `to`, degrees in [0, 360).
pub fn screen_angle_deg(from: [f64; 2], to: [f64; 2]) -> f64 {
    let a = (-(to[1] - from[1])).atan2(to[0] - from[0]).to_degrees();
    wrap_deg(a)
}

/// Wrap to [0, 360).
pub fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w >= 360.0 { 0.0 } else { w }
}

/// Smallest absolute difference of two angles, degrees.
pub fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn centroid(b: &Blob) -> [f64; 2] {
    [b.cx, b.cy]
}

impl Detector {
    pub fn new(cal: &Calibration) -> Result<Self, VisionError> {
        Self::with_params(cal, DetectorParams::default())
    }

    pub fn with_params(cal: &Calibration, params: DetectorParams) -> Result<Self, VisionError> {
        cal.validate().map_err(VisionError::Calibration)?;
        Ok(Detector {
            lut: ColourLut::new(cal),
            cal: cal.clone(),
            params,
            geometries: HashMap::new(),
            seg: Segmenter::new(),
            candidates: Vec::new(),
        })
    }

    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    pub fn params(&self) -> &DetectorParams {
        &self.params
    }

    /// Replace the calibration; the lookup table is rebuilt only when the
    /// colour thresholds changed, the crop only when the geometry changed.
    pub fn set_calibration(&mut self, cal: &Calibration) -> Result<(), VisionError> {
        cal.validate().map_err(VisionError::Calibration)?;
        let colours_changed =
            ColourName::ALL.map(|c| cal.colour(c)) != ColourName::ALL.map(|c| self.cal.colour(c));
        if colours_changed {
            self.lut = ColourLut::new(cal);
        }
        if cal.camera != self.cal.camera || cal.pitch != self.cal.pitch {
            self.geometries.clear();
        }
        self.cal = cal.clone();
        Ok(())
    }

    /// Crop and pitch map for frames of this size (computed once per size).
    pub fn frame_geometry(
        &mut self,
        width: usize,
        height: usize,
    ) -> Result<&FrameGeometry, VisionError> {
        if !self.geometries.contains_key(&(width, height)) {
            let g = FrameGeometry::new(&self.cal, width, height, self.params.pitch_margin_mm)?;
            self.geometries.insert((width, height), g);
        }
        Ok(&self.geometries[&(width, height)])
    }

    /// Blobs of the last frame, in [`ColourName::ALL`] order, largest first.
    pub fn blobs(&self) -> &[Vec<Blob>; 5] {
        &self.seg.blobs
    }

    /// Every plate candidate of the last frame, best first (accepted or not).
    pub fn candidates(&self) -> &[PlateCandidate] {
        &self.candidates
    }

    /// Detect robots and ball in a raw RGB buffer.
    pub fn detect_rgb(
        &mut self,
        width: usize,
        height: usize,
        data: &[u8],
    ) -> Result<Detections, VisionError> {
        let frame = RgbFrame::new_checked(width, height, data)?;
        self.detect(frame)
    }

    /// Detect robots and ball in a frame.
    pub fn detect(&mut self, frame: RgbFrame<'_>) -> Result<Detections, VisionError> {
        let (w, h) = (frame.width(), frame.height());
        self.frame_geometry(w, h)?;
        let fg = &self.geometries[&(w, h)];
        let p = &self.params;
        let s = ((w * h) as f64 / (640.0 * 480.0)).sqrt();
        let s2 = s * s;
        let min_area = (p.marker_area.0.min(p.centre_area.0).min(p.ball_area.0) * s2)
            .floor()
            .max(1.0) as u32;
        self.seg.segment(
            frame.data(),
            w,
            h,
            &fg.rows,
            &self.lut,
            p.smoothing,
            min_area,
        );
        let blobs = &self.seg.blobs;
        let max_side = p.max_blob_side_px * s;
        let sized = |b: &Blob, (lo, hi): (f64, f64)| {
            let a = b.area as f64;
            a >= lo * s2
                && a <= hi * s2
                && (b.width() as f64) <= max_side
                && (b.height() as f64) <= max_side
                && b.fill() >= 0.3
        };
        let col = |c: ColourName| &blobs[ColourName::ALL.iter().position(|&x| x == c).unwrap()];
        let pinks: Vec<Blob> = col(ColourName::Pink)
            .iter()
            .filter(|b| sized(b, p.marker_area))
            .copied()
            .collect();
        let greens: Vec<Blob> = col(ColourName::Green)
            .iter()
            .filter(|b| sized(b, p.marker_area))
            .copied()
            .collect();
        let half = p.window_px * s / 2.0;
        let dd = p.dot_distance_px * s;
        let mut cands = Vec::new();
        let mut resegmented = 0usize;
        for team in Team::ALL {
            let colour = match team {
                Team::Yellow => ColourName::Yellow,
                Team::Blue => ColourName::Blue,
            };
            for c in col(colour).iter().filter(|b| sized(b, p.centre_area)) {
                let cc = centroid(c);
                if !fg.on_pitch(cc) {
                    continue;
                }
                let base = identify(
                    team,
                    c,
                    &pinks,
                    &greens,
                    half,
                    dd,
                    s2,
                    self.cal.plate.heading_offset_deg,
                );
                let mut best = base;
                // a window with no dot at all is not a plate to rescue
                let some_dot = pinks
                    .iter()
                    .chain(&greens)
                    .any(|b| (b.cx - cc[0]).abs() <= half && (b.cy - cc[1]).abs() <= half);
                if p.resegment
                    && some_dot
                    && resegmented < p.max_resegment
                    && best.as_ref().is_none_or(|b| b.confidence < 0.5)
                {
                    // marker dots merged into one large blob (blur, a white
                    // line under the plate, the plate itself): split them
                    // with stricter thresholds inside the window
                    let win = window_rect(cc, half + 2.0, w, h);
                    let mut win_hsv: Option<Vec<[u16; 3]>> = None;
                    for (colour, list) in [(ColourName::Pink, &pinks), (ColourName::Green, &greens)]
                    {
                        let big = col(colour).iter().any(|b| {
                            !sized(b, p.marker_area)
                                && b.area as f64 > p.marker_area.1 * s2 * 0.5
                                && intersects(b, win)
                        }) || col(colour).iter().any(|b| {
                            (b.width() as f64 > max_side || b.height() as f64 > max_side)
                                && intersects(b, win)
                        });
                        if !big {
                            continue;
                        }
                        let range = self.cal.colour(colour);
                        if win_hsv.is_none() {
                            resegmented += 1;
                            win_hsv = Some(window_hsv(&frame, win));
                        }
                        let hsv = win_hsv.as_deref().unwrap_or(&[]);
                        for k in 1..=4u16 {
                            let mut r = range;
                            r.min[1] = r.min[1] + k * (255 - r.min[1].min(255)) / 5;
                            r.min[2] = r.min[2] + k * (255 - r.min[2].min(255)) / 10;
                            let local: Vec<Blob> = local_blobs(hsv, win, r, colour)
                                .into_iter()
                                .filter(|b| sized(b, p.marker_area))
                                .chain(list.iter().copied().filter(|b| !intersects(b, win)))
                                .collect();
                            let (pk, gr) = match colour {
                                ColourName::Pink => (&local, &greens),
                                _ => (&pinks, &local),
                            };
                            if let Some(mut cand) = identify(
                                team,
                                c,
                                pk,
                                gr,
                                half,
                                dd,
                                s2,
                                self.cal.plate.heading_offset_deg,
                            ) {
                                // less certain than dots found directly
                                cand.confidence *= 0.85;
                                let good = cand.confidence >= 0.6;
                                if best.as_ref().is_none_or(|b| cand.confidence > b.confidence) {
                                    best = Some(cand);
                                }
                                if good {
                                    break;
                                }
                            }
                        }
                    }
                }
                if let Some(mut cand) = best {
                    cand.confidence *= clutter_factor(&cand, blobs, half, s2);
                    cands.push(cand);
                }
            }
        }
        cands.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
        // best first: one robot per (team, role); a dot belongs to one plate
        let mut robots: Vec<RobotDetection> = Vec::new();
        let mut used_dots: Vec<[f64; 2]> = Vec::new();
        let mut accepted_centres: Vec<[f64; 2]> = Vec::new();
        for cand in cands.iter().filter(|c| c.confidence >= p.min_confidence) {
            if robots
                .iter()
                .any(|r| r.team == cand.team && r.role == cand.role)
            {
                continue;
            }
            let cc = centroid(&cand.centre);
            if accepted_centres.iter().any(|&a| dist(a, cc) < 1.5 * dd) {
                continue;
            }
            let dots: Vec<[f64; 2]> = cand
                .role_dots
                .iter()
                .chain(cand.odd_dot.iter())
                .map(centroid)
                .collect();
            if dots
                .iter()
                .any(|d| used_dots.iter().any(|u| dist(*u, *d) < 0.5))
            {
                continue;
            }
            used_dots.extend(dots);
            accepted_centres.push(cc);
            robots.push(RobotDetection {
                team: cand.team,
                role: cand.role,
                px: cc,
                heading_deg: cand.heading_deg,
                pitch_mm: fg.geometry.px_to_pitch(cc),
                confidence: cand.confidence,
            });
        }
        // ball: largest red blob on the pitch that is not part of a plate
        // (near any candidate's centre: pink markers overlap red thresholds)
        let plate_r = 1.9 * dd;
        let ball = col(ColourName::Red)
            .iter()
            .filter(|b| sized(b, p.ball_area))
            .filter(|b| {
                let (lo, hi) = (
                    b.width().min(b.height()) as f64,
                    b.width().max(b.height()) as f64,
                );
                lo >= p.ball_min_side_px * s && hi <= 2.0 * lo && b.fill() >= 0.55
            })
            .filter(|b| {
                let bc = centroid(b);
                !cands
                    .iter()
                    .any(|c| dist(centroid(&c.centre), bc) < plate_r)
                    && !accepted_centres.iter().any(|&a| dist(a, bc) < plate_r)
            })
            .filter(|b| {
                // one of a group of dots (a plate whose centre dot was not
                // seen): other dot-sized marker or red blobs a dot spacing away
                let bc = centroid(b);
                let near = [ColourName::Red, ColourName::Pink, ColourName::Green]
                    .iter()
                    .flat_map(|&c| col(c).iter())
                    .filter(|o| sized(o, p.marker_area))
                    .filter(|o| {
                        let d = dist(centroid(o), bc);
                        d > 0.6 * dd && d < 2.8 * dd
                    })
                    .count();
                near < 2
            })
            .filter(|b| {
                // a pink dot whose redder pixels pass the red thresholds is
                // mostly pink, unlike the ball, which is red throughout
                let bc = centroid(b);
                !col(ColourName::Pink).iter().any(|pb| {
                    dist(centroid(pb), bc) < 3.0 && (b.area as f64) < 0.7 * pb.area as f64
                })
            })
            .find(|b| fg.on_pitch(centroid(b)))
            .map(|b| {
                let bc = centroid(b);
                BallDetection {
                    px: bc,
                    pitch_mm: fg.geometry.px_to_pitch(bc),
                }
            });
        self.candidates = cands;
        Ok(Detections { robots, ball })
    }
}

/// Plate identification around one team-colour blob: marker dots in the
/// window, role by majority, heading from the odd dot (or, when it is
/// missing and three role dots are seen, from the place it must be), and a
/// confidence from how well the evidence fits a whole plate.
#[allow(clippy::too_many_arguments)]
fn identify(
    team: Team,
    centre: &Blob,
    pinks: &[Blob],
    greens: &[Blob],
    half: f64,
    dd: f64,
    s2: f64,
    heading_offset_deg: f64,
) -> Option<PlateCandidate> {
    let cc = centroid(centre);
    let near = |b: &&Blob| {
        let (dx, dy) = (b.cx - cc[0], b.cy - cc[1]);
        let d = (dx * dx + dy * dy).sqrt();
        dx.abs() <= half && dy.abs() <= half && d >= 0.4 * dd && d <= 1.9 * dd
    };
    let pk: Vec<Blob> = pinks.iter().filter(near).copied().collect();
    let gr: Vec<Blob> = greens.iter().filter(near).copied().collect();
    if pk.is_empty() && gr.is_empty() {
        return None;
    }
    let area = |v: &[Blob]| v.iter().map(|b| b.area as f64).sum::<f64>();
    let role = match pk.len().cmp(&gr.len()) {
        std::cmp::Ordering::Greater => Role::Pink,
        std::cmp::Ordering::Less => Role::Green,
        std::cmp::Ordering::Equal => {
            if pk.len() < 2 {
                // one dot of each: no way to tell which is the odd one
                return None;
            }
            if area(&pk) >= area(&gr) {
                Role::Pink
            } else {
                Role::Green
            }
        }
    };
    let (mut same, mut other) = match role {
        Role::Pink => (pk, gr),
        Role::Green => (gr, pk),
    };
    // closest to the expected dot distance first
    let fit = |b: &Blob| (dist(centroid(b), cc) - dd).abs();
    same.sort_by(|a, b| fit(a).total_cmp(&fit(b)));
    other.sort_by(|a, b| fit(a).total_cmp(&fit(b)));
    let extra = same.len().saturating_sub(3) + other.len().saturating_sub(1);
    same.truncate(3);
    other.truncate(1);
    let odd_dot = other.first().copied();
    let odd_px = match odd_dot {
        Some(b) => centroid(&b),
        None => {
            if same.len() < 3 {
                return None;
            }
            // the two dots furthest apart are diagonal; the third is
            // opposite the missing odd dot
            let pairs = [(0, 1, 2), (0, 2, 1), (1, 2, 0)];
            let (_, _, k) = pairs
                .into_iter()
                .max_by(|a, b| {
                    dist(centroid(&same[a.0]), centroid(&same[a.1]))
                        .total_cmp(&dist(centroid(&same[b.0]), centroid(&same[b.1])))
                })
                .unwrap();
            let o = centroid(&same[k]);
            [2.0 * cc[0] - o[0], 2.0 * cc[1] - o[1]]
        }
    };
    let heading_deg = wrap_deg(screen_angle_deg(odd_px, cc) + heading_offset_deg);

    // confidence
    let mut conf: f64 = match (same.len(), odd_dot.is_some()) {
        (3, true) => 1.0,
        (2, true) => 0.6,
        // heading from the odd dot's inferred place: a hint only (the
        // corner dots are not a regular square)
        (3, false) => 0.25,
        (1, true) => 0.35,
        _ => 0.3,
    };
    conf *= 0.7f64.powi(extra as i32);
    // dot distances near the expected one
    let all: Vec<[f64; 2]> = same
        .iter()
        .map(centroid)
        .chain(odd_dot.iter().map(centroid))
        .collect();
    let dev = all
        .iter()
        .map(|d| (dist(*d, cc) / dd - 1.0).abs())
        .sum::<f64>()
        / all.len() as f64;
    conf *= (-(dev / 0.35).powi(2)).exp().max(0.2);
    // role dots at about 90, 180, 270 degrees from the odd dot
    let a_odd = screen_angle_deg(cc, odd_px);
    let mut worst = 0.0f64;
    for d in &same {
        let a = screen_angle_deg(cc, centroid(d));
        let rel = angle_diff_deg(a, a_odd);
        let err = (rel - 90.0).abs().min((rel - 180.0).abs());
        worst = worst.max(err);
    }
    if odd_dot.is_some() {
        conf *= (1.0 - (worst - 25.0).max(0.0) / 60.0).clamp(0.3, 1.0);
    }
    // centre dot size: a 50 mm dot is about 10 px across at 640 x 480
    let expected_area = 70.0 * s2;
    let r = centre.area as f64 / expected_area;
    conf *= (r.min(1.0 / r) * 2.0).clamp(0.4, 1.0);
    Some(PlateCandidate {
        team,
        role,
        centre: *centre,
        role_dots: same,
        odd_dot,
        odd_px,
        heading_deg,
        confidence: conf.clamp(0.0, 1.0),
    })
}

/// Evidence against a plate beyond its own dots: stray blobs of any colour
/// in its window (noise, fringes, another object), and tiny markers (noise
/// specks rather than 45 mm dots, which are about 60 px at 640 x 480).
fn clutter_factor(cand: &PlateCandidate, blobs: &[Vec<Blob>; 5], half: f64, s2: f64) -> f64 {
    let cc = centroid(&cand.centre);
    let own: Vec<&Blob> = std::iter::once(&cand.centre)
        .chain(cand.role_dots.iter())
        .chain(cand.odd_dot.iter())
        .collect();
    let overlaps = |a: &Blob, b: &Blob| {
        a.x_max + 1 >= b.x_min
            && b.x_max + 1 >= a.x_min
            && a.y_max + 1 >= b.y_min
            && b.y_max + 1 >= a.y_min
    };
    let stray = blobs
        .iter()
        .flatten()
        .filter(|b| b.area as f64 >= 8.0 * s2)
        .filter(|b| (b.cx - cc[0]).abs() <= half && (b.cy - cc[1]).abs() <= half)
        .filter(|b| !own.iter().any(|o| overlaps(o, b)))
        .count();
    let smallest = cand
        .role_dots
        .iter()
        .chain(cand.odd_dot.iter())
        .map(|b| b.area as f64)
        .fold(f64::INFINITY, f64::min);
    let size = if smallest.is_finite() {
        (smallest / (20.0 * s2)).clamp(0.3, 1.0)
    } else {
        1.0
    };
    0.9f64.powi(stray.min(10) as i32) * size
}

/// Inclusive pixel rectangle `(x0, y0, x1, y1)` of a square window.
fn window_rect(c: [f64; 2], half: f64, w: usize, h: usize) -> (usize, usize, usize, usize) {
    let x0 = (c[0] - half).floor().max(0.0) as usize;
    let y0 = (c[1] - half).floor().max(0.0) as usize;
    let x1 = ((c[0] + half).ceil().max(0.0) as usize).min(w - 1);
    let y1 = ((c[1] + half).ceil().max(0.0) as usize).min(h - 1);
    (x0, y0, x1, y1)
}

fn intersects(b: &Blob, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> bool {
    (b.x_max as usize) >= x0
        && (b.x_min as usize) <= x1
        && (b.y_max as usize) >= y0
        && (b.y_min as usize) <= y1
}

/// HSV of the 3 x 3 binomial-smoothed pixels of a small rectangle, row by
/// row (computed directly, no lookup table), for re-segmenting a plate's
/// window at several thresholds.
fn window_hsv(
    frame: &RgbFrame<'_>,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
) -> Vec<[u16; 3]> {
    let (w, h) = (frame.width(), frame.height());
    let data = frame.data();
    let px = |x: usize, y: usize, ch: usize| data[(y * w + x) * 3 + ch] as u32;
    let mut out = Vec::with_capacity((x1 + 1 - x0) * (y1 + 1 - y0));
    for y in y0..=y1 {
        let (ya, yb) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for x in x0..=x1 {
            let (xa, xb) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let mut rgb = [0u8; 3];
            for (ch, o) in rgb.iter_mut().enumerate() {
                let row = |yy: usize| px(xa, yy, ch) + 2 * px(x, yy, ch) + px(xb, yy, ch);
                *o = ((row(ya) + 2 * row(y) + row(yb) + 8) >> 4) as u8;
            }
            out.push(rgb_to_hsv(rgb[0], rgb[1], rgb[2]));
        }
    }
    out
}

/// Blobs of one colour range in a rectangle whose HSV is `hsv` (from
/// [`window_hsv`]), joined 8-connected by flood fill.
fn local_blobs(
    hsv: &[[u16; 3]],
    (x0, y0, x1, y1): (usize, usize, usize, usize),
    range: HsvRange,
    colour: ColourName,
) -> Vec<Blob> {
    let (rw, rh) = (x1 + 1 - x0, y1 + 1 - y0);
    if hsv.len() != rw * rh {
        return Vec::new();
    }
    let mut mask: Vec<bool> = hsv
        .iter()
        .map(|&[h, s, v]| range.contains(h, s, v))
        .collect();
    let mut blobs = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] {
            continue;
        }
        mask[start] = false;
        stack.push(start);
        let (mut area, mut sx, mut sy) = (0u32, 0usize, 0usize);
        let (mut bx0, mut by0, mut bx1, mut by1) = (usize::MAX, usize::MAX, 0, 0);
        while let Some(i) = stack.pop() {
            let (lx, ly) = (i % rw, i / rw);
            area += 1;
            sx += lx;
            sy += ly;
            bx0 = bx0.min(lx);
            by0 = by0.min(ly);
            bx1 = bx1.max(lx);
            by1 = by1.max(ly);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (lx as i64 + dx, ly as i64 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < rw && (ny as usize) < rh {
                        let j = ny as usize * rw + nx as usize;
                        if mask[j] {
                            mask[j] = false;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        blobs.push(Blob {
            colour,
            area,
            cx: x0 as f64 + sx as f64 / area as f64,
            cy: y0 as f64 + sy as f64 / area as f64,
            x_min: (x0 + bx0) as u16,
            y_min: (y0 + by0) as u16,
            x_max: (x0 + bx1) as u16,
            y_max: (y0 + by1) as u16,
        });
    }
    blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
    blobs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screen_angles_follow_the_convention() {
        assert!((screen_angle_deg([0.0, 0.0], [1.0, 0.0]) - 0.0).abs() < 1e-9);
        assert!((screen_angle_deg([0.0, 0.0], [0.0, -1.0]) - 90.0).abs() < 1e-9);
        assert!((screen_angle_deg([0.0, 0.0], [-1.0, 0.0]) - 180.0).abs() < 1e-9);
        assert!((screen_angle_deg([0.0, 0.0], [0.0, 1.0]) - 270.0).abs() < 1e-9);
        // pitch1's yellow plate label: odd (487.9, 411.4), centre (498.2, 411.6)
        let h = wrap_deg(screen_angle_deg([487.9, 411.4], [498.2, 411.6]) + 45.0);
        assert!((h - 43.9).abs() < 0.05, "{h}");
        assert_eq!(wrap_deg(-1e-18), 0.0);
        assert!((angle_diff_deg(359.0, 2.0) - 3.0).abs() < 1e-9);
    }
}
