//! The one place the web UI calls vision's pixel functions: colour
//! classification (the mask), click calibration and detection. Everything
//! here is a thin call into `vision`, so the page shows exactly what the
//! detector sees: the same lookup table, the same smoothing, the same
//! click rules (`vision::click`).

use std::sync::Arc;

use vision::click::{Click, fit_clicks};
use vision::colour::ColourLut;
use vision::segment::Segmenter;
use vision::{Calibration, ColourName, Detections, Detector, DetectorParams, HsvRange, RgbFrame};

use crate::source::Frame;

fn rgb_frame(frame: &Frame) -> Result<RgbFrame<'_>, String> {
    RgbFrame::new_checked(frame.width as usize, frame.height as usize, &frame.rgb)
        .map_err(|e| e.to_string())
}

/// The colour's mask over the whole frame as vision classifies it (its
/// lookup table after its default smoothing): 255 inside, 0 outside; and the
/// number of pixels inside.
pub fn mask(
    frame: &Frame,
    cal: &Calibration,
    colour: ColourName,
) -> Result<(Vec<u8>, usize), String> {
    let f = rgb_frame(frame)?;
    let (w, h) = (f.width(), f.height());
    let lut = ColourLut::new(cal);
    let mut seg = Segmenter::new();
    let rows = vec![(0u16, w as u16); h];
    seg.segment(
        f.data(),
        w,
        h,
        &rows,
        &lut,
        DetectorParams::default().smoothing,
        u32::MAX,
    );
    let mut out = vec![0u8; w * h];
    let mut count = 0;
    for &(y, x0, x1) in seg.colour_runs(colour) {
        let row = y as usize * w;
        out[row + x0 as usize..row + x1 as usize].fill(255);
        count += (x1 - x0) as usize;
    }
    Ok((out, count))
}

/// Built-in hue window per colour for clicks (vision's).
pub fn built_in_hue(colour: ColourName) -> (u16, u16) {
    vision::click::click_hue_range(colour)
}

/// What a click did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ClickOutcome {
    pub colour: ColourName,
    /// The colour's new thresholds, from all its clicks so far.
    pub range: HsvRange,
    /// Clicks on this colour the range is fitted to.
    pub clicks: usize,
    /// Pixels (of their 3 x 3 squares) inside the colour's hue window.
    pub pixels: usize,
}

/// A click kept for refitting: the frame it was made on and the pixel.
#[derive(Clone, Debug)]
pub struct ClickRecord {
    pub frame: Frame,
    pub x: i64,
    pub y: i64,
}

/// Turn the page's click position into a pixel; an error says why not.
pub fn click_pixel(frame: &Frame, x: f64, y: f64) -> Result<(i64, i64), String> {
    if !(x.is_finite() && y.is_finite()) {
        return Err(format!("click ({x}, {y}) is not a pixel position"));
    }
    let (cx, cy) = (x.round(), y.round());
    if cx < 0.0 || cy < 0.0 || cx >= frame.width as f64 || cy >= frame.height as f64 {
        return Err(format!(
            "click ({x:.1}, {y:.1}) is off the {}x{} image",
            frame.width, frame.height
        ));
    }
    Ok((cx as i64, cy as i64))
}

/// Fit `colour` to all of its clicks (spec 2.2, vision's rules: several
/// clicks widen the range). Clicks made on different frames are fitted per
/// frame and the ranges joined.
pub fn fit_colour(colour: ColourName, clicks: &[ClickRecord]) -> Result<ClickOutcome, String> {
    let mut groups: Vec<(&Frame, Vec<Click>)> = Vec::new();
    for c in clicks {
        let click = Click {
            colour,
            x: c.x,
            y: c.y,
        };
        match groups
            .iter_mut()
            .find(|(f, _)| Arc::ptr_eq(&f.rgb, &c.frame.rgb))
        {
            Some((_, v)) => v.push(click),
            None => groups.push((&c.frame, vec![click])),
        }
    }
    let (lo, _) = built_in_hue(colour);
    let mut joined: Option<HsvRange> = None;
    let mut pixels = 0;
    for (frame, group) in &groups {
        let fits = fit_clicks(&rgb_frame(frame)?, group).map_err(|e| e.to_string())?;
        let fit = fits
            .get(&colour)
            .ok_or_else(|| format!("vision fitted no {} range", colour.name()))?;
        pixels += fit.pixels;
        joined = Some(match joined {
            None => fit.range,
            Some(prev) => join(prev, fit.range, lo),
        });
    }
    let range = joined.ok_or_else(|| format!("no clicks on {}", colour.name()))?;
    Ok(ClickOutcome {
        colour,
        range,
        clicks: clicks.len(),
        pixels,
    })
}

