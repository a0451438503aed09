//! Decoding a photo into the one grayscale copy that every later step reads.
//!
//! Only the luminance is kept: marker detection and the texture estimator are
//! both grayscale methods, and one 8-bit plane of a 20 MP photo is 20 MB where
//! an RGBA copy would be 80 MB (which matters in a phone's browser tab).

use image::{DynamicImage, GrayImage, ImageDecoder, ImageReader, Limits};
use std::io::Cursor;

/// The largest photo accepted, in pixels. A 20 MP phone photo is about a
/// quarter of it; anything larger is refused before it is decoded.
pub const MAX_PIXELS: u64 = 80_000_000;

/// Why a photo could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PhotoError {
    #[error("not an image this program can read (JPEG or PNG expected): {0}")]
    UnknownFormat(String),
    #[error("the image is {width}×{height} px ({mp:.0} MP), more than the {max} MP accepted", mp = (*width as f64) * (*height as f64) / 1e6, max = MAX_PIXELS / 1_000_000)]
    TooLarge { width: u32, height: u32 },
    #[error("the image file is damaged or truncated: {0}")]
    Corrupt(String),
    #[error("the image is empty (0 pixels)")]
    Empty,
}

/// Decodes JPEG or PNG bytes into a grayscale image in display orientation
/// (the EXIF orientation tag is applied), refusing huge or damaged files.
pub fn decode_gray(bytes: &[u8]) -> Result<GrayImage, PhotoError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| PhotoError::UnknownFormat(e.to_string()))?;
    match reader.format() {
        None => return Err(PhotoError::UnknownFormat("the file's first bytes match no known image format".into())),
        // The JPEG decoder fills a cut-off file's missing rows with grey
        // rather than failing: check the file's structure first.
        Some(image::ImageFormat::Jpeg) => check_jpeg_complete(bytes)?,
        Some(_) => {}
    }
    let mut decoder = reader.into_decoder().map_err(classify)?;
    let (width, height) = decoder.dimensions();
    if width == 0 || height == 0 {
        return Err(PhotoError::Empty);
    }
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(PhotoError::TooLarge { width, height });
    }
    let mut limits = Limits::default();
    limits.max_alloc = Some(MAX_PIXELS * 4 + (64 << 20));
    decoder.set_limits(limits).map_err(classify)?;
    let orientation = decoder.orientation().unwrap_or(image::metadata::Orientation::NoTransforms);
    let img = DynamicImage::from_decoder(decoder).map_err(classify)?;
    // Turned after the conversion, so the turn copies one plane, not three.
    let mut gray = DynamicImage::ImageLuma8(to_gray(img));
    gray.apply_orientation(orientation);
    Ok(to_gray(gray))
}

/// Walks a JPEG's segments from the start-of-image marker to the
/// end-of-image marker, through every scan's entropy-coded data, and fails if
/// the file ends first (a truncated upload or copy).
fn check_jpeg_complete(bytes: &[u8]) -> Result<(), PhotoError> {
    let truncated = || PhotoError::Corrupt("the JPEG file ends before its end-of-image marker (truncated)".into());
    let mut i = 2; // after SOI (FF D8), which format detection has seen
    loop {
        // Decoders skip stray bytes between segments (with a warning), and a
        // marker may be preceded by any number of FF fill bytes.
        while bytes.get(i).is_some_and(|&b| b != 0xFF) {
            i += 1;
        }
        while bytes.get(i) == Some(&0xFF) && bytes.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        let (Some(&0xFF), Some(&marker)) = (bytes.get(i), bytes.get(i + 1)) else { return Err(truncated()) };
        i += 2;
        match marker {
            0xD9 => return Ok(()),
            // Standalone markers: no length field.
            0x01 | 0xD0..=0xD7 => continue,
            _ => {}
        }
        let length = match (bytes.get(i), bytes.get(i + 1)) {
            (Some(&hi), Some(&lo)) => usize::from(hi) << 8 | usize::from(lo),
            _ => return Err(truncated()),
        };
        if length < 2 || i + length > bytes.len() {
            return Err(truncated());
        }
        i += length;
        if marker == 0xDA {
            // Entropy-coded data runs to the next marker that is neither a
            // stuffed zero (FF 00) nor a restart marker (FF D0–D7).
            loop {
                match bytes.get(i..i + 2) {
                    None => return Err(truncated()),
                    Some([0xFF, next]) if *next == 0x00 || (0xD0..=0xD7).contains(next) => i += 2,
                    Some([0xFF, 0xFF]) => i += 1,
                    Some([0xFF, _]) => break,
                    Some(_) => i += 1,
                }
            }
        }
    }
}

