//! The web side of the app: what the page hands the user as downloads (screenshots, baked
//! maps), the screenshot's read-back, which a browser cannot wait for, and the editor's
//! unsaved edits, kept across a reload of the page and warned of before it closes.

use super::PunosApp;
use crate::gpu::PendingImage;
use crate::scene_file::{self, ShotMetadata};

/// A screenshot on its way back from the GPU, with its scene.
pub struct PendingShot {
    image: PendingImage,
    meta: ShotMetadata,
}

impl PunosApp {
    /// Starts the screenshot; [`PunosApp::step_screenshot`] downloads it once it is back.
    pub(super) fn start_screenshot(&mut self, meta: ShotMetadata) {
        let Some(v) = &mut self.viewport else {
            return;
        };
        match v.renderer.start_image(&self.scene, meta.width, meta.height) {
            Ok(image) => {
                self.pending_shot = Some(PendingShot { image, meta });
                self.ctx.request_repaint();
            }
            Err(e) => self.note(format!("screenshot failed: {e}")),
        }
    }

    /// Takes the screenshot under way once the GPU has it back, and offers it as a PNG.
    pub(super) fn step_screenshot(&mut self) {
        let (Some(shot), Some(v)) = (&self.pending_shot, &self.viewport) else {
            return;
        };
        let Some(result) = shot.image.poll(&v.renderer, false) else {
            self.ctx.request_repaint();
            return;
        };
        let meta = self.pending_shot.take().expect("checked above").meta;
        let note = result
            .map_err(|e| e.to_string())
            .and_then(|image| scene_file::encode_png(&image, &meta).map_err(|e| e.to_string()))
            .and_then(|png| {
                let name = format!("punos-{}.png", js_sys::Date::now() as u64);
                download(&name, "image/png", &png).map(|()| name)
            });
        self.note(match note {
            Ok(name) => format!("screenshot {}x{}: {name}", meta.width, meta.height),
            Err(e) => format!("screenshot failed: {e}"),
        });
    }
}

/// Where the page keeps the editor's unsaved edits (`localStorage`): the text they were
/// made on and the edited text, as JSON.
const UNSAVED_KEY: &str = "punos.unsaved-edits";

#[derive(serde::Serialize, serde::Deserialize)]
struct Unsaved {
    base: String,
    text: String,
}

/// What the page keeps of the editor between visits, and whether closing it loses edits.
pub struct PageKeeping {
    /// The text last written to storage (none: nothing stored).
    stored: Option<String>,
    /// Whether the initial text has come, so the last visit's edits were offered.
    restored: bool,
    /// Read by the page's `beforeunload` listener.
    dirty: std::rc::Rc<std::cell::Cell<bool>>,
}

fn storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok()?
}

impl PageKeeping {
    /// Registers the listener that asks before the page closes over unsaved edits.
    pub fn new() -> PageKeeping {
        use wasm_bindgen::JsCast;
        let dirty = std::rc::Rc::new(std::cell::Cell::new(false));
        if let Some(window) = web_sys::window() {
            let flag = dirty.clone();
            let ask = wasm_bindgen::closure::Closure::<dyn FnMut(web_sys::BeforeUnloadEvent)>::new(
                move |e: web_sys::BeforeUnloadEvent| {
                    if flag.get() {
                        e.prevent_default();
                        e.set_return_value("the editor has unsaved edits");
                    }
                },
            );
            let _ = window
                .add_event_listener_with_callback("beforeunload", ask.as_ref().unchecked_ref());
            // The listener lives as long as the page.
            ask.forget();
        }
        PageKeeping {
            stored: None,
            restored: false,
            dirty,
        }
    }
}

impl PunosApp {
    /// Once the source's first text is in the editor, the edits left unsaved on the last
    /// visit come back as unsaved edits, over the text they were made on (where the file has
    /// changed since, as a conflict the editor shows); then, every frame, the storage
    /// follows the editor.
    pub(super) fn keep_unsaved(&mut self) {
        if !self.page.restored {
            if self.editor.disk.is_empty() {
                return;
            }
            self.page.restored = true;
            let kept = storage()
                .and_then(|s| s.get_item(UNSAVED_KEY).ok().flatten())
                .and_then(|json| serde_json::from_str::<Unsaved>(&json).ok());
            let kept = kept.filter(|k| k.text != self.editor.disk);
            if kept.is_none() {
                // Nothing left unsaved (or saved since): nothing to keep for a later visit.
                if let Some(storage) = storage() {
                    let _ = storage.remove_item(UNSAVED_KEY);
                }
            }
            if let Some(kept) = kept {
                let disk = std::mem::take(&mut self.editor.disk);
                if kept.base != disk {
                    self.editor.conflict = Some(disk.clone());
                }
                self.editor.disk = kept.base;
                self.editor.text = kept.text.clone();
                self.show_editor = true;
                self.apply_text(&kept.text, crate::source::reload::Origin::Editor);
                self.note("the editor has the edits left unsaved on your last visit");
            }
        }
        let dirty = self.editor.dirty();
        self.page.dirty.set(dirty);
        let Some(storage) = storage() else {
            return;
        };
        if !dirty {
            if self.page.stored.take().is_some() {
                let _ = storage.remove_item(UNSAVED_KEY);
            }
            return;
        }
        if self.page.stored.as_deref() != Some(self.editor.text.as_str()) {
            let kept = Unsaved {
                base: self.editor.disk.clone(),
                text: self.editor.text.clone(),
            };
            let json = serde_json::to_string(&kept).expect("serialises");
            if storage.set_item(UNSAVED_KEY, &json).is_ok() {
                self.page.stored = Some(kept.text);
            }
        }
    }
}

/// Offers `bytes` to the user as a download named `name` (a Blob behind a clicked link).
pub fn download(name: &str, mime: &str, bytes: &[u8]) -> Result<(), String> {
    use wasm_bindgen::JsCast;
    let why = |e: wasm_bindgen::JsValue| format!("{e:?}");
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob =
        web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(why)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(why)?;
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?;
    let link: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(why)?
        .dyn_into()
        .map_err(|_| "not an anchor".to_string())?;
    link.set_href(&url);
    link.set_download(name);
    link.click();
    web_sys::Url::revoke_object_url(&url).map_err(why)
}
