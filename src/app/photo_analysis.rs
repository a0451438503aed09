//! The work on one photo — decoding and marker detection, which the worker
//! runs — and the small helpers the page shares with it (reading a file,
//! the preview's size, times, error text).

use super::protocol::{Analysis, FoundMarker};
use crate::marker::{Detection, DetectorConfig, detect};
use crate::view::sizes::preview_size;
use image::GrayImage;
use js_sys::{Array, Promise};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;
use web_sys::{Blob, ImageBitmap, ImageBitmapOptions, ImageData, ResizeQuality};

/// Milliseconds since some fixed moment, where the page and workers both have it.
pub fn now_ms() -> f64 {
    js_sys::Date::now()
}

/// "2026-12-13 20:58": `ms` in the browser's time zone.
pub fn local_date_time(ms: f64) -> String {
    let d = js_sys::Date::new(&ms.into());
    format!(
        "{:04}-{:02}-{:02} {:02}:{:02}",
        d.get_full_year(),
        d.get_month() + 1,
        d.get_date(),
        d.get_hours(),
        d.get_minutes()
    )
}

/// Reads a file's bytes.
pub async fn read_bytes(file: &Blob) -> Result<Vec<u8>, String> {
    let buffer = JsFuture::from(file.array_buffer())
        .await
        .map_err(|e| format!("the file could not be read ({})", describe(&e)))?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

/// Decodes a photo to grayscale in display orientation, with the message the
/// user sees when it cannot be done.
pub fn decode(bytes: &[u8]) -> Result<GrayImage, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    crate::photo::decode_gray(bytes).map_err(|e| e.to_string())
}

/// Finds every marker of the common dictionaries.
pub fn detect_markers(gray: &GrayImage) -> Vec<Detection> {
    detect(gray, &DetectorConfig::default())
}

/// Puts the timings and results together.
pub fn analysis(gray: &GrayImage, markers: Vec<FoundMarker>, decode_ms: f64, detect_ms: f64, ran_in: &str) -> Analysis {
    Analysis { width: gray.width(), height: gray.height(), markers, decode_ms, detect_ms, ran_in: ran_in.to_string() }
}

/// A colour preview of the photo made by the browser's own decoder (which
/// applies the EXIF orientation too), shrunk to [`preview_size`]. Falls back to
/// a grey preview from our decoded copy when the browser cannot decode the
/// file or turns it differently than we did, so the outlines always match.
pub async fn make_preview(file: &Blob, gray: &GrayImage) -> Option<ImageBitmap> {
    let (pw, ph) = preview_size(gray.width(), gray.height());
    if let Some(full) = await_bitmap(create_image_bitmap(file.as_ref(), None)).await {
        let (fw, fh) = (full.width(), full.height());
        let same_shape = fw > 0
            && fh > 0
            && ((f64::from(fw) / f64::from(fh)) / (f64::from(gray.width()) / f64::from(gray.height())) - 1.0).abs()
                < 0.01;
        if same_shape {
            if (fw, fh) == (pw, ph) {
                return Some(full);
            }
            let options = ImageBitmapOptions::new();
            options.set_resize_width(pw);
            options.set_resize_height(ph);
            options.set_resize_quality(ResizeQuality::High);
            let small = await_bitmap(create_image_bitmap(full.as_ref(), Some(&options))).await;
            full.close();
            if small.is_some() {
                return small;
            }
        } else {
            full.close();
        }
    }
    gray_preview(gray, pw, ph).await
}

async fn gray_preview(gray: &GrayImage, pw: u32, ph: u32) -> Option<ImageBitmap> {
    let small = if (pw, ph) == gray.dimensions() {
        gray.clone()
    } else {
        image::imageops::resize(gray, pw, ph, image::imageops::FilterType::Triangle)
    };
    let mut rgba = Vec::with_capacity(small.as_raw().len() * 4);
    for &v in small.as_raw() {
        rgba.extend_from_slice(&[v, v, v, 255]);
    }
    let data = ImageData::new_with_u8_clamped_array_and_sh(wasm_bindgen::Clamped(&rgba), pw, ph).ok()?;
    await_bitmap(create_image_bitmap(data.as_ref(), None)).await
}

async fn await_bitmap(promise: Option<Promise>) -> Option<ImageBitmap> {
    let value = JsFuture::from(promise?).await.ok()?;
    value.dyn_into::<ImageBitmap>().ok()
}

/// `createImageBitmap` of whichever global this runs in (window or worker).
fn create_image_bitmap(source: &JsValue, options: Option<&ImageBitmapOptions>) -> Option<Promise> {
    create_image_bitmap_of(source, None, options)
}

/// `createImageBitmap`, of the rectangle `crop` (x, y, width, height) of
/// `source` if given.
fn create_image_bitmap_of(
    source: &JsValue,
    crop: Option<[f64; 4]>,
    options: Option<&ImageBitmapOptions>,
) -> Option<Promise> {
    let global = js_sys::global();
    let f = js_sys::Reflect::get(&global, &JsValue::from_str("createImageBitmap")).ok()?;
    let f: js_sys::Function = f.dyn_into().ok()?;
    let args = Array::of1(source);
    for v in crop.into_iter().flatten() {
        args.push(&JsValue::from_f64(v));
    }
    if let Some(o) = options {
        args.push(o.as_ref());
    }
    f.apply(&global, &args).ok()?.dyn_into::<Promise>().ok()
}

/// A part of the photo at up to its full resolution, for a deep zoom: the
/// rectangle `crop` (x, y, width, height, photo px) of `file` decoded by the
/// browser, resized to `out` px. `None` if the browser's decode is not of
/// `photo_size` (turned differently than ours), so the part always lines up
/// with the outlines. The full decode is let go at once: a 20 MP bitmap
/// holds 80 MB.
pub async fn photo_part(file: &Blob, photo_size: (u32, u32), crop: [f64; 4], out: (u32, u32)) -> Option<ImageBitmap> {
    let full = await_bitmap(create_image_bitmap(file.as_ref(), None)).await?;
    if (full.width(), full.height()) != photo_size {
        full.close();
        return None;
    }
    let options = ImageBitmapOptions::new();
    options.set_resize_width(out.0.max(1));
    options.set_resize_height(out.1.max(1));
    options.set_resize_quality(ResizeQuality::High);
    let part = await_bitmap(create_image_bitmap_of(full.as_ref(), Some(crop), Some(&options))).await;
    full.close();
    part
}

/// A short text for a JS exception or value.
pub fn describe(e: &JsValue) -> String {
    if let Some(err) = e.dyn_ref::<js_sys::Error>() {
        return String::from(err.message());
    }
    e.as_string().unwrap_or_else(|| format!("{e:?}"))
}
