//! ADAPTER to the vision crate: the only place the web UI calls vision's
//! pixel functions (colour classification, click calibration, detection).
//!
//! INTERIM: when this was written, `vision` had only its contract types
//! (`Calibration`, `HsvRange`, `ColourName`, `Geometry`), not yet the
//! detector or the click-calibration routine (issue 3, in progress). The
//! functions below code against that contract. Each says what it stands in
//! for; when vision's public function lands, the body here becomes a call
//! to it and the pages do not change.

use vision::{Calibration, ColourName, Detections, HsvRange};

use crate::source::Frame;

/// RGB -> HSV on OpenCV's 8-bit scale (H 0..180, S and V 0..255), the scale
/// of the calibration file.
pub fn rgb_to_hsv([r, g, b]: [u8; 3]) -> [u16; 3] {
    let (r, g, b) = (r as i32, g as i32, b as i32);
    let v = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = v - min;
    let s = if v == 0 { 0 } else { (255 * delta + v / 2) / v };
    let h = if delta == 0 {
        0.0
    } else if v == r {
        60.0 * (g - b) as f64 / delta as f64
    } else if v == g {
        120.0 + 60.0 * (b - r) as f64 / delta as f64
    } else {
        240.0 + 60.0 * (r - g) as f64 / delta as f64
    };
    let h = if h < 0.0 { h + 360.0 } else { h };
    let h = ((h / 2.0).round() as u16) % 180;
    [h, s as u16, v as u16]
}

/// The colour's mask over the whole frame: 255 where the pixel is inside
/// `range`, else 0; and the number of pixels inside.
///
/// Stands in for vision's classifier (its lookup table). Uses
/// [`HsvRange::contains`], the contract's definition of "inside".
pub fn mask(frame: &Frame, range: &HsvRange) -> (Vec<u8>, usize) {
    let mut out = Vec::with_capacity(frame.width as usize * frame.height as usize);
    let mut count = 0;
    for px in frame.rgb.chunks_exact(3) {
        let [h, s, v] = rgb_to_hsv([px[0], px[1], px[2]]);
        if range.contains(h, s, v) {
            out.push(255);
            count += 1;
        } else {
            out.push(0);
        }
    }
    (out, count)
}

/// Hard-coded hue window per colour for click calibration (spec 2.2), on
/// the calibration file's scale: `hi` above 180 wraps (red).
pub fn built_in_hue(colour: ColourName) -> (u16, u16) {
    match colour {
        ColourName::Red => (165, 195),
        ColourName::Yellow => (15, 40),
        ColourName::Blue => (80, 130),
        ColourName::Green => (35, 85),
        ColourName::Pink => (135, 176),
    }
}

/// What one click did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ClickOutcome {
    pub colour: ColourName,
    pub range: HsvRange,
    /// Pixels of the 3 x 3 square inside the colour's hue window.
    pub used: usize,
    /// Pixels discarded (wrong hue, or too grey to have a hue).
    pub discarded: usize,
}

/// Pixels greyer than this have no trustworthy hue.
const MIN_SATURATION: u16 = 40;
const MIN_VALUE: u16 = 40;
/// How far the new range reaches beyond the clicked pixels.
const HUE_MARGIN: u16 = 4;
const SV_MARGIN: u16 = 30;

/// The semi-automatic calibration of spec 2.2 for one click at raw pixel
/// (x, y): the 3 x 3 pixels around it, those inside the colour's built-in hue
/// window kept, the colour's range set from them (S and V maximum 255, as in
/// 2016). With `previous` (an earlier click on the same colour this session)
/// the result is widened to include it.
///
/// Stands in for vision's click-calibration function (issue 3).
pub fn click_calibrate(
    frame: &Frame,
    colour: ColourName,
    x: f64,
    y: f64,
    previous: Option<HsvRange>,
) -> Result<ClickOutcome, String> {
    if !(x.is_finite() && y.is_finite()) {
        return Err(format!("click ({x}, {y}) is not a pixel position"));
    }
    let (cx, cy) = (x.round() as i64, y.round() as i64);
    if frame.pixel(cx, cy).is_none() {
        return Err(format!(
            "click ({x:.1}, {y:.1}) is off the {}x{} image",
            frame.width, frame.height
        ));
    }
    let (lo, hi) = built_in_hue(colour);
    let wraps = hi >= 180;
    let mut kept: Vec<[u16; 3]> = Vec::new();
    let mut seen: Vec<[u16; 3]> = Vec::new();
    for dy in -1..=1 {
        for dx in -1..=1 {
            let Some(rgb) = frame.pixel(cx + dx, cy + dy) else {
                continue;
            };
            let [h, s, v] = rgb_to_hsv(rgb);
            seen.push([h, s, v]);
            let h = if wraps && h < 90 { h + 180 } else { h };
            if (lo..=hi).contains(&h) && s >= MIN_SATURATION && v >= MIN_VALUE {
                kept.push([h, s, v]);
            }
        }
    }
    if kept.is_empty() {
        let centre = rgb_to_hsv(frame.pixel(cx, cy).unwrap_or_default());
        return Err(format!(
            "no pixel around ({cx}, {cy}) looks {}: its built-in hue window is H {lo}..{hi} \
             (S, V at least {MIN_SATURATION}), the clicked pixel is HSV {centre:?}",
            colour.name()
        ));
    }
    let h_min = kept.iter().map(|p| p[0]).min().unwrap_or(lo);
    let h_max = kept.iter().map(|p| p[0]).max().unwrap_or(hi);
    let s_min = kept.iter().map(|p| p[1]).min().unwrap_or(0);
    let v_min = kept.iter().map(|p| p[2]).min().unwrap_or(0);
    let mut range = HsvRange {
        min: [
            h_min.saturating_sub(HUE_MARGIN).max(lo),
            s_min.saturating_sub(SV_MARGIN),
            v_min.saturating_sub(SV_MARGIN),
        ],
        max: [(h_max + HUE_MARGIN).min(hi), 255, 255],
    };
    if let Some(p) = previous {
        // Bring the earlier range onto the same (unwrapped) hue scale.
        let unwrap = |h: u16| if wraps && h < 90 { h + 180 } else { h };
        range.min[0] = range.min[0].min(unwrap(p.min[0]));
        range.max[0] = range.max[0].max(unwrap(p.max[0]));
        range.min[1] = range.min[1].min(p.min[1]);
        range.min[2] = range.min[2].min(p.min[2]);
        range.max[1] = range.max[1].max(p.max[1]);
        range.max[2] = range.max[2].max(p.max[2]);
    }
    Ok(ClickOutcome {
        colour,
        range,
        used: kept.len(),
        discarded: seen.len() - kept.len(),
    })
}

