//! The photo, fitted to the screen or zoomed into, with each marker found
//! outlined and named, the ROIs and the reference line drawn over it, the
//! texture patches where they were read, and what the pointer does there:
//! the clicks of the drawing tools, selecting a shape and dragging its
//! vertices, panning with a drag (or the middle button, or two fingers) and
//! zooming with the wheel or a pinch.
//!
//! Every position goes through one mapping, [`Viewport`], so a point lands
//! on the photo pixel under the pointer at any zoom.

use crate::app::protocol::TextureEstimate;
use crate::app::state::{Action, Drawing, PhotoResult};
use crate::geometry::Point;
use crate::measure::Roi;
use crate::view::sizes::preview_size;
use crate::view::{Frame, Target, Viewport, hit};
use std::cell::RefCell;
use std::f64::consts::TAU;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement, ImageBitmap};
use yew::prelude::*;

/// How near a vertex or an outline a click must be to hit it, CSS px: a
/// mouse is precise, a finger is not.
const MOUSE_TOLERANCE: f64 = 8.0;
const TOUCH_TOLERANCE: f64 = 18.0;
/// How far a finger may move and still tap (add a point) rather than pan.
const TAP_SLOP: f64 = 8.0;
/// Zoom per pixel of wheel travel: one notch (100 px) is about ×1.22.
const WHEEL_ZOOM_PER_PX: f64 = 0.002;

#[derive(Properties, PartialEq)]
pub struct PhotoViewProps {
    pub photo: Rc<PhotoResult>,
    /// What the page draws; `None` if the browser could make no bitmap.
    pub preview: Option<ImageBitmap>,
    /// Index of the marker the scale comes from.
    pub primary: Option<usize>,
    pub drawing: Drawing,
    pub view: Viewport,
    /// The texture estimate whose patches are shown.
    pub texture: Option<Rc<TextureEstimate>>,
    /// The photo's file, read again at full resolution when zoomed in far.
    #[prop_or_default]
    pub source: Option<web_sys::File>,
    /// Points, selections, vertex moves, zoom and pan, as reducer actions.
    pub on_action: Callback<Action>,
}

/// What the pointers on the canvas are doing.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Gesture {
    #[default]
    Idle,
    /// Dragging the photo.
    Pan,
    /// Dragging vertex `.1` of a shape.
    Vertex(Target, usize),
    /// Two fingers zooming and panning.
    Pinch,
    /// A finger down with a drawing tool, from here: a point if it lifts
    /// without moving, a pan if it moves.
    Tap(Point),
}

/// The pointers down on the canvas (id and last position, CSS px) and
/// their gesture.
#[derive(Default)]
struct Pointers {
    down: Vec<(i32, Point)>,
    gesture: Gesture,
}

/// What event handlers need that may be newer than the render that made
/// them: several wheel or move events can come between two renders.
struct Live {
    view: Viewport,
    photo: (f64, f64),
    drawing: Drawing,
    on_action: Callback<Action>,
}

type Shared<T> = Rc<RefCell<T>>;

