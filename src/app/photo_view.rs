//! The photo, fitted to the screen, with each marker found outlined and
//! named, the ROIs and the reference line drawn over it, the texture
//! patches where they were read, and the clicks of the drawing tools.

use super::analysis::preview_size;
use super::protocol::TextureEstimate;
use super::state::{Drawing, PhotoResult};
use crate::geometry::Point;
use crate::measure::Roi;
use std::f64::consts::TAU;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct PhotoViewProps {
    pub photo: Rc<PhotoResult>,
    /// Index of the marker the scale comes from.
    pub primary: Option<usize>,
    pub drawing: Drawing,
    /// The texture estimate whose patches are shown.
    pub texture: Option<Rc<TextureEstimate>>,
    /// A click with a drawing tool, in photo pixels.
    pub on_point: Callback<Point>,
    /// A double-click: the path being drawn is done.
    pub on_finish: Callback<()>,
}

#[component]
pub fn PhotoView(props: &PhotoViewProps) -> Html {
    let canvas_ref = use_node_ref();
    let a = &props.photo.analysis;
    let (w, h) = match &props.photo.preview {
        Some(b) => (b.width(), b.height()),
        None => preview_size(a.width, a.height),
    };
    {
        // Draw now, and again when the window's size changes (the outlines
        // and labels are sized in screen pixels).
        let canvas_ref = canvas_ref.clone();
        use_effect_with(
            (props.photo.clone(), props.primary, props.drawing.clone(), props.texture.clone()),
            move |(photo, primary, drawing, texture)| {
                let redraw = {
                    let (photo, primary, drawing, texture) = (photo.clone(), *primary, drawing.clone(), texture.clone());
                    move || {
                        if let Some(canvas) = canvas_ref.cast::<HtmlCanvasElement>() {
                            draw(&canvas, &photo, primary);
                            draw_overlay(&canvas, &photo, &drawing, texture.as_deref());
                        }
                    }
                };
                redraw();
                let listener = Closure::<dyn Fn()>::new(redraw);
                let window = web_sys::window();
                if let Some(w) = &window {
                    let _ = w.add_event_listener_with_callback(
                        "resize",
                        listener.as_ref().unchecked_ref(),
                    );
                }
                move || {
                    if let Some(w) = &window {
                        let _ = w.remove_event_listener_with_callback(
                            "resize",
                            listener.as_ref().unchecked_ref(),
                        );
                    }
                }
            },
        );
    }
    let label = match a.markers.len() {
        0 => format!(
            "Photo {} ({} × {} px), no marker found",
            props.photo.name, a.width, a.height
        ),
        n => format!(
            "Photo {} ({} × {} px) with {} marker{} outlined: {}",
            props.photo.name,
            a.width,
            a.height,
            n,
            if n == 1 { "" } else { "s" },
            a.markers
                .iter()
                .map(|m| format!("{} #{}", m.dictionary, m.id))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let (width, height) = (a.width, a.height);
    let to_photo = move |e: &MouseEvent| -> Option<Point> {
        let canvas: HtmlCanvasElement = e.target_dyn_into()?;
        let (cw, ch) = (f64::from(canvas.client_width()), f64::from(canvas.client_height()));
        // offsetX/Y as the browser has them, fractional (web-sys rounds to i32).
        let offset = |name: &str| js_sys::Reflect::get(e, &name.into()).ok().and_then(|v| v.as_f64());
        let (x, y) = (offset("offsetX")?, offset("offsetY")?);
        (cw > 0.0 && ch > 0.0).then(|| Point::new(x / cw * f64::from(width), y / ch * f64::from(height)))
    };
    let drawing_now = props.drawing.tool.is_some();
    let onpointerdown = {
        let on_point = props.on_point.clone();
        move |e: PointerEvent| {
            if drawing_now && let Some(p) = to_photo(&e) {
                e.prevent_default();
                on_point.emit(p);
            }
        }
    };
    let ondblclick = props.on_finish.reform(|_: MouseEvent| ());
    html! {
        <figure class={classes!("photo", drawing_now.then_some("drawing"))}>
            <canvas
                {onpointerdown}
                {ondblclick}
                ref={canvas_ref}
                width={w.to_string()}
                height={h.to_string()}
                role="img"
                aria-label={label}
                data-testid="photo-canvas"
                data-markers={a.markers.len().to_string()}
                data-photo-size={format!("{}x{}", a.width, a.height)}
                data-rois={props.drawing.rois.len().to_string()}
            />
            <figcaption>{props.photo.name.clone()}</figcaption>
        </figure>
    }
}

fn context_2d(canvas: &HtmlCanvasElement) -> Option<CanvasRenderingContext2d> {
    canvas.get_context("2d").ok().flatten().and_then(|c| c.dyn_into::<CanvasRenderingContext2d>().ok())
}

fn draw(canvas: &HtmlCanvasElement, photo: &PhotoResult, primary: Option<usize>) {
    let Some(ctx) = context_2d(canvas) else { return };
    let (cw, ch) = (f64::from(canvas.width()), f64::from(canvas.height()));
    ctx.set_fill_style_str("#3a3f44");
    ctx.fill_rect(0.0, 0.0, cw, ch);
    if let Some(bitmap) = &photo.preview {
        let _ = ctx.draw_image_with_image_bitmap_and_dw_and_dh(bitmap, 0.0, 0.0, cw, ch);
    }
    let a = &photo.analysis;
    let k = cw / f64::from(a.width.max(1));
    // Line widths and text in screen pixels, whatever the photo's size and
    // however much the canvas is shrunk to fit.
    let css_width = f64::from(canvas.client_width());
    let unit = if css_width > 0.0 {
        cw / css_width
    } else {
        (cw.max(ch) / 800.0).max(1.0)
    };
    for (i, m) in a.markers.iter().enumerate() {
        let is_primary = Some(i) == primary;
        let colour = if is_primary { "#ffd400" } else { "#38d9ff" };
        let pts: Vec<(f64, f64)> = m.corners.iter().map(|p| (p.x * k, p.y * k)).collect();
        let outline = |width: f64, style: &str| {
            ctx.begin_path();
            ctx.move_to(pts[0].0, pts[0].1);
            for p in &pts[1..] {
                ctx.line_to(p.0, p.1);
            }
            ctx.close_path();
            ctx.set_line_width(width);
            ctx.set_stroke_style_str(style);
            ctx.stroke();
        };
        outline(unit * 4.5, "rgba(0,0,0,0.75)");
        outline(unit * 2.0, colour);
        // Corner dots; the first (the printed top-left) is larger.
        for (j, p) in pts.iter().enumerate() {
            let r = if j == 0 { unit * 5.0 } else { unit * 3.0 };
            ctx.begin_path();
            let _ = ctx.arc(p.0, p.1, r, 0.0, TAU);
            ctx.set_fill_style_str(colour);
            ctx.fill();
            ctx.set_line_width(unit * 1.2);
            ctx.set_stroke_style_str("rgba(0,0,0,0.8)");
            ctx.stroke();
        }
        // The name, above the marker's topmost corner.
        let text = format!("{} #{}", m.dictionary, m.id);
        let size = (unit * 14.0).round();
        ctx.set_font(&format!("600 {size}px system-ui, sans-serif"));
        let top = pts.iter().copied().fold(
            (f64::MAX, f64::MAX),
            |acc, p| if p.1 < acc.1 { p } else { acc },
        );
        let tw = ctx
            .measure_text(&text)
            .map(|t| t.width())
            .unwrap_or(size * text.len() as f64 * 0.6);
        let pad = size * 0.3;
        let x = (top.0 - tw / 2.0).clamp(0.0, (cw - tw - 2.0 * pad).max(0.0));
        let mut y = top.1 - size * 1.6;
        if y < 0.0 {
            y = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max) + size * 0.4;
        }
        ctx.set_fill_style_str("rgba(0,0,0,0.72)");
        ctx.fill_rect(x, y, tw + 2.0 * pad, size * 1.3);
        ctx.set_fill_style_str(colour);
        ctx.set_text_baseline("top");
        let _ = ctx.fill_text(&text, x + pad, y + size * 0.15);
    }
}

/// The ROIs (yellow), the reference line (magenta), the shape being drawn
/// (white, dashed) and the texture patches (cyan squares), over the photo.
fn draw_overlay(canvas: &HtmlCanvasElement, photo: &PhotoResult, drawing: &Drawing, texture: Option<&TextureEstimate>) {
    let Some(ctx) = context_2d(canvas) else { return };
    let cw = f64::from(canvas.width());
    let k = cw / f64::from(photo.analysis.width.max(1));
    let css_width = f64::from(canvas.client_width());
    let unit = if css_width > 0.0 { cw / css_width } else { 1.0 };
    let path = |points: &[Point], closed: bool, colour: &str| {
        if points.is_empty() {
            return;
        }
        for (width, style) in [(unit * 4.0, "rgba(0,0,0,0.7)"), (unit * 2.0, colour)] {
            ctx.begin_path();
            ctx.move_to(points[0].x * k, points[0].y * k);
            for p in &points[1..] {
                ctx.line_to(p.x * k, p.y * k);
            }
            if closed {
                ctx.close_path();
            }
            ctx.set_line_width(width);
            ctx.set_stroke_style_str(style);
            ctx.stroke();
        }
        for p in points {
            ctx.begin_path();
            let _ = ctx.arc(p.x * k, p.y * k, unit * 3.0, 0.0, TAU);
            ctx.set_fill_style_str(colour);
            ctx.fill();
        }
    };
    if let Some(t) = texture {
        ctx.set_line_width(unit);
        ctx.set_stroke_style_str("rgba(56,217,255,0.8)");
        for &[x, y, side, _] in &t.per_patch {
            ctx.stroke_rect((x - side / 2.0) * k, (y - side / 2.0) * k, side * k, side * k);
        }
    }
    for roi in &drawing.rois {
        match roi {
            Roi::Line { a, b } | Roi::Width { a, b } => path(&[*a, *b], false, "#ffd400"),
            Roi::Polyline { points } => path(points, false, "#ffd400"),
            Roi::Polygon { points } => path(points, true, "#ffd400"),
            Roi::Rect { a, b } => {
                path(&[*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)], true, "#ffd400")
            }
        }
    }
    if let Some((a, b)) = drawing.reference {
        path(&[a, b], false, "#ff4fd8");
    }
    let _ = ctx.set_line_dash(&js_sys::Array::of2(&(unit * 6.0).into(), &(unit * 4.0).into()));
    path(&drawing.draft, false, "#ffffff");
    let _ = ctx.set_line_dash(&js_sys::Array::new());
}
