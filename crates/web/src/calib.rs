//! The calibration page's state: the calibration being edited, the frame it
//! is edited on, and saving it (atomically, old file kept as `.bak`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use serde::Serialize;
use vision::{Calibration, ColourName, Geometry, HsvRange};

use crate::source::Frame;
use crate::vision_adapter::{self, ClickOutcome, ClickRecord, DetectorCache};

/// A request the page got wrong; the message says what.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    #[error("{0}")]
    BadRequest(String),
    #[error("{0}")]
    NoFrame(String),
    #[error("{0}")]
    Save(String),
}

pub struct CalibrationSession {
    path: PathBuf,
    /// The calibration being edited; shared with sources that detect with
    /// it (the still-image source) so the live view follows the edits.
    working: Arc<Mutex<Calibration>>,
    /// What is in the file (or the defaults when there is none yet).
    saved: Calibration,
    frame: Option<(Frame, String)>,
    /// Clicks per colour since the last save or reload: another click
    /// widens the range (vision refits to all of them).
    clicks: BTreeMap<ColourName, Vec<ClickRecord>>,
    detector: DetectorCache,
}

/// What the page gets from `GET /api/calibration`.
#[derive(Serialize)]
pub struct CalibrationView {
    pub path: String,
    pub file_exists: bool,
    pub dirty: bool,
    pub calibration: Calibration,
    /// Every colour's range (the file's or the built-in default).
    pub colours: Vec<(ColourName, HsvRange)>,
    pub corners_px: [[f64; 2]; 4],
    pub frame: Option<FrameView>,
    pub clicked: Vec<ColourName>,
    pub built_in_hue: Vec<(ColourName, (u16, u16))>,
}

#[derive(Serialize)]
pub struct FrameView {
    pub width: u32,
    pub height: u32,
    pub origin: String,
}

#[derive(Serialize)]
pub struct SaveOutcome {
    pub path: String,
    /// The previous file, kept; `None` when there was none.
    pub backup: Option<String>,
    pub bytes: usize,
}

impl CalibrationSession {
    pub fn new(path: PathBuf, calibration: Calibration) -> Self {
        CalibrationSession {
            path,
            working: Arc::new(Mutex::new(calibration.clone())),
            saved: calibration,
            frame: None,
            clicks: BTreeMap::new(),
            detector: DetectorCache::default(),
        }
    }

    pub fn shared(&self) -> Arc<Mutex<Calibration>> {
        self.working.clone()
    }

    pub fn working(&self) -> Calibration {
        self.working.lock().map(|c| c.clone()).unwrap_or_default()
    }

    fn set_working(&self, cal: Calibration) {
        if let Ok(mut w) = self.working.lock() {
            *w = cal;
        }
    }

    pub fn set_frame(&mut self, frame: Frame, origin: String) {
        self.frame = Some((frame, origin));
    }

    pub fn frame(&self) -> Option<&Frame> {
        self.frame.as_ref().map(|(f, _)| f)
    }

    fn need_frame(&self) -> Result<&Frame, CalibError> {
        self.frame().ok_or_else(|| {
            CalibError::NoFrame(
                "no frame to calibrate on: start serve with --image FILE, or a match/replay with frames and press \"use live frame\"".into(),
            )
        })
    }

    pub fn view(&self) -> CalibrationView {
        let cal = self.working();
        CalibrationView {
            path: self.path.display().to_string(),
            file_exists: self.path.exists(),
            dirty: cal != self.saved,
            colours: ColourName::ALL
                .iter()
                .map(|&c| (c, cal.colour(c)))
                .collect(),
            corners_px: cal.corners_px(),
            frame: self.frame.as_ref().map(|(f, o)| FrameView {
                width: f.width,
                height: f.height,
                origin: o.clone(),
            }),
            clicked: self.clicks.keys().copied().collect(),
            built_in_hue: ColourName::ALL
                .iter()
                .map(|&c| (c, vision_adapter::built_in_hue(c)))
                .collect(),
            calibration: cal,
        }
    }

    pub fn parse_colour(name: &str) -> Result<ColourName, CalibError> {
        ColourName::parse(name).ok_or_else(|| {
            CalibError::BadRequest(format!(
                "unknown colour {name:?}: one of red, yellow, blue, pink, green"
            ))
        })
    }

    /// Set one colour's thresholds (the sliders).
    pub fn set_colour(&mut self, colour: ColourName, range: HsvRange) -> Result<(), CalibError> {
        let mut cal = self.working();
        cal.colours.insert(colour, range);
        self.record_floor(&mut cal);
        cal.validate().map_err(CalibError::BadRequest)?;
        self.set_working(cal);
        Ok(())
    }