#[component]
pub fn PhotoView(props: &PhotoViewProps) -> Html {
    let canvas_ref = use_node_ref();
    let a = &props.photo.analysis;
    let (w, h) = match &props.preview {
        Some(b) => (b.width(), b.height()),
        None => preview_size(a.width, a.height),
    };
    let photo_size = (f64::from(a.width), f64::from(a.height));
    let live: Shared<Live> = use_mut_ref(|| Live {
        view: props.view,
        photo: photo_size,
        drawing: props.drawing.clone(),
        on_action: props.on_action.clone(),
    });
    {
        let mut l = live.borrow_mut();
        (l.view, l.photo, l.drawing, l.on_action) =
            (props.view, photo_size, props.drawing.clone(), props.on_action.clone());
    }
    let pointers: Shared<Pointers> = use_mut_ref(Pointers::default);
    let detail = use_detail(&canvas_ref, props);
    use_repaint(&canvas_ref, props, detail.clone());
    use_wheel_zoom(&canvas_ref, &live);

    let label = match a.markers.len() {
        0 => format!("Photo {} ({} × {} px), no marker found", props.photo.name, a.width, a.height),
        n => format!(
            "Photo {} ({} × {} px) with {} marker{} outlined: {}",
            props.photo.name,
            a.width,
            a.height,
            n,
            if n == 1 { "" } else { "s" },
            a.markers.iter().map(|m| format!("{} #{}", m.dictionary, m.id)).collect::<Vec<_>>().join(", ")
        ),
    };
    let handler = |f: fn(&PointerEvent, Frame, Point, &Live, &mut Pointers) -> Vec<Action>| {
        let (canvas_ref, live, pointers) = (canvas_ref.clone(), live.clone(), pointers.clone());
        move |e: PointerEvent| {
            let Some(canvas) = canvas_ref.cast::<HtmlCanvasElement>() else { return };
            let Some(pos) = offset(&e) else { return };
            let Some(frame) = css_frame(&canvas, live.borrow().photo) else { return };
            if e.type_() == "pointerdown" {
                e.prevent_default();
                let _ = canvas.set_pointer_capture(e.pointer_id());
            }
            // No borrow is held while the actions run: they may re-render.
            let (actions, on_action) = {
                let mut l = live.borrow_mut();
                let actions = f(&e, frame, pos, &l, &mut pointers.borrow_mut());
                for action in &actions {
                    if let Action::View(v) = action {
                        l.view = v.clamped(l.photo);
                    }
                }
                (actions, l.on_action.clone())
            };
            for action in actions {
                on_action.emit(action);
            }
        }
    };
    let onpointerdown = handler(pointer_down);
    let onpointermove = handler(pointer_move);
    let onpointerup = handler(pointer_up);
    let onpointercancel = handler(pointer_up);
    let ondblclick = props.on_action.reform(|_: MouseEvent| Action::Finish);
    let drawing_now = props.drawing.tool.is_some();
    let selected = match props.drawing.selected {
        Some(Target::Roi(i)) => format!("roi-{i}"),
        Some(Target::Reference) => "reference".into(),
        None => String::new(),
    };
    html! {
        <figure class={classes!("photo", drawing_now.then_some("drawing"), (props.view.zoom > 1.0).then_some("zoomed"))}>
            <canvas
                {onpointerdown}
                {onpointermove}
                {onpointerup}
                {onpointercancel}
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
                data-zoom={props.view.zoom.to_string()}
                data-origin={format!("{:.2},{:.2}", props.view.origin.x, props.view.origin.y)}
                data-detail={detail.as_ref().map_or("preview", |_| "full").to_string()}
                data-selected={selected}
            />
            <figcaption>{props.photo.name.clone()}</figcaption>
        </figure>
    }
}

/// A pointer pressed: a point with a drawing tool (on release for a
/// finger), else a vertex grabbed, a shape selected or a pan begun; a
/// second finger starts a pinch.
fn pointer_down(e: &PointerEvent, frame: Frame, pos: Point, live: &Live, p: &mut Pointers) -> Vec<Action> {
    let mut actions = Vec::new();
    p.down.retain(|(id, _)| *id != e.pointer_id());
    p.down.push((e.pointer_id(), pos));
    if p.down.len() >= 2 {
        if let Gesture::Vertex(..) = p.gesture {
            actions.push(Action::EndMove);
        }
        p.gesture = Gesture::Pinch;
        return actions;
    }
    let at = live.view.to_photo(frame, pos);
    let touch = e.pointer_type() == "touch";
    p.gesture = if e.button() == 1 {
        Gesture::Pan
    } else if live.drawing.tool.is_some() {
        if touch {
            Gesture::Tap(pos)
        } else {
            actions.push(Action::Point(at));
            Gesture::Idle
        }
    } else {
        let tolerance = live.view.photo_length(frame, if touch { TOUCH_TOLERANCE } else { MOUSE_TOLERANCE });
        select_or_grab(&live.drawing, at, tolerance, &mut actions)
    };
    actions
}

/// In select mode: a vertex of the selected shape is grabbed; else the
/// shape under the click is selected (and its vertex grabbed, if the click
/// is on one); a click on nothing clears the selection and pans.
fn select_or_grab(d: &Drawing, at: Point, tolerance: f64, actions: &mut Vec<Action>) -> Gesture {
    let grab = |t: Target| hit::grab(&d.rois, d.reference, t, at, tolerance);
    if let Some(t) = d.selected
        && let Some(v) = grab(t)
    {
        return Gesture::Vertex(t, v);
    }
    match hit::pick(&d.rois, d.reference, at, tolerance) {
        Some(t) => {
            actions.push(Action::Select(Some(t)));
            grab(t).map_or(Gesture::Idle, |v| Gesture::Vertex(t, v))
        }
        None => {
            if d.selected.is_some() {
                actions.push(Action::Select(None));
            }
            Gesture::Pan
        }
    }
}

