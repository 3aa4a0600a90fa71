//! Encoding frames and masks for the browser.

use image::{ExtendedColorType, ImageEncoder};

use crate::source::Frame;

/// JPEG quality for streamed frames: small enough for a remote laptop at
/// 25 fps, sharp enough to see the plate dots.
pub const JPEG_QUALITY: u8 = 85;

pub fn encode_jpeg(frame: &Frame) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(frame.rgb.len() / 8);
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .encode(
            &frame.rgb,
            frame.width,
            frame.height,
            ExtendedColorType::Rgb8,
        )
        .map_err(|e| format!("cannot encode frame: {e}"))?;
    Ok(out)
}

/// Lossless, for the calibration page (the user judges colours on it).
pub fn encode_png(frame: &Frame) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &frame.rgb,
            frame.width,
            frame.height,
            ExtendedColorType::Rgb8,
        )
        .map_err(|e| format!("cannot encode frame: {e}"))?;
    Ok(out)
}

pub fn encode_grey_png(width: u32, height: u32, grey: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(grey, width, height, ExtendedColorType::L8)
        .map_err(|e| format!("cannot encode mask: {e}"))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoded_images_decode_to_the_same_size() {
        let f = Frame::new(8, 6, [10u8, 200, 30].repeat(48)).unwrap();
        for bytes in [encode_jpeg(&f).unwrap(), encode_png(&f).unwrap()] {
            let img = image::load_from_memory(&bytes).unwrap();
            assert_eq!((img.width(), img.height()), (8, 6));
        }
        let png = encode_png(&f).unwrap();
        assert_eq!(
            image::load_from_memory(&png).unwrap().to_rgb8().into_raw(),
            f.rgb.to_vec()
        );
        let m = encode_grey_png(8, 6, &[255u8; 48]).unwrap();
        assert_eq!(
            image::load_from_memory(&m).unwrap().to_luma8().into_raw(),
            vec![255u8; 48]
        );
    }
}
