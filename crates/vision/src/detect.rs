//! The detector: RGB frame in, [`Detections`] out.
//!
//! Stages: pitch crop (rows of the frame inside the pitch outline plus a
//! margin), smoothing + lookup-table classification + run-length encoding +
//! connected components ([`crate::segment`]), then plates and ball.

use std::collections::HashMap;

use crate::calibration::{Calibration, ColourName, Geometry};
use crate::colour::ColourLut;
use crate::frame::{RgbFrame, VisionError};
use crate::plate::PlateCandidate;
use crate::segment::{Blob, Segmenter, Smoothing};
use crate::types::Detections;
use crate::{ball, plate};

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
    /// Coarse-to-fine segmentation (default on): classify 2 x 4 cells
    /// first (with the table's 5-bit version: a bin has the classes of most
    /// of its finer bins), then
    /// classify at full resolution only around team-colour and red blobs
    /// (the windows their plate and ball rules look at). Off: one
    /// full-resolution pass over the whole crop. Both give the same blobs
    /// wherever a plate or ball can be found.
    pub coarse_to_fine: bool,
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
            coarse_to_fine: true,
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
        let geometry = Geometry::new(&c).map_err(|e| {
            VisionError::Calibration(if c.pitch.corners_px.is_none() {
                format!(
                    "the {width}x{height} frame is too small for a pitch outline: without \
                     [pitch] corners_px the outline is the frame's corners, and they \
                     coincide ({e})"
                )
            } else {
                e
            })
        })?;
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

/// The detector. Keeps its lookup table, per-size crop and scratch buffers
/// between frames; [`Detector::set_calibration`] rebuilds what changed.
#[derive(Debug)]
pub struct Detector {
    cal: Calibration,
    params: DetectorParams,
    lut: ColourLut,
    /// Lighting compensation (crate::adapt): tables for the frame's light.
    lighting: crate::adapt::Lighting,
    /// Full-resolution windows of the last frame (scratch).
    rects: Vec<(usize, usize, usize, usize)>,
    /// Red blobs of the fine pass's first region (scratch).
    red: Vec<Blob>,
    /// Centroids of the red blobs whose ball windows were classified in
    /// the last frame.
    discs: Vec<[f64; 2]>,
    /// The windows' grid of cells near a marker (scratch).
    near_marker: Vec<bool>,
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

/// One frame's blobs with everything the plate and ball stages need.
pub(crate) struct Scene<'a> {
    pub frame: RgbFrame<'a>,
    pub blobs: &'a [Vec<Blob>; 5],
    pub params: &'a DetectorParams,
    pub cal: &'a Calibration,
    /// The table the frame was classified with.
    pub lut: &'a ColourLut,
    pub fg: &'a FrameGeometry,
    /// Linear scale of this frame against 640 x 480, and its square.
    pub s: f64,
    pub s2: f64,
}

impl Scene<'_> {
    /// Blobs of one colour, largest first.
    pub fn col(&self, c: ColourName) -> &[Blob] {
        &self.blobs[c as usize]
    }
    /// Largest bounding-box side of a dot or ball here, px.
    pub fn max_side(&self) -> f64 {
        self.params.max_blob_side_px * self.s
    }
    /// Half the marker window, px.
    pub fn half(&self) -> f64 {
        self.params.window_px * self.s / 2.0
    }
    /// Expected centre-to-corner dot distance, px.
    pub fn dd(&self) -> f64 {
        self.params.dot_distance_px * self.s
    }
    /// Is the blob of a dot's or ball's size (`range` in 640 x 480 px of
    /// area), compact and not cut off by the classified region?
    pub fn sized(&self, b: &Blob, range: (f64, f64)) -> bool {
        sized(b, range, self.params, self.s)
    }
}

