//! Decoding a photo into the one grayscale copy that every later step reads.
//!
//! Only the luminance is kept: marker detection and the texture estimator are
//! both grayscale methods, and one 8-bit plane of a 20 MP photo is 20 MB where
//! an RGBA copy would be 80 MB (which matters in a phone's browser tab).

use image::metadata::Orientation;
use image::{DynamicImage, GrayImage, ImageDecoder, ImageReader, Limits};
use std::io::Cursor;

/// The largest photo accepted, in pixels. A 20 MP phone photo is about a
/// quarter of it; anything larger is refused before it is decoded.
pub const MAX_PIXELS: u64 = 80_000_000;
/// The most memory the decoded image may take before it becomes one gray
/// plane: an 80 MP photo in 8-bit RGBA. With the file's bytes and the gray
/// plane (one byte a pixel, twice while it is turned upright) this bounds
/// what decoding a photo needs: the file (twice for a JPEG, which the strict
/// decoder reads from a copy) + 320 MB + 160 MB at most, about 20 + 60 + 40
/// MB for a 20 MP phone JPEG.
pub const MAX_DECODED_BYTES: u64 = 320_000_000;
/// The largest PNG chunk other than image data accepted (an ICC profile or
/// text is a few kB to a few MB): a decoder holds such a chunk whole.
pub const MAX_PNG_ANCILLARY_BYTES: u32 = 16 << 20;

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
    #[error(
        "decoding the {width}×{height} px image would take {} ({kind}), more than the {} allowed; save it as an \
         8-bit JPEG or PNG",
        crate::fsutil::human_bytes(*bytes),
        crate::fsutil::human_bytes(MAX_DECODED_BYTES)
    )]
    TooDeep { width: u32, height: u32, bytes: u64, kind: String },
}

/// Decodes JPEG or PNG bytes into a grayscale image in display orientation
/// (the EXIF orientation tag is applied), refusing huge or damaged files.
pub fn decode_gray(bytes: &[u8]) -> Result<GrayImage, PhotoError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| PhotoError::UnknownFormat(e.to_string()))?;
    let (img, orientation) = match reader.format() {
        None => return Err(PhotoError::UnknownFormat("the file's first bytes match no known image format".into())),
        Some(image::ImageFormat::Jpeg) => decode_jpeg(&jpeg_for_strict_decoding(bytes)?)?,
        Some(format) => {
            if format == image::ImageFormat::Png {
                check_png_chunks(bytes)?;
            }
            let mut decoder = reader.into_decoder().map_err(classify)?;
            let (width, height) = decoder.dimensions();
            check_size(width, height, decoder.total_bytes(), &format!("{:?}", decoder.color_type()))?;
            let mut limits = Limits::default();
            limits.max_alloc = Some(MAX_DECODED_BYTES + (64 << 20));
            decoder.set_limits(limits).map_err(classify)?;
            let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
            (DynamicImage::from_decoder(decoder).map_err(classify)?, orientation)
        }
    };
    // Turned after the conversion, so the turn copies one plane, not three.
    let mut gray = DynamicImage::ImageLuma8(to_gray(img));
    gray.apply_orientation(orientation);
    Ok(to_gray(gray))
}

/// Refuses an image before its pixels are decoded: empty, beyond
/// [`MAX_PIXELS`], or needing more than [`MAX_DECODED_BYTES`] decoded.
fn check_size(width: u32, height: u32, decoded_bytes: u64, kind: &str) -> Result<(), PhotoError> {
    if width == 0 || height == 0 {
        return Err(PhotoError::Empty);
    }
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(PhotoError::TooLarge { width, height });
    }
    if decoded_bytes > MAX_DECODED_BYTES {
        return Err(PhotoError::TooDeep { width, height, bytes: decoded_bytes, kind: kind.into() });
    }
    Ok(())
}

