//! Where the shader text comes from and where it is saved: the [`ShaderSource`] boundary the
//! app sees (so the same app runs natively on a watched file and on the web without a file
//! system), the one file watcher (the window's [`FileSource`] and `punos serve` both use it),
//! the one atomic save with a `.bak`, and the [`reload::Reload`] state machine.

pub mod reload;
#[cfg(not(target_arch = "wasm32"))]
mod save;
#[cfg(not(target_arch = "wasm32"))]
mod watch;

#[cfg(not(target_arch = "wasm32"))]
pub use save::{backup_path, save_atomic};
#[cfg(not(target_arch = "wasm32"))]
pub use watch::{FileSource, FileWatch, WatchError};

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

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};
    use std::sync::mpsc;
    use std::time::{Duration, Instant};

    struct Fixture {
        dir: PathBuf,
        path: PathBuf,
        source: FileSource,
        woken: mpsc::Receiver<()>,
    }

    fn fixture(name: &str, initial: Option<&str>) -> Fixture {
        let dir = std::env::temp_dir().join(format!("punos-source-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("weave.wgsl");
        if let Some(text) = initial {
            std::fs::write(&path, text).unwrap();
        }
        let (tx, woken) = mpsc::channel();
        let source = FileSource::new(
            &path,
            Box::new(move || {
                let _ = tx.send(());
            }),
        )
        .unwrap();
        Fixture {
            dir,
            path,
            source,
            woken,
        }
    }

    impl Fixture {
        /// Every event until `quiet` passes without one.
        fn events(&mut self, quiet: Duration) -> Vec<SourceEvent> {
            let mut out = Vec::new();
            let deadline = Instant::now() + Duration::from_secs(5);
            loop {
                out.extend(self.source.poll());
                if self.woken.recv_timeout(quiet).is_err() || Instant::now() > deadline {
                    out.extend(self.source.poll());
                    return out;
                }
            }
        }
        fn settle(&mut self) -> Vec<SourceEvent> {
            self.events(Duration::from_millis(300))
        }
    }

    impl Drop for Fixture {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }

    fn changed(text: &str) -> SourceEvent {
        SourceEvent::Changed(text.to_string())
    }

    #[test]
    fn editors_save_styles_each_arrive_once() {
        let mut f = fixture("styles", Some("v1"));
        assert_eq!(f.settle(), [changed("v1")]);
        // Truncate and write in two pieces, as some editors do.
        {
            use std::io::Write;
            let mut file = std::fs::File::create(&f.path).unwrap();
            file.write_all(b"v2 first half").unwrap();
            file.flush().unwrap();
            std::thread::sleep(Duration::from_millis(5));
            file.write_all(b", second half").unwrap();
        }
        let events = f.settle();
        assert_eq!(
            events.last(),
            Some(&changed("v2 first half, second half")),
            "{events:?}"
        );
        // Write a new file and rename it over the old one.
        let tmp = f.dir.join(".weave.wgsl.swp");
        std::fs::write(&tmp, "v3").unwrap();
        std::fs::rename(&tmp, &f.path).unwrap();
        assert_eq!(f.settle(), [changed("v3")]);
        // Delete, then re-create.
        std::fs::remove_file(&f.path).unwrap();
        let events = f.settle();
        assert!(
            matches!(events.as_slice(), [SourceEvent::Unavailable(m)] if m.contains("gone")),
            "{events:?}"
        );
        std::fs::write(&f.path, "v4").unwrap();
        assert_eq!(f.settle(), [changed("v4")]);
        // Other files in the folder are not ours.
        std::fs::write(f.dir.join("other.wgsl"), "x").unwrap();
        assert_eq!(f.settle(), []);
    }

    #[test]
    fn a_file_left_half_written_is_reported_and_then_picked_up() {
        let mut f = fixture("half", Some("v1"));
        f.settle();
        // Cut inside a UTF-8 sequence ("ä" is two bytes).
        std::fs::write(&f.path, &"fn ä()".as_bytes()[..4]).unwrap();
        let events = f.settle();
        assert!(
            matches!(events.as_slice(), [SourceEvent::Unavailable(m)] if m.contains("UTF-8")),
            "{events:?}"
        );
        std::fs::write(&f.path, "fn ä()").unwrap();
        assert_eq!(f.settle(), [changed("fn ä()")]);
    }

    #[test]
    fn save_is_atomic_keeps_a_backup_and_is_not_reloaded() {
        let mut f = fixture("save", Some("old"));
        f.settle();
        f.source.save("new");
        assert_eq!(f.settle(), [SourceEvent::Saved]);
        assert_eq!(std::fs::read_to_string(&f.path).unwrap(), "new");
        assert_eq!(
            std::fs::read_to_string(backup_path(&f.path)).unwrap(),
            "old"
        );
        let leftovers: Vec<_> = std::fs::read_dir(&f.dir)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        // A later outside edit still arrives.
        std::fs::write(&f.path, "outside").unwrap();
        assert_eq!(f.settle(), [changed("outside")]);
    }

    #[test]
    fn a_missing_file_or_folder_is_reported() {
        let mut f = fixture("missing", None);
        let events = f.settle();
        assert!(
            matches!(events.as_slice(), [SourceEvent::Unavailable(_)]),
            "{events:?}"
        );
        std::fs::write(&f.path, "now").unwrap();
        assert_eq!(f.settle(), [changed("now")]);
        let err = FileSource::new(Path::new("/no/such/dir/x.wgsl"), Box::new(|| ())).err();
        assert!(err.unwrap().to_string().contains("does not exist"));
    }

    #[test]
    fn a_save_into_a_read_only_place_fails_cleanly() {
        let mut f = fixture("readonly", Some("v1"));
        f.settle();
        // A directory where the file should be: rename onto it fails.
        std::fs::remove_file(&f.path).unwrap();
        std::fs::create_dir(&f.path).unwrap();
        f.settle();
        f.source.save("text");
        let events = f.settle();
        assert!(
            events
                .iter()
                .any(|e| matches!(e, SourceEvent::SaveFailed(m) if m.contains("saving"))),
            "{events:?}"
        );
    }
}
