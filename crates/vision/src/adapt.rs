//! Automatic compensation of lighting changes (room lights dimmed, clouds,
//! camera auto-exposure, a colour cast).
//!
//! The colour thresholds are set on one frame; the calibration file keeps
//! that frame's pitch floor colour (`[lighting] floor_rgb`, see
//! [`crate::calibration`]). Every frame, [`Lighting::measure`] takes the same
//! statistic on a sparse grid of the pitch crop ([`floor_colour`]: per
//! channel the interquartile mean of at most about [`TARGET_SAMPLES`]
//! pixels, a few microseconds) and divides it by the reference: the
//! per-channel gains of the light. [`Lighting::lut`] hands the detector a
//! table built for those gains ([`ColourLut::compensated`]: each colour
//! divided by the gains before the thresholds are applied, so V bounds scale
//! with the brightness while H and S, ratios of the channels, stay), or the
//! base table while every gain is within the [`DEAD_BAND`]. Gains are
//! quantised in steps of [`STEP`] (in log space) with hysteresis, and the
//! tables of the last [`MAX_CACHED`] steps are kept, so a steady light never
//! rebuilds a table (a build costs about 4 ms on the project machine).
//!
//! What the real 2016 frames show (clicked dot pixels, frames scaled by a
//! factor): darkened to 0.55 or 0.7, hue moves by at most 1 OpenCV unit and
//! S by 0.1 % on average: only V changes, by the factor. Brightened to 1.2
//! or 1.35, the pink dots, whose red channel is already at 255 on the clean
//! frames, move by up to 6 to 12 hue units towards magenta and lose 6 to 14 %
//! of S as their green and blue rise under the clipped red; hence a single
//! clipped channel is kept at 255 when the table is corrected (see
//! [`ColourLut::compensated`]).

use crate::calibration::{Calibration, ColourName, HsvRange};
use crate::colour::ColourLut;
use crate::detect::{DetectorParams, FrameGeometry};
use crate::frame::{RgbFrame, VisionError};

/// About this many pixels are sampled per frame.
pub const TARGET_SAMPLES: usize = 2000;
/// Gains within this fraction of 1 (every channel) use the base table.
pub const DEAD_BAND: f64 = 0.05;
/// Quantisation step of the gains, in natural log (about 4 %).
pub const STEP: f64 = 0.04;
/// A new step is taken only when the gain is this far (log) past the edge
/// of the current one, so a gain on a boundary does not flicker.
pub const HYSTERESIS: f64 = 0.01;
/// Gains are clamped to this range (a covered lens must not turn noise
/// into colours).
pub const GAIN_LIMITS: (f64, f64) = (0.4, 2.5);
/// The colour cast (each channel's gain against the geometric mean of the
/// three) is clamped to `exp(+-CAST_LIMIT)` (0.78 to 1.28): a floor far
/// more off-colour than that is another floor (another room or camera set-up,
/// where the colours must be clicked again), and correcting it fully turns
/// brown carpet into red.
pub const CAST_LIMIT: f64 = 0.25;
/// Compensated tables kept (256 KiB each).
pub const MAX_CACHED: usize = 8;

/// The pitch floor's colour: per channel R, G, B the interquartile mean
/// (mean of the middle half) of a grid of pixels inside `rows` (per image
/// row the x range of the pitch crop, as [`FrameGeometry::rows`]), spaced
/// so that about [`TARGET_SAMPLES`] are taken. Robots, ball and lines cover
/// well under a quarter of the pitch, so they fall in the trimmed tails.
/// `None` when fewer than 16 pixels are in the crop.
pub fn floor_colour(frame: RgbFrame<'_>, rows: &[(u16, u16)]) -> Option<[f64; 3]> {
    let (w, h) = (frame.width(), frame.height());
    let rows = &rows[..rows.len().min(h)];
    let area: usize = rows
        .iter()
        .map(|&(a, b)| (b as usize).min(w).saturating_sub(a as usize))
        .sum();
    if area < 16 {
        return None;
    }
    let step = ((area as f64 / TARGET_SAMPLES as f64).sqrt().ceil() as usize).max(1);
    let mut hist = [[0u32; 256]; 3];
    let mut n = 0usize;
    let data = frame.data();
    for y in (step / 2..rows.len()).step_by(step) {
        let (a, b) = rows[y];
        let (a, b) = (a as usize, (b as usize).min(w));
        // staggered columns: a grid that does not line up with the rows'
        // starts row after row
        let off = ((y / step) % 2) * (step / 2);
        let mut x = a + off;
        let row = &data[y * w * 3..(y + 1) * w * 3];
        while x < b {
            let p = &row[x * 3..x * 3 + 3];
            hist[0][p[0] as usize] += 1;
            hist[1][p[1] as usize] += 1;
            hist[2][p[2] as usize] += 1;
            n += 1;
            x += step;
        }
    }
    if n < 16 {
        return None;
    }
    Some(hist.map(|hc| interquartile_mean(&hc, n)))
}

