//! The annotated PNG: the photo at its full resolution with every ROI drawn
//! and labelled with its size and range, and a footer naming the scale and
//! where it came from — a picture that can go into a report as it is.
//!
//! The photo is decoded again by the browser from the file kept with the
//! inspection (the preview on screen is smaller). Browsers refuse canvases
//! beyond about 16384 px a side or 268 MP; a larger photo is drawn smaller,
//! and the footer says by how much.

use crate::app::photo_analysis::describe;
use crate::app::state::AppState;
use crate::geometry::Point;
use crate::measure::Roi;
use crate::view::sizes::canvas_size;
use js_sys::Promise;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;
use web_sys::{Blob, CanvasRenderingContext2d, HtmlCanvasElement, ImageBitmap};

const ROI_COLOUR: &str = "#ffb703";
const REFERENCE_COLOUR: &str = "#38d9ff";

/// The annotated PNG of the inspection shown, drawn from its photo's `file`
/// (or the `preview`, if the browser cannot decode the file again), as a
/// file to download.
pub async fn annotated_png(state: &AppState, file: &Blob, preview: Option<&ImageBitmap>) -> Result<Blob, String> {
    let photo = state.photo.as_ref().filter(|_| state.inspection.is_some()).ok_or("there is no photo to export")?;
    let (pw, ph) = (photo.analysis.width, photo.analysis.height);
    let (cw, ch, k) = canvas_size(pw, ph);
    let canvas = new_canvas(cw, ch)?;
    let ctx = context_2d(&canvas)?;
    let full = decode_full(file).await;
    match full.as_ref().or(preview) {
        Some(bitmap) => ctx
            .draw_image_with_image_bitmap_and_dw_and_dh(bitmap, 0.0, 0.0, f64::from(cw), f64::from(ch))
            .map_err(|e| describe(&e))?,
        None => return Err("the photo could not be decoded again".into()),
    }
    if let Some(b) = full {
        b.close();
    }
    // Lines and text grow with the photo, so that they read the same on a
    // page whatever its resolution; never thinner than on a 1000 px photo.
    let unit = (f64::from(cw.max(ch)) / 1000.0).max(1.0);
    draw_rois(&ctx, state, k, unit);
    draw_footer(&ctx, state, (cw, ch), k, unit);
    to_png(&canvas).await
}

/// The photo decoded by the browser (EXIF orientation applied), if it can.
async fn decode_full(file: &Blob) -> Option<ImageBitmap> {
    let promise = web_sys::window()?.create_image_bitmap_with_blob(file).ok()?;
    JsFuture::from(promise).await.ok()?.dyn_into::<ImageBitmap>().ok()
}

fn new_canvas(w: u32, h: u32) -> Result<HtmlCanvasElement, String> {
    let canvas = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.create_element("canvas").ok())
        .and_then(|e| e.dyn_into::<HtmlCanvasElement>().ok())
        .ok_or("no canvas in this page")?;
    canvas.set_width(w);
    canvas.set_height(h);
    Ok(canvas)
}

fn context_2d(canvas: &HtmlCanvasElement) -> Result<CanvasRenderingContext2d, String> {
    canvas
        .get_context("2d")
        .ok()
        .flatten()
        .and_then(|c| c.dyn_into().ok())
        .ok_or_else(|| "the browser gave no drawing surface of that size".into())
}

/// Every ROI and the reference line, with a label at each ROI's start:
/// its number, the defect's name if it has one, and its size with range
/// (and grade, for widths).
fn draw_rois(ctx: &CanvasRenderingContext2d, state: &AppState, k: f64, unit: f64) {
    let rows = state.measurements();
    ctx.set_line_join("round");
    ctx.set_line_cap("round");
    if let Some((a, b)) = state.drawing.reference {
        stroke_path(ctx, &[a, b], false, k, 2.5 * unit, REFERENCE_COLOUR);
        let label = format!("reference {} mm", state.reference_mm_text.trim());
        draw_label(ctx, &label, b.scale(k), unit, REFERENCE_COLOUR);
    }
    for (i, (roi, row)) in state.drawing.rois.iter().zip(&rows).enumerate() {
        let (points, closed) = outline(roi);
        stroke_path(ctx, &points, closed, k, 2.5 * unit, ROI_COLOUR);
        let size = match row {
            Ok(r) => match &r.grade {
                Some(g) => format!("{} grade {g}", r.shown),
                None => r.shown.clone(),
            },
            Err(e) => e.clone(),
        };
        let name = row.as_ref().map(|r| r.name.trim()).unwrap_or_default();
        let label = if name.is_empty() { format!("#{} {size}", i + 1) } else { format!("#{} {name} {size}", i + 1) };
        draw_label(ctx, &label, points[0].scale(k), unit, ROI_COLOUR);
    }
}

