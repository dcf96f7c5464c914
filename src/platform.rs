//! The few things that differ between the native window and the browser: where a PNG goes,
//! what a link looks like, and the page's read-only test hook. It knows nothing of the app:
//! callers hand it text and images.

/// Percent-encodes text for a query-string value (RFC 3986 unreserved characters kept).
pub fn percent_encode(text: &str) -> String {
    let mut out = String::with_capacity(text.len() * 3);
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Decodes `percent_encode` (and `+` as space, as forms write it). `None` if malformed.
pub fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' => {
                let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            b => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// Where the native app's links point unless `LAGRANGE_LAB_URL` or the Scenario window says
/// otherwise: the address `cargo xtask serve` prints.
pub const DEFAULT_LINK_BASE: &str = "http://127.0.0.1:8080/";

/// A link that opens `toml` (a scenario file) in the page at `base`.
pub fn scenario_link(base: &str, toml: &str) -> String {
    format!("{base}?scenario={}", percent_encode(toml))
}

#[cfg(not(target_arch = "wasm32"))]
mod imp {

    /// Natively there is no page to read the state.
    pub fn publish_state(_ctx: &egui::Context, _state: impl FnOnce() -> String) {}

    /// Natively there is no page: links take their base from the user's setting.
    pub fn page_address() -> Option<String> {
        None
    }

    /// Writes a text file (an export) into the working directory.
    pub fn save_text(name: &str, text: &str, _mime: &str) -> Result<String, String> {
        std::fs::write(name, text).map_err(|e| e.to_string())?;
        Ok(name.to_string())
    }

    pub fn save_png(name: &str, image: &egui::ColorImage) -> Result<String, String> {
        let [w, h] = image.size;
        let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
        let buffer = image::RgbaImage::from_raw(w as u32, h as u32, bytes).ok_or("bad image size")?;
        buffer.save(name).map_err(|e| e.to_string())?;
        Ok(name.to_string())
    }
}

#[cfg(target_arch = "wasm32")]
mod imp {
    use std::cell::{Cell, RefCell};

    use wasm_bindgen::JsCast as _;

    thread_local! {
        static STATE: RefCell<String> = const { RefCell::new(String::new()) };
        /// Whether anyone has asked for the state: until then no frame pays for the JSON.
        static WANTED: Cell<bool> = const { Cell::new(false) };
        /// To ask for a frame when the hook is first called (a paused app draws none by itself).
        static CONTEXT: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
        static FIRST_FRAME: Cell<bool> = const { Cell::new(true) };
    }

    /// Keeps the state for the test hook; `state` is called only once somebody has asked.
    pub fn publish_state(ctx: &egui::Context, state: impl FnOnce() -> String) {
        if FIRST_FRAME.replace(false) {
            CONTEXT.with(|c| *c.borrow_mut() = Some(ctx.clone()));
            if let Some(window) = web_sys::window() {
                // When the first frame was produced, for the page-load budget test.
                let now = window.performance().map_or(0.0, |p| p.now());
                let _ = js_sys::Reflect::set(&window, &"lagrangeLabFirstFrameMs".into(), &now.into());
            }
        }
        if WANTED.get() {
            let json = state();
            STATE.with(|s| *s.borrow_mut() = json);
        }
    }

    /// The latest state as JSON, for `window.lagrangeLab.state()`; empty until a frame has been
    /// drawn since the first call.
    pub fn state_json() -> String {
        if !WANTED.replace(true) {
            CONTEXT.with(|c| {
                if let Some(ctx) = c.borrow().as_ref() {
                    ctx.request_repaint();
                }
            });
        }
        STATE.with(|s| s.borrow().clone())
    }

    /// The page's own address without its query (`https://host/path/`).
    pub fn page_address() -> Option<String> {
        let location = web_sys::window()?.location();
        Some(format!("{}{}", location.origin().ok()?, location.pathname().ok()?))
    }

    /// Downloads a text file (an export) through a data URL.
    pub fn save_text(name: &str, text: &str, mime: &str) -> Result<String, String> {
        let js = |e: wasm_bindgen::JsValue| format!("{e:?}");
        let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
        let a: web_sys::HtmlAnchorElement =
            document.create_element("a").map_err(js)?.dyn_into().map_err(|_| "no anchor")?;
        a.set_href(&format!("data:{mime};charset=utf-8,{}", super::percent_encode(text)));
        a.set_download(name);
        a.click();
        Ok(format!("{name} (download)"))
    }

    pub fn save_png(name: &str, image: &egui::ColorImage) -> Result<String, String> {
        let js = |e: wasm_bindgen::JsValue| format!("{e:?}");
        let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
        let canvas: web_sys::HtmlCanvasElement =
            document.create_element("canvas").map_err(js)?.dyn_into().map_err(|_| "no canvas")?;
        let [w, h] = image.size;
        canvas.set_width(w as u32);
        canvas.set_height(h as u32);
        let ctx: web_sys::CanvasRenderingContext2d = canvas
            .get_context("2d")
            .map_err(js)?
            .ok_or("no 2d context")?
            .dyn_into()
            .map_err(|_| "no 2d context")?;
        let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
        let data = web_sys::ImageData::new_with_u8_clamped_array_and_sh(
            wasm_bindgen::Clamped(&bytes),
            w as u32,
            h as u32,
        )
        .map_err(js)?;
        ctx.put_image_data(&data, 0.0, 0.0).map_err(js)?;
        let url = canvas.to_data_url_with_type("image/png").map_err(js)?;
        let a: web_sys::HtmlAnchorElement =
            document.create_element("a").map_err(js)?.dyn_into().map_err(|_| "no anchor")?;
        a.set_href(&url);
        a.set_download(name);
        a.click();
        Ok(format!("{name} (download)"))
    }
}

pub use imp::*;