/// Mean of the samples ranked n/4 .. 3n/4 of a histogram of n samples.
fn interquartile_mean(hist: &[u32; 256], n: usize) -> f64 {
    let (lo, hi) = (n / 4, n - n / 4);
    let (mut rank, mut sum, mut count) = (0usize, 0f64, 0usize);
    for (v, &c) in hist.iter().enumerate() {
        let c = c as usize;
        // samples of this value with rank in [lo, hi)
        let start = rank.max(lo);
        let end = (rank + c).min(hi);
        if end > start {
            sum += (end - start) as f64 * v as f64;
            count += end - start;
        }
        rank += c;
        if rank >= hi {
            break;
        }
    }
    if count == 0 { 0.0 } else { sum / count as f64 }
}

/// The reference to store in `[lighting] floor_rgb` for thresholds set on
/// `frame`: [`floor_colour`] over the crop the detector uses for this
/// calibration and frame size (default margin).
pub fn floor_reference(cal: &Calibration, frame: RgbFrame<'_>) -> Result<[f64; 3], VisionError> {
    let fg = FrameGeometry::new(
        cal,
        frame.width(),
        frame.height(),
        DetectorParams::default().pitch_margin_mm,
    )?;
    let f = floor_colour(frame, &fg.rows).ok_or_else(|| {
        VisionError::Calibration("the pitch crop is too small to measure the floor".into())
    })?;
    // one decimal is plenty, and keeps the file readable
    Ok(f.map(|v| ((v * 10.0).round() / 10.0).clamp(1.0, 255.0)))
}

fn ranges_of(cal: &Calibration) -> [HsvRange; 5] {
    ColourName::ALL.map(|c| cal.colour(c))
}

/// A colour range moved to a frame whose light is the reference's times
/// `gains` (R, G, B): a representative colour of the range (its middle hue,
/// S half way from its minimum to 255, V 200) is multiplied by the gains;
/// the range's hue bounds move by that colour's hue shift, its S minimum and
/// V bounds scale by its S and V ratios (a V or S maximum of 255 stays).
/// For equal gains (a plain brightness change) only V moves, by the gain.
/// The compensated table ([`ColourLut::compensated`]) is exact per colour;
/// this is its first-order HSV-box image for code that thresholds HSV.
pub fn adapt_range(range: HsvRange, gains: [f64; 3]) -> HsvRange {
    let (lo, mut hi) = (range.min[0] as f64, range.max[0] as f64);
    if range.min[0] > range.max[0] {
        hi += 180.0;
    }
    let h = (lo + hi) / 2.0;
    let s = (range.min[1] as f64 + 255.0) / 2.0;
    let v = 200.0;
    let rgb = hsv_to_rgb(h, s, v);
    let lit = [0, 1, 2].map(|k| rgb[k] * gains[k]);
    let [h2, s2, v2] = rgb_to_hsv_f(lit);
    let mut dh = h2 - h.rem_euclid(180.0);
    if dh > 90.0 {
        dh -= 180.0;
    } else if dh < -90.0 {
        dh += 180.0;
    }
    let (sr, vr) = (s2 / s.max(1.0), v2 / v);
    let dh = dh.round() as i32;
    let (mut nlo, mut nhi) = (range.min[0] as i32 + dh, hi as i32 + dh);
    if nlo < 0 {
        nlo += 180;
        nhi += 180;
    } else if nlo >= 180 {
        nlo -= 180;
        nhi -= 180;
    }
    let scale = |x: u16, r: f64| ((x as f64 * r).round().clamp(0.0, 255.0)) as u16;
    let keep_max = |x: u16, r: f64| if x >= 255 { 255 } else { scale(x, r) };
    let mut out = HsvRange {
        min: [nlo as u16, scale(range.min[1], sr), scale(range.min[2], vr)],
        max: [
            nhi as u16,
            keep_max(range.max[1], sr),
            keep_max(range.max[2], vr),
        ],
    };
    out.min[1] = out.min[1].min(out.max[1]);
    out.min[2] = out.min[2].min(out.max[2]);
    out
}

