//! The device's position, asked of the browser only when the inspector taps
//! "Add position" (the browser then asks the user for permission). One
//! reading, with high accuracy and no cached fix older than a minute: the
//! position of this photo, not of the last one.

use super::site::Position;
use crate::app::photo_analysis::describe;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

/// How long the browser may take for a fix before it gives up, ms.
const TIMEOUT_MS: u32 = 30_000;
const MAX_AGE_MS: u32 = 60_000;

/// The position now, or why there is none (denied, unavailable, timed out,
/// no Geolocation in this browser), worded for the user.
pub async fn current_position() -> Result<Position, String> {
    let geolocation = web_sys::window()
        .ok_or("no window")?
        .navigator()
        .geolocation()
        .map_err(|_| "this browser gives no position (no Geolocation)".to_string())?;
    let options = web_sys::PositionOptions::new();
    options.set_enable_high_accuracy(true);
    options.set_timeout(TIMEOUT_MS);
    options.set_maximum_age(MAX_AGE_MS);
    let mut asked: Result<(), JsValue> = Ok(());
    let promise = js_sys::Promise::new(&mut |resolve, reject| {
        asked = geolocation.get_current_position_with_error_callback_and_options(&resolve, Some(&reject), &options);
    });
    asked.map_err(|e| describe(&e))?;
    let answer = JsFuture::from(promise).await.map_err(|e| refusal(&e))?;
    // GeolocationPosition's bindings are among web-sys's unstable APIs:
    // its few fields are read by name.
    let coords = field(&answer, "coords")?;
    let number = |of: &JsValue, name: &str| {
        field(of, name)?.as_f64().ok_or_else(|| format!("the browser's position has no number “{name}”"))
    };
    Position::checked(
        number(&coords, "latitude")?,
        number(&coords, "longitude")?,
        number(&coords, "accuracy")?,
        number(&answer, "timestamp")?,
    )
}

fn field(of: &JsValue, name: &str) -> Result<JsValue, String> {
    js_sys::Reflect::get(of, &JsValue::from_str(name))
        .ok()
        .filter(|v| !v.is_undefined() && !v.is_null())
        .ok_or_else(|| format!("the browser's position has no “{name}”"))
}

/// Why the browser gave no position, from its error code
/// (GeolocationPositionError: 1 denied, 2 unavailable, 3 timed out).
fn refusal(e: &JsValue) -> String {
    match field(e, "code").ok().and_then(|c| c.as_f64()) {
        Some(1.0) => "the position was not allowed for this page".into(),
        Some(2.0) => "the device could not find its position".into(),
        Some(3.0) => format!("no position came within {} s", TIMEOUT_MS / 1000),
        _ => field(e, "message").ok().and_then(|m| m.as_string()).unwrap_or_else(|| describe(e)),
    }
}