    /// Thresholds set on the current frame are for its light: record its
    /// pitch floor as `[lighting] floor_rgb` (vision's brightness
    /// compensation measures every frame against it). No frame, no change.
    fn record_floor(&self, cal: &mut Calibration) {
        let Some(frame) = self.frame() else { return };
        let Ok(rgb) =
            vision::RgbFrame::new_checked(frame.width as usize, frame.height as usize, &frame.rgb)
        else {
            return;
        };
        if let Ok(floor) = vision::adapt::floor_reference(cal, rgb) {
            cal.lighting.floor_rgb = Some(floor);
        }
    }

    /// A click on the frame at raw pixel (x, y) calibrates `colour`.
    pub fn click(
        &mut self,
        colour: ColourName,
        x: f64,
        y: f64,
    ) -> Result<ClickOutcome, CalibError> {
        let frame = self.need_frame()?;
        let (px, py) = vision_adapter::click_pixel(frame, x, y).map_err(CalibError::BadRequest)?;
        let mut records = self.clicks.get(&colour).cloned().unwrap_or_default();
        records.push(ClickRecord {
            frame: frame.clone(),
            x: px,
            y: py,
        });
        let outcome =
            vision_adapter::fit_colour(colour, &records).map_err(CalibError::BadRequest)?;
        let mut cal = self.working();
        cal.colours.insert(colour, outcome.range);
        self.record_floor(&mut cal);
        cal.validate().map_err(CalibError::BadRequest)?;
        self.set_working(cal);
        self.clicks.insert(colour, records);
        Ok(outcome)
    }

    /// Forget earlier clicks on `colour`: the next click starts afresh.
    pub fn forget_clicks(&mut self, colour: ColourName) {
        self.clicks.remove(&colour);
    }

    /// The pitch floor's corners in raw pixels, TL TR BR BL.
    pub fn set_corners(&mut self, corners: [[f64; 2]; 4]) -> Result<(), CalibError> {
        let mut cal = self.working();
        let (w, h) = match self.frame() {
            Some(f) => (f.width as f64, f.height as f64),
            None => (cal.camera.width as f64, cal.camera.height as f64),
        };
        for (i, [x, y]) in corners.iter().enumerate() {
            if !(x.is_finite() && y.is_finite())
                || *x < 0.0
                || *y < 0.0
                || *x > w - 1.0
                || *y > h - 1.0
            {
                let name = vision::calibration::CORNER_NAMES[i];
                return Err(CalibError::BadRequest(format!(
                    "{name} corner ({x}, {y}) is off the {w}x{h} image"
                )));
            }
        }
        // TL TR BR BL go clockwise on screen (y down): every turn is the same way.
        for i in 0..4 {
            let [a, b, c] = [corners[i], corners[(i + 1) % 4], corners[(i + 2) % 4]];
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if cross <= 0.0 {
                return Err(CalibError::BadRequest(
                    "pitch corners must be top-left, top-right, bottom-right, bottom-left \
                     around a convex outline"
                        .into(),
                ));
            }
        }
        cal.pitch.corners_px = Some(corners);
        Geometry::new(&cal).map_err(CalibError::BadRequest)?;
        cal.validate().map_err(CalibError::BadRequest)?;
        self.set_working(cal);
        Ok(())
    }

    pub fn set_heading_offset(&mut self, deg: f64) -> Result<(), CalibError> {
        if !deg.is_finite() || !(-180.0..=180.0).contains(&deg) {
            return Err(CalibError::BadRequest(format!(
                "heading offset {deg} must be between -180 and 180 degrees"
            )));
        }
        let mut cal = self.working();
        cal.plate.heading_offset_deg = deg;
        self.set_working(cal);
        Ok(())
    }

    /// The colour's mask on the frame, as a grey PNG, and its pixel count.
    pub fn mask_png(&self, colour: ColourName) -> Result<(Vec<u8>, usize), CalibError> {
        let frame = self.need_frame()?;
        let (mask, count) =
            vision_adapter::mask(frame, &self.working(), colour).map_err(CalibError::Save)?;
        let png = crate::imaging::encode_grey_png(frame.width, frame.height, &mask)
            .map_err(CalibError::Save)?;
        Ok((png, count))
    }

    pub fn detect(&mut self) -> Result<vision::Detections, CalibError> {
        let cal = self.working();
        let frame = self.need_frame()?.clone();
        self.detector
            .detect(&frame, &cal)
            .map_err(CalibError::NoFrame)
    }