/// OpenCV-scale HSV (H 0..180, S and V 0..255) to RGB, as floats.
fn hsv_to_rgb(h: f64, s: f64, v: f64) -> [f64; 3] {
    let h6 = (h * 2.0).rem_euclid(360.0) / 60.0;
    let c = v * s / 255.0;
    let x = c * (1.0 - (h6 % 2.0 - 1.0).abs());
    let m = v - c;
    let [r, g, b] = match h6 as u32 {
        0 => [c, x, 0.0],
        1 => [x, c, 0.0],
        2 => [0.0, c, x],
        3 => [0.0, x, c],
        4 => [x, 0.0, c],
        _ => [c, 0.0, x],
    };
    [r + m, g + m, b + m]
}

/// RGB floats to OpenCV-scale HSV floats (channels clipped to 0..255, as
/// the camera clips them).
fn rgb_to_hsv_f(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(|v| v.clamp(0.0, 255.0));
    let v = r.max(g).max(b);
    let d = v - r.min(g).min(b);
    let s = if v > 0.0 { 255.0 * d / v } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if v == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if v == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    [h / 2.0, s, v]
}

/// Per-frame lighting state of a detector: the reference, the current
/// quantised gains and a cache of compensated tables.
pub struct Lighting {
    reference: Option<[f64; 3]>,
    /// Quantised log gains of the table in use; `[0; 3]` is the base table.
    current: [i16; 3],
    /// Gains of the last [`Lighting::measure`].
    last: [f64; 3],
    cache: Vec<Cached>,
    /// The calibration with thresholds adapted to `current`, for the
    /// stages that look at pixels themselves ([`Lighting::calibration`]).
    adapted: Option<([i16; 3], Calibration)>,
    /// The base thresholds `adapted` was made from.
    adapted_from: Option<[HsvRange; 5]>,
    tick: u64,
    builds: usize,
}

struct Cached {
    /// Thresholds of the base table it compensates (a detector may use
    /// several base tables, e.g. a looser one for a coarse pass).
    ranges: [HsvRange; 5],
    key: [i16; 3],
    lut: ColourLut,
    used: u64,
}

impl std::fmt::Debug for Lighting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lighting")
            .field("reference", &self.reference)
            .field("gains", &self.gains())
            .field("cached", &self.cache.len())
            .field("builds", &self.builds)
            .finish()
    }
}

impl Lighting {
    pub fn new(cal: &Calibration) -> Self {
        Lighting {
            reference: cal.lighting.floor_rgb,
            current: [0; 3],
            last: [1.0; 3],
            cache: Vec::new(),
            adapted: None,
            adapted_from: None,
            tick: 0,
            builds: 0,
        }
    }

    /// Follow a new calibration: a new reference is used from the next
    /// frame; cached tables are kept per base table's thresholds, so those
    /// of old thresholds are simply never used again (and age out).
    pub fn set_calibration(&mut self, cal: &Calibration) {
        if cal.lighting.floor_rgb != self.reference {
            self.reference = cal.lighting.floor_rgb;
            self.current = [0; 3];
            self.last = [1.0; 3];
        }
    }

    /// Is there a reference to compensate against?
    pub fn enabled(&self) -> bool {
        self.reference.is_some()
    }

    /// Measure the frame's floor against the reference: per-channel gains
    /// (R, G, B), their geometric mean (the brightness) clamped to
    /// [`GAIN_LIMITS`] and the cast to [`CAST_LIMIT`]. `[1, 1, 1]` without a
    /// reference (nothing is sampled) or when the crop is too small.
    pub fn measure(&mut self, frame: RgbFrame<'_>, rows: &[(u16, u16)]) -> [f64; 3] {
        let Some(reference) = self.reference else {
            return [1.0; 3];
        };
        let gains = match floor_colour(frame, rows) {
            Some(f) => {
                let l = [0, 1, 2].map(|k| (f[k].max(0.5) / reference[k].max(1.0)).ln());
                let mean = (l[0] + l[1] + l[2]) / 3.0;
                let bright = mean.clamp(GAIN_LIMITS.0.ln(), GAIN_LIMITS.1.ln());
                l.map(|v| (bright + (v - mean).clamp(-CAST_LIMIT, CAST_LIMIT)).exp())
            }
            None => [1.0; 3],
        };
        self.last = gains;
        gains
    }

    /// Gains of the table in use (after quantisation and dead band).
    pub fn gains(&self) -> [f64; 3] {
        self.current.map(|k| (k as f64 * STEP).exp())
    }

    /// Gains of the last measurement, unquantised.
    pub fn measured(&self) -> [f64; 3] {
        self.last
    }

