//! Semi-automatic colour calibration (spec 2.2): thresholds from clicks.
//!
//! Each click takes the 3 x 3 pixels around it and keeps those inside the
//! colour's built-in hue range ([`click_hue_range`]) with enough saturation
//! and brightness for the hue to mean something. The kept pixels of all
//! clicks on one colour give its thresholds: hue from their spread plus
//! [`HUE_MARGIN`] (kept inside the built-in range), S and V minimum at
//! [`V_MARGIN`] of the smallest V seen (the click hits a dot's core; its rim,
//! blurred edges and twins in darker corners of the pitch are duller;
//! [`S_MARGIN`] for S), S and
//! V maximum 255 as in 2016.

use std::collections::BTreeMap;

use crate::calibration::{CalibrationError, ColourName, HsvRange};
use crate::colour::rgb_to_hsv;
use crate::frame::RgbFrame;

/// Hue margin added each side of the clicked pixels' hues (OpenCV units:
/// 2 degrees each).
pub const HUE_MARGIN: u16 = 6;
/// S minimum = this fraction of the smallest S clicked (dots far from the
/// lights are paler: the 2016 frames have centre dots from S 60 to S 160).
pub const S_MARGIN: f64 = 0.5;
/// V minimum = this fraction of the smallest V clicked.
pub const V_MARGIN: f64 = 0.65;
/// A clicked pixel needs at least this saturation and value to count.
pub const MIN_SAMPLE_S: u16 = 40;
pub const MIN_SAMPLE_V: u16 = 60;
/// The minimum saturation of a clicked pixel for each colour. Yellow needs
/// more than the others: the yellow centre dots of the 2016 frames have S
/// 137 to 255 whatever the light, the carpet at most about 112.
pub fn click_min_s(c: ColourName) -> u16 {
    match c {
        ColourName::Yellow => 120,
        _ => MIN_SAMPLE_S,
    }
}
/// Pixels of the 3 x 3 that must be of the colour for a click to count.
pub const MIN_KEPT: usize = 3;

/// The built-in hue range of each colour for clicks, `(lo, hi)` in OpenCV
/// units; `hi` above 180 wraps through 0 (red and pink straddle 180).
pub fn click_hue_range(c: ColourName) -> (u16, u16) {
    match c {
        ColourName::Red => (165, 195),
        // Not below 24: the 2016 carpet is a dull orange-brown at H 17-23
        // (S 60-112, V 60-133) that a wider window took for yellow.
        ColourName::Yellow => (24, 40),
        ColourName::Blue => (75, 130),
        ColourName::Pink => (140, 185),
        ColourName::Green => (41, 85),
    }
}

/// One click: a colour and a pixel (x right, y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Click {
    pub colour: ColourName,
    pub x: i64,
    pub y: i64,
}

impl std::str::FromStr for Click {
    type Err = String;
    /// `COLOUR=X,Y`, e.g. `pink=221,186`.
    fn from_str(s: &str) -> Result<Self, String> {
        let (name, pos) = s
            .split_once('=')
            .ok_or_else(|| format!("click {s:?}: expected COLOUR=X,Y"))?;
        let colour = ColourName::parse(name.trim()).ok_or_else(|| {
            format!("click {s:?}: unknown colour {name:?} (red, yellow, blue, pink, green)")
        })?;
        let (x, y) = pos
            .split_once(',')
            .ok_or_else(|| format!("click {s:?}: expected COLOUR=X,Y"))?;
        let parse = |v: &str| {
            let v = v.trim();
            v.parse::<i64>()
                .or_else(|_| {
                    v.parse::<f64>()
                        .ok()
                        .filter(|f| f.is_finite() && f.abs() < 1e9)
                        .map(|f| f.round() as i64)
                        .ok_or(())
                })
                .map_err(|_| format!("click {s:?}: {v:?} is not a pixel coordinate"))
        };
        Ok(Click {
            colour,
            x: parse(x)?,
            y: parse(y)?,
        })
    }
}

