//! The browser layer: wasm-bindgen exports used by `web/app.js`. Thin by design; the math is in
//! the core modules.

mod draw;
mod player;

pub use player::ClipPlayer;

use wasm_bindgen::prelude::*;

#[wasm_bindgen]
extern "C" {
    /// Defined by `web/app.js`: shows an error in the page.
    #[wasm_bindgen(js_namespace = window, js_name = mvaeReportError)]
    fn report_error(msg: &str);
}

/// Panics go to the console and into the page, never to a blank canvas.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        console_error_panic_hook::hook(info);
        report_error(&format!("internal error: {info}"));
    }));
}

pub(crate) fn js_err(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}
