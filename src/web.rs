//! The browser entry point: the same App as the native window, on the page's canvas.
//!
//! The shader comes from `punos serve` (GET `shader`, server-sent `events` when the file
//! changes, PUT with If-Match on save). A page served as plain static files has no such
//! routes; it then runs the built-in shader, without live reload or saving.
//!
//! The page's status bar shows the backend (also as `<html data-backend>`) and the state of
//! the shader, the mesh and what the frame is drawn with where the scene asks for what the
//! loaded pattern does not allow, so that people and tests can read them outside the canvas.

use crate::app::PunosApp;
use crate::source::{ShaderSource, SourceEvent};
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

#[wasm_bindgen(start)]
pub fn start() {
    eframe::WebLogger::init(log::LevelFilter::Info).ok();
    wasm_bindgen_futures::spawn_local(run());
}

fn document() -> Option<web_sys::Document> {
    web_sys::window()?.document()
}

fn set_text(id: &str, text: &str) {
    if let Some(e) = document().and_then(|d| d.get_element_by_id(id)) {
        e.set_text_content(Some(text));
    }
}

fn set_backend(tag: &str, text: &str) {
    if let Some(root) = document().and_then(|d| d.document_element()) {
        let _ = root.set_attribute("data-backend", tag);
    }
    set_text("backend", text);
}

fn set_attribute(id: &str, name: &str, value: &str) {
    if let Some(e) = document().and_then(|d| d.get_element_by_id(id)) {
        let _ = e.set_attribute(name, value);
    }
}

/// The App, with its shader state mirrored into the page's status bar (text in the canvas
/// is out of reach of screen readers, find-in-page and tests).
struct WebApp {
    app: PunosApp,
    status: String,
    mesh_status: String,
    /// What the frame is drawn with where the scene's effects give way (`Substitution`).
    drawn_status: String,
}

impl eframe::App for WebApp {
    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        self.app.logic(ctx, frame);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.app.ui(ui, frame);
        let errors = self.app.errors();
        let status = match errors.first() {
            None => format!(
                "shader ok ({} parameters)",
                self.app.shader().layout.fields.len()
            ),
            Some(first) => format!(
                "{} error(s), the last good shader is drawing: {first}",
                errors.len()
            ),
        };
        let scene = self.app.scene();
        let mesh_status = match (scene.mesh.builtin(), self.app.mesh_file()) {
            (Some(kind), _) => format!("mesh: {}", kind.name()),
            (None, Some(m)) => format!("mesh: {} ({} triangles)", m.name, m.triangle_count()),
            (None, None) => format!("mesh: {} (not loaded)", scene.mesh),
        };
        let mesh_status = match self.app.last_mesh_note() {
            Some(note) => format!("{mesh_status} · {note}"),
            None => mesh_status,
        };
        let drawn = self.app.substitutions();
        let drawn = if self.app.building_pipelines() {
            "building the program of these effects: the browser compiles it, holding the page \
             (seconds on a software GPU); the picture shown stands until it is done"
                .to_string()
        } else if drawn.is_empty() {
            "drawn as asked".to_string()
        } else {
            drawn.join("; ")
        };
        if drawn != self.drawn_status {
            set_text("drawn-status", &drawn);
            self.drawn_status = drawn;
        }
        if mesh_status != self.mesh_status {
            set_text("mesh-status", &mesh_status);
            self.mesh_status = mesh_status;
        }
        if status != self.status {
            set_text("shader-status", &status);
            if let Some(e) = document().and_then(|d| d.get_element_by_id("shader-status")) {
                e.set_class_name(if errors.is_empty() { "" } else { "error" });
            }
            self.status = status;
        }
    }
}

fn query() -> Option<web_sys::UrlSearchParams> {
    web_sys::window()
        .and_then(|w| w.location().search().ok())
        .and_then(|q| web_sys::UrlSearchParams::new_with_str(&q).ok())
}