/// A pointer moved: the gesture goes on (hovering does nothing).
fn pointer_move(e: &PointerEvent, frame: Frame, pos: Point, live: &Live, p: &mut Pointers) -> Vec<Action> {
    let Some(i) = p.down.iter().position(|(id, _)| *id == e.pointer_id()) else { return vec![] };
    let before_all: Vec<Point> = p.down.iter().map(|(_, q)| *q).collect();
    p.down[i].1 = pos;
    let view = live.view;
    let action = match p.gesture {
        Gesture::Idle => None,
        Gesture::Pan => Some(Action::View(view.dragged(frame, pos.sub(before_all[i])))),
        Gesture::Vertex(target, vertex) => Some(Action::MoveVertex { target, vertex, to: view.to_photo(frame, pos) }),
        Gesture::Pinch if p.down.len() >= 2 => {
            let after = [p.down[0].1, p.down[1].1];
            Some(Action::View(view.pinched(frame, [before_all[0], before_all[1]], after)))
        }
        Gesture::Pinch => None,
        Gesture::Tap(start) if pos.distance(start) > TAP_SLOP => {
            p.gesture = Gesture::Pan;
            Some(Action::View(view.dragged(frame, pos.sub(start))))
        }
        Gesture::Tap(_) => None,
    };
    action.into_iter().collect()
}

/// A pointer lifted (or cancelled): a tap adds its point, a vertex drag
/// becomes one undo step; a pinch ends when a finger lifts.
fn pointer_up(e: &PointerEvent, frame: Frame, pos: Point, live: &Live, p: &mut Pointers) -> Vec<Action> {
    let was_down = p.down.iter().any(|(id, _)| *id == e.pointer_id());
    p.down.retain(|(id, _)| *id != e.pointer_id());
    if !was_down {
        return vec![];
    }
    let gesture = std::mem::take(&mut p.gesture);
    match gesture {
        Gesture::Vertex(..) => vec![Action::EndMove],
        Gesture::Tap(_) if e.type_() == "pointerup" => vec![Action::Point(live.view.to_photo(frame, pos))],
        _ => vec![],
    }
}

/// The pointer's position on the canvas, CSS px: offsetX/Y as the browser
/// has them, fractional (web-sys rounds them to integers).
fn offset(e: &MouseEvent) -> Option<Point> {
    let get = |name: &str| js_sys::Reflect::get(e, &name.into()).ok().and_then(|v| v.as_f64());
    Some(Point::new(get("offsetX")?, get("offsetY")?))
}

/// The photo in the canvas as laid out on the page, CSS px.
fn css_frame(canvas: &HtmlCanvasElement, photo: (f64, f64)) -> Option<Frame> {
    let (cw, ch) = (f64::from(canvas.client_width()), f64::from(canvas.client_height()));
    (cw > 0.0 && ch > 0.0).then_some(Frame::new(photo, (cw, ch)))
}

/// Paints the photo and everything over it now, and again when the
/// window's size changes (outlines and labels are sized in screen pixels).
#[hook]
fn use_repaint(canvas_ref: &NodeRef, props: &PhotoViewProps, detail: Option<Rc<Detail>>) {
    let canvas_ref = canvas_ref.clone();
    use_effect_with(
        (
            (props.photo.clone(), props.preview.clone()),
            props.primary,
            props.drawing.clone(),
            props.texture.clone(),
            props.view,
            detail,
        ),
        move |((photo, preview), primary, drawing, texture, view, detail)| {
            let redraw = {
                let (photo, preview, primary, drawing, texture, view, detail) =
                    (photo.clone(), preview.clone(), *primary, drawing.clone(), texture.clone(), *view, detail.clone());
                move || {
                    if let Some(canvas) = canvas_ref.cast::<HtmlCanvasElement>() {
                        draw(&canvas, &photo, preview.as_ref(), primary, view, detail.as_deref());
                        draw_overlay(&canvas, &photo, &drawing, texture.as_deref(), view);
                    }
                }
            };
            redraw();
            let listener = Closure::<dyn Fn()>::new(redraw);
            let window = web_sys::window();
            if let Some(w) = &window {
                let _ = w.add_event_listener_with_callback("resize", listener.as_ref().unchecked_ref());
            }
            move || {
                if let Some(w) = &window {
                    let _ = w.remove_event_listener_with_callback("resize", listener.as_ref().unchecked_ref());
                }
            }
        },
    );
}

/// A part of the photo at (up to) full resolution, and where it is.
#[derive(Debug, PartialEq)]
struct Detail {
    corner: Point,
    size: Point,
    bitmap: web_sys::ImageBitmap,
}