/// Luminance (Rec. 601 weights, as `image` uses) of any decoded image.
fn to_gray(img: DynamicImage) -> GrayImage {
    match img {
        DynamicImage::ImageLuma8(g) => g,
        other => other.into_luma8(),
    }
}

fn classify(e: image::ImageError) -> PhotoError {
    match e {
        image::ImageError::Unsupported(u) => PhotoError::UnknownFormat(u.to_string()),
        image::ImageError::Limits(_) => PhotoError::Corrupt(format!("decoding would need too much memory ({e})")),
        other => PhotoError::Corrupt(other.to_string()),
    }
}

/// The image's intensity at a continuous position by bilinear interpolation,
/// with pixel centres at integer + 0.5 and the border pixels extended outward.
pub fn sample_bilinear(img: &GrayImage, x: f64, y: f64) -> f32 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let fx = (x - 0.5).clamp(0.0, (w - 1) as f64);
    let fy = (y - 0.5).clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (fx as usize, fy as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
    let raw = img.as_raw();
    let at = |xx: usize, yy: usize| f32::from(raw[yy * w + xx]);
    let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
    let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
    top * (1.0 - ty) + bottom * ty
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageEncoder, Luma};

    fn png_bytes(img: &GrayImage) -> Vec<u8> {
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::L8)
            .unwrap();
        out
    }

    #[test]
    fn bilinear_sampling_uses_pixel_centres() {
        let img = GrayImage::from_fn(2, 1, |x, _| Luma([if x == 0 { 0 } else { 100 }]));
        assert_eq!(sample_bilinear(&img, 0.5, 0.5), 0.0);
        assert_eq!(sample_bilinear(&img, 1.5, 0.5), 100.0);
        assert_eq!(sample_bilinear(&img, 1.0, 0.5), 50.0);
        assert_eq!(sample_bilinear(&img, -3.0, 9.0), 0.0);
    }

    #[test]
    fn decodes_png_to_gray() {
        let img = GrayImage::from_fn(7, 5, |x, y| Luma([(x * 30 + y) as u8]));
        let back = decode_gray(&png_bytes(&img)).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn refuses_text_and_truncated_files() {
        let err = decode_gray(b"this is not an image").unwrap_err();
        assert!(matches!(err, PhotoError::UnknownFormat(_)), "{err}");
        let img = GrayImage::from_fn(64, 64, |x, y| Luma([(x ^ y) as u8]));
        let bytes = png_bytes(&img);
        let err = decode_gray(&bytes[..bytes.len() / 2]).unwrap_err();
        assert!(matches!(err, PhotoError::Corrupt(_)), "{err}");
    }

    fn jpeg_bytes(img: &GrayImage) -> Vec<u8> {
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90).encode_image(img).unwrap();
        out
    }

    #[test]
    fn a_truncated_jpeg_is_refused_and_a_whole_one_decodes() {
        let img = GrayImage::from_fn(256, 192, |x, y| Luma([((x * 7) ^ (y * 3)) as u8]));
        let bytes = jpeg_bytes(&img);
        let back = decode_gray(&bytes).unwrap();
        assert_eq!(back.dimensions(), (256, 192));
        for cut in [bytes.len() - 2, bytes.len() / 2, 200] {
            let err = decode_gray(&bytes[..cut]).unwrap_err();
            assert!(err.to_string().contains("truncated"), "cut at {cut}: {err}");
        }
        // Stray bytes between segments are skipped, as decoders do.
        let mut stray = bytes.clone();
        let app0_end = 4 + usize::from(bytes[4]) * 256 + usize::from(bytes[5]);
        stray.splice(app0_end..app0_end, [0u8, 0u8]);
        assert!(decode_gray(&stray).is_ok());
        // Bytes after the end-of-image marker (some cameras append data) are fine.
        let mut trailing = bytes.clone();
        trailing.extend_from_slice(b"trailer");
        assert!(decode_gray(&trailing).is_ok());
    }

    #[test]
    fn refuses_huge_images_before_decoding() {
        // A valid PNG header claiming 20000 × 20000 px, with no pixel data.
        let mut bytes = png_bytes(&GrayImage::new(1, 1));
        bytes[16..20].copy_from_slice(&20000u32.to_be_bytes());
        bytes[20..24].copy_from_slice(&20000u32.to_be_bytes());
        let err = decode_gray(&bytes).unwrap_err();
        assert!(matches!(err, PhotoError::TooLarge { .. }) || matches!(err, PhotoError::Corrupt(_)), "{err}");
    }
}