    /// Compensated tables built so far (each costs about a millisecond).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// The quantised step for `gains`, keeping the current one while the
    /// gains stay near it.
    fn step_for(&self, gains: [f64; 3]) -> [i16; 3] {
        let l = gains.map(|g| g.ln());
        let near = |key: [i16; 3], half: f64| {
            (0..3).all(|k| (l[k] - key[k] as f64 * STEP).abs() <= half + HYSTERESIS)
        };
        let dead = (1.0 + DEAD_BAND).ln();
        let base_half = if self.current == [0; 3] {
            dead
        } else {
            dead - HYSTERESIS
        };
        let cur_half = if self.current == [0; 3] {
            dead
        } else {
            STEP / 2.0
        };
        if near(self.current, cur_half) {
            return self.current;
        }
        if l.iter().all(|v| v.abs() <= base_half) {
            return [0; 3];
        }
        l.map(|v| (v / STEP).round() as i16)
    }

    /// The calibration for the stages after segmentation that judge pixels
    /// against the thresholds themselves (the plate stage's dot refinement
    /// and re-segmentation): `cal` while the base table is in use, else
    /// `cal` with every colour range moved to the gains of the table in use
    /// ([`adapt_range`]). Call after [`Lighting::lut`]; cached per step.
    pub fn calibration<'a>(&'a mut self, cal: &'a Calibration) -> &'a Calibration {
        if self.reference.is_none() || self.current == [0; 3] {
            return cal;
        }
        let fresh = self.adapted.as_ref().is_some_and(|(k, a)| {
            *k == self.current
                && a.plate == cal.plate
                && a.camera == cal.camera
                && a.pitch == cal.pitch
                && a.lighting == cal.lighting
        }) && self.adapted_from == Some(ranges_of(cal));
        if !fresh {
            let g = self.gains();
            let mut a = cal.clone();
            for c in ColourName::ALL {
                a.colours.insert(c, adapt_range(cal.colour(c), g));
            }
            self.adapted = Some((self.current, a));
            self.adapted_from = Some(ranges_of(cal));
        }
        match &self.adapted {
            Some((_, a)) => a,
            None => cal,
        }
    }

    /// Where the compensated table of `base`'s thresholds for step `key`
    /// is in the cache.
    fn cached(&self, key: [i16; 3], base: &ColourLut) -> Option<usize> {
        let ranges = base.ranges();
        self.cache
            .iter()
            .position(|c| c.key == key && c.ranges == *ranges)
    }

