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
///
/// The file's structure is checked before decoding: the image crate's
/// decoders turn a truncated JPEG (and a PNG cut after its last image data)
/// into a partial frame without an error, so a JPEG must run from its
/// start-of-image marker through whole segments and its scans to an
/// end-of-image marker, and a PNG must be whole chunks up to its IEND chunk.
/// Bytes after the end (EOI, IEND) are allowed, as decoders allow them.
pub fn load_rgb(path: &Path) -> Result<image::RgbImage, VisionError> {
    let err = |message: String| VisionError::Image {
        path: path.display().to_string(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    if bytes.is_empty() {
        return Err(err("empty file".into()));
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes.as_slice()));
    // the content decides the format; the extension is the fallback
    if let Ok(f) = image::ImageFormat::from_path(path) {
        reader.set_format(f);
    }
    let reader = reader
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    match reader.format() {
        Some(image::ImageFormat::Jpeg) => check_jpeg(&bytes).map_err(err)?,
        Some(image::ImageFormat::Png) => check_png(&bytes).map_err(err)?,
        _ => {}
    }
    let img = reader.decode().map_err(|e| err(e.to_string()))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(err(format!("size {w}x{h} out of range (1..=16384 a side)")));
    }
    Ok(img.into_rgb8())
}

/// A JPEG's marker structure: SOI, then length-prefixed segments, each SOS
/// followed by entropy-coded data (in which 0xFF is stuffed as FF 00 or is a
/// restart marker FF D0..D7), until an EOI after at least one scan.
fn check_jpeg(d: &[u8]) -> Result<(), String> {
    const NO_EOI: &str = "truncated JPEG: no end-of-image marker";
    if d.len() < 2 || d[0] != 0xFF || d[1] != 0xD8 {
        return Err("not a JPEG: no start-of-image marker".into());
    }
    let n = d.len();
    let mut i = 2;
    let mut scans = 0usize;
    let ended = |scans: usize| -> String {
        if scans > 0 {
            NO_EOI.into()
        } else {
            "truncated JPEG: the file ends in the headers, before any image data".into()
        }
    };
    loop {
        if i >= n {
            return Err(ended(scans));
        }
        if d[i] != 0xFF {
            return Err(format!(
                "corrupt JPEG: expected a marker at byte {i}, found 0x{:02X}",
                d[i]
            ));
        }
        let at = i;
        while i < n && d[i] == 0xFF {
            i += 1; // fill bytes
        }
        if i >= n {
            return Err(ended(scans));
        }
        let m = d[i];
        i += 1;
        match m {
            0xD9 if scans > 0 => return Ok(()),
            0xD9 => {
                return Err(format!(
                    "corrupt JPEG: end-of-image marker at byte {at} before any image data"
                ));
            }
            0xD8 => {
                return Err(format!(
                    "corrupt JPEG: second start-of-image marker at byte {at}"
                ));
            }
            0x00 => return Err(format!("corrupt JPEG: invalid marker FF 00 at byte {at}")),
            0x01 | 0xD0..=0xD7 => {} // stand-alone markers
            _ => {
                if i + 2 > n {
                    return Err(format!(
                        "truncated JPEG: marker FF {m:02X} at byte {at} has no segment length"
                    ));
                }
                let len = u16::from_be_bytes([d[i], d[i + 1]]) as usize;
                if len < 2 {
                    return Err(format!(
                        "corrupt JPEG: segment FF {m:02X} at byte {at} has length {len}"
                    ));
                }
                if i + len > n {
                    return Err(format!(
                        "truncated JPEG: segment FF {m:02X} at byte {at} of {len} bytes runs past \
                         the end of the file ({n} bytes)"
                    ));
                }
                i += len;
                if m == 0xDA {
                    scans += 1;
                    // entropy-coded data up to the next marker that is not
                    // a stuffed byte or a restart marker
                    loop {
                        match d[i..].iter().position(|&b| b == 0xFF) {
                            None => return Err(NO_EOI.into()),
                            Some(k) => i += k,
                        }
                        match d.get(i + 1) {
                            None => return Err(NO_EOI.into()),
                            Some(0x00 | 0xD0..=0xD7) => i += 2,
                            Some(_) => break,
                        }
                    }
                }
            }
        }
    }
}

