//! Labelled frame sets for vision: K random legal scenes rendered as PNG,
//! their ground truth (`truth.json`) and the camera's calibration
//! (`calibration.toml`). What `touchline sim render` writes.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vision::calibration::write_atomic;

use crate::render::{RenderParams, Renderer, encode_png};
use crate::scene::{FrameTruth, random_scene};

/// Error writing a frame set.
///
/// The messages of `CreateDir` and `Write` include the OS error's text, so
/// `source()` does not also return it (an error chain printer would print
/// it twice).
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("invalid parameters: {0}")]
    Invalid(String),
    #[error("cannot create output directory {path}: {error}")]
    CreateDir {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{0} exists and is not a directory")]
    NotADirectory(PathBuf),
    #[error("cannot write {path}: {error}")]
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
}

/// What [`write_frames`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub frames: usize,
    pub robots: usize,
    pub balls: usize,
}

/// Most frames one call writes.
pub const MAX_FRAMES: usize = 100_000;

/// Render `frames` random scenes from `seed` into `dir` (created if missing):
/// `0000.png`..., `truth.json`, `calibration.toml`. Every file is written
/// atomically (temporary file, then rename); `truth.json` last, so a
/// complete `truth.json` means a complete set.
pub fn write_frames(
    dir: &Path,
    seed: u64,
    frames: usize,
    params: RenderParams,
) -> Result<Summary, DatasetError> {
    if frames == 0 || frames > MAX_FRAMES {
        return Err(DatasetError::Invalid(format!(
            "frames = {frames} must be 1..={MAX_FRAMES}"
        )));
    }
    params.validate().map_err(DatasetError::Invalid)?;
    if dir.exists() && !dir.is_dir() {
        return Err(DatasetError::NotADirectory(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir).map_err(|error| DatasetError::CreateDir {
        path: dir.to_path_buf(),
        error,
    })?;
    let params = RenderParams { seed, ..params };
    let (w, h) = (params.width, params.height);
    let mut renderer = Renderer::new(params).map_err(DatasetError::Invalid)?;
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        write_atomic(&path, bytes, false).map_err(|error| DatasetError::Write { path, error })
    };
    write(
        "calibration.toml",
        renderer.calibration().to_toml_string().as_bytes(),
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut truths: Vec<FrameTruth> = Vec::with_capacity(frames);
    let digits = (frames - 1).max(1).to_string().len().max(4);
    let mut rgb = Vec::new();
    for k in 0..frames {
        let scene = random_scene(&mut rng);
        let mut truth = renderer.render_into(&scene, &mut rgb);
        let name = format!("{k:0digits$}.png");
        let png = encode_png(&rgb, w, h).map_err(DatasetError::Invalid)?;
        write(&name, &png)?;
        truth.image = name;
        truths.push(truth);
    }
    let json = serde_json::to_string_pretty(&truths).expect("truth serialises");
    write("truth.json", json.as_bytes())?;
    Ok(Summary {
        frames,
        robots: truths.iter().map(|t| t.robots.len()).sum(),
        balls: truths.iter().filter(|t| t.ball.is_some()).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    /// The OS error appears once in a printed error chain: in the message,
    /// not again as a `source()` (a chain printer prints both).
    #[test]
    fn io_errors_say_the_os_error_once() {
        let base = std::env::temp_dir().join(format!("touchline-dataset-{}", std::process::id()));
        std::fs::create_dir_all(&base).unwrap();

        // The output directory cannot be created under a plain file.
        let file = base.join("file");
        std::fs::write(&file, b"x").unwrap();
        let dir = file.join("frames");
        let e = write_frames(&dir, 1, 1, RenderParams::default()).unwrap_err();
        let DatasetError::CreateDir { error, .. } = &e else {
            panic!("{e:?}");
        };
        let os = error.to_string();
        assert_eq!(
            e.to_string(),
            format!("cannot create output directory {}: {os}", dir.display())
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());

        // A file cannot replace a directory of the same name.
        let dir = base.join("frames");
        std::fs::create_dir_all(dir.join("calibration.toml").join("in-the-way")).unwrap();
        let e = write_frames(&dir, 1, 1, RenderParams::default()).unwrap_err();
        let DatasetError::Write { error, .. } = &e else {
            panic!("{e:?}");
        };
        let os = error.to_string();
        assert_eq!(
            e.to_string(),
            format!(
                "cannot write {}: {os}",
                dir.join("calibration.toml").display()
            )
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());

        std::fs::remove_dir_all(&base).unwrap();
    }
}