    /// The table [`Lighting::lut`] chose for this frame (for `base`'s
    /// thresholds) and the [`Lighting::calibration`] that goes with it, at
    /// once, for the stages after segmentation. Call after
    /// [`Lighting::lut`].
    pub fn tables<'a>(
        &'a mut self,
        base: &'a ColourLut,
        cal: &'a Calibration,
    ) -> (&'a ColourLut, &'a Calibration) {
        // brings `adapted` up to date for `cal`
        let _ = self.calibration(cal);
        let this: &'a Lighting = self;
        if this.reference.is_none() || this.current == [0; 3] {
            return (base, cal);
        }
        let lut = this
            .cached(this.current, base)
            .map_or(base, |i| &this.cache[i].lut);
        let cal = match &this.adapted {
            Some((k, a)) if *k == this.current => a,
            _ => cal,
        };
        (lut, cal)
    }

    /// The table to classify this frame with: `base` (the thresholds' own
    /// table) inside the dead band, else the compensated table of `base`'s
    /// thresholds for the quantised `gains`, built once and cached. Calling
    /// it again with the same gains for another base table (a coarse pass's
    /// looser thresholds) uses the same step.
    pub fn lut<'a>(&'a mut self, base: &'a ColourLut, gains: [f64; 3]) -> &'a ColourLut {
        if self.reference.is_none() {
            return base;
        }
        self.current = self.step_for(gains);
        if self.current == [0; 3] {
            return base;
        }
        self.tick += 1;
        let key = self.current;
        let ranges = *base.ranges();
        let i = match self.cached(key, base) {
            Some(i) => i,
            None => {
                if self.cache.len() >= MAX_CACHED {
                    let oldest = (0..self.cache.len())
                        .min_by_key(|&i| self.cache[i].used)
                        .unwrap_or(0);
                    self.cache.swap_remove(oldest);
                }
                let g = key.map(|k| (k as f64 * STEP).exp());
                self.cache.push(Cached {
                    ranges,
                    key,
                    lut: ColourLut::compensated(ranges, g),
                    used: 0,
                });
                self.builds += 1;
                self.cache.len() - 1
            }
        };
        self.cache[i].used = self.tick;
        &self.cache[i].lut
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: usize, h: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
        let mut v = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                v.extend(f(x, y));
            }
        }
        v
    }

    #[test]
    fn floor_colour_ignores_a_minority_of_bright_blobs() {
        let (w, h) = (200, 100);
        // grey floor with 20 % of its pixels bright yellow, in squares
        let data = frame(w, h, |x, y| {
            if (x / 10 + y / 10) % 5 == 0 {
                [250, 240, 30]
            } else {
                [90, 80, 60]
            }
        });
        let f = RgbFrame::new_checked(w, h, &data).unwrap();
        let rows = vec![(0u16, w as u16); h];
        let c = floor_colour(f, &rows).unwrap();
        assert_eq!(c, [90.0, 80.0, 60.0]);
        // only the crop counts
        let rows: Vec<(u16, u16)> = (0..h).map(|_| (0u16, 0u16)).collect();
        assert!(floor_colour(f, &rows).is_none());
    }

    #[test]
    fn interquartile_mean_of_a_histogram() {
        let mut hist = [0u32; 256];
        for v in [1usize, 2, 3, 4, 5, 6, 7, 100] {
            hist[v] += 1;
        }
        // ranks 2..6 of 8: 3, 4, 5, 6
        assert_eq!(interquartile_mean(&hist, 8), 4.5);
    }

    #[test]
    fn steady_light_never_rebuilds_and_the_dead_band_uses_the_base_table() {
        let mut cal = Calibration::default();
        cal.lighting.floor_rgb = Some([100.0, 100.0, 100.0]);
        let base = ColourLut::new(&cal);
        let mut l = Lighting::new(&cal);
        let p = l.lut(&base, [1.03, 0.98, 1.0]) as *const ColourLut;
        assert_eq!(p, &base as *const ColourLut);
        assert_eq!(l.builds(), 0);
        for g in [0.55, 0.56, 0.545, 0.55] {
            l.lut(&base, [g; 3]);
        }
        assert_eq!(l.builds(), 1, "one step for 0.545..0.56");
        assert!((l.gains()[0] - 0.55).abs() < 0.02, "{:?}", l.gains());
        l.lut(&base, [1.35; 3]);
        l.lut(&base, [0.55; 3]);
        assert_eq!(l.builds(), 2, "back to a cached step");
        // no reference: always the base table, nothing measured
        let mut off = Lighting::new(&Calibration::default());
        let p = off.lut(&base, [0.5; 3]) as *const ColourLut;
        assert_eq!(p, &base as *const ColourLut);
    }

    #[test]
    fn adapted_ranges_scale_v_for_brightness_and_follow_a_cast() {
        let red = Calibration::default_colour(ColourName::Red);
        let dark = adapt_range(red, [0.5; 3]);
        assert_eq!((dark.min[0], dark.max[0]), (red.min[0], red.max[0]));
        assert_eq!(dark.min[1], red.min[1]);
        assert_eq!(dark.min[2], 41);
        assert_eq!(dark.max[2], 255);
        let pink = Calibration::default_colour(ColourName::Pink);
        assert_eq!(adapt_range(pink, [0.5; 3]).max[2], 123);
        // more blue light turns every hue towards blue: red (H about 4)
        // wraps below 0 towards magenta, green (H 55) moves up
        let blue = [0.9, 1.0, 1.2];
        let r = adapt_range(red, blue);
        assert!(r.min[0] < red.min[0] && r.min[0] > 160, "{r:?}");
        let green = Calibration::default_colour(ColourName::Green);
        assert!(adapt_range(green, blue).min[0] > green.min[0]);
        assert_eq!(adapt_range(green, [1.0; 3]), green);
    }

    #[test]
    fn a_compensated_table_classifies_a_darkened_colour_as_the_original() {
        let cal = Calibration::default();
        let base = ColourLut::new(&cal);
        let dark = ColourLut::compensated(*base.ranges(), [0.55; 3]);
        for rgb in [
            [250u8, 10, 10],
            [230, 220, 30],
            [20, 150, 220],
            [40, 220, 40],
        ] {
            let d = rgb.map(|v| (v as f64 * 0.55).round() as u8);
            assert_ne!(base.classify(rgb[0], rgb[1], rgb[2]), 0);
            assert_eq!(
                dark.classify(d[0], d[1], d[2]),
                base.classify(rgb[0], rgb[1], rgb[2]),
                "{rgb:?}"
            );
        }
        // a white line brightened into clipping stays no colour
        let bright = ColourLut::compensated(*base.ranges(), [1.35; 3]);
        assert_eq!(bright.classify(255, 255, 255), 0);
        assert_eq!(bright.classify(243, 255, 255), 0);
        assert_eq!(
            ColourLut::from_ranges(*base.ranges()).classify(250, 10, 10),
            1
        );
    }
}
