//! The calibration file (TOML): camera, pitch outline, plate, colours.
//!
//! Contract (other keys are allowed and kept by tools that rewrite the file):
//!
//! ```toml
//! [camera]            # OpenCV model; defaults: the 2016 camera
//! width = 640
//! height = 480
//! fx = 430.49
//! fy = 441.06
//! cx = 335.19
//! cy = 242.62
//! distortion = [-0.1566, 0.0474, 0.0040, -0.0006, -0.0087]   # k1 k2 p1 p2 k3
//!
//! [pitch]             # default corners: the image corners
//! size_mm = [3000, 2200]
//! corners_px = [[0, 0], [639, 0], [639, 479], [0, 479]]     # TL TR BR BL, raw px
//!
//! [plate]
//! heading_offset_deg = 45
//!
//! [colours.red]       # OpenCV HSV scale: H 0-180, S and V 0-255
//! min = [177, 148, 82]
//! max = [192, 255, 255]   # H max above 180 wraps round (red)
//!
//! [lighting]          # optional; missing: no brightness compensation
//! floor_rgb = [88.6, 78.4, 59.1]
//! ```
//!
//! `lighting.floor_rgb` is the pitch floor's colour on the frame the colour
//! thresholds were set on: per channel R, G, B (0..255), the interquartile
//! mean of a sparse grid of about 2000 pixels inside the pitch crop (the
//! corners' outline plus the detector's 120 mm margin; robots, ball and
//! lines are too few to move it). `touchline calibrate colours` and the web
//! calibration page write it with the thresholds. When it is present, the
//! detector measures the same statistic on every frame and, when a channel
//! differs by more than 5 %, classifies with a table corrected by the
//! per-channel gains (see [`crate::adapt`]); thresholds set by hand for
//! another light should come without it (delete the key to switch the
//! compensation off).
//!
//! The pitch's corners are the floor's corners as seen in the raw image;
//! pitch x runs from the top-left/bottom-left side to the right, y from the
//! bottom edge to the top edge, origin at the bottom-left corner.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, Homography};

/// Error loading, validating or saving a calibration file.
///
/// The messages of `Read` and `Write` include the OS error's text, so
/// `source()` does not also return it (an error chain printer would print
/// it twice).
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("cannot read {path}: {error}")]
    Read { path: String, error: std::io::Error },
    #[error("{path}: not a valid calibration file: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("cannot write {path}: {error}")]
    Write { path: String, error: std::io::Error },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraConfig {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// k1, k2, p1, p2, k3
    pub distortion: [f64; 5],
}