/// The points to stroke for an ROI, and whether the outline closes.
fn outline(roi: &Roi) -> (Vec<Point>, bool) {
    match roi {
        Roi::Line { a, b } | Roi::Width { a, b } => (vec![*a, *b], false),
        Roi::Polyline { points } => (points.clone(), false),
        Roi::Polygon { points } => (points.clone(), true),
        Roi::Rect { a, b } => (vec![*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)], true),
    }
}

/// A path drawn twice, dark under light, so it shows on any surface.
fn stroke_path(ctx: &CanvasRenderingContext2d, points: &[Point], closed: bool, k: f64, width: f64, colour: &str) {
    let Some(first) = points.first() else { return };
    ctx.begin_path();
    ctx.move_to(first.x * k, first.y * k);
    for p in &points[1..] {
        ctx.line_to(p.x * k, p.y * k);
    }
    if closed {
        ctx.close_path();
    }
    ctx.set_stroke_style_str("rgba(0,0,0,0.75)");
    ctx.set_line_width(width * 2.2);
    ctx.stroke();
    ctx.set_stroke_style_str(colour);
    ctx.set_line_width(width);
    ctx.stroke();
}

/// `text` on a dark box just above `at` (kept inside the canvas).
fn draw_label(ctx: &CanvasRenderingContext2d, text: &str, at: Point, unit: f64, colour: &str) {
    let size = (14.0 * unit).max(12.0);
    ctx.set_font(&format!("600 {size}px system-ui, sans-serif"));
    let width = ctx.measure_text(text).map(|m| m.width()).unwrap_or(size * text.len() as f64 * 0.6);
    let pad = size * 0.3;
    let canvas_w = ctx.canvas().map_or(f64::MAX, |c| f64::from(c.width()));
    let x = at.x.min(canvas_w - width - 2.0 * pad).max(0.0);
    let y = (at.y - size * 0.6).max(size + 2.0 * pad);
    ctx.set_fill_style_str("rgba(0,0,0,0.72)");
    ctx.fill_rect(x, y - size - pad, width + 2.0 * pad, size + 2.0 * pad);
    ctx.set_fill_style_str(colour);
    let _ = ctx.fill_text(text, x + pad, y - pad * 0.5);
}

/// A band across the foot of the photo: the scale with its source and
/// range, the photo, and a note if it was drawn smaller.
fn draw_footer(ctx: &CanvasRenderingContext2d, state: &AppState, (cw, ch): (u32, u32), k: f64, unit: f64) {
    let size = (13.0 * unit).max(12.0);
    let (w, h) = (f64::from(cw), f64::from(ch));
    let lines = state.png_footer(k);
    let band = size * 1.5 * lines.len() as f64 + size * 0.8;
    ctx.set_fill_style_str("rgba(0,0,0,0.7)");
    ctx.fill_rect(0.0, h - band, w, band);
    ctx.set_fill_style_str("#ffffff");
    ctx.set_font(&format!("500 {size}px system-ui, sans-serif"));
    for (i, line) in lines.iter().enumerate() {
        let _ = ctx.fill_text(line, size * 0.6, h - band + size * (1.4 + 1.5 * i as f64));
    }
}

/// The canvas as PNG bytes, through `toBlob` (no data-URL copy).
async fn to_png(canvas: &HtmlCanvasElement) -> Result<Blob, String> {
    let mut done = None;
    let promise = Promise::new(&mut |resolve, _reject| done = Some(resolve));
    let resolve = done.ok_or("no promise")?;
    let callback = Closure::once(move |blob: JsValue| {
        let _ = resolve.call1(&JsValue::NULL, &blob);
    });
    canvas.to_blob_with_type(callback.as_ref().unchecked_ref(), "image/png").map_err(|e| describe(&e))?;
    let value = JsFuture::from(promise).await.map_err(|e| describe(&e))?;
    value.dyn_into::<Blob>().map_err(|_| "the browser could not make a PNG of that size".into())
}