/// `?backend=webgl` forces WebGL2, to try the fallback in a browser that has WebGPU;
/// `?backend=webgpu` (or none) lets the page take WebGPU where it can. Any other value is
/// said in the console, and the page goes on as without it.
fn forced_webgl() -> bool {
    let Some(asked) = query().and_then(|p| p.get("backend")) else {
        return false;
    };
    let is = |name: &str| asked.eq_ignore_ascii_case(name);
    if !(is("webgl") || is("webgl2") || is("webgpu")) {
        log::error!(
            "?backend={asked}: the page takes webgl (or webgl2) or webgpu; choosing as without it"
        );
    }
    is("webgl") || is("webgl2")
}

/// Reads each file chosen in `<input id="mesh-file">` into `inbox` (tests set the input's
/// files directly, as a user's choice does).
fn watch_mesh_picker(inbox: crate::app::mesh_files::Inbox, ctx: egui::Context) {
    let Some(input) = document()
        .and_then(|d| d.get_element_by_id("mesh-file"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
    else {
        return;
    };
    let target = input.clone();
    let on_change = Closure::<dyn FnMut()>::new(move || {
        let Some(file) = target.files().and_then(|f| f.get(0)) else {
            return;
        };
        target.set_value("");
        let (inbox, ctx) = (inbox.clone(), ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            match JsFuture::from(file.array_buffer()).await {
                Ok(buffer) => {
                    let bytes = js_sys::Uint8Array::new(&buffer).to_vec();
                    inbox.lock().expect("inbox").push((file.name(), bytes));
                }
                Err(e) => log::error!("{}: {e:?}", file.name()),
            }
            ctx.request_repaint();
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget();
}

/// `?effect=NAME=VALUE` (repeatable) opens the page with those effects, as `--effect` does on
/// the command line; a value the shader refuses is logged and left out.
fn start_effects(app: &mut PunosApp) {
    let Some(params) = query() else { return };
    let mut scene = app.scene().clone();
    for entry in params.get_all("effect").iter() {
        let Some(text) = entry.as_string() else {
            continue;
        };
        let Some((name, value)) = text.split_once('=') else {
            log::error!("?effect={text} is not NAME=VALUE");
            continue;
        };
        if let Err(e) = scene.set_text(&app.shader().layout, name.trim(), value.trim()) {
            log::error!("?effect={text}: {e}");
        }
    }
    if let Err(e) = app.set_scene(scene) {
        log::error!("?effect: {e}");
    }
}

async fn run() {
    let Some(canvas) = document()
        .and_then(|d| d.get_element_by_id("punos"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
    else {
        log::error!("the page has no <canvas id=\"punos\">");
        return;
    };
    let mut options = eframe::WebOptions::default();
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(setup) = &mut options.wgpu_options.wgpu_setup {
        if forced_webgl() {
            setup.instance_descriptor.backends = wgpu::Backends::GL;
        }
        let base = setup.device_descriptor.clone();
        setup.device_descriptor = std::sync::Arc::new(move |adapter| {
            let mut descriptor = base(adapter);
            // The prefilter's maps in full precision where the browser filters 32-bit floats.
            descriptor.required_features |= adapter.features() & wgpu::Features::FLOAT32_FILTERABLE;
            descriptor
        });
    }
    let started = eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(|cc| {
                if let Some(rs) = &cc.wgpu_render_state {
                    let info = rs.adapter.get_info();
                    let (tag, name) = match info.backend {
                        wgpu::Backend::BrowserWebGpu => ("webgpu", "WebGPU"),
                        wgpu::Backend::Gl => ("webgl2", "WebGL2"),
                        _ => ("other", "other"),
                    };
                    // A browser's WebGPU names no adapter (it would identify the machine).
                    match info.name.as_str() {
                        "" => log::info!("punos: rendering with {name}"),
                        adapter => log::info!("punos: rendering with {name} ({adapter})"),
                    }
                    set_backend(tag, name);
                }
                let source = WebSource::new(cc.egui_ctx.clone());
                let mut app = PunosApp::new(cc, Box::new(source));
                start_effects(&mut app);
                watch_mesh_picker(app.inbox(), cc.egui_ctx.clone());
                app.on_shown(|shown| {
                    let [x, y, w, h] = shown.viewport;
                    set_attribute("punos", "data-viewport", &format!("{x},{y},{w},{h}"));
                });
                Ok(Box::new(WebApp {
                    app,
                    status: String::new(),
                    mesh_status: String::new(),
                    drawn_status: String::new(),
                }))
            }),
        )
        .await;
    if let Err(e) = started {
        let message = e.as_string().unwrap_or_else(|| format!("{e:?}"));
        log::error!("punos could not start: {message}");
        set_backend("none", &format!("none ({message})"));
    }
}

/// Where the shader comes from, as far as the page knows yet.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Connecting,
    /// `punos serve` answers: live reload and saving.
    Served,
    /// Plain static files: the built-in shader only.
    Static,
}

struct State {
    mode: Mode,
    events: Vec<SourceEvent>,
    /// The ETag of the text last handed to the App (and the version saves are made from).
    etag: Option<String>,
    saving: bool,
    /// Whether the event stream is known to be down, so that it is reported once.
    lost: bool,
    file: String,
    /// The ETag of the library last handed to the App.
    library_etag: Option<String>,
    ctx: egui::Context,
    _events: Option<web_sys::EventSource>,
}

impl State {
    fn push(&mut self, event: SourceEvent) {
        self.events.push(event);
        self.ctx.request_repaint();
    }
}

/// The shader of `punos serve`, over HTTP.
pub struct WebSource {
    state: Rc<RefCell<State>>,
}

impl WebSource {
    pub fn new(ctx: egui::Context) -> WebSource {
        let state = Rc::new(RefCell::new(State {
            mode: Mode::Connecting,
            events: Vec::new(),
            etag: None,
            saving: false,
            lost: false,
            file: "shader".into(),
            library_etag: None,
            ctx,
            _events: None,
        }));
        wasm_bindgen_futures::spawn_local(connect(state.clone()));
        WebSource { state }
    }
}

impl ShaderSource for WebSource {
    fn poll(&mut self) -> Vec<SourceEvent> {
        std::mem::take(&mut self.state.borrow_mut().events)
    }

    fn save(&mut self, text: &str) {
        let mut state = self.state.borrow_mut();
        let refusal = match (state.mode, &state.etag) {
            (Mode::Static, _) => {
                Some("this page is served as plain files: saving needs `punos serve`")
            }
            (Mode::Connecting, _) | (_, None) => Some("not connected to `punos serve` yet"),
            _ if state.saving => Some("a save is still in progress"),
            _ => None,
        };
        if let Some(why) = refusal {
            state.push(SourceEvent::SaveFailed(why.into()));
            return;
        }
        state.saving = true;
        let etag = state.etag.clone().unwrap_or_default();
        drop(state);
        wasm_bindgen_futures::spawn_local(save(self.state.clone(), text.to_string(), etag));
    }

    fn label(&self) -> String {
        let state = self.state.borrow();
        // The App names diagnostics after the label it sees first, before the server has
        // answered: so that is the shader's plain name.
        match state.mode {
            Mode::Connecting => "weave.wgsl".into(),
            Mode::Served => format!("{} (punos serve: live reload, saves to disk)", state.file),
            Mode::Static => "weave.wgsl (built-in: static page, no live reload, no saving)".into(),
        }
    }
}

/// What went wrong talking to the browser or to `punos serve`.
#[derive(Debug, thiserror::Error)]
enum WebError {
    #[error("no window")]
    NoWindow,
    /// What the browser threw: a JavaScript value, which is neither `Send` nor a Rust
    /// error, so its message is what is kept.
    #[error("{0}")]
    Js(String),
    #[error("GET shader: {status} {body}")]
    GetShader { status: u16, body: String },
}

impl From<JsValue> for WebError {
    fn from(e: JsValue) -> WebError {
        WebError::Js(
            e.as_string()
                .or_else(|| {
                    e.dyn_ref::<js_sys::Error>()
                        .map(|e| String::from(e.message()))
                })
                .unwrap_or_else(|| format!("{e:?}")),
        )
    }
}

/// A same-origin request for `url`, never from the cache.
async fn fetch(
    method: &str,
    url: &str,
    headers: &[(&str, &str)],
    body: Option<&str>,
) -> Result<web_sys::Response, WebError> {
    let window = web_sys::window().ok_or(WebError::NoWindow)?;
    let init = web_sys::RequestInit::new();
    init.set_method(method);
    init.set_cache(web_sys::RequestCache::NoStore);
    let h = web_sys::Headers::new()?;
    for (name, value) in headers {
        h.set(name, value)?;
    }
    init.set_headers(&h);
    if let Some(body) = body {
        init.set_body(&JsValue::from_str(body));
    }
    let response = JsFuture::from(window.fetch_with_str_and_init(url, &init)).await?;
    Ok(response.dyn_into()?)
}

async fn response_text(response: &web_sys::Response) -> Result<String, WebError> {
    let text = JsFuture::from(response.text()?).await?;
    Ok(text.as_string().unwrap_or_default())
}

/// The shader text, its ETag and file name, if `punos serve` answers `shader`.
async fn get_shader() -> Result<(String, String, String), WebError> {
    let response = fetch("GET", "shader", &[], None).await?;
    let etag = response.headers().get("etag").ok().flatten();
    let file = response
        .headers()
        .get("x-punos-file")
        .ok()
        .flatten()
        .unwrap_or_else(|| "shader".into());
    let plain = response
        .headers()
        .get("content-type")
        .ok()
        .flatten()
        .is_some_and(|t| t.starts_with("text/plain"));
    match etag {
        Some(etag) if response.ok() && plain => Ok((response_text(&response).await?, etag, file)),
        _ => Err(WebError::GetShader {
            status: response.status(),
            body: response_text(&response)
                .await
                .unwrap_or_default()
                .trim()
                .to_string(),
        }),
    }
}

/// The renderer's library files `punos serve` was started with (none: the page keeps the
/// library built into it), each by its name.
async fn get_library() -> Result<Vec<crate::shader::SourceFile>, WebError> {
    let names = response_text(&fetch("GET", "library", &[], None).await?).await?;
    let mut files = Vec::new();
    for (i, name) in names.lines().enumerate() {
        let response = fetch("GET", &format!("library/{i}"), &[], None).await?;
        if !response.ok() {
            return Err(WebError::GetShader {
                status: response.status(),
                body: response_text(&response).await?.trim().to_string(),
            });
        }
        files.push(crate::shader::SourceFile {
            name: name.to_string(),
            text: response_text(&response).await?,
        });
    }
    Ok(files)
}

/// Fetches the library and hands it to the App (which recompiles where it changed).
async fn reload_library(state: &Rc<RefCell<State>>) {
    match get_library().await {
        Ok(files) if !files.is_empty() => state.borrow_mut().push(SourceEvent::Library(files)),
        Ok(_) => {}
        Err(e) => log::warn!("the library did not load ({e}); the built-in one draws"),
    }
}

/// Fetches the shader and hands it to the App unless it is the version it already has.
async fn reload(state: &Rc<RefCell<State>>) {
    match get_shader().await {
        Ok((text, etag, _)) => {
            let mut s = state.borrow_mut();
            if s.etag.as_deref() != Some(etag.as_str()) {
                s.etag = Some(etag);
                s.push(SourceEvent::Changed(text));
            }
        }
        Err(e) => state
            .borrow_mut()
            .push(SourceEvent::Unavailable(e.to_string())),
    }
}

async fn connect(state: Rc<RefCell<State>>) {
    let (text, etag, file) = match get_shader().await {
        Ok(found) => found,
        Err(e) => {
            log::info!("no punos serve behind this page ({e}): running the built-in shader");
            let mut s = state.borrow_mut();
            s.mode = Mode::Static;
            set_text(
                "source",
                "built-in shader (static page: no live reload, no saving)",
            );
            s.push(SourceEvent::Changed(crate::DEFAULT_SHADER.to_string()));
            return;
        }
    };
    {
        let mut s = state.borrow_mut();
        s.mode = Mode::Served;
        s.etag = Some(etag);
        set_text("source", &format!("shader: {file} (live from punos serve)"));
        s.file = file;
        s.push(SourceEvent::Changed(text));
    }
    if let Err(e) = listen(&state) {
        state
            .borrow_mut()
            .push(SourceEvent::Unavailable(format!("no live reload: {e}")));
    }
}

/// Subscribes to the server's change events; each carries the ETag of the text on disk.
fn listen(state: &Rc<RefCell<State>>) -> Result<(), WebError> {
    let events = web_sys::EventSource::new("events")?;
    let on_version = {
        let state = state.clone();
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            let announced = e.data().as_string().unwrap_or_default();
            let stale = {
                let mut s = state.borrow_mut();
                s.lost = false;
                !s.saving && s.etag.as_deref() != Some(announced.as_str())
            };
            if stale {
                let state = state.clone();
                wasm_bindgen_futures::spawn_local(async move { reload(&state).await });
            }
        })
    };
    let on_library = {
        let state = state.clone();
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            let announced = e.data().as_string().unwrap_or_default();
            let stale = {
                let mut s = state.borrow_mut();
                let stale = s.library_etag.as_deref() != Some(announced.as_str());
                s.library_etag = Some(announced);
                stale
            };
            if stale {
                let state = state.clone();
                wasm_bindgen_futures::spawn_local(async move { reload_library(&state).await });
            }
        })
    };
    let on_unavailable = {
        let state = state.clone();
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            let why = e.data().as_string().unwrap_or_default();
            state.borrow_mut().push(SourceEvent::Unavailable(why));
        })
    };
    let on_error = {
        let state = state.clone();
        Closure::<dyn FnMut(web_sys::Event)>::new(move |_: web_sys::Event| {
            // The browser reconnects by itself; the first event after that is the version
            // on disk, which reloads if it changed meanwhile.
            let mut s = state.borrow_mut();
            if !s.lost {
                s.lost = true;
                s.push(SourceEvent::Unavailable(
                    "lost the connection to punos serve; reconnecting".into(),
                ));
            }
        })
    };
    let listen = |name: &str, f: &js_sys::Function| {
        events
            .add_event_listener_with_callback(name, f)
            .map_err(WebError::from)
    };
    listen("shader", on_version.as_ref().unchecked_ref())?;
    listen("library", on_library.as_ref().unchecked_ref())?;
    listen("unavailable", on_unavailable.as_ref().unchecked_ref())?;
    listen("error", on_error.as_ref().unchecked_ref())?;
    // The listeners live as long as the page.
    on_version.forget();
    on_library.forget();
    on_unavailable.forget();
    on_error.forget();
    state.borrow_mut()._events = Some(events);
    Ok(())
}

async fn save(state: Rc<RefCell<State>>, text: String, etag: String) {
    let result = fetch(
        "PUT",
        "shader",
        &[
            ("If-Match", etag.as_str()),
            ("Content-Type", "text/plain; charset=utf-8"),
        ],
        Some(&text),
    )
    .await;
    let event = match result {
        Ok(response) if response.ok() => {
            let new_tag = response.headers().get("etag").ok().flatten();
            state.borrow_mut().etag = new_tag;
            SourceEvent::Saved
        }
        Ok(response) => {
            let body = response_text(&response).await.unwrap_or_default();
            SourceEvent::SaveFailed(match response.status() {
                412 => format!(
                    "not saved: the file changed on disk since it was loaded ({})",
                    body.trim()
                ),
                status => format!("not saved: {status} {}", body.trim()),
            })
        }
        Err(e) => SourceEvent::SaveFailed(format!("not saved: {e}")),
    };
    let mut s = state.borrow_mut();
    s.saving = false;
    s.push(event);
}