impl Drop for Detail {
    fn drop(&mut self) {
        self.bitmap.close();
    }
}

impl Detail {
    /// Whether it holds all of the photo the viewport shows.
    fn covers(&self, view: Viewport, photo: (f64, f64)) -> bool {
        let (corner, size) = view.visible(photo);
        let end = corner.add(size);
        corner.x >= self.corner.x - 0.5
            && corner.y >= self.corner.y - 0.5
            && end.x <= self.corner.x + self.size.x + 0.5
            && end.y <= self.corner.y + self.size.y + 0.5
    }
}

/// How far the preview may be magnified on the canvas before the shown part
/// is read again from the file at full resolution.
const DETAIL_AFTER: f64 = 1.5;
/// Quiet time after the last zoom or pan before that read starts, ms.
const DETAIL_DELAY_MS: u32 = 250;

/// The part of the photo around what is shown, read from the file at up to
/// full resolution once the zoom magnifies the 2048 px preview beyond
/// [`DETAIL_AFTER`]: enough to place a point on a single pixel of a 20 MP
/// photo. Read when zoom and pan have rested, with a margin of a quarter of
/// the view on each side, so small pans need no new read.
#[hook]
fn use_detail(canvas_ref: &NodeRef, props: &PhotoViewProps) -> Option<Rc<Detail>> {
    let detail = use_state(|| None::<Rc<Detail>>);
    let generation = use_mut_ref(|| 0u32);
    let (canvas_ref, photo, view, source) =
        (canvas_ref.clone(), (props.photo.clone(), props.preview.clone()), props.view, props.source.clone());
    {
        let detail = detail.clone();
        use_effect_with((photo, view, source), move |((photo, preview), view, source)| {
            *generation.borrow_mut() += 1;
            let run = *generation.borrow();
            let a = &photo.analysis;
            let size = (f64::from(a.width), f64::from(a.height));
            let canvas_w = canvas_ref.cast::<HtmlCanvasElement>().map_or(0.0, |c| f64::from(c.width()));
            let preview_w = preview.as_ref().map_or(size.0, |b| f64::from(b.width()));
            let (_, shown) = view.visible(size);
            let magnified = canvas_w / (shown.x * preview_w / size.0) > DETAIL_AFTER;
            let current = (*detail).clone();
            if (!magnified || preview.is_none()) && current.is_some() {
                detail.set(None);
            }
            let wanted = magnified && current.as_ref().is_none_or(|d| !d.covers(*view, size));
            let timer = (wanted && canvas_w > 0.0).then(|| source.clone()).flatten().map(|file| {
                let (view, dims) = (*view, (a.width, a.height));
                gloo_timers::callback::Timeout::new(DETAIL_DELAY_MS, move || {
                    wasm_bindgen_futures::spawn_local(async move {
                        let (crop, out) = detail_request(view, size, canvas_w);
                        let part = crate::app::photo_analysis::photo_part(&file, dims, crop, out).await;
                        if *generation.borrow() != run {
                            if let Some(b) = part {
                                b.close();
                            }
                            return;
                        }
                        if let Some(bitmap) = part {
                            let (corner, size) = (Point::new(crop[0], crop[1]), Point::new(crop[2], crop[3]));
                            detail.set(Some(Rc::new(Detail { corner, size, bitmap })));
                        }
                    });
                })
            });
            move || drop(timer)
        });
    }
    (*detail).clone().filter(|d| {
        d.covers(props.view, (f64::from(props.photo.analysis.width), f64::from(props.photo.analysis.height)))
    })
}

/// The rectangle to read (x, y, width, height, photo px: what is shown and a
/// quarter more on each side, within the photo) and the bitmap's size: the
/// photo's own pixels, or fewer where the canvas has fewer pixels than that.
fn detail_request(view: Viewport, photo: (f64, f64), canvas_w: f64) -> ([f64; 4], (u32, u32)) {
    let (corner, size) = view.visible(photo);
    let x0 = (corner.x - size.x / 4.0).max(0.0).floor();
    let y0 = (corner.y - size.y / 4.0).max(0.0).floor();
    let x1 = (corner.x + size.x * 1.25).min(photo.0).ceil();
    let y1 = (corner.y + size.y * 1.25).min(photo.1).ceil();
    let (w, h) = (x1 - x0, y1 - y0);
    let k = (canvas_w / size.x).min(1.0);
    ([x0, y0, w, h], ((w * k).round().max(1.0) as u32, (h * k).round().max(1.0) as u32))
}