/// A PNG's chunk structure: the signature, then whole chunks (length, type,
/// data, CRC) up to IEND. CRCs and contents are the decoder's to check.
fn check_png(d: &[u8]) -> Result<(), String> {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    if d.len() < 8 || d[..8] != SIG {
        return Err("not a PNG: no PNG signature".into());
    }
    let n = d.len();
    let mut i = 8;
    loop {
        if i >= n {
            return Err("truncated PNG: no IEND chunk".into());
        }
        if i + 8 > n {
            return Err(format!(
                "truncated PNG: chunk header at byte {i} runs past the end of the file ({n} bytes)"
            ));
        }
        let len = u32::from_be_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]]) as usize;
        let kind = &d[i + 4..i + 8];
        let name = String::from_utf8_lossy(kind);
        if len > 0x7FFF_FFFF || !kind.iter().all(u8::is_ascii_alphabetic) {
            return Err(format!("corrupt PNG: bad chunk header at byte {i}"));
        }
        if i + 12 + len > n {
            return Err(format!(
                "truncated PNG: chunk {name} at byte {i} of {len} bytes runs past the end of the \
                 file ({n} bytes)"
            ));
        }
        if kind == b"IEND" {
            return Ok(());
        }
        i += 12 + len;
    }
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

    fn shared_data() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("vision-frame-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// `load_rgb` of `bytes` written to `dir/name`.
    fn load_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Result<image::RgbImage, VisionError> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        load_rgb(&p)
    }

    #[test]
    fn all_shared_frames_and_chessboards_load() {
        let mut n = 0;
        for sub in ["frames", "chessboards"] {
            for e in std::fs::read_dir(shared_data().join(sub)).unwrap() {
                let p = e.unwrap().path();
                let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("");
                if !["png", "jpg", "jpeg"].contains(&ext) {
                    continue;
                }
                let img = load_rgb(&p).unwrap_or_else(|e| panic!("{e}"));
                assert!(img.width() > 0 && img.height() > 0);
                n += 1;
            }
        }
        assert!(n >= 50, "only {n} images found");
    }

    #[test]
    fn truncated_jpegs_are_refused() {
        let jpg = std::fs::read(shared_data().join("frames/blurred-7501adb.jpg")).unwrap();
        let dir = scratch("trunc-jpg");
        let len = jpg.len();
        // in the headers, in the entropy-coded data (the image crate decodes
        // these as a partial frame), and just before / inside the EOI marker
        for (cut, want) in [
            (1, "no start-of-image marker"),
            (3, "truncated JPEG"),
            (13, "truncated JPEG: segment FF E0 at byte 2"),
            (21, "truncated JPEG: the file ends in the headers"),
            (200, "truncated JPEG"),
            (len * 3 / 10, "truncated JPEG: no end-of-image marker"),
            (len * 6 / 10, "truncated JPEG: no end-of-image marker"),
            (len * 9 / 10, "truncated JPEG: no end-of-image marker"),
            (len - 2, "truncated JPEG: no end-of-image marker"),
            (len - 1, "truncated JPEG: no end-of-image marker"),
        ] {
            let e = load_bytes(&dir, "cut.jpg", &jpg[..cut])
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "cut at {cut}: {e}");
            assert!(e.contains("cut.jpg"), "cut at {cut}: {e}");
        }
        // the same without a telling extension: the content decides
        let e = load_bytes(&dir, "cut", &jpg[..len * 6 / 10])
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated JPEG"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn corrupt_jpeg_headers_are_refused() {
        let jpg = std::fs::read(shared_data().join("frames/blurred-7501adb.jpg")).unwrap();
        let dir = scratch("corrupt-jpg");
        // the APP0 segment's length made huge
        let mut bad = jpg.clone();
        bad[4] = 0xFF;
        bad[5] = 0xF0;
        let e = load_bytes(&dir, "len.jpg", &bad).unwrap_err().to_string();
        assert!(
            e.contains("corrupt JPEG") || e.contains("truncated JPEG"),
            "{e}"
        );
        // the APP0 segment's length made < 2
        let mut bad = jpg.clone();
        bad[4] = 0;
        bad[5] = 1;
        let e = load_bytes(&dir, "len1.jpg", &bad).unwrap_err().to_string();
        assert!(
            e.contains("corrupt JPEG: segment FF E0 at byte 2 has length 1"),
            "{e}"
        );
        // the marker after APP0 overwritten
        let app0_end = 4 + u16::from_be_bytes([jpg[4], jpg[5]]) as usize;
        let mut bad = jpg.clone();
        bad[app0_end] = 0x12;
        let e = load_bytes(&dir, "marker.jpg", &bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!(
                "corrupt JPEG: expected a marker at byte {app0_end}, found 0x12"
            )),
            "{e}"
        );
        // a frame header (SOF0) claiming zero width: the decoder refuses it
        let sof = jpg.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        let mut bad = jpg.clone();
        bad[sof + 7] = 0;
        bad[sof + 8] = 0;
        let e = load_bytes(&dir, "sof.jpg", &bad).unwrap_err().to_string();
        assert!(e.contains("sof.jpg"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn images_with_trailing_bytes_load_as_without() {
        let dir = scratch("trailing");
        for f in ["blurred-7501adb.jpg", "pitch1.png"] {
            let good = std::fs::read(shared_data().join("frames").join(f)).unwrap();
            let want = load_bytes(&dir, f, &good).unwrap();
            let mut more = good.clone();
            more.extend_from_slice(b"\xFF\xD8 trailing garbage \x00\xFF\xFF");
            let got = load_bytes(&dir, &format!("more-{f}"), &more).unwrap();
            assert_eq!(got, want, "{f}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn truncated_and_corrupt_pngs_are_refused() {
        let png = std::fs::read(shared_data().join("frames/pitch1.png")).unwrap();
        let dir = scratch("trunc-png");
        let len = png.len();
        for (cut, want) in [
            (5, "not a PNG"),
            (8, "truncated PNG: no IEND chunk"),
            (12, "truncated PNG: chunk header"),
            (30, "truncated PNG: chunk IHDR"),
            (len / 2, "truncated PNG"),
            (len - 12, "truncated PNG: no IEND chunk"), // all the image data, no IEND
            (len - 1, "truncated PNG: chunk IEND"),
        ] {
            let e = load_bytes(&dir, "cut.png", &png[..cut])
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "cut at {cut}: {e}");
            assert!(e.contains("cut.png"), "cut at {cut}: {e}");
        }
        // a corrupted IHDR (width byte changed, CRC no longer matches)
        let mut bad = png.clone();
        bad[17] ^= 0x40;
        let e = load_bytes(&dir, "crc.png", &bad).unwrap_err().to_string();
        assert!(e.contains("crc.png"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn empty_file_is_refused() {
        let dir = scratch("empty");
        for name in ["empty.png", "empty.jpg", "empty"] {
            let e = load_bytes(&dir, name, b"").unwrap_err().to_string();
            assert!(e.contains(name) && e.contains("empty file"), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
