//! Where the shader text comes from and where it is saved: the [`ShaderSource`] boundary the
//! app sees (so the same app runs natively on a watched file and on the web without a file
//! system), the window's [`FileSource`] and the [`reload::Reload`] state machine. The file
//! watcher and the atomic save under `FileSource` are `punos_files`'s (`punos serve` uses
//! the same ones).

#[cfg(not(target_arch = "wasm32"))]
mod file;
pub mod reload;

#[cfg(not(target_arch = "wasm32"))]
pub use file::FileSource;

use std::sync::{Arc, Mutex};

/// What a source reports; `poll` hands them over in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SourceEvent {
    /// New shader text (the first one is the initial text).
    Changed(String),
    /// The text given to `save` is stored.
    Saved,
    /// `save` failed; the reason is for the user.
    SaveFailed(String),
    /// The source cannot be read right now (file removed, unreadable); the last text stays.
    Unavailable(String),
    /// The renderer's library as it now stands (the files beside the weave file, read-only):
    /// the first one when the source starts, then after each change of one of them.
    Library(Vec<crate::shader::SourceFile>),
}

pub trait ShaderSource {
    /// Events since the last call; never blocks.
    fn poll(&mut self) -> Vec<SourceEvent>;
    /// Stores `text`; the result arrives later as `Saved` or `SaveFailed`. A source does not
    /// report its own save back as `Changed`.
    fn save(&mut self, text: &str);
    /// What the user sees as the shader's name (a path, "built-in").
    fn label(&self) -> String;
}

/// Called by a source when it has events, so an idle UI wakes up (`egui::Context::request_repaint`).
pub type Waker = Box<dyn Fn() + Send + Sync>;

/// A source fed from code: the web build (text from the page, saves handed back to it) and
/// tests. `MemorySource::new` returns the source and a handle that pushes events into it.
pub struct MemorySource {
    label: String,
    shared: Arc<Mutex<MemoryShared>>,
}

#[derive(Default)]
struct MemoryShared {
    events: Vec<SourceEvent>,
    saved: Vec<String>,
    waker: Option<Waker>,
}

/// The other end of a [`MemorySource`].
#[derive(Clone)]
pub struct MemoryHandle {
    shared: Arc<Mutex<MemoryShared>>,
}

impl MemorySource {
    /// A source whose first event is `initial`.
    pub fn new(label: &str, initial: &str) -> (MemorySource, MemoryHandle) {
        let shared = Arc::new(Mutex::new(MemoryShared {
            events: vec![SourceEvent::Changed(initial.to_string())],
            ..Default::default()
        }));
        (
            MemorySource {
                label: label.to_string(),
                shared: shared.clone(),
            },
            MemoryHandle { shared },
        )
    }
}

fn lock(shared: &Mutex<MemoryShared>) -> std::sync::MutexGuard<'_, MemoryShared> {
    shared.lock().unwrap_or_else(|p| p.into_inner())
}

impl MemoryHandle {
    /// Queues an event and wakes the UI.
    pub fn push(&self, event: SourceEvent) {
        let mut s = lock(&self.shared);
        s.events.push(event);
        if let Some(wake) = &s.waker {
            wake();
        }
    }

    /// Every text saved so far, oldest first.
    pub fn saved(&self) -> Vec<String> {
        lock(&self.shared).saved.clone()
    }

    pub fn set_waker(&self, waker: Waker) {
        lock(&self.shared).waker = Some(waker);
    }
}

impl ShaderSource for MemorySource {
    fn poll(&mut self) -> Vec<SourceEvent> {
        std::mem::take(&mut lock(&self.shared).events)
    }

    fn save(&mut self, text: &str) {
        let mut s = lock(&self.shared);
        s.saved.push(text.to_string());
        s.events.push(SourceEvent::Saved);
    }

    fn label(&self) -> String {
        self.label.clone()
    }
}