/// The wheel zooms about the pointer. Listened to on the canvas itself, not
/// through Yew's delegation at the document, where wheel listeners are
/// passive and could not keep the page from scrolling.
#[hook]
fn use_wheel_zoom(canvas_ref: &NodeRef, live: &Shared<Live>) {
    let (canvas_ref, live) = (canvas_ref.clone(), live.clone());
    use_effect_with((), move |_| {
        let canvas = canvas_ref.cast::<HtmlCanvasElement>();
        let on_wheel = {
            let canvas = canvas.clone();
            Closure::<dyn Fn(web_sys::WheelEvent)>::new(move |e: web_sys::WheelEvent| {
                let (Some(canvas), Some(pos)) = (&canvas, offset(&e)) else { return };
                e.prevent_default();
                let px_per_unit = match e.delta_mode() {
                    1 => 16.0,  // lines
                    2 => 400.0, // pages
                    _ => 1.0,
                };
                let factor = (-e.delta_y() * px_per_unit * WHEEL_ZOOM_PER_PX).exp();
                let (action, on_action) = {
                    let mut l = live.borrow_mut();
                    let Some(frame) = css_frame(canvas, l.photo) else { return };
                    let at = l.view.to_photo(frame, pos);
                    l.view = l.view.zoomed_about(at, factor, l.photo);
                    (Action::View(l.view), l.on_action.clone())
                };
                on_action.emit(action);
            })
        };
        if let Some(c) = &canvas {
            let _ = c.add_event_listener_with_callback("wheel", on_wheel.as_ref().unchecked_ref());
        }
        move || {
            if let Some(c) = &canvas {
                let _ = c.remove_event_listener_with_callback("wheel", on_wheel.as_ref().unchecked_ref());
            }
        }
    });
}

fn context_2d(canvas: &HtmlCanvasElement) -> Option<CanvasRenderingContext2d> {
    canvas.get_context("2d").ok().flatten().and_then(|c| c.dyn_into::<CanvasRenderingContext2d>().ok())
}

/// The photo in the canvas's own pixels.
fn canvas_frame(canvas: &HtmlCanvasElement, photo: &PhotoResult) -> Frame {
    let a = &photo.analysis;
    Frame::new(
        (f64::from(a.width.max(1)), f64::from(a.height.max(1))),
        (f64::from(canvas.width()), f64::from(canvas.height())),
    )
}

