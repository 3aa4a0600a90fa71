//! Frames: a checked view of an 8-bit RGB buffer, and image-file loading.

use std::path::Path;

/// Error from vision's frame handling and detection.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    #[error("frame of {width}x{height} needs {expected} bytes of RGB, got {actual}")]
    BufferSize {
        width: usize,
        height: usize,
        expected: usize,
        actual: usize,
    },
    #[error("frame size {width}x{height} out of range (1..=16384 a side)")]
    FrameSize { width: usize, height: usize },
    #[error("cannot read image {path}: {message}")]
    Image { path: String, message: String },
    #[error("calibration: {0}")]
    Calibration(String),
}

/// A borrowed 8-bit RGB frame, row-major, 3 bytes a pixel, no padding.
/// Built with [`RgbFrame::new_checked`], after which nothing indexes out of
/// bounds.
#[derive(Clone, Copy, Debug)]
pub struct RgbFrame<'a> {
    width: usize,
    height: usize,
    data: &'a [u8],
}

/// Largest frame side vision accepts (run coordinates are `u16`).
pub const MAX_SIDE: usize = 16384;

impl<'a> RgbFrame<'a> {
    pub fn new_checked(width: usize, height: usize, data: &'a [u8]) -> Result<Self, VisionError> {
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(VisionError::FrameSize { width, height });
        }
        let expected = width * height * 3;
        if data.len() != expected {
            return Err(VisionError::BufferSize {
                width,
                height,
                expected,
                actual: data.len(),
            });
        }
        Ok(RgbFrame {
            width,
            height,
            data,
        })
    }

    pub fn from_image(img: &'a image::RgbImage) -> Result<Self, VisionError> {
        Self::new_checked(img.width() as usize, img.height() as usize, img.as_raw())
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn data(&self) -> &'a [u8] {
        self.data
    }
    /// The pixel at (x, y), `None` outside the frame.
    pub fn pixel(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        let i = (y as usize * self.width + x as usize) * 3;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }
}

/// Decode an image file (PNG, JPEG) to 8-bit RGB.
pub fn load_rgb(path: &Path) -> Result<image::RgbImage, VisionError> {
    let img = image::ImageReader::open(path)
        .map_err(|e| VisionError::Image {
            path: path.display().to_string(),
            message: e.to_string(),
        })?
        .with_guessed_format()
        .map_err(|e| VisionError::Image {
            path: path.display().to_string(),
            message: e.to_string(),
        })?
        .decode()
        .map_err(|e| VisionError::Image {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(VisionError::Image {
            path: path.display().to_string(),
            message: format!("size {w}x{h} out of range (1..=16384 a side)"),
        });
    }
    Ok(img.into_rgb8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_sizes_are_errors() {
        assert!(RgbFrame::new_checked(2, 2, &[0; 12]).is_ok());
        let e = RgbFrame::new_checked(2, 2, &[0; 11]).unwrap_err();
        assert!(e.to_string().contains("needs 12 bytes"), "{e}");
        assert!(RgbFrame::new_checked(0, 2, &[]).is_err());
        assert!(RgbFrame::new_checked(20000, 1, &[0; 60000]).is_err());
        let f = RgbFrame::new_checked(2, 1, &[1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(f.pixel(1, 0), Some([4, 5, 6]));
        assert_eq!(f.pixel(2, 0), None);
        assert_eq!(f.pixel(-1, 0), None);
    }

    #[test]
    fn unreadable_files_are_errors() {
        let e = load_rgb(Path::new("/nonexistent/x.png")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.png"), "{e}");
        let dir = std::env::temp_dir().join(format!("vision-frame-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("junk.png");
        std::fs::write(&p, b"not a png at all").unwrap();
        assert!(load_rgb(&p).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