impl Default for CameraConfig {
    /// The 2016 team's camera (REFERENCE.md).
    fn default() -> Self {
        CameraConfig {
            width: 640,
            height: 480,
            fx: 430.49,
            fy: 441.06,
            cx: 335.19,
            cy: 242.62,
            distortion: [-0.1566, 0.0474, 0.0040, -0.0006, -0.0087],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PitchConfig {
    /// Floor size, mm: [x length, y width].
    pub size_mm: [f64; 2],
    /// Raw pixel positions of the floor corners: TL, TR, BR, BL. `None`:
    /// the image corners. A corner may lie off the image, by at most an
    /// image size (x in `-width..=2 width`, y in `-height..=2 height`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corners_px: Option<[[f64; 2]; 4]>,
}

impl Default for PitchConfig {
    fn default() -> Self {
        PitchConfig {
            size_mm: [3000.0, 2200.0],
            corners_px: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlateConfig {
    /// Added to the angle (odd dot -> centre dot), degrees, screen convention.
    pub heading_offset_deg: f64,
}

impl Default for PlateConfig {
    fn default() -> Self {
        PlateConfig {
            heading_offset_deg: 45.0,
        }
    }
}

/// A colour's HSV box, OpenCV scale. Hue wraps: `max[0]` above 180 (or
/// `min[0] > max[0]`) means the range crosses 180 -> 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct HsvRange {
    pub min: [u16; 3],
    pub max: [u16; 3],
}

impl HsvRange {
    /// Is the OpenCV-scale HSV triple inside this range?
    pub fn contains(&self, h: u16, s: u16, v: u16) -> bool {
        let hue_ok = if self.max[0] >= 180 || self.min[0] > self.max[0] {
            let hi = if self.max[0] >= 180 {
                self.max[0] - 180
            } else {
                self.max[0]
            };
            h >= self.min[0] || h <= hi
        } else {
            h >= self.min[0] && h <= self.max[0]
        };
        hue_ok
            && (self.min[1]..=self.max[1]).contains(&s)
            && (self.min[2]..=self.max[2]).contains(&v)
    }
}

/// The five colours vision classifies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourName {
    Red,
    Yellow,
    Blue,
    Pink,
    Green,
}

impl ColourName {
    pub const ALL: [ColourName; 5] = [
        ColourName::Red,
        ColourName::Yellow,
        ColourName::Blue,
        ColourName::Pink,
        ColourName::Green,
    ];
    pub fn name(self) -> &'static str {
        match self {
            ColourName::Red => "red",
            ColourName::Yellow => "yellow",
            ColourName::Blue => "blue",
            ColourName::Pink => "pink",
            ColourName::Green => "green",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        ColourName::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// The light the colour thresholds were set under (`[lighting]`).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LightingConfig {
    /// The pitch floor's R, G, B on the frame the colours were clicked on
    /// ([`crate::adapt::floor_colour`]). `None`: no compensation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_rgb: Option<[f64; 3]>,
}

impl LightingConfig {
    fn is_empty(&self) -> bool {
        self.floor_rgb.is_none()
    }
}

/// The whole calibration file.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Calibration {
    pub camera: CameraConfig,
    pub pitch: PitchConfig,
    pub plate: PlateConfig,
    /// Missing colours take [`Calibration::default_colour`].
    pub colours: BTreeMap<ColourName, HsvRange>,
    /// Reference light of the thresholds; empty (no compensation) by default.
    #[serde(skip_serializing_if = "LightingConfig::is_empty")]
    pub lighting: LightingConfig,
}

impl Calibration {
    /// Built-in thresholds (the 2016 room 3.D03 values of REFERENCE.md).
    pub fn default_colour(c: ColourName) -> HsvRange {
        let (min, max) = match c {
            ColourName::Red => ([177, 148, 82], [192, 255, 255]),
            ColourName::Yellow => ([24, 112, 157], [36, 255, 255]),
            ColourName::Blue => ([80, 96, 101], [110, 255, 255]),
            ColourName::Green => ([40, 126, 102], [70, 255, 255]),
            ColourName::Pink => ([150, 85, 102], [180, 222, 246]),
        };
        HsvRange { min, max }
    }

    /// The colour's range: the file's, else the built-in default.
    pub fn colour(&self, c: ColourName) -> HsvRange {
        self.colours
            .get(&c)
            .copied()
            .unwrap_or_else(|| Self::default_colour(c))
    }

    /// Pitch corners in raw pixels (TL, TR, BR, BL).
    pub fn corners_px(&self) -> [[f64; 2]; 4] {
        self.pitch.corners_px.unwrap_or_else(|| {
            let (w, h) = (
                self.camera.width as f64 - 1.0,
                self.camera.height as f64 - 1.0,
            );
            [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
        })
    }

    /// Parse TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, CalibrationError> {
        let cal: Calibration = toml::from_str(text).map_err(|e| CalibrationError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        cal.validate()
            .map_err(|message| CalibrationError::Invalid {
                path: origin.to_string(),
                message,
            })?;
        Ok(cal)
    }

    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let text = std::fs::read_to_string(path).map_err(|error| CalibrationError::Read {
            path: path.display().to_string(),
            error,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Load `path`, or the defaults when it does not exist.
    pub fn load_or_default(path: &Path) -> Result<Self, CalibrationError> {
        if path.exists() {
            Self::load(path)
        } else {
            Ok(Self::default())
        }
    }

    /// Check the values make sense; the message says which key is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let c = &self.camera;
        if c.width == 0 || c.height == 0 || c.width > 16384 || c.height > 16384 {
            return Err(format!(
                "camera.width/height {}x{} out of range 1..16384",
                c.width, c.height
            ));
        }
        for (name, v) in [("fx", c.fx), ("fy", c.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("camera.{name} = {v} must be a positive number"));
            }
        }
        for (name, v) in [("cx", c.cx), ("cy", c.cy)] {
            if !v.is_finite() {
                return Err(format!("camera.{name} = {v} must be finite"));
            }
        }
        if c.distortion.iter().any(|v| !v.is_finite()) {
            return Err("camera.distortion must be five finite numbers".into());
        }
        let [sx, sy] = self.pitch.size_mm;
        if !(sx.is_finite() && sy.is_finite() && sx > 0.0 && sy > 0.0) {
            return Err(format!(
                "pitch.size_mm = [{sx}, {sy}] must be two positive numbers"
            ));
        }
        if let Some(cs) = self.pitch.corners_px {
            if cs.iter().flatten().any(|v| !v.is_finite()) {
                return Err("pitch.corners_px must be four [x, y] finite pairs".into());
            }
            // a corner may lie off the image (a camera that does not see
            // the whole pitch), but not more than an image size off it:
            // the lens model does not reach that far, and such a number
            // is a typing slip (9000 for 900)
            let (w, h) = (c.width as f64, c.height as f64);
            for (p, name) in cs.iter().zip(CORNER_NAMES) {
                if p[0] < -w || p[0] > 2.0 * w || p[1] < -h || p[1] > 2.0 * h {
                    return Err(format!(
                        "pitch.corners_px: the {name} corner [{}, {}] is more than an image \
                         size off the {}x{} camera image",
                        p[0], p[1], c.width, c.height
                    ));
                }
            }
        }
        if !self.plate.heading_offset_deg.is_finite() {
            return Err("plate.heading_offset_deg must be finite".into());
        }
        for (name, r) in &self.colours {
            if r.min[0] > 360
                || r.max[0] > 360
                || r.min[1] > 255
                || r.max[1] > 255
                || r.min[2] > 255
                || r.max[2] > 255
            {
                return Err(format!(
                    "colours.{}: H must be 0..360 (above 180 wraps), S and V 0..255",
                    name.name()
                ));
            }
            if r.min[0] > 180 {
                return Err(format!(
                    "colours.{}: H min {} above 180 (H is 0..180; only H max may go above 180 to wrap)",
                    name.name(),
                    r.min[0]
                ));
            }
            if r.min[1] > r.max[1] || r.min[2] > r.max[2] {
                return Err(format!("colours.{}: min S/V above max S/V", name.name()));
            }
        }
        if let Some(f) = self.lighting.floor_rgb {
            if f.iter()
                .any(|v| !(v.is_finite() && (1.0..=255.0).contains(v)))
            {
                return Err(
                    "lighting.floor_rgb must be three numbers from 1 to 255 (R, G, B)".into(),
                );
            }
        }
        Geometry::new(self).map(|_| ())
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("calibration serialises to TOML")
    }
}

/// Write `contents` to `path` atomically: a temporary file in the same
/// directory, fsync, rename over. If `backup` is set and `path` exists, the
/// old file is kept as `path` + `.bak` first.
pub fn write_atomic(path: &Path, contents: &[u8], backup: bool) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
        })?
        .to_string_lossy()
        .into_owned();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        drop(f);
        if backup && path.exists() {
            std::fs::copy(path, dir.join(format!("{name}.bak")))?;
        }
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The pitch corners in `corners_px` order.
pub const CORNER_NAMES: [&str; 4] = ["top-left", "top-right", "bottom-right", "bottom-left"];

/// Precomputed camera model and pixel <-> pitch maps for one calibration.
#[derive(Clone, Debug)]
pub struct Geometry {
    pub camera: CameraModel,
    /// Undistorted pixel -> pitch mm.
    pub to_pitch: Homography,
    /// Pitch mm -> undistorted pixel.
    pub from_pitch: Homography,
    /// Raw pixel corners of the pitch (TL, TR, BR, BL).
    pub corners_px: [[f64; 2]; 4],
}

impl Geometry {
    pub fn new(cal: &Calibration) -> Result<Self, String> {
        let camera = CameraModel::from_config(&cal.camera);
        let corners_px = cal.corners_px();
        let ideal = corners_px.map(|p| camera.undistort_px(p));
        let [sx, sy] = cal.pitch.size_mm;
        let pitch = [[0.0, sy], [sx, sy], [sx, 0.0], [0.0, 0.0]];
        let to_pitch = Homography::from_points(&ideal, &pitch)
            .ok_or("pitch.corners_px: three corners are collinear or repeated")?;
        let from_pitch = to_pitch
            .inverse()
            .ok_or("pitch.corners_px: degenerate pitch outline")?;
        Ok(Geometry {
            camera,
            to_pitch,
            from_pitch,
            corners_px,
        })
    }

    /// Raw pixel -> pitch mm.
    pub fn px_to_pitch(&self, px: [f64; 2]) -> [f64; 2] {
        self.to_pitch.apply(self.camera.undistort_px(px))
    }

    /// Pitch mm -> raw pixel.
    pub fn pitch_to_px(&self, mm: [f64; 2]) -> [f64; 2] {
        self.camera.distort_px(self.from_pitch.apply(mm))
    }

    /// The floor's scale at raw pixel `px`: mm on the pitch per pixel step
    /// along image x and along image y.
    pub fn mm_per_px(&self, px: [f64; 2]) -> [f64; 2] {
        let at = self.px_to_pitch(px);
        let step = |q: [f64; 2]| {
            let p = self.px_to_pitch(q);
            ((p[0] - at[0]).powi(2) + (p[1] - at[1]).powi(2)).sqrt()
        };
        [step([px[0] + 1.0, px[1]]), step([px[0], px[1] + 1.0])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_defaults_and_roundtrips() {
        let cal = Calibration::from_toml_str("", "test").unwrap();
        assert_eq!(cal, Calibration::default());
        let again = Calibration::from_toml_str(&cal.to_toml_string(), "again").unwrap();
        assert_eq!(again, cal);
    }

    #[test]
    fn red_wraps_round_180() {
        let red = Calibration::default_colour(ColourName::Red);
        assert!(red.contains(179, 200, 200));
        assert!(red.contains(5, 200, 200));
        assert!(!red.contains(20, 200, 200));
        assert!(!red.contains(170, 200, 200));
    }

    #[test]
    fn bad_values_are_named() {
        let e = Calibration::from_toml_str("[camera]\nfx = -3.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("camera.fx"), "{e}");
        let e = Calibration::from_toml_str(
            "[pitch]\ncorners_px = [[0,0],[0,0],[0,0],[0,0]]\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("corners_px"), "{e}");
        // a corner more than an image size off the image (the default
        // camera is 640 x 480); one a little off it is fine
        let corners =
            |tr: &str| format!("[pitch]\ncorners_px = [[-20,-20],{tr},[660,500],[-20,500]]\n");
        let e = Calibration::from_toml_str(&corners("[9000,0]"), "f.toml").unwrap_err();
        assert!(e.to_string().contains("top-right corner [9000, 0]"), "{e}");
        assert!(Calibration::from_toml_str(&corners("[1280,0]"), "f.toml").is_ok());
        assert!(Calibration::from_toml_str(&corners("[1281,0]"), "f.toml").is_err());
        assert!(Calibration::from_toml_str(&corners("[660,-480]"), "f.toml").is_ok());
        assert!(Calibration::from_toml_str(&corners("[660,-481]"), "f.toml").is_err());
        let e = Calibration::from_toml_str(
            "[colours.red]\nmin = [300, 0, 0]\nmax = [1, 1, 1]\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("colours.red"), "{e}");
        let e = Calibration::from_toml_str("[camera\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("f.toml"), "{e}");
    }

    #[test]
    fn pitch_map_roundtrips_and_corners_land_on_pitch_corners() {
        let cal = Calibration::default();
        let g = Geometry::new(&cal).unwrap();
        let bl = g.px_to_pitch([0.0, 479.0]);
        assert!(bl[0].abs() < 1e-6 && bl[1].abs() < 1e-6, "{bl:?}");
        let p = g.pitch_to_px([1500.0, 1100.0]);
        let back = g.px_to_pitch(p);
        assert!((back[0] - 1500.0).abs() < 1e-6 && (back[1] - 1100.0).abs() < 1e-6);
    }

    /// The OS error appears once in a printed error chain: in the message,
    /// not again as a `source()` (a chain printer prints both).
    #[test]
    fn io_errors_say_the_os_error_once() {
        use std::error::Error as _;
        let dir =
            std::env::temp_dir().join(format!("touchline-no-such-dir-{}", std::process::id()));
        let path = dir.join("cal.toml");
        let e = Calibration::load(&path).unwrap_err();
        let os = std::fs::read_to_string(&path).unwrap_err().to_string();
        assert!(matches!(e, CalibrationError::Read { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!("cannot read {}: {os}", path.display())
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());

        let os = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        let os_text = os.to_string();
        let e = CalibrationError::Write {
            path: "cal.toml".into(),
            error: os,
        };
        assert_eq!(e.to_string(), format!("cannot write cal.toml: {os_text}"));
        assert_eq!(e.to_string().matches(&os_text).count(), 1, "{e}");
        assert!(e.source().is_none());
    }
}