/// The part of the photo the viewport shows, from the preview, and the
/// markers over it.
fn draw(
    canvas: &HtmlCanvasElement,
    photo: &PhotoResult,
    preview: Option<&ImageBitmap>,
    primary: Option<usize>,
    view: Viewport,
    detail: Option<&Detail>,
) {
    let Some(ctx) = context_2d(canvas) else { return };
    let (cw, ch) = (f64::from(canvas.width()), f64::from(canvas.height()));
    let frame = canvas_frame(canvas, photo);
    ctx.set_fill_style_str("#3a3f44");
    ctx.fill_rect(0.0, 0.0, cw, ch);
    match (detail, preview) {
        (Some(d), _) => draw_visible_part(&ctx, &d.bitmap, (d.corner, d.size), frame, view),
        (None, Some(bitmap)) => draw_visible_part(
            &ctx,
            bitmap,
            (Point::new(0.0, 0.0), Point::new(frame.photo.0, frame.photo.1)),
            frame,
            view,
        ),
        (None, None) => {}
    }
    let a = &photo.analysis;
    let to = |p: &Point| {
        let q = view.to_view(frame, *p);
        (q.x, q.y)
    };
    // Line widths and text in screen pixels, whatever the photo's size and
    // however much the canvas is shrunk to fit.
    let css_width = f64::from(canvas.client_width());
    let unit = if css_width > 0.0 { cw / css_width } else { (cw.max(ch) / 800.0).max(1.0) };
    for (i, m) in a.markers.iter().enumerate() {
        let is_primary = Some(i) == primary;
        let colour = if is_primary { "#ffd400" } else { "#38d9ff" };
        let pts: Vec<(f64, f64)> = m.corners.iter().map(to).collect();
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
        let top = pts.iter().copied().fold((f64::MAX, f64::MAX), |acc, p| if p.1 < acc.1 { p } else { acc });
        let tw = ctx.measure_text(&text).map(|t| t.width()).unwrap_or(size * text.len() as f64 * 0.6);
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

/// The visible part of `bitmap` over the whole canvas; `bitmap` holds the
/// photo's rectangle `holds` (corner and size, photo px): the whole photo
/// for the preview, a part for a deep zoom. Where one bitmap pixel spans
/// several canvas pixels it is drawn as a crisp block, so a point is placed
/// against what the bitmap really holds rather than a blur.
fn draw_visible_part(
    ctx: &CanvasRenderingContext2d,
    bitmap: &web_sys::ImageBitmap,
    holds: (Point, Point),
    frame: Frame,
    view: Viewport,
) {
    let (corner, size) = view.visible(frame.photo);
    let (kx, ky) = (f64::from(bitmap.width()) / holds.1.x, f64::from(bitmap.height()) / holds.1.y);
    let magnification = frame.view.0 / (size.x * kx);
    ctx.set_image_smoothing_enabled(magnification < 2.0);
    let _ = ctx.draw_image_with_image_bitmap_and_sw_and_sh_and_dx_and_dy_and_dw_and_dh(
        bitmap,
        (corner.x - holds.0.x) * kx,
        (corner.y - holds.0.y) * ky,
        size.x * kx,
        size.y * ky,
        0.0,
        0.0,
        frame.view.0,
        frame.view.1,
    );
    ctx.set_image_smoothing_enabled(true);
}

/// The ROIs (yellow; the selected one orange, with square handles on its
/// vertices), the reference line (magenta), the shape being drawn (white,
/// dashed) and the texture patches (cyan squares), over the photo.
fn draw_overlay(
    canvas: &HtmlCanvasElement,
    photo: &PhotoResult,
    drawing: &Drawing,
    texture: Option<&TextureEstimate>,
    view: Viewport,
) {
    let Some(ctx) = context_2d(canvas) else { return };
    let frame = canvas_frame(canvas, photo);
    let to = |p: Point| view.to_view(frame, p);
    let css_width = f64::from(canvas.client_width());
    let unit = if css_width > 0.0 { frame.view.0 / css_width } else { 1.0 };
    let path = |points: &[Point], closed: bool, colour: &str, handles: bool| {
        let Some(&first) = points.first() else { return };
        let grow = if handles { 1.5 } else { 1.0 };
        for (width, style) in [(unit * 4.0 * grow, "rgba(0,0,0,0.7)"), (unit * 2.0 * grow, colour)] {
            ctx.begin_path();
            let start = to(first);
            ctx.move_to(start.x, start.y);
            for p in &points[1..] {
                let q = to(*p);
                ctx.line_to(q.x, q.y);
            }
            if closed {
                ctx.close_path();
            }
            ctx.set_line_width(width);
            ctx.set_stroke_style_str(style);
            ctx.stroke();
        }
        for p in points {
            let q = to(*p);
            if handles {
                let r = unit * 5.0;
                ctx.set_fill_style_str("#ffffff");
                ctx.fill_rect(q.x - r, q.y - r, 2.0 * r, 2.0 * r);
                ctx.set_line_width(unit * 1.5);
                ctx.set_stroke_style_str(colour);
                ctx.stroke_rect(q.x - r, q.y - r, 2.0 * r, 2.0 * r);
            } else {
                ctx.begin_path();
                let _ = ctx.arc(q.x, q.y, unit * 3.0, 0.0, TAU);
                ctx.set_fill_style_str(colour);
                ctx.fill();
            }
        }
    };
    if let Some(t) = texture {
        ctx.set_line_width(unit);
        ctx.set_stroke_style_str("rgba(56,217,255,0.8)");
        let k = view.scale(frame);
        for &[x, y, side, _] in &t.per_patch {
            let q = to(Point::new(x - side / 2.0, y - side / 2.0));
            ctx.stroke_rect(q.x, q.y, side * k.x, side * k.y);
        }
    }
    for (i, roi) in drawing.rois.iter().enumerate() {
        let selected = drawing.selected == Some(Target::Roi(i));
        let colour = if selected { "#ff8a00" } else { "#ffd400" };
        let closed = matches!(roi, Roi::Polygon { .. } | Roi::Rect { .. });
        path(&hit::vertices(roi), closed, colour, selected);
    }
    if let Some((a, b)) = drawing.reference {
        path(&[a, b], false, "#ff4fd8", drawing.selected == Some(Target::Reference));
    }
    let _ = ctx.set_line_dash(&js_sys::Array::of2(&(unit * 6.0).into(), &(unit * 4.0).into()));
    path(&drawing.draft, false, "#ffffff", false);
    let _ = ctx.set_line_dash(&js_sys::Array::new());
}
