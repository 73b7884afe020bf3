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
    /// The page's training task ([`WorkbenchApp::runs_tick`] every
    /// [`crate::platform::TRAINING_TASK_EVERY_MS`]): its timer and its closure, kept until
    /// [`WebHandle::destroy`].
    training: std::cell::RefCell<Option<(i32, Closure<dyn FnMut()>)>>,
}

#[wasm_bindgen]
impl WebHandle {
    /// A handle, with eframe's panic handler installed and logs going to the browser console.
    #[wasm_bindgen(constructor)]
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        // Set once per page; a second handle finds it set.
        let _already_set = eframe::WebLogger::init(log::LevelFilter::Info);
        Self { runner: eframe::WebRunner::new(), warm_up_ms: std::cell::Cell::new(0.0), training: std::cell::RefCell::new(None) }
    }

    /// Starts the workbench on `canvas`, opening what the page's URL query names. A bad query
    /// key is an error in the status bar; the keys that parsed still open.
    ///
    /// First, while the page loads and before any frame, it runs the learners' warm-up
    /// ([`crisp_learn::warm::warm_up`]), so that the browser's compiling of the gradient
    /// updates' code does not land in a training slice. It makes the canvas' WebGL2 context
    /// itself ([`prepare_context`]) before eframe asks for it, and once the app runs, it starts
    /// the page's training task: training runs in timer tasks of its own, not inside frames.
    pub async fn start(&self, canvas: web_sys::HtmlCanvasElement) -> Result<(), JsValue> {
        prepare_context(&canvas);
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
            .await?;
        self.start_training_task()
    }

    /// Starts the timer that runs [`WorkbenchApp::runs_tick`]: a training task every
    /// [`crate::platform::TRAINING_TASK_EVERY_MS`], each at most
    /// [`crate::platform::TRAINING_TASK_MS`] (and one slice) long. Between tasks the browser
    /// draws frames and handles input; a frame reads what the runs reported. A task that finds
    /// the app busy (or panicked) does nothing.
    fn start_training_task(&self) -> Result<(), JsValue> {
        let runner = self.runner.clone();
        let task = Closure::<dyn FnMut()>::new(move || {
            if let Some(mut app) = runner.app_mut::<WorkbenchApp>() {
                app.runs_tick();
            }
        });
        let window = web_sys::window().ok_or_else(|| JsValue::from_str("no browser window"))?;
        let id = window.set_interval_with_callback_and_timeout_and_arguments_0(task.as_ref().unchecked_ref(), crate::platform::TRAINING_TASK_EVERY_MS)?;
        *self.training.borrow_mut() = Some((id, task));
        Ok(())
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
        if let (Some((id, _task)), Some(window)) = (self.training.borrow_mut().take(), web_sys::window()) {
            window.clear_interval_with_handle(id);
        }
        self.runner.destroy();
    }
}

/// Makes `canvas`' WebGL2 context with multisampling and the depth buffer off, before eframe
/// asks for one (a canvas hands a second request the context it already has). egui smooths
/// its edges itself, and the web build draws no depth-tested geometry; the browser's default
/// context multisamples every pixel, which doubled the swap of each frame under Chromium's
/// software GL (SwiftShader: 129 ms median at 1280 x 800 with it, 62 without; our trace in
/// `docs/results/workbench.md`). Where WebGL2 is missing, eframe falls back as before.
fn prepare_context(canvas: &web_sys::HtmlCanvasElement) {
    let attributes = js_sys::Object::new();
    for key in ["antialias", "depth"] {
        let _set = js_sys::Reflect::set(&attributes, &JsValue::from_str(key), &JsValue::FALSE);
    }
    match canvas.get_context_with_context_options("webgl2", &attributes) {
        Ok(Some(_context)) => {}
        Ok(None) => log::info!("no WebGL2 context here: eframe chooses one"),
        Err(e) => log::warn!("{}", js_error("the canvas' WebGL2 context", &e)),
    }
}

/// The page's worker's demo job (`web/worker.js`; [`crate::platform::BackgroundJob::offloaded`]):
/// `count` demos of `task` by its expert with `seed`, by [`crisp_expert::generate`]'s rule
/// ([`crate::demos::InOrder`]), as the bytes of an `.npz` demo file. `progress` hears the count
/// of attempts after each. `seed` is a decimal string (a `u64` does not fit a JS number).
#[wasm_bindgen]
pub fn worker_generate_demos(task: &str, count: u32, seed: &str, progress: &js_sys::Function) -> Result<js_sys::Uint8Array, JsValue> {
    let kind: crisp_env::TaskKind = task.parse().map_err(|e| JsValue::from_str(&format!("task {task:?}: {e}")))?;
    let seed: u64 = seed.parse().map_err(|e| JsValue::from_str(&format!("seed {seed:?}: {e}")))?;
    let mut in_order = crate::demos::InOrder::new(kind, count as usize, seed);
    while !in_order.done() {
        in_order.attempt();
        let _ignored = progress.call1(&JsValue::NULL, &JsValue::from_f64(in_order.next as f64));
    }
    let bytes = in_order.take().to_npz_bytes().map_err(|e| JsValue::from_str(&format!("the demos of {task}: {e}")))?;
    Ok(js_sys::Uint8Array::from(bytes.as_slice()))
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