/// The smallest range holding both, hues compared on the scale unwrapped
/// from the colour's built-in window start `lo` (red and pink straddle 180).
fn join(a: HsvRange, b: HsvRange, lo: u16) -> HsvRange {
    let unwrap = |r: HsvRange| {
        let (mut h0, mut h1) = (r.min[0], r.max[0]);
        if h1 < h0 {
            h1 += 180;
        }
        if h0 < lo && h0 + 180 >= lo {
            h0 += 180;
            h1 += 180;
        }
        (h0, h1)
    };
    let (a0, a1) = unwrap(a);
    let (b0, b1) = unwrap(b);
    let (mut h0, mut h1) = (a0.min(b0), a1.max(b1));
    if h0 >= 180 {
        h0 -= 180;
        h1 -= 180;
    }
    HsvRange {
        min: [h0, a.min[1].min(b.min[1]), a.min[2].min(b.min[2])],
        max: [h1.min(360), a.max[1].max(b.max[1]), a.max[2].max(b.max[2])],
    }
}

/// Vision's detector, rebuilt only when the calibration changes.
#[derive(Default)]
pub struct DetectorCache {
    detector: Option<Detector>,
}

impl DetectorCache {
    pub fn detect(&mut self, frame: &Frame, cal: &Calibration) -> Result<Detections, String> {
        let det = match &mut self.detector {
            Some(d) => {
                if d.calibration() != cal {
                    d.set_calibration(cal).map_err(|e| e.to_string())?;
                }
                d
            }
            None => self
                .detector
                .insert(Detector::new(cal).map_err(|e| e.to_string())?),
        };
        det.detect(rgb_frame(frame)?).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, rgb: [u8; 3]) -> Frame {
        Frame::new(w, h, rgb.repeat((w * h) as usize)).unwrap()
    }

    fn rec(frame: &Frame, x: i64, y: i64) -> ClickRecord {
        ClickRecord {
            frame: frame.clone(),
            x,
            y,
        }
    }

    #[test]
    fn mask_counts_pixels_inside_the_range() {
        let f = solid(6, 4, [230, 210, 30]);
        let cal = Calibration::default();
        let (m, n) = mask(&f, &cal, ColourName::Yellow).unwrap();
        assert_eq!(n, 24);
        assert!(m.iter().all(|&v| v == 255));
        let (_, n) = mask(&f, &cal, ColourName::Blue).unwrap();
        assert_eq!(n, 0);
    }

    #[test]
    fn click_on_red_sets_a_range_holding_it() {
        let f = solid(5, 5, [220, 20, 30]);
        let out = fit_colour(ColourName::Red, &[rec(&f, 2, 2)]).unwrap();
        assert_eq!((out.clicks, out.pixels), (1, 9));
        let [h, s, v] = vision::colour::rgb_to_hsv(220, 20, 30);
        assert!(out.range.contains(h, s, v), "{:?}", out.range);
        assert!(!out.range.contains(30, 200, 200));
    }

    #[test]
    fn wrong_colour_and_off_image_clicks_are_errors() {
        let f = solid(4, 4, [30, 30, 220]);
        let e = fit_colour(ColourName::Yellow, &[rec(&f, 1, 1)]).unwrap_err();
        assert!(e.contains("not on yellow"), "{e}");
        assert!(
            click_pixel(&f, 4.0, 1.0)
                .unwrap_err()
                .contains("off the 4x4 image")
        );
        assert!(click_pixel(&f, -0.6, 1.0).is_err());
        assert!(click_pixel(&f, f64::NAN, 1.0).is_err());
        assert_eq!(click_pixel(&f, 3.4, 0.2), Ok((3, 0)));
    }

    #[test]
    fn clicks_on_two_frames_widen_the_range() {
        let dark = solid(3, 3, [20, 40, 120]);
        let bright = solid(3, 3, [60, 120, 250]);
        let a = fit_colour(ColourName::Blue, &[rec(&bright, 1, 1)]).unwrap();
        let [h, s, v] = vision::colour::rgb_to_hsv(20, 40, 120);
        assert!(!a.range.contains(h, s, v), "{:?}", a.range);
        let b = fit_colour(ColourName::Blue, &[rec(&bright, 1, 1), rec(&dark, 1, 1)]).unwrap();
        assert!(b.range.contains(h, s, v));
        let [h, s, v] = vision::colour::rgb_to_hsv(60, 120, 250);
        assert!(b.range.contains(h, s, v));
    }

    #[test]
    fn join_keeps_wrapping_hues_together() {
        let r = |h0, h1| HsvRange {
            min: [h0, 100, 100],
            max: [h1, 255, 255],
        };
        // red: 170..178 joined with 2..8 (past 180) is 170..188
        let j = join(r(170, 178), r(2, 8), 165);
        assert_eq!((j.min[0], j.max[0]), (170, 188));
        let j = join(r(20, 25), r(28, 33), 15);
        assert_eq!((j.min[0], j.max[0]), (20, 33));
    }

    #[test]
    fn detector_runs_on_a_frame_and_follows_the_calibration() {
        let f = solid(64, 48, [90, 90, 90]);
        let mut d = DetectorCache::default();
        let cal = Calibration::default();
        let det = d.detect(&f, &cal).unwrap();
        assert!(det.robots.is_empty() && det.ball.is_none());
        let mut cal2 = cal.clone();
        cal2.plate.heading_offset_deg = 38.0;
        assert!(d.detect(&f, &cal2).is_ok());
    }
}