/// Decodes a JPEG strictly: where a lenient decoder paints the rows a file
/// lacks grey, or decodes damaged entropy-coded data into noise, this one
/// refuses the file (the header of a cut-off file promises rows its data
/// does not hold). The pixels are those the `image` crate gives for a sound
/// file: the same decoder, the same colour conversion.
fn decode_jpeg(bytes: &[u8]) -> Result<(DynamicImage, Orientation), PhotoError> {
    use zune_core::colorspace::ColorSpace;
    let damaged = |e: zune_jpeg::errors::DecodeErrors| {
        let text = format!("{e:?}");
        PhotoError::Corrupt(if text.contains("Premature end") || text.contains("Exhausted data") {
            "the JPEG's data ends before the last rows its header declares (a file cut short)".into()
        } else {
            format!("damaged JPEG data: {}", text.trim_matches('"'))
        })
    };
    let options = zune_core::options::DecoderOptions::default()
        .set_strict_mode(true)
        .set_max_width(usize::from(u16::MAX))
        .set_max_height(usize::from(u16::MAX));
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(zune_core::bytestream::ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(damaged)?;
    let (width, height) = decoder.dimensions().expect("headers decoded");
    let (width, height) = (width as u32, height as u32);
    let input = decoder.input_colorspace().expect("headers decoded");
    let output = match input {
        ColorSpace::Luma | ColorSpace::LumaA | ColorSpace::RGB | ColorSpace::RGBA => input,
        _ => ColorSpace::RGB,
    };
    let channels = output.num_components() as u64;
    check_size(width, height, u64::from(width) * u64::from(height) * channels, &format!("{output:?}"))?;
    decoder.set_options(decoder.options().jpeg_set_out_colorspace(output));
    let pixels = decoder.decode().map_err(damaged)?;
    let orientation =
        decoder.exif().and_then(|exif| Orientation::from_exif_chunk(exif)).unwrap_or(Orientation::NoTransforms);
    let wrong_length = || PhotoError::Corrupt("the JPEG decoded to fewer pixels than its header declares".into());
    let img = match output {
        ColorSpace::Luma => {
            DynamicImage::ImageLuma8(image::GrayImage::from_raw(width, height, pixels).ok_or_else(wrong_length)?)
        }
        ColorSpace::LumaA => {
            DynamicImage::ImageLumaA8(image::GrayAlphaImage::from_raw(width, height, pixels).ok_or_else(wrong_length)?)
        }
        ColorSpace::RGBA => {
            DynamicImage::ImageRgba8(image::RgbaImage::from_raw(width, height, pixels).ok_or_else(wrong_length)?)
        }
        _ => DynamicImage::ImageRgb8(image::RgbImage::from_raw(width, height, pixels).ok_or_else(wrong_length)?),
    };
    Ok((img, orientation))
}

/// Walks a PNG's chunks by their lengths, refusing a file cut short and any
/// chunk other than image data beyond [`MAX_PNG_ANCILLARY_BYTES`] (a decoder
/// reads such a chunk, an ICC profile say, whole into memory).
fn check_png_chunks(bytes: &[u8]) -> Result<(), PhotoError> {
    let mut i = 8; // after the signature, which format detection has seen
    while let Some(header) = bytes.get(i..i + 8) {
        let length = u32::from_be_bytes(header[..4].try_into().expect("4 bytes"));
        let kind = String::from_utf8_lossy(&header[4..8]).into_owned();
        if kind != "IDAT" && length > MAX_PNG_ANCILLARY_BYTES {
            return Err(PhotoError::Corrupt(format!(
                "its {kind} chunk holds {}, more than the {} any chunk but the image data may",
                crate::fsutil::human_bytes(u64::from(length)),
                crate::fsutil::human_bytes(u64::from(MAX_PNG_ANCILLARY_BYTES))
            )));
        }
        if kind == "IEND" {
            return Ok(());
        }
        i += 12 + length as usize;
    }
    Err(PhotoError::Corrupt("the PNG file ends before its IEND chunk (truncated)".into()))
}

/// The JPEG as the strict decoder should see it. Lenient decoders skip
/// bytes between segments (some writers leave a few), which the strict one
/// refuses, so they go. And the end-of-image marker goes, replaced by a few
/// zero bytes: a decoder that meets it mid-scan takes it for the end of the
/// data and paints the rows still to come grey, as if the file held them
/// (a file cut short, its marker added back; a header promising 8000 rows
/// over 600 rows of data); without it, data that runs out before the last
/// row is an error. The zeros let the decoder read a little ahead at the
/// end of a whole file. Progressive files are left as they are: their last
/// scan refines the whole image, so there the rows are not read in order.
fn jpeg_for_strict_decoding(bytes: &[u8]) -> Result<std::borrow::Cow<'_, [u8]>, PhotoError> {
    let layout = jpeg_layout(bytes)?;
    let cut_marker = !layout.progressive;
    if layout.stray.is_empty() && !cut_marker {
        return Ok(std::borrow::Cow::Borrowed(bytes));
    }
    let end = if cut_marker { layout.end_of_image } else { bytes.len() };
    let mut kept = Vec::with_capacity(end + 16);
    let mut from = 0;
    for range in layout.stray {
        kept.extend_from_slice(&bytes[from..range.start]);
        from = range.end;
    }
    kept.extend_from_slice(&bytes[from..end]);
    if cut_marker {
        kept.extend_from_slice(&[0; 16]);
    }
    Ok(std::borrow::Cow::Owned(kept))
}

/// Where a JPEG's parts lie.
struct JpegLayout {
    /// Stray bytes between segments.
    stray: Vec<std::ops::Range<usize>>,
    /// Where the end-of-image marker starts.
    end_of_image: usize,
    progressive: bool,
}

