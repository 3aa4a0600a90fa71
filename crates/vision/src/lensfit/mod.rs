//! Lens model fitting from chessboard images (camera calibration).
//!
//! - [`detect`]: chessboard inner-corner detection in a grey image, ordered
//!   and refined to sub-pixel.
//! - [`fit`]: Zhang's initialisation and a Levenberg-Marquardt fit of the
//!   OpenCV model (fx, fy, cx, cy; k1, k2, p1, p2, k3) to the views, with
//!   the projection of [`crate::CameraModel::distort_normalised`].
//! - Here: loading images, the whole image-files-to-model run
//!   ([`calibrate_images`]) and writing the `[camera]` section of a
//!   calibration file while keeping the rest of it ([`write_camera_section`]).

pub mod detect;
pub mod fit;
mod linalg;

use std::path::{Path, PathBuf};

pub use detect::{DetectError, GreyImage, PatternSize, find_chessboard};
pub use fit::{Fit, FitError, FitOptions, Pose, calibrate, project};

use crate::calibration::{Calibration, CameraConfig, write_atomic};

/// Fewest boards a calibration accepts.
pub const MIN_BOARDS: usize = 3;

#[derive(Debug, thiserror::Error)]
pub enum LensfitError {
    #[error("no images given")]
    NoImages,
    #[error("cannot read image {path}: {message}")]
    Image { path: String, message: String },
    #[error("chessboard found in only {found} of {total} images; at least {need} needed")]
    TooFewBoards {
        found: usize,
        total: usize,
        need: usize,
        /// What happened to each image.
        images: Vec<ImageOutcome>,
    },
    #[error(transparent)]
    Fit(#[from] FitError),
    /// The OS error's text is in the message, so it is not also the
    /// `source()` (a chain printer would repeat it); likewise `WriteFile`.
    #[error("cannot read {path}: {error}")]
    ReadFile { path: String, error: std::io::Error },
    #[error("{path}: {message}")]
    BadFile { path: String, message: String },
    #[error("cannot write {path}: {error}")]
    WriteFile { path: String, error: std::io::Error },
}

/// Target coordinates of the pattern's inner corners, in the order of
/// [`find_chessboard`]: corner `(i, j)` at `(i * square, j * square)`.
pub fn board_points(pattern: PatternSize, square: f64) -> Vec<[f64; 2]> {
    (0..pattern.rows)
        .flat_map(|j| (0..pattern.cols).map(move |i| [i as f64 * square, j as f64 * square]))
        .collect()
}

/// Decode an image file (PNG, JPEG) to grey.
pub fn load_grey(path: &Path) -> Result<GreyImage, LensfitError> {
    let err = |message: String| LensfitError::Image {
        path: path.display().to_string(),
        message,
    };
    let img = image::ImageReader::open(path)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?
        .decode()
        .map_err(|e| err(e.to_string()))?;
    let grey = img.to_luma8();
    GreyImage::from_luma8(grey.width() as usize, grey.height() as usize, grey.as_raw())
        .ok_or_else(|| err("bad image buffer".into()))
}

/// What happened to one image of a calibration run.
#[derive(Clone, Debug)]
pub struct ImageOutcome {
    pub path: PathBuf,
    /// The board's corners, or why the image was skipped.
    pub corners: Result<Vec<[f64; 2]>, String>,
}

/// Result of [`calibrate_images`].
#[derive(Clone, Debug)]
pub struct CameraCalibration {
    pub width: u32,
    pub height: u32,
    pub images: Vec<ImageOutcome>,
    /// Indices into `images` of the views fitted, in the order of
    /// `fit.poses` and `fit.per_view_rms`.
    pub used: Vec<usize>,
    pub fit: Fit,
}

impl CameraCalibration {
    /// The `[camera]` section for the calibration file.
    pub fn camera_config(&self) -> CameraConfig {
        let c = &self.fit.camera;
        CameraConfig {
            width: self.width,
            height: self.height,
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            distortion: [c.k1, c.k2, c.p1, c.p2, c.k3],
        }
    }
}

/// Detect the board in every image (skipping, with the reason, images that
/// cannot be read, have another size than the first readable one, or show
/// no board) and fit the lens model to the boards found.
pub fn calibrate_images(
    paths: &[PathBuf],
    pattern: PatternSize,
    options: &FitOptions,
) -> Result<CameraCalibration, LensfitError> {
    if paths.is_empty() {
        return Err(LensfitError::NoImages);
    }
    let detected: Vec<Detection> = detect_all(paths, pattern);
    let mut size: Option<(usize, usize)> = None;
    let mut images = Vec::with_capacity(paths.len());
    let mut used = Vec::new();
    let mut views = Vec::new();
    for (k, (path, d)) in paths.iter().zip(detected).enumerate() {
        let corners = d.and_then(|(w, h, c)| match size {
            Some(s) if s != (w, h) => Err(format!(
                "image is {w} x {h}, the first board image {} x {}",
                s.0, s.1
            )),
            _ => {
                size = Some((w, h));
                Ok(c)
            }
        });
        if let Ok(c) = &corners {
            used.push(k);
            views.push(c.clone());
        }
        images.push(ImageOutcome {
            path: path.clone(),
            corners,
        });
    }
    if views.len() < MIN_BOARDS {
        return Err(LensfitError::TooFewBoards {
            found: views.len(),
            total: paths.len(),
            need: MIN_BOARDS,
            images,
        });
    }
    let (w, h) = size.expect("at least one board");
    let object = board_points(pattern, 1.0);
    let fit = calibrate(&object, &views, w as u32, h as u32, options)?;
    Ok(CameraCalibration {
        width: w as u32,
        height: h as u32,
        images,
        used,
        fit,
    })
}

type Detection = Result<(usize, usize, Vec<[f64; 2]>), String>;

/// Load and detect, on up to two threads.
fn detect_all(paths: &[PathBuf], pattern: PatternSize) -> Vec<Detection> {
    let one = |p: &PathBuf| -> Detection {
        let img = load_grey(p).map_err(|e| match e {
            LensfitError::Image { message, .. } => format!("unreadable: {message}"),
            other => other.to_string(),
        })?;
        let c = find_chessboard(&img, pattern).map_err(|e| e.to_string())?;
        Ok((img.width, img.height, c))
    };
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(2);
    if threads < 2 || paths.len() < 2 {
        return paths.iter().map(one).collect();
    }
    let half = paths.len().div_ceil(2);
    std::thread::scope(|s| {
        let h = s.spawn(|| paths[half..].iter().map(one).collect::<Vec<_>>());
        let mut out: Vec<Detection> = paths[..half].iter().map(one).collect();
        match h.join() {
            Ok(rest) => out.extend(rest),
            Err(_) => out.extend(
                paths[half..]
                    .iter()
                    .map(|_| Err("detection thread panicked".to_string())),
            ),
        }
        out
    })
}

/// Read a calibration file as a TOML table (empty if it does not exist),
/// checking that it is a valid calibration file.
pub fn read_calibration_table(path: &Path) -> Result<toml::Table, LensfitError> {
    let name = path.display().to_string();
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(toml::Table::new()),
        Err(error) => return Err(LensfitError::ReadFile { path: name, error }),
    };
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| LensfitError::BadFile {
            path: name.clone(),
            message: format!("not valid TOML: {e}"),
        })?;
    Calibration::from_toml_str(&text, &name).map_err(|e| LensfitError::BadFile {
        path: name.clone(),
        message: e.to_string(),
    })?;
    Ok(table)
}