/// [`Scene::sized`] for a frame of linear scale `s`.
pub(crate) fn sized(b: &Blob, (lo, hi): (f64, f64), p: &DetectorParams, s: f64) -> bool {
    let a = b.area as f64;
    let max_side = p.max_blob_side_px * s;
    a >= lo * s * s
        && a <= hi * s * s
        && (b.width() as f64) <= max_side
        && (b.height() as f64) <= max_side
        && b.fill() >= 0.3
        && !b.clipped
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

pub(crate) fn centroid(b: &Blob) -> [f64; 2] {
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
            lighting: crate::adapt::Lighting::new(cal),
            rects: Vec::new(),
            red: Vec::new(),
            discs: Vec::new(),
            near_marker: Vec::new(),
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
        self.lighting.set_calibration(cal);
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

    /// Blobs of the last frame's coarse pass (coarse-to-fine only), in
    /// full-resolution coordinates, by colour, in row order.
    pub fn coarse_blobs(&self) -> &[Vec<Blob>; 5] {
        &self.seg.coarse_blobs
    }

    /// Full-resolution windows of the last frame (coarse-to-fine only),
    /// inclusive `(x0, y0, x1, y1)`.
    pub fn windows(&self) -> &[(usize, usize, usize, usize)] {
        &self.rects
    }

    /// Pixels classified at full resolution in the last frame
    /// (coarse-to-fine only).
    pub fn fine_pixels(&self) -> usize {
        self.seg.fine_pixels()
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
        // blobs this large or smaller may be cut by the region (larger
        // ones are never a dot or the ball)
        let check_side = (p.max_blob_side_px * s).ceil() as u32;
        let gains = self.lighting.measure(frame, &fg.rows);
        if p.coarse_to_fine {
            let lut = self.lighting.lut(&self.lut, gains);
            // the smallest coarse blob `windows` looks at
            let min = CoarseMinimums::new(p, s2);
            let coarse_min = min.team.min(min.marker).min(min.red).floor().max(1.0) as u32;
            self.seg
                .coarse(frame.data(), w, h, &fg.rows, lut, coarse_min);
            windows(
                &self.seg.coarse_blobs,
                (w, h),
                &min,
                p,
                s,
                &mut self.near_marker,
                &mut self.rects,
            );
            let (rows, data) = (&fg.rows, frame.data());
            self.seg
                .fine(data, w, h, rows, &self.rects, lut, p.smoothing);
            // then red blobs the region cut, grown to the most a blob of
            // ball size could need (one still cut is larger)
            let red_blobs = |seg: &mut Segmenter, red: &mut Vec<Blob>| {
                seg.region_colour_blobs(ColourName::Red, w, h, rows, min_area, check_side, red)
            };
            let mut red = std::mem::take(&mut self.red);
            red_blobs(&mut self.seg, &mut red);
            let first = self.rects.len();
            let cs = check_side as usize;
            for b in red.iter().filter(|b| b.clipped) {
                let (gx, gy) = (
                    cs.saturating_sub(b.width() as usize),
                    cs.saturating_sub(b.height() as usize),
                );
                self.rects.push((
                    (b.x_min as usize).saturating_sub(gx),
                    (b.y_min as usize).saturating_sub(gy),
                    b.x_max as usize + gx,
                    b.y_max as usize + gy,
                ));
            }
            let red_bit = crate::colour::colour_bit(ColourName::Red);
            let grown = self.rects.len() > first;
            let added = if grown {
                self.seg
                    .extend(data, w, h, rows, &self.rects[first..], lut, p.smoothing)
            } else {
                0
            };
            if added & red_bit != 0 {
                red_blobs(&mut self.seg, &mut red);
            }
            if grown && added & red_bit == 0 {
                // no new red runs: the same blobs, their clipped marks set
                // again for the grown region
                self.seg
                    .reuse_blobs(ColourName::Red, &mut red, w, h, rows, check_side);
            } else {
                self.seg.set_blobs(ColourName::Red, &mut red);
            }
            // the other colours' blobs (the ball's own windows come after
            // the plates, below)
            self.seg
                .region_blobs_except(w, h, rows, min_area, check_side, red_bit);
            self.red = red;
        } else {
            self.seg.segment(
                frame.data(),
                w,
                h,
                &fg.rows,
                self.lighting.lut(&self.lut, gains),
                p.smoothing,
                min_area,
            );
        }
        let (lut, cal) = self.lighting.tables(&self.lut, &self.cal);
        // the scene of the blobs found so far
        macro_rules! scene {
            () => {
                Scene {
                    frame,
                    blobs: &self.seg.blobs,
                    params: p,
                    cal,
                    lut,
                    fg,
                    s,
                    s2,
                }
            };
        }
        let cands = plate::candidates(&scene!());
        let robots = plate::select(&scene!(), &cands);
        // the ball: coarse to fine, the reach of its group-of-dots rule
        // (plus a dot) is classified around each red blob the search gets
        // to, in turn, the blobs found again with its pixels
        self.discs.clear();
        let reach = ball::GROUP_REACH * p.dot_distance_px * s + 8.0 * s;
        // the colours the ball's rules look at (the team colours' blobs stay
        // those the plates were found from)
        let ball_colours = [ColourName::Red, ColourName::Pink, ColourName::Green]
            .map(crate::colour::colour_bit)
            .iter()
            .fold(0, |a, b| a | b);
        let ball = loop {
            let classified = |c: [f64; 2]| !p.coarse_to_fine || self.discs.contains(&c);
            match ball::find(&scene!(), &cands, &robots, classified) {
                ball::Search::Done(ball) => break ball,
                ball::Search::Needs(c) => {
                    self.discs.push(c);
                    let first = self.rects.len();
                    disc_strips(c, reach, fg.rows.len(), &mut self.rects);
                    let (rows, data) = (&fg.rows, frame.data());
                    let added =
                        self.seg
                            .extend(data, w, h, rows, &self.rects[first..], lut, p.smoothing);
                    self.seg
                        .update_blobs(ball_colours, added, w, h, rows, min_area, check_side);
                }
            }
        };
        self.candidates = cands;
        Ok(Detections { robots, ball })
    }
}

/// The smallest coarse blobs (full-resolution pixels of area) that
/// [`windows`] looks at.
struct CoarseMinimums {
    /// A centre dot: half the smallest centre-dot area (a dot of that
    /// size, pale or dim, can show in a single coarse cell).
    team: f64,
    /// A marker: three coarse cells or more (one or two cells are
    /// interference specks and fringes; a dot of the smallest marker size
    /// covers three).
    marker: f64,
    /// The ball: half its smallest area.
    red: f64,
}

impl CoarseMinimums {
    fn new(p: &DetectorParams, s2: f64) -> Self {
        CoarseMinimums {
            team: 0.5 * p.centre_area.0 * s2,
            marker: (3.2 * p.marker_area.0 * s2).max(16.0 * s2),
            red: 0.5 * p.ball_area.0 * s2,
        }
    }
}

/// Full-resolution windows from the coarse blobs: around every team-colour
/// blob that could hold a centre dot and has a marker-coloured blob near it,
/// the marker window plus a dot spacing (plate rules look at whole dots in
/// it); around every red blob that could be the ball, its box plus
/// [`BALL_MARGIN_PX`] (the reach of the ball's rules around it is
/// classified later, in [`Detector::detect`]). A team-colour blob too large to be
/// a dot (it may have merged with a dot at the coarse pass's looser
/// thresholds) gets windows around the marker blobs near it instead.
fn windows(
    coarse: &[Vec<Blob>; 5],
    (width, height): (usize, usize),
    min: &CoarseMinimums,
    p: &DetectorParams,
    s: f64,
    near_marker: &mut Vec<bool>,
    out: &mut Vec<(usize, usize, usize, usize)>,
) {
    out.clear();
    let s2 = s * s;
    let max_side = p.max_blob_side_px * s;
    let dd = p.dot_distance_px * s;
    let half = p.window_px * s / 2.0;
    let mut push = |x0: f64, y0: f64, x1: f64, y1: f64, r: f64| {
        out.push((
            (x0 - r).max(0.0) as usize,
            (y0 - r).max(0.0) as usize,
            (x1 + r).max(0.0) as usize,
            (y1 + r).max(0.0) as usize,
        ));
    };
    // marker blobs by x, so that those near a blob are a slice: markers
    // (the marker size or more) and specks (one or two coarse cells)
    let by_x = |keep: &dyn Fn(&Blob) -> bool| {
        let mut v: Vec<&Blob> = coarse[ColourName::Pink as usize]
            .iter()
            .chain(&coarse[ColourName::Green as usize])
            .filter(|m| keep(m))
            .collect();
        v.sort_unstable_by(|a, b| a.cx.total_cmp(&b.cx));
        v
    };
    let markers = by_x(&|m| m.area as f64 >= min.marker);
    let specks = by_x(&|m| (m.area as f64) < min.marker);
    let within_x = |x0: f64, x1: f64| in_x(&markers, x0, x1);
    // 8 x 8 px cells within the marker search reach of some marker: a
    // team-colour blob elsewhere (most, on a noisy frame) is passed over
    // at once
    const G: usize = 8;
    let (gw, gh) = (width / G + 1, height / G + 1);
    near_marker.clear();
    near_marker.resize(gw * gh, false);
    let search = half + 2.0;
    for m in &markers {
        let gx = |x: f64| (x.max(0.0) as usize / G).min(gw - 1);
        let gy = |y: f64| (y.max(0.0) as usize / G).min(gh - 1);
        for y in gy(m.cy - search)..=gy(m.cy + search) {
            near_marker[y * gw + gx(m.cx - search)..=y * gw + gx(m.cx + search)].fill(true);
        }
    }
    // (`as u32` takes a negative or NaN centroid to 0, as `max(0.0)`
    // did, a coarse centroid is at least 0.5 anyway, and a huge one to
    // the last cell; it is cheaper than `as usize`)
    let may_have_markers = |b: &Blob| {
        let (x, y) = (b.cx as u32 as usize / G, b.cy as u32 as usize / G);
        near_marker[y.min(gh - 1) * gw + x.min(gw - 1)]
    };
    // whole dots around every centroid the plate rules look at (half +
    // 2): a dot is 8 to 12 px across at 640 x 480 (REFERENCE.md), so up to
    // 6 px from its centroid, and a pixel more for blur
    let dot_r = 7.0 * s;
    let team_reach = half + 2.0 + dot_r;
    // the farthest a plate's marker dots can be from its centre (coarse
    // centroids are a little off)
    let marker_reach = 1.9 * dd + 3.0;
    // one coarse marker blob this large is two dots merged
    let merged_pair = 70.0 * s2;
    // how far outside its markers' centroids a centre's coarse centroid
    // can be (both are a little off)
    let amid_tol = 0.25 * dd + 2.0;
    // a marker close enough to team-colour blob `o` to be one of its
    // plate's dots (coarse centroids, within 1.9 spacings)
    let near = |o: &Blob, m: &Blob| {
        let (dx, dy) = (m.cx - o.cx, m.cy - o.cy);
        dx.abs() <= half + 2.0
            && dy.abs() <= half + 2.0
            && dx * dx + dy * dy <= marker_reach.powi(2)
    };
    // the team-colour blobs given a plate window, with whether they are
    // amid their markers (see below)
    let mut plates: Vec<(&Blob, bool)> = Vec::new();
    // the same tests in integers: `area < t` is `area < ceil(t)` and
    // `side > t` is `side > floor(t)` for whole `area` and `side` (a NaN
    // bound passes every blob as the float tests did: none skipped, none
    // big)
    let team_area = min.team.max(0.0).ceil() as u32;
    let big_side = match (max_side + 4.0).floor() {
        t if t.is_nan() => u32::MAX,
        t => t.clamp(0.0, u32::MAX as f64) as u32,
    };
    for c in [ColourName::Yellow, ColourName::Blue] {
        for b in &coarse[c as usize] {
            if b.area < team_area {
                continue;
            }
            let big = b.width() > big_side || b.height() > big_side;
            if !big && !may_have_markers(b) {
                continue;
            }
            if !big {
                // a plate needs two marker dots at least (or one blob of
                // two merged ones) within 1.9 spacings of its centre
                let near_b = |m: &&&Blob| near(b, m);
                let (x0, x1) = (b.cx - half - 2.0, b.cx + half + 2.0);
                let (n, area, bx) = within_x(x0, x1).iter().filter(near_b).fold(
                    (
                        0,
                        0.0,
                        [
                            f64::INFINITY,
                            f64::INFINITY,
                            f64::NEG_INFINITY,
                            f64::NEG_INFINITY,
                        ],
                    ),
                    |(n, a, r), m| {
                        let r = [
                            r[0].min(m.cx),
                            r[1].min(m.cy),
                            r[2].max(m.cx),
                            r[3].max(m.cy),
                        ];
                        (n + 1, a + m.area as f64, r)
                    },
                );
                // or one, with two marker specks: in dim light a plate's
                // smaller dots can fall below the coarse marker size
                let with_specks =
                    n == 1 && in_x(&specks, x0, x1).iter().filter(near_b).count() >= 2;
                if n >= 2 || area >= merged_pair || with_specks {
                    // amid three markers or more: within their centroids'
                    // box, as a plate's centre is within its corners'
                    let amid = n >= 3
                        && b.cx >= bx[0] - amid_tol
                        && b.cx <= bx[2] + amid_tol
                        && b.cy >= bx[1] - amid_tol
                        && b.cy <= bx[3] + amid_tol;
                    plates.push((b, amid));
                }
            } else {
                // the blob may have merged with a centre dot: windows around
                // the markers near its box that have a second marker within
                // two spacings (or are two merged ones), as a plate's do;
                // the centre dot is within 1.9 spacings of each of its
                // markers, and the window also within reach of the box
                let reach = marker_reach;
                for m in within_x(b.x_min as f64 - reach, b.x_max as f64 + reach)
                    .iter()
                    .filter(|m| m.cy >= b.y_min as f64 - reach && m.cy <= b.y_max as f64 + reach)
                {
                    let paired = m.area as f64 >= merged_pair
                        || within_x(m.cx - 2.0 * reach, m.cx + 2.0 * reach)
                            .iter()
                            .any(|o| {
                                !std::ptr::eq(*o, *m)
                                    && (o.cx - m.cx).powi(2) + (o.cy - m.cy).powi(2)
                                        <= (2.0 * reach).powi(2)
                            });
                    if !paired {
                        continue;
                    }
                    let r = 1.9 * dd + team_reach;
                    let (x0, x1) = (
                        (m.cx - r).max(b.x_min as f64 - team_reach),
                        (m.cx + r).min(b.x_max as f64 + team_reach),
                    );
                    let (y0, y1) = (
                        (m.cy - r).max(b.y_min as f64 - team_reach),
                        (m.cy + r).min(b.y_max as f64 + team_reach),
                    );
                    if x0 <= x1 && y0 <= y1 {
                        push(x0, y0, x1, y1, 0.0);
                    }
                }
            }
        }
    }
    // a team-colour blob beside a plate (interference specks, a fringe)
    // sees that plate's markers but is not amid them: it gets no window of
    // its own when a blob amid them has every marker near it as near
    let near_all = |a: &Blob, b: &Blob| {
        within_x(b.cx - half - 2.0, b.cx + half + 2.0)
            .iter()
            .filter(|m| near(b, m))
            .all(|m| near(a, m))
    };
    for &(b, amid) in &plates {
        let explained = !amid
            && plates
                .iter()
                .any(|&(a, a_amid)| a_amid && !std::ptr::eq(a, b) && near_all(a, b));
        if !explained {
            push(b.cx, b.cy, b.cx, b.cy, team_reach);
        }
    }
    // red blobs: the blob itself (the reach of the ball's rules around it
    // comes later, see `Detector::detect`)
    for b in &coarse[ColourName::Red as usize] {
        // the ball's own rules, loosely: size, thickness, shape, fill
        let (bw, bh) = (b.width() as f64, b.height() as f64);
        if (b.area as f64) < min.red
            || bw.min(bh) < p.ball_min_side_px * s - 3.0
            || bw.max(bh) > max_side + 4.0
            || bw.max(bh) > 3.0 * bw.min(bh)
            || (b.area as f64) < 0.3 * bw * bh
        {
            continue;
        }
        push(
            b.x_min as f64,
            b.y_min as f64,
            b.x_max as f64,
            b.y_max as f64,
            BALL_MARGIN_PX * s,
        );
    }
}

/// The blobs of `list` (sorted by centroid x) whose centroid x is in
/// `[x0, x1]`.
fn in_x<'l, 'b>(list: &'l [&'b Blob], x0: f64, x1: f64) -> &'l [&'b Blob] {
    let a = list.partition_point(|m| m.cx < x0);
    let b = list.partition_point(|m| m.cx <= x1);
    &list[a..b.max(a)]
}