    /// Throw the edits away: back to the file (or the defaults).
    pub fn reload(&mut self) -> Result<(), CalibError> {
        let cal = Calibration::load_or_default(&self.path)
            .map_err(|e| CalibError::Save(e.to_string()))?;
        self.saved = cal.clone();
        self.set_working(cal);
        self.clicks.clear();
        Ok(())
    }

    /// Write the calibration: keys of the file this page does not edit are
    /// kept, the write is atomic and the old file is kept as `FILE.bak`.
    pub fn save(&mut self) -> Result<SaveOutcome, CalibError> {
        let cal = self.working();
        let text = merged_toml(&self.path, &cal)?;
        // Never write what we could not read back.
        let check = Calibration::from_toml_str(&text, &self.path.display().to_string())
            .map_err(|e| CalibError::Save(format!("refusing to save: {e}")))?;
        let existed = self.path.exists();
        vision::calibration::write_atomic(&self.path, text.as_bytes(), true)
            .map_err(|e| CalibError::Save(format!("cannot write {}: {e}", self.path.display())))?;
        self.saved = check;
        self.clicks.clear();
        Ok(SaveOutcome {
            path: self.path.display().to_string(),
            backup: existed.then(|| format!("{}.bak", self.path.display())),
            bytes: text.len(),
        })
    }
}