/// Robots and ball in `frame` under `cal`.
///
/// Stands in for vision's detector (issue 3): until it lands this says so,
/// and the pages show the message instead of detections.
pub fn detect(_frame: &Frame, _cal: &Calibration) -> Result<Detections, String> {
    Err("the vision detector has not landed yet (issue 3): no detections".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, rgb: [u8; 3]) -> Frame {
        Frame::new(w, h, rgb.repeat((w * h) as usize)).unwrap()
    }

    #[test]
    fn hsv_matches_opencv_for_primaries_and_greys() {
        assert_eq!(rgb_to_hsv([255, 0, 0]), [0, 255, 255]);
        assert_eq!(rgb_to_hsv([0, 255, 0]), [60, 255, 255]);
        assert_eq!(rgb_to_hsv([0, 0, 255]), [120, 255, 255]);
        assert_eq!(rgb_to_hsv([255, 255, 0]), [30, 255, 255]);
        assert_eq!(rgb_to_hsv([128, 128, 128]), [0, 0, 128]);
        assert_eq!(rgb_to_hsv([0, 0, 0]), [0, 0, 0]);
        // A pinkish red just below 360 degrees lands near 180, not at 180.
        assert_eq!(rgb_to_hsv([255, 0, 10]), [179, 255, 255]);
    }

    #[test]
    fn mask_counts_pixels_inside_the_range() {
        let mut rgb = [200u8, 200, 40].repeat(4);
        rgb[0..3].copy_from_slice(&[90, 90, 90]);
        let f = Frame::new(2, 2, rgb).unwrap();
        let yellow = Calibration::default_colour(ColourName::Yellow);
        let (m, n) = mask(&f, &yellow);
        assert_eq!(n, 3);
        assert_eq!(m, vec![0, 255, 255, 255]);
    }

    #[test]
    fn click_on_red_sets_a_wrapping_red_range() {
        let f = solid(5, 5, [220, 20, 30]);
        let out = click_calibrate(&f, ColourName::Red, 2.0, 2.0, None).unwrap();
        assert_eq!(out.used, 9);
        let [h, s, v] = rgb_to_hsv([220, 20, 30]);
        assert!(out.range.contains(h, s, v));
        assert_eq!(out.range.max[1], 255);
        assert!(out.range.max[0] > 180, "{:?}", out.range);
        assert!(!out.range.contains(30, 200, 200));
    }

    #[test]
    fn click_at_the_edge_uses_the_pixels_that_exist() {
        let f = solid(4, 4, [220, 210, 30]);
        let out = click_calibrate(&f, ColourName::Yellow, 0.0, 0.0, None).unwrap();
        assert_eq!(out.used + out.discarded, 4);
    }

    #[test]
    fn wrong_colour_and_off_image_clicks_are_errors() {
        let f = solid(4, 4, [30, 30, 220]);
        let e = click_calibrate(&f, ColourName::Yellow, 1.0, 1.0, None).unwrap_err();
        assert!(e.contains("looks yellow"), "{e}");
        let e = click_calibrate(&f, ColourName::Blue, 4.0, 1.0, None).unwrap_err();
        assert!(e.contains("off the 4x4 image"), "{e}");
        assert!(click_calibrate(&f, ColourName::Blue, f64::NAN, 1.0, None).is_err());
    }

    #[test]
    fn second_click_widens_the_range() {
        let dark = solid(3, 3, [20, 40, 120]);
        let bright = solid(3, 3, [60, 120, 250]);
        let a = click_calibrate(&bright, ColourName::Blue, 1.0, 1.0, None).unwrap();
        let [h, s, v] = rgb_to_hsv([20, 40, 120]);
        assert!(!a.range.contains(h, s, v), "{:?}", a.range);
        let b = click_calibrate(&dark, ColourName::Blue, 1.0, 1.0, Some(a.range)).unwrap();
        assert!(b.range.contains(h, s, v));
        let [h, s, v] = rgb_to_hsv([60, 120, 250]);
        assert!(b.range.contains(h, s, v));
    }
}