/// Margin around a coarse red blob's box classified at full resolution
/// to see the blob itself (a blob cut by it is looked at further anyway).
const BALL_MARGIN_PX: f64 = 8.0;

/// The pixels within `r` of `c` in rows `0..height` as inclusive
/// rectangles `(x0, y0, x1, y1)` of whole 2 x 2 cells, one per cell row
/// (each as wide as the disc's widest row in it).
fn disc_strips(c: [f64; 2], r: f64, height: usize, out: &mut Vec<(usize, usize, usize, usize)>) {
    let y_lo = ((c[1] - r).ceil().max(0.0) as usize) & !1;
    let y_hi = (c[1] + r).floor().min(height as f64 - 1.0);
    if y_hi < 0.0 {
        return;
    }
    let mut y = y_lo;
    while y as f64 <= y_hi {
        // the strip's row nearest the centre
        let near = (c[1].clamp(y as f64, y as f64 + 1.0) - c[1]).abs();
        let half = (r * r - near * near).max(0.0).sqrt();
        let (x0, x1) = ((c[0] - half).ceil(), (c[0] + half).floor());
        if x1 >= 0.0 && x0 <= x1 {
            out.push((x0.max(0.0) as usize, y, x1 as usize, y + 1));
        }
        y += 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_strips_cover_the_disc_in_whole_cells() {
        for (c, r) in [
            ([100.0, 80.0], 38.8),
            ([100.3, 81.6], 30.2),
            ([5.5, 3.0], 20.0),
            ([630.0, 470.5], 12.5),
        ] {
            let mut strips = Vec::new();
            disc_strips(c, r, 600, &mut strips);
            let inside = |x: usize, y: usize| {
                strips
                    .iter()
                    .any(|&(x0, y0, x1, y1)| x >= x0 && x <= x1 && y >= y0 && y <= y1)
            };
            let (mut covered, mut extra) = (0, 0);
            for y in 0..600 {
                for x in 0..800 {
                    let d = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
                    match (d <= r, inside(x, y)) {
                        (true, false) => panic!("({x}, {y}) of the disc {c:?} {r} is left out"),
                        (true, true) => covered += 1,
                        (false, true) => extra += 1,
                        _ => {}
                    }
                }
            }
            // strips start on even rows, and hold no more than the rows'
            // pairing adds
            assert!(strips.iter().all(|s| s.1 % 2 == 0 && s.3 == s.1 + 1));
            assert!(extra < covered / 4, "{c:?} {r}: {extra} beyond {covered}");
        }
        // rows past the frame's last are left out
        let mut strips = Vec::new();
        disc_strips([100.0, 470.0], 38.8, 480, &mut strips);
        assert_eq!(strips.last().map(|s| s.3), Some(479));
        strips.clear();
        disc_strips([100.0, 100.0], 1e12, 480, &mut strips);
        assert_eq!(strips.len(), 240);
    }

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

    #[test]
    fn a_frame_too_thin_for_the_default_outline_says_so() {
        let mut d = Detector::new(&Calibration::default()).unwrap();
        for (w, h) in [(1, 1), (7, 1), (1, 5)] {
            let px = vec![0u8; w * h * 3];
            let e = d
                .detect(RgbFrame::new_checked(w, h, &px).unwrap())
                .unwrap_err();
            let m = e.to_string();
            assert!(
                m.contains(&format!("the {w}x{h} frame is too small")),
                "{m}"
            );
        }
        // a 2 x 2 frame has an outline
        let px = vec![0u8; 12];
        assert!(d.detect(RgbFrame::new_checked(2, 2, &px).unwrap()).is_ok());
    }

    /// A coarse blob of `area` pixels, `side` px square, centred at (x, y).
    fn coarse_blob(colour: ColourName, (x, y): (f64, f64), side: u16, area: u32) -> Blob {
        let (x0, y0) = (
            (x - side as f64 / 2.0) as u16,
            (y - side as f64 / 2.0) as u16,
        );
        Blob {
            colour,
            area,
            cx: x,
            cy: y,
            x_min: x0,
            y_min: y0,
            x_max: x0 + side - 1,
            y_max: y0 + side - 1,
            clipped: false,
        }
    }

    #[test]
    fn team_specks_beside_a_plate_get_no_window_of_their_own() {
        let p = DetectorParams::default();
        let min = CoarseMinimums::new(&p, 1.0);
        // a blue centre amid four markers at (100, 100), and a yellow speck
        // 14 px to its right that sees the same markers
        let plate = |centre: bool, extra: bool| {
            let mut coarse: [Vec<Blob>; 5] = Default::default();
            if centre {
                coarse[ColourName::Blue as usize].push(coarse_blob(
                    ColourName::Blue,
                    (100.0, 100.0),
                    6,
                    32,
                ));
            }
            for (k, (dx, dy)) in [(-8.0, -8.0), (8.0, -8.0), (-8.0, 8.0), (8.0, 8.0)]
                .into_iter()
                .enumerate()
            {
                let c = if k == 0 {
                    ColourName::Pink
                } else {
                    ColourName::Green
                };
                coarse[c as usize].push(coarse_blob(c, (100.0 + dx, 100.0 + dy), 6, 32));
            }
            if extra {
                // elsewhere, a speck with two markers of its own
                let y = ColourName::Yellow;
                coarse[y as usize].push(coarse_blob(y, (300.0, 300.0), 4, 16));
                for x in [292.0, 308.0] {
                    let g = ColourName::Green;
                    coarse[g as usize].push(coarse_blob(g, (x, 292.0), 6, 32));
                }
            }
            coarse[ColourName::Yellow as usize].push(coarse_blob(
                ColourName::Yellow,
                (114.0, 100.0),
                4,
                16,
            ));
            let mut out = Vec::new();
            windows(
                &coarse,
                (640, 480),
                &min,
                &p,
                1.0,
                &mut Vec::new(),
                &mut out,
            );
            out
        };
        let reach = (p.window_px / 2.0 + 2.0 + 7.0) as usize;
        let around = |x: usize, y: usize| (x - reach, y - reach, x + reach, y + reach);
        assert_eq!(plate(true, false), vec![around(100, 100)]);
        // no blob amid the markers: the speck keeps its window
        assert_eq!(plate(false, false), vec![around(114, 100)]);
        // a speck elsewhere, with markers the centre does not see, keeps
        // its window
        let both = plate(true, true);
        assert_eq!(both.len(), 2, "{both:?}");
        assert!(
            both.contains(&around(100, 100)) && both.contains(&around(300, 300)),
            "{both:?}"
        );
    }
}