/// Walks a JPEG's segments from the start-of-image marker to the
/// end-of-image marker, through every scan's entropy-coded data, and fails if
/// the file ends first (a truncated upload or copy).
fn jpeg_layout(bytes: &[u8]) -> Result<JpegLayout, PhotoError> {
    let mut stray = Vec::new();
    let mut progressive = false;
    let truncated = || PhotoError::Corrupt("the JPEG file ends before its end-of-image marker (truncated)".into());
    let mut i = 2; // after SOI (FF D8), which format detection has seen
    loop {
        // Decoders skip stray bytes between segments (with a warning), and a
        // marker may be preceded by any number of FF fill bytes.
        let start = i;
        while bytes.get(i).is_some_and(|&b| b != 0xFF) {
            i += 1;
        }
        if i > start {
            stray.push(start..i);
        }
        while bytes.get(i) == Some(&0xFF) && bytes.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        let (Some(&0xFF), Some(&marker)) = (bytes.get(i), bytes.get(i + 1)) else { return Err(truncated()) };
        i += 2;
        match marker {
            0xD9 => return Ok(JpegLayout { stray, end_of_image: i - 2, progressive }),
            0xC2 | 0xC6 | 0xCA | 0xCE => progressive = true,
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
        let stray_result = decode_gray(&stray);
        assert!(stray_result.is_ok(), "{:?}", stray_result.err());
        // Bytes after the end-of-image marker (some cameras append data) are fine.
        let mut trailing = bytes.clone();
        trailing.extend_from_slice(b"trailer");
        assert!(decode_gray(&trailing).is_ok());
    }

    /// Why `bytes` are refused; fails the test if they decode.
    fn refusal(bytes: &[u8]) -> PhotoError {
        match decode_gray(bytes) {
            Err(e) => e,
            Ok(img) => panic!("a {}×{} image decoded", img.width(), img.height()),
        }
    }

    /// A photo-like JPEG: texture enough that its scan is long.
    fn textured_jpeg(width: u32, height: u32) -> Vec<u8> {
        jpeg_bytes(&GrayImage::from_fn(width, height, |x, y| Luma([((x * 7) ^ (y * 3) ^ (x * y / 5)) as u8])))
    }

    #[test]
    fn a_jpeg_cut_short_but_ending_in_its_end_marker_is_refused() {
        let bytes = textured_jpeg(320, 240);
        let mut cut = bytes[..bytes.len() / 2].to_vec();
        cut.extend_from_slice(&[0xFF, 0xD9]);
        let err = refusal(&cut);
        assert!(err.to_string().contains("cut short"), "{err}");
    }

    #[test]
    fn a_jpeg_whose_header_promises_more_rows_than_its_data_holds_is_refused() {
        let mut bytes = textured_jpeg(800, 600);
        let sof = bytes.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        bytes[sof + 5..sof + 9].copy_from_slice(&[0x1F, 0x40, 0x1F, 0x40]); // 8000 × 8000
        let err = refusal(&bytes);
        assert!(err.to_string().contains("cut short"), "{err}");
    }

    /// A PNG of `width` × `height` claimed in its header, of 16-bit RGBA,
    /// with the header's checksum mended.
    fn png_claiming(width: u32, height: u32) -> Vec<u8> {
        let mut bytes = Vec::new();
        let img = image::ImageBuffer::<image::Rgba<u16>, Vec<u16>>::new(1, 1);
        let raw: Vec<u8> = img.as_raw().iter().flat_map(|v| v.to_be_bytes()).collect();
        image::codecs::png::PngEncoder::new(&mut bytes)
            .write_image(&raw, 1, 1, image::ExtendedColorType::Rgba16)
            .unwrap();
        bytes[16..20].copy_from_slice(&width.to_be_bytes());
        bytes[20..24].copy_from_slice(&height.to_be_bytes());
        let crc = crc32fast::hash(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        bytes
    }

    #[test]
    fn a_deep_png_is_refused_before_its_pixels_are_decoded() {
        // 79 MP is within the pixel limit, but 16-bit RGBA needs 634 MB decoded.
        let err = refusal(&png_claiming(8900, 8900));
        assert!(err.to_string().contains("634 MB (Rgba16), more than the 320 MB allowed"), "{err}");
    }

    #[test]
    fn a_png_chunk_too_large_for_its_kind_is_refused_by_its_length() {
        let mut bytes = png_bytes(&GrayImage::new(4, 4));
        // An iCCP chunk declaring 1 GiB, inserted after IHDR (8 + 25 bytes).
        let mut chunk = (1u32 << 30).to_be_bytes().to_vec();
        chunk.extend_from_slice(b"iCCP");
        bytes.splice(33..33, chunk);
        let err = refusal(&bytes);
        assert!(err.to_string().contains("its iCCP chunk holds 1.1 GB"), "{err}");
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
