//! Encoding a rendered image to the bytes of a JPEG or PNG file (usable in the
//! browser too). Both encoders are deterministic, so same pixels and settings
//! give the same bytes.

use super::SynthError;
use super::sample::ImageFormat;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{GrayImage, ImageEncoder};

/// The file bytes of `image` in `format`, at `jpeg_quality` (1–100) for JPEG.
pub fn encode(image: &GrayImage, format: ImageFormat, jpeg_quality: u8) -> Result<Vec<u8>, SynthError> {
    let mut bytes = Vec::new();
    let (w, h) = image.dimensions();
    match format {
        ImageFormat::Jpeg => JpegEncoder::new_with_quality(&mut bytes, jpeg_quality.clamp(1, 100)).write_image(
            image.as_raw(),
            w,
            h,
            image::ExtendedColorType::L8,
        )?,
        ImageFormat::Png => {
            PngEncoder::new(&mut bytes).write_image(image.as_raw(), w, h, image::ExtendedColorType::L8)?
        }
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trips_and_jpeg_decodes() {
        let img = GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 5 + y) as u8]));
        let png = encode(&img, ImageFormat::Png, 90).unwrap();
        assert_eq!(image::load_from_memory(&png).unwrap().to_luma8(), img);
        let jpg = encode(&img, ImageFormat::Jpeg, 90).unwrap();
        assert_eq!(image::load_from_memory(&jpg).unwrap().to_luma8().dimensions(), (40, 30));
    }
}