/// Why a click was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClickError {
    #[error("{colour} click at ({x}, {y}) is off the {width}x{height} image")]
    OffImage {
        colour: &'static str,
        x: i64,
        y: i64,
        width: usize,
        height: usize,
    },
    #[error(
        "{colour} click at ({x}, {y}) is not on {colour}: {kept} of the 3x3 pixels are in its hue \
         range {lo}..{hi} with S >= {min_s} and V >= {min_v} (need {need}); the clicked pixel is \
         HSV {h}/{s}/{v}"
    )]
    WrongColour {
        colour: &'static str,
        x: i64,
        y: i64,
        kept: usize,
        need: usize,
        lo: u16,
        hi: u16,
        min_s: u16,
        min_v: u16,
        h: u16,
        s: u16,
        v: u16,
    },
}

/// The thresholds set for one colour and the evidence behind them.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourFit {
    pub range: HsvRange,
    pub clicks: usize,
    pub pixels: usize,
}

/// Thresholds for every clicked colour (colours not clicked are absent).
/// All clicks are checked before anything is returned: one bad click fails
/// the whole call.
pub fn fit_clicks(
    frame: &RgbFrame<'_>,
    clicks: &[Click],
) -> Result<BTreeMap<ColourName, ColourFit>, ClickError> {
    let mut samples: BTreeMap<ColourName, (usize, Vec<[u16; 3]>)> = BTreeMap::new();
    for c in clicks {
        let Some([r, g, b]) = frame.pixel(c.x, c.y) else {
            return Err(ClickError::OffImage {
                colour: c.colour.name(),
                x: c.x,
                y: c.y,
                width: frame.width(),
                height: frame.height(),
            });
        };
        let (lo, hi) = click_hue_range(c.colour);
        let min_s = click_min_s(c.colour);
        let mut kept = Vec::new();
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some([r, g, b]) = frame.pixel(c.x + dx, c.y + dy) {
                    let [h, s, v] = rgb_to_hsv(r, g, b);
                    let hu = unwrap_hue(h, lo);
                    if hu >= lo && hu <= hi && s >= min_s && v >= MIN_SAMPLE_V {
                        kept.push([hu, s, v]);
                    }
                }
            }
        }
        if kept.len() < MIN_KEPT {
            let [h, s, v] = rgb_to_hsv(r, g, b);
            return Err(ClickError::WrongColour {
                colour: c.colour.name(),
                x: c.x,
                y: c.y,
                kept: kept.len(),
                need: MIN_KEPT,
                lo,
                hi,
                min_s,
                min_v: MIN_SAMPLE_V,
                h,
                s,
                v,
            });
        }
        let e = samples.entry(c.colour).or_default();
        e.0 += 1;
        e.1.extend(kept);
    }
    // hue limits per colour: the samples' spread plus the margin, inside
    // the built-in range
    let mut hue: BTreeMap<ColourName, (u16, u16)> = samples
        .iter()
        .map(|(&colour, (_, px))| {
            let (lo, hi) = click_hue_range(colour);
            let h_min = px.iter().map(|p| p[0]).min().unwrap_or(lo);
            let h_max = px.iter().map(|p| p[0]).max().unwrap_or(hi);
            (
                colour,
                (
                    h_min.saturating_sub(HUE_MARGIN).max(lo),
                    (h_max + HUE_MARGIN).min(hi),
                ),
            )
        })
        .collect();
    // pink and red are hue neighbours (pink dots were taken for the ball in
    // 2016): when both are clicked and their samples do not overlap, the
    // margins stop half way between them
    if let (Some((_, pk)), Some((_, rd))) = (
        samples.get(&ColourName::Pink),
        samples.get(&ColourName::Red),
    ) {
        let pink_max = pk.iter().map(|p| p[0]).max().unwrap_or(0);
        let red_min = rd.iter().map(|p| p[0]).min().unwrap_or(0);
        if pink_max < red_min {
            let mid = (pink_max + red_min).div_ceil(2);
            if let Some(h) = hue.get_mut(&ColourName::Pink) {
                h.1 = h.1.min(mid);
            }
            if let Some(h) = hue.get_mut(&ColourName::Red) {
                h.0 = h.0.max(mid);
            }
        }
    }
    Ok(samples
        .into_iter()
        .map(|(colour, (clicks, px))| {
            let s_min = px.iter().map(|p| p[1]).min().unwrap_or(0);
            let v_min = px.iter().map(|p| p[2]).min().unwrap_or(0);
            let (mut h0, mut h1) = hue[&colour];
            // a range wholly past 180 is stored below 180
            if h0 >= 180 {
                h0 -= 180;
                h1 -= 180;
            }
            let range = HsvRange {
                min: [
                    h0,
                    (s_min as f64 * S_MARGIN).floor() as u16,
                    (v_min as f64 * V_MARGIN).floor() as u16,
                ],
                max: [h1, 255, 255],
            };
            (
                colour,
                ColourFit {
                    range,
                    clicks,
                    pixels: px.len(),
                },
            )
        })
        .collect())
}