/// The existing file's TOML with the sections this page edits replaced by
/// `cal`'s: `[pitch] corners_px`, `[plate] heading_offset_deg`, every
/// `[colours.NAME]`, `[lighting] floor_rgb` (when set). Other sections and
/// keys stay as they were.
fn merged_toml(path: &Path, cal: &Calibration) -> Result<String, CalibError> {
    let mut doc: toml::Table = if path.exists() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CalibError::Save(format!("cannot read {}: {e}", path.display())))?;
        text.parse().map_err(|e| {
            CalibError::Save(format!(
                "{} is not valid TOML, not overwriting it: {e}",
                path.display()
            ))
        })?
    } else {
        toml::Table::new()
    };
    let ours: toml::Table = toml::Table::try_from(cal)
        .map_err(|e| CalibError::Save(format!("cannot serialise the calibration: {e}")))?;
    for section in ["camera", "pitch", "plate", "colours", "lighting"] {
        let Some(toml::Value::Table(new)) = ours.get(section) else {
            continue;
        };
        let entry = doc
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(old) = entry {
            for (k, v) in new {
                old.insert(k.clone(), v.clone());
            }
        } else {
            *entry = toml::Value::Table(new.clone());
        }
    }
    Ok(toml::to_string_pretty(&doc).unwrap_or_else(|_| cal.to_toml_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("touchline-web-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn frame() -> Frame {
        // Left half yellow, right half blue, 10 x 4.
        let mut rgb = Vec::new();
        for _y in 0..4 {
            for x in 0..10 {
                rgb.extend_from_slice(if x < 5 {
                    &[230, 210, 30]
                } else {
                    &[30, 60, 220]
                });
            }
        }
        Frame::new(10, 4, rgb).unwrap()
    }

    #[test]
    fn click_then_save_writes_the_file_and_keeps_a_backup_and_other_keys() {
        let d = tmpdir("save");
        let path = d.join("cal.toml");
        std::fs::write(
            &path,
            "note = \"mine\"\n[plate]\nheading_offset_deg = 38\nextra = 1\n",
        )
        .unwrap();
        let cal = Calibration::load(&path).unwrap();
        let mut s = CalibrationSession::new(path.clone(), cal);
        s.set_frame(frame(), "test".into());
        let out = s.click(ColourName::Yellow, 1.0, 1.0).unwrap();
        assert!(s.view().dirty);
        let saved = s.save().unwrap();
        assert_eq!(
            saved.backup.as_deref(),
            Some(format!("{}.bak", path.display()).as_str())
        );
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("note = \"mine\"") && text.contains("extra = 1"),
            "{text}"
        );
        let back = Calibration::load(&path).unwrap();
        assert_eq!(back.colour(ColourName::Yellow), out.range);
        assert_eq!(back.plate.heading_offset_deg, 38.0);
        // the clicked frame's floor is saved as the lighting reference
        assert!(back.lighting.floor_rgb.is_some(), "{text}");
        let bak = std::fs::read_to_string(d.join("cal.toml.bak")).unwrap();
        assert!(bak.contains("heading_offset_deg = 38"));
        assert!(!s.view().dirty);
    }

    #[test]
    fn bad_requests_leave_the_working_calibration_alone() {
        let d = tmpdir("bad");
        let mut s = CalibrationSession::new(d.join("c.toml"), Calibration::default());
        assert!(matches!(
            s.click(ColourName::Red, 1.0, 1.0),
            Err(CalibError::NoFrame(_))
        ));
        s.set_frame(frame(), "test".into());
        let before = s.working();
        assert!(s.click(ColourName::Red, 1.0, 1.0).is_err()); // yellow pixel
        assert!(s.click(ColourName::Blue, 20.0, 1.0).is_err()); // off the image
        let bad = HsvRange {
            min: [0, 200, 0],
            max: [10, 100, 255],
        };
        assert!(s.set_colour(ColourName::Blue, bad).is_err());
        let bad = HsvRange {
            min: [0, 0, 0],
            max: [10, 300, 255],
        };
        assert!(s.set_colour(ColourName::Blue, bad).is_err());
        assert!(s.set_heading_offset(400.0).is_err());
        assert!(s.set_heading_offset(f64::NAN).is_err());
        assert!(
            s.set_corners([[0.0, 0.0], [9.0, 0.0], [9.0, 3.0], [0.0, 30.0]])
                .is_err()
        );
        assert!(
            s.set_corners([[0.0, 0.0], [4.0, 0.0], [9.0, 0.0], [0.0, 3.0]])
                .is_err()
        ); // collinear
        assert!(
            s.set_corners([[0.0, 0.0], [9.0, 3.0], [9.0, 0.0], [0.0, 3.0]])
                .is_err()
        ); // crossed
        assert_eq!(s.working(), before);
        assert!(!d.join("c.toml").exists());
    }

    #[test]
    fn second_click_widens_until_saved() {
        let d = tmpdir("widen");
        let mut s = CalibrationSession::new(d.join("c.toml"), Calibration::default());
        s.set_frame(frame(), "test".into());
        let a = s.click(ColourName::Blue, 7.0, 1.0).unwrap().range;
        let mut f = frame();
        let mut rgb = f.rgb.to_vec();
        for px in rgb.chunks_exact_mut(3) {
            px.copy_from_slice(&[10, 30, 110]);
        }
        f.rgb = rgb.into();
        s.set_frame(f, "darker".into());
        let b = s.click(ColourName::Blue, 7.0, 1.0).unwrap().range;
        assert!(b.min[2] < a.min[2], "{a:?} {b:?}");
        s.forget_clicks(ColourName::Blue);
        let c = s.click(ColourName::Blue, 7.0, 1.0).unwrap().range;
        assert!(c.min[2] <= b.min[2] && c != b);
    }

    #[test]
    fn mask_follows_the_thresholds() {
        let d = tmpdir("mask");
        let mut s = CalibrationSession::new(d.join("c.toml"), Calibration::default());
        s.set_frame(frame(), "test".into());
        let (_, n) = s.mask_png(ColourName::Yellow).unwrap();
        assert_eq!(n, 20);
        s.set_colour(
            ColourName::Yellow,
            HsvRange {
                min: [24, 250, 0],
                max: [36, 255, 255],
            },
        )
        .unwrap();
        let (_, n) = s.mask_png(ColourName::Yellow).unwrap();
        assert_eq!(n, 0);
    }

    #[test]
    fn corners_and_heading_are_saved() {
        let d = tmpdir("corners");
        let path = d.join("c.toml");
        let mut s = CalibrationSession::new(path.clone(), Calibration::default());
        s.set_frame(frame(), "test".into());
        let corners = [[1.0, 0.0], [8.0, 0.5], [9.0, 3.0], [0.0, 3.0]];
        s.set_corners(corners).unwrap();
        s.set_heading_offset(38.0).unwrap();
        let out = s.save().unwrap();
        assert!(out.backup.is_none());
        let back = Calibration::load(&path).unwrap();
        assert_eq!(back.pitch.corners_px, Some(corners));
        assert_eq!(back.plate.heading_offset_deg, 38.0);
    }

    #[test]
    fn an_unreadable_file_is_not_overwritten() {
        let d = tmpdir("garbage");
        let path = d.join("c.toml");
        let mut s = CalibrationSession::new(path.clone(), Calibration::default());
        std::fs::write(&path, "[[[ not toml").unwrap();
        let e = s.save().err().unwrap();
        assert!(e.to_string().contains("not valid TOML"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "[[[ not toml");
    }
}