fn round_to(v: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (v * s).round() / s
}

/// `table` with its `[camera]` keys width, height, fx, fy, cx, cy and
/// distortion set from `cam` (other keys and sections kept), as TOML text.
/// Pixel values are rounded to 1e-4 px, distortion to 1e-7.
pub fn with_camera(
    mut table: toml::Table,
    cam: &CameraConfig,
    origin: &str,
) -> Result<String, LensfitError> {
    let bad = |message: String| LensfitError::BadFile {
        path: origin.to_string(),
        message,
    };
    let section = table
        .entry("camera")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(section) = section else {
        return Err(bad("`camera` is not a table".into()));
    };
    section.insert("width".into(), toml::Value::Integer(cam.width as i64));
    section.insert("height".into(), toml::Value::Integer(cam.height as i64));
    for (k, v) in [
        ("fx", cam.fx),
        ("fy", cam.fy),
        ("cx", cam.cx),
        ("cy", cam.cy),
    ] {
        section.insert(k.into(), toml::Value::Float(round_to(v, 4)));
    }
    section.insert(
        "distortion".into(),
        toml::Value::Array(
            cam.distortion
                .iter()
                .map(|&d| toml::Value::Float(round_to(d, 7)))
                .collect(),
        ),
    );
    let text = toml::to_string(&table).map_err(|e| bad(format!("cannot serialise: {e}")))?;
    Calibration::from_toml_str(&text, origin)
        .map_err(|e| bad(format!("result would be invalid: {e}")))?;
    Ok(text)
}

/// Set the `[camera]` section of the calibration file `path` (created if
/// missing; every other key and section kept; comments are not kept),
/// written atomically. On error the file is untouched.
pub fn write_camera_section(path: &Path, cam: &CameraConfig) -> Result<(), LensfitError> {
    let table = read_calibration_table(path)?;
    let text = with_camera(table, cam, &path.display().to_string())?;
    write_atomic(path, text.as_bytes(), false).map_err(|error| LensfitError::WriteFile {
        path: path.display().to_string(),
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    /// The OS error appears once in a printed error chain: in the message,
    /// not again as a `source()` (a chain printer prints both).
    #[test]
    fn file_errors_say_the_os_error_once() {
        // A directory cannot be read as a file (and is not "not found", which
        // reads as an empty table).
        let dir = std::env::temp_dir();
        let os = std::fs::read_to_string(&dir).unwrap_err().to_string();
        let e = read_calibration_table(&dir).unwrap_err();
        assert!(matches!(e, LensfitError::ReadFile { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!("cannot read {}: {os}", dir.display())
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());

        // Writing into a directory that does not exist.
        let path = dir
            .join(format!("touchline-no-such-dir-{}", std::process::id()))
            .join("cal.toml");
        let e = write_camera_section(&path, &CameraConfig::default()).unwrap_err();
        assert!(matches!(e, LensfitError::WriteFile { .. }), "{e:?}");
        let os = std::fs::File::create(&path).unwrap_err().to_string();
        assert_eq!(
            e.to_string(),
            format!("cannot write {}: {os}", path.display())
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());
    }
}
