//! The web page's entry point (wasm32 only). `web/index.html` loads the module that
//! `scripts/web.sh` builds, makes a [`WebHandle`] and starts it on its canvas: the same
//! [`WorkbenchApp`] as the desktop, run by `eframe::WebRunner`. The page's URL query chooses
//! what opens ([`crate::Launch`]: `?task=pick&tab=pip`), settings persist in the browser's local
//! storage (eframe's storage), and [`WebHandle::status`] is the page's `crispStatus()` hook.

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use crate::{AppState, Launch, WorkbenchApp};

/// The workbench on one canvas of a page.
#[wasm_bindgen]
pub struct WebHandle {
    runner: eframe::WebRunner,
    /// How long [`crisp_learn::warm::warm_up`] took in [`WebHandle::start`], ms.
    warm_up_ms: std::cell::Cell<f32>,
}

#[wasm_bindgen]
impl WebHandle {
    /// A handle, with eframe's panic handler installed and logs going to the browser console.
    #[wasm_bindgen(constructor)]
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        // Set once per page; a second handle finds it set.
        let _already_set = eframe::WebLogger::init(log::LevelFilter::Info);
        Self { runner: eframe::WebRunner::new(), warm_up_ms: std::cell::Cell::new(0.0) }
    }

    /// Starts the workbench on `canvas`, opening what the page's URL query names. A bad query
    /// key is an error in the status bar; the keys that parsed still open.
    ///
    /// First, while the page loads and before any frame, it runs the learners' warm-up
    /// ([`crisp_learn::warm::warm_up`]), so that the browser's compiling of the gradient
    /// updates' code does not land in a training slice.
    pub async fn start(&self, canvas: web_sys::HtmlCanvasElement) -> Result<(), JsValue> {
        let t0 = web_time::Instant::now();
        if let Err(e) = crisp_learn::warm::warm_up(&crisp_learn::train_device()) {
            log::warn!("the learners' warm-up: {e}");
        }
        self.warm_up_ms.set(1e3 * t0.elapsed().as_secs_f32());
        log::info!("the learners' warm-up took {:.1} ms", self.warm_up_ms.get());
        let query = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
        let (launch, errors) = Launch::from_query(&query);
        let options = eframe::WebOptions::default();
        self.runner
            .start(
                canvas,
                options,
                Box::new(move |cc| {
                    let mut app = if launch.reset { WorkbenchApp::with_state(AppState::default()) } else { WorkbenchApp::new(cc) };
                    for e in errors {
                        app.notify(format!("URL: {e}"), true);
                    }
                    if let Err(e) = launch.apply(&mut app) {
                        app.notify(e, true);
                    }
                    Ok(Box::new(app))
                }),
            )
            .await
    }

    /// The workbench's state as JSON ([`crate::status::WorkbenchStatus`]); after a panic,
    /// `{"panic": message}`.
    pub fn status(&self) -> String {
        if let Some(summary) = self.runner.panic_summary() {
            return serde_json::json!({ "panic": summary.message() }).to_string();
        }
        match self.runner.app_mut::<WorkbenchApp>() {
            Some(app) => app.status_json(),
            None => serde_json::json!({ "starting": true }).to_string(),
        }
    }

    /// How long the learners' warm-up took while the page loaded, ms.
    pub fn warm_up_ms(&self) -> f32 {
        self.warm_up_ms.get()
    }

    /// Downloads the Training tab's config as TOML, as *Export > Training config as TOML* does
    /// (the browser test checks downloads through it).
    pub fn export_config(&self) {
        if let Some(mut app) = self.runner.app_mut::<WorkbenchApp>() {
            app.export_config();
        }
    }

    /// Downloads a figure, as *Export > Figure for a paper* does: `panel` is `histograms` or
    /// `success`, `format` is `svg`, `pdf` or `png` (the browser test checks the download).
    pub fn export_figure(&self, panel: &str, format: &str) -> Result<(), JsValue> {
        let panel = match panel {
            "histograms" => crate::export::FigurePanel::Histograms,
            "success" => crate::export::FigurePanel::Success,
            other => return Err(JsValue::from_str(&format!("panel {other:?}: expected histograms or success"))),
        };
        let format: crisp_record::figure::Format = format.parse().map_err(|e: crisp_record::figure::FigureError| JsValue::from_str(&e.to_string()))?;
        if let Some(mut app) = self.runner.app_mut::<WorkbenchApp>() {
            app.export_data_figure(panel, format);
        }
        Ok(())
    }

    /// Whether the app has panicked (the page then shows the message).
    pub fn has_panicked(&self) -> bool {
        self.runner.has_panicked()
    }

    /// The panic's message, if there was one.
    pub fn panic_message(&self) -> Option<String> {
        self.runner.panic_summary().map(|s| s.message())
    }

    /// Shuts the workbench down and releases the canvas.
    pub fn destroy(&self) {
        self.runner.destroy();
    }
}

fn js_error(what: &str, e: &JsValue) -> String {
    format!("{what}: {}", e.as_string().unwrap_or_else(|| format!("{e:?}")))
}

/// Offers `bytes` as a download named `name`: a Blob behind an object URL, clicked through a
/// temporary link; the URL is released a minute later, once the browser has the file.
pub(crate) fn download(name: &str, bytes: &[u8]) -> Result<(), String> {
    let window = web_sys::window().ok_or("no browser window")?;
    let document = window.document().ok_or("no document")?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("application/octet-stream");
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(|e| js_error("a download's blob", &e))?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(|e| js_error("a download's URL", &e))?;
    let link: web_sys::HtmlAnchorElement = document.create_element("a").map_err(|e| js_error("a download link", &e))?.dyn_into().map_err(|_| "a download link is not an anchor")?;
    link.set_href(&url);
    link.set_download(name);
    link.style().set_property("display", "none").map_err(|e| js_error("a download link", &e))?;
    let body = document.body().ok_or("no document body")?;
    body.append_child(&link).map_err(|e| js_error("a download link", &e))?;
    link.click();
    link.remove();
    let revoke = Closure::once_into_js(move || {
        let _released = web_sys::Url::revoke_object_url(&url);
    });
    window.set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000).map_err(|e| js_error("releasing a download", &e))?;
    Ok(())
}
