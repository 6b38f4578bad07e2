//! Where the shader text comes from and where Save writes it. The app only sees this
//! boundary, so the same app runs natively (a watched file) and on the web (no file system).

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

#[cfg(not(target_arch = "wasm32"))]
pub use file::{backup_path, FileSource};

#[cfg(not(target_arch = "wasm32"))]
mod file {
    //! The native source: a shader file watched with notify, saved atomically.

    use super::{ShaderSource, SourceEvent, Waker};
    use notify::event::{AccessKind, AccessMode};
    use notify::{EventKind, RecursiveMode, Watcher};
    use std::path::{Path, PathBuf};
    use std::sync::mpsc;
    use std::time::{Duration, Instant};

    /// After a burst of file events, the file is read once more this long after the last
    /// one. The first event of a burst is read at once (no delay on a single save); this
    /// trailing read catches the end of a write that arrived in pieces.
    const SETTLE: Duration = Duration::from_millis(40);

    enum Msg {
        Fs(notify::Result<notify::Event>),
        Save(String),
    }

    /// The previous version of `path` that Save keeps: `weave.wgsl` -> `weave.wgsl.bak`.
    pub fn backup_path(path: &Path) -> PathBuf {
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".bak");
        path.with_file_name(name)
    }

    /// Watches one file. Its directory is watched rather than the file, so editors that save
    /// by rename, a file deleted and re-created, and truncate-then-write all arrive as events
    /// for the same name.
    pub struct FileSource {
        path: PathBuf,
        to_worker: mpsc::Sender<Msg>,
        from_worker: mpsc::Receiver<SourceEvent>,
        // Dropping the watcher stops the events; it lives as long as the source.
        _watcher: notify::RecommendedWatcher,
    }

    impl FileSource {
        /// Starts watching `path`; its current text arrives as the first `Changed` (or
        /// `Unavailable`). `waker` is called whenever events are ready.
        pub fn new(path: &Path, waker: Waker) -> Result<FileSource, String> {
            let path = std::path::absolute(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let dir = path
                .parent()
                .filter(|d| d.is_dir())
                .ok_or_else(|| format!("{}: its folder does not exist", path.display()))?
                .to_path_buf();
            let (to_worker, inbox) = mpsc::channel();
            let fs_tx = to_worker.clone();
            let mut watcher = notify::recommended_watcher(move |e| {
                let _ = fs_tx.send(Msg::Fs(e));
            })
            .map_err(|e| format!("cannot watch {}: {e}", dir.display()))?;
            watcher
                .watch(&dir, RecursiveMode::NonRecursive)
                .map_err(|e| format!("cannot watch {}: {e}", dir.display()))?;
            let (outbox, from_worker) = mpsc::channel();
            let worker = Worker {
                path: path.clone(),
                last: None,
                missing_reported: false,
                outbox,
                waker,
            };
            std::thread::Builder::new()
                .name("punos-shader-watch".into())
                .spawn(move || worker.run(inbox))
                .map_err(|e| format!("cannot start the watcher thread: {e}"))?;
            Ok(FileSource {
                path,
                to_worker,
                from_worker,
                _watcher: watcher,
            })
        }

        pub fn path(&self) -> &Path {
            &self.path
        }
    }

    impl ShaderSource for FileSource {
        fn poll(&mut self) -> Vec<SourceEvent> {
            self.from_worker.try_iter().collect()
        }

        fn save(&mut self, text: &str) {
            if self.to_worker.send(Msg::Save(text.to_string())).is_err() {
                // The worker only stops when it panicked; say so instead of losing the save.
                let e = "the watcher thread stopped; the shader was not saved";
                let (tx, rx) = mpsc::channel();
                let _ = tx.send(SourceEvent::SaveFailed(e.into()));
                self.from_worker = rx;
            }
        }

        fn label(&self) -> String {
            self.path.display().to_string()
        }
    }

    struct Worker {
        path: PathBuf,
        /// The text last reported or saved: a read that finds it again reports nothing.
        last: Option<String>,
        missing_reported: bool,
        outbox: mpsc::Sender<SourceEvent>,
        waker: Waker,
    }

    /// What one read found.
    enum Read {
        Text(String),
        /// Empty or cut inside a UTF-8 sequence: most likely a write in progress.
        Incomplete(String),
        Missing,
        Failed(String),
    }

    impl Worker {
        fn run(mut self, inbox: mpsc::Receiver<Msg>) {
            self.check(true);
            let mut reread_at: Option<Instant> = None;
            loop {
                let msg = match reread_at {
                    None => inbox
                        .recv()
                        .map_err(|_| mpsc::RecvTimeoutError::Disconnected),
                    Some(at) => inbox.recv_timeout(at.saturating_duration_since(Instant::now())),
                };
                match msg {
                    Ok(Msg::Fs(Ok(event))) => {
                        if self.concerns_us(&event) {
                            self.check(false);
                            reread_at = Some(Instant::now() + SETTLE);
                        }
                    }
                    Ok(Msg::Fs(Err(e))) => self.send(SourceEvent::Unavailable(format!(
                        "watching {}: {e}",
                        self.path.display()
                    ))),
                    Ok(Msg::Save(text)) => self.save(text),
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        reread_at = None;
                        self.check(true);
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => return,
                }
            }
        }

        fn send(&self, event: SourceEvent) {
            if self.outbox.send(event).is_ok() {
                (self.waker)();
            }
        }

        fn concerns_us(&self, event: &notify::Event) -> bool {
            // Opening and reading the file (our own reads included) change nothing.
            let mutating = match event.kind {
                EventKind::Access(AccessKind::Close(AccessMode::Write)) => true,
                EventKind::Access(_) => false,
                _ => true,
            };
            mutating
                && event
                    .paths
                    .iter()
                    .any(|p| p.file_name() == self.path.file_name())
        }

        fn read(&self) -> Read {
            // Look before reading: a pipe would block the read forever, a huge file would
            // fill memory only to be refused.
            match std::fs::metadata(&self.path) {
                Ok(m) if !m.is_file() => {
                    return Read::Failed(
                        "is not a regular file (a folder, a pipe or a device); waiting for the shader to come back".into(),
                    )
                }
                Ok(m) if m.len() > crate::shader::MAX_SOURCE_BYTES as u64 => {
                    return Read::Failed(format!(
                        "is {:.1} MB; punos reads shaders up to {} KiB (the last good shader keeps drawing)",
                        m.len() as f64 / 1e6,
                        crate::shader::MAX_SOURCE_BYTES / 1024
                    ))
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Read::Missing,
                _ => {}
            }
            match std::fs::read(&self.path) {
                Ok(bytes) if bytes.is_empty() => Read::Incomplete("the file is empty".into()),
                Ok(bytes) => match String::from_utf8(bytes) {
                    Ok(text) => Read::Text(text),
                    Err(e) => Read::Incomplete(format!(
                        "the file is not valid UTF-8 (byte {})",
                        e.utf8_error().valid_up_to()
                    )),
                },
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Read::Missing,
                Err(e) => Read::Failed(e.to_string()),
            }
        }

        /// Reads the file and reports what changed. `settled`: no write is expected to be
        /// in progress, so an empty or broken file is reported rather than waited out.
        fn check(&mut self, settled: bool) {
            let shown = self.path.display();
            match self.read() {
                Read::Text(text) => {
                    self.missing_reported = false;
                    if self.last.as_ref() != Some(&text) {
                        self.last = Some(text.clone());
                        self.send(SourceEvent::Changed(text));
                    }
                }
                Read::Incomplete(why) => {
                    if settled {
                        self.send(SourceEvent::Unavailable(format!("{shown}: {why}")));
                    }
                }
                Read::Missing => {
                    if !self.missing_reported {
                        self.missing_reported = true;
                        self.send(SourceEvent::Unavailable(format!(
                            "{shown} is gone; the last good shader keeps drawing until it is back"
                        )));
                    }
                }
                Read::Failed(e) => self.send(SourceEvent::Unavailable(format!("{shown}: {e}"))),
            }
        }

        fn save(&mut self, text: String) {
            match save_atomic(&self.path, &text) {
                Ok(()) => {
                    // The rename fires watcher events; this makes them find nothing new.
                    self.last = Some(text);
                    self.missing_reported = false;
                    self.send(SourceEvent::Saved);
                }
                Err(e) => self.send(SourceEvent::SaveFailed(format!(
                    "saving {}: {e}",
                    self.path.display()
                ))),
            }
        }
    }

    /// Writes `text` to a temporary file beside `path`, keeps the current file as
    /// [`backup_path`], then renames the new one into place: a reader sees the old file or
    /// the new one, never half of one.
    fn save_atomic(path: &Path, text: &str) -> std::io::Result<()> {
        use std::io::Write;
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(path.file_name().unwrap_or_default());
        tmp_name.push(format!(".{}.tmp", std::process::id()));
        let tmp = path.with_file_name(tmp_name);
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            f.sync_all()?;
            if path.exists() {
                std::fs::copy(path, backup_path(path))?;
            }
            std::fs::rename(&tmp, path)
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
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
        assert!(err.unwrap().contains("does not exist"));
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