/// Hue in the unwrapped scale of a range starting at `lo` (a hue below
/// `lo` that the range reaches by wrapping is moved up by 180).
fn unwrap_hue(h: u16, lo: u16) -> u16 {
    if h < lo && h + 180 >= lo { h + 180 } else { h }
}

/// The TOML document of a calibration file's text.
fn parse_doc(text: &str, origin: &str) -> Result<toml::Table, CalibrationError> {
    text.parse()
        .map_err(|e: toml::de::Error| CalibrationError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })
}

/// The table `key` of `doc`, created when missing; an error when `key` holds
/// something else.
fn table_entry<'a>(
    doc: &'a mut toml::Table,
    key: &str,
    what: &str,
    origin: &str,
) -> Result<&'a mut toml::Table, CalibrationError> {
    doc.entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or_else(|| CalibrationError::Invalid {
            path: origin.to_string(),
            message: format!("`{what}` is not a table"),
        })
}

/// `doc` as TOML text, checked to be a valid calibration.
fn finish_doc(doc: &toml::Table, origin: &str) -> Result<String, CalibrationError> {
    let out = toml::to_string(doc).map_err(|e| CalibrationError::Invalid {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    crate::calibration::Calibration::from_toml_str(&out, origin)?;
    Ok(out)
}

/// Set `colours.NAME.min/max` for each fit in the TOML text of a
/// calibration file, keeping every other section and key (unknown ones
/// too). The result is checked to be a valid calibration. `origin` names the
/// file in errors.
pub fn set_colours_in_toml(
    text: &str,
    fits: &BTreeMap<ColourName, ColourFit>,
    origin: &str,
) -> Result<String, CalibrationError> {
    let mut doc = parse_doc(text, origin)?;
    // the file must be a valid calibration before we touch it
    crate::calibration::Calibration::from_toml_str(text, origin)?;
    let colours = table_entry(&mut doc, "colours", "colours", origin)?;
    for (c, fit) in fits {
        let t = table_entry(colours, c.name(), &format!("colours.{}", c.name()), origin)?;
        let arr = |v: [u16; 3]| {
            toml::Value::Array(v.iter().map(|&x| toml::Value::Integer(x as i64)).collect())
        };
        t.insert("min".into(), arr(fit.range.min));
        t.insert("max".into(), arr(fit.range.max));
    }
    finish_doc(&doc, origin)
}

/// Set `[lighting] floor_rgb` (the light the thresholds were set under, see
/// [`crate::adapt`]) in the TOML text of a calibration file, keeping every
/// other section and key; the result is checked to be a valid calibration.
/// Called with the thresholds of [`set_colours_in_toml`] and
/// [`crate::adapt::floor_reference`] of the clicked frame.
pub fn set_lighting_in_toml(
    text: &str,
    floor_rgb: [f64; 3],
    origin: &str,
) -> Result<String, CalibrationError> {
    let mut doc = parse_doc(text, origin)?;
    let t = table_entry(&mut doc, "lighting", "lighting", origin)?;
    t.insert(
        "floor_rgb".into(),
        toml::Value::Array(floor_rgb.iter().map(|&v| toml::Value::Float(v)).collect()),
    );
    finish_doc(&doc, origin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Calibration;

    fn frame_of(px: [u8; 3], w: usize, h: usize) -> Vec<u8> {
        px.iter().copied().cycle().take(w * h * 3).collect()
    }

    #[test]
    fn clicks_parse_and_reject_junk() {
        let c: Click = "pink=221,186".parse().unwrap();
        assert_eq!(
            c,
            Click {
                colour: ColourName::Pink,
                x: 221,
                y: 186
            }
        );
        let c: Click = "red=450.4,355.6".parse().unwrap();
        assert_eq!((c.x, c.y), (450, 356));
        assert!(
            "purple=1,2"
                .parse::<Click>()
                .unwrap_err()
                .contains("unknown colour")
        );
        assert!("red=1".parse::<Click>().is_err());
        assert!("red=a,b".parse::<Click>().is_err());
        assert!("red=NaN,1".parse::<Click>().is_err());
    }

    #[test]
    fn a_click_sets_a_range_around_its_pixels() {
        // a uniform pink-red frame (BGR 100, 60, 220 -> H 175 S 186 V 220)
        let data = frame_of([220, 60, 100], 8, 8);
        let f = RgbFrame::new_checked(8, 8, &data).unwrap();
        let [h, s, v] = rgb_to_hsv(220, 60, 100);
        let fits = fit_clicks(&f, &["pink=3,3".parse().unwrap()]).unwrap();
        let fit = &fits[&ColourName::Pink];
        assert_eq!(fit.pixels, 9);
        assert_eq!(fit.range.min[0], h - HUE_MARGIN);
        assert_eq!(fit.range.max[0], (h + HUE_MARGIN).min(185));
        assert_eq!(fit.range.min[1], (s as f64 * S_MARGIN) as u16);
        assert_eq!(fit.range.min[2], (v as f64 * V_MARGIN) as u16);
        assert!(fit.range.contains(h, s, v));
        // the corner click keeps only the 4 pixels inside the image
        let fits = fit_clicks(&f, &["pink=0,0".parse().unwrap()]).unwrap();
        assert_eq!(fits[&ColourName::Pink].pixels, 4);
    }

    #[test]
    fn red_clicks_wrap_round_180_and_several_clicks_widen() {
        let mut data = frame_of([230, 20, 20], 10, 4); // H 0
        // right half: H 176 (slightly bluish red)
        for y in 0..4 {
            for x in 5..10 {
                let i = (y * 10 + x) * 3;
                data[i..i + 3].copy_from_slice(&[230, 20, 50]);
            }
        }
        let f = RgbFrame::new_checked(10, 4, &data).unwrap();
        let one = fit_clicks(&f, &["red=1,1".parse().unwrap()]).unwrap()[&ColourName::Red].range;
        assert_eq!((one.min[0], one.max[0]), (174, 186));
        assert!(one.contains(0, 200, 200) && one.contains(178, 200, 200));
        let two = fit_clicks(
            &f,
            &["red=1,1".parse().unwrap(), "red=8,1".parse().unwrap()],
        )
        .unwrap()[&ColourName::Red]
            .range;
        let [h, _, _] = rgb_to_hsv(230, 20, 50);
        assert_eq!(two.min[0], h - HUE_MARGIN);
        assert_eq!(two.max[0], 186);
    }

    #[test]
    fn pink_and_red_clicked_together_split_their_hue_gap() {
        // left: pink H 174, right: red H 1
        let mut data = frame_of([230, 20, 60], 10, 4);
        for y in 0..4 {
            for x in 5..10 {
                let i = (y * 10 + x) * 3;
                data[i..i + 3].copy_from_slice(&[230, 30, 20]);
            }
        }
        let f = RgbFrame::new_checked(10, 4, &data).unwrap();
        let [hp, _, _] = rgb_to_hsv(230, 20, 60);
        let [hr, _, _] = rgb_to_hsv(230, 30, 20);
        let mid = (hp + hr + 180).div_ceil(2);
        assert_eq!((hp, hr, mid), (174, 1, 178));
        let fits = fit_clicks(
            &f,
            &["pink=1,1".parse().unwrap(), "red=8,1".parse().unwrap()],
        )
        .unwrap();
        assert_eq!(fits[&ColourName::Pink].range.max[0], mid);
        assert_eq!(
            fits[&ColourName::Red].range.min[0],
            mid - 180 * (mid >= 180) as u16
        );
        // alone, each keeps its full margin
        let red = fit_clicks(&f, &["red=8,1".parse().unwrap()]).unwrap();
        assert_eq!(red[&ColourName::Red].range.min[0], hr + 180 - HUE_MARGIN);
    }

    #[test]
    fn bad_clicks_are_clear_errors() {
        let data = frame_of([100, 100, 100], 8, 8);
        let f = RgbFrame::new_checked(8, 8, &data).unwrap();
        let e = fit_clicks(&f, &["green=3,3".parse().unwrap()]).unwrap_err();
        assert!(matches!(e, ClickError::WrongColour { kept: 0, .. }), "{e}");
        assert!(e.to_string().contains("not on green"), "{e}");
        let e = fit_clicks(&f, &["green=8,3".parse().unwrap()]).unwrap_err();
        assert!(e.to_string().contains("off the 8x8 image"), "{e}");
        let e = fit_clicks(&f, &["green=-1,3".parse().unwrap()]).unwrap_err();
        assert!(matches!(e, ClickError::OffImage { .. }));
        // yellow is not green
        let data = frame_of([230, 220, 30], 8, 8);
        let f = RgbFrame::new_checked(8, 8, &data).unwrap();
        assert!(fit_clicks(&f, &["green=3,3".parse().unwrap()]).is_err());
        assert!(fit_clicks(&f, &["yellow=3,3".parse().unwrap()]).is_ok());
    }

    #[test]
    fn toml_edit_keeps_other_sections_and_unknown_keys() {
        let text = "note = \"room 3.D03\"\n[camera]\nfx = 400.0\nlens = \"wide\"\n\
                    [colours.red]\nmin = [1, 2, 3]\nmax = [10, 255, 255]\n\
                    [colours.blue]\nmin = [80, 96, 101]\nmax = [110, 255, 255]\nextra = 1\n";
        let mut fits = BTreeMap::new();
        fits.insert(
            ColourName::Blue,
            ColourFit {
                range: HsvRange {
                    min: [85, 40, 90],
                    max: [105, 255, 255],
                },
                clicks: 1,
                pixels: 9,
            },
        );
        let out = set_colours_in_toml(text, &fits, "f.toml").unwrap();
        let t: toml::Table = out.parse().unwrap();
        assert_eq!(t["note"].as_str(), Some("room 3.D03"));
        assert_eq!(t["camera"]["lens"].as_str(), Some("wide"));
        assert_eq!(t["colours"]["blue"]["extra"].as_integer(), Some(1));
        let cal = Calibration::from_toml_str(&out, "out").unwrap();
        assert_eq!(cal.camera.fx, 400.0);
        assert_eq!(cal.colours[&ColourName::Red].min, [1, 2, 3]);
        assert_eq!(cal.colours[&ColourName::Blue].min, [85, 40, 90]);
        // empty file: the section is created
        let out = set_colours_in_toml("", &fits, "new.toml").unwrap();
        let cal = Calibration::from_toml_str(&out, "out").unwrap();
        assert_eq!(cal.colours[&ColourName::Blue].max, [105, 255, 255]);
        // the lighting reference goes beside them
        let lit = set_lighting_in_toml(&out, [88.5, 78.0, 59.25], "new.toml").unwrap();
        let cal = Calibration::from_toml_str(&lit, "out").unwrap();
        assert_eq!(cal.lighting.floor_rgb, Some([88.5, 78.0, 59.25]));
        assert_eq!(cal.colours[&ColourName::Blue].max, [105, 255, 255]);
        assert!(set_lighting_in_toml(&out, [0.0, 78.0, 59.0], "f.toml").is_err());
        assert!(set_lighting_in_toml("lighting = 1\n", [9.0; 3], "f.toml").is_err());
        // an invalid file is refused
        assert!(set_colours_in_toml("[camera]\nfx = -1.0\n", &fits, "bad.toml").is_err());
        assert!(set_colours_in_toml("colours = 3\n", &fits, "bad.toml").is_err());
    }
}
