//! The one file watcher: a shader file watched with notify, read once at the first event of a
//! burst and once more when the burst has settled. The window's [`FileSource`] and
//! `punos serve` both take their events from it.

use super::{save_atomic, ShaderSource, SourceEvent, Waker};
use notify::event::{AccessKind, AccessMode};
use notify::{EventKind, RecursiveMode, Watcher};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// After a burst of file events, the file is read once more this long after the last
/// one. The first event of a burst is read at once (no delay on a single save); this
/// trailing read catches the end of a write that arrived in pieces.
pub const SETTLE: Duration = Duration::from_millis(40);

#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error("{0}: {1}")]
    Path(PathBuf, std::io::Error),
    #[error("{0}: its folder does not exist")]
    NoFolder(PathBuf),
    #[error("cannot watch {0}: {1}")]
    Watch(PathBuf, notify::Error),
    #[error("cannot start the watcher thread: {0}")]
    Thread(std::io::Error),
}

enum Msg {
    Fs(notify::Result<notify::Event>),
    Save(String),
}

/// Watches one file and hands what it finds to `report`, on a thread of its own. Its
/// directory is watched rather than the file, so editors that save by rename, a file deleted
/// and re-created, and truncate-then-write all arrive as events for the same name. Dropping
/// it stops the watching.
pub struct FileWatch {
    path: PathBuf,
    to_worker: mpsc::Sender<Msg>,
    // Dropping the watcher stops the events; it lives as long as the watch.
    _watcher: notify::RecommendedWatcher,
}

impl FileWatch {
    /// Starts watching `path`; its current text arrives as the first `Changed` (or
    /// `Unavailable`).
    pub fn new(
        path: &Path,
        report: impl Fn(SourceEvent) + Send + 'static,
    ) -> Result<FileWatch, WatchError> {
        let path = std::path::absolute(path).map_err(|e| WatchError::Path(path.into(), e))?;
        let dir = path
            .parent()
            .filter(|d| d.is_dir())
            .ok_or_else(|| WatchError::NoFolder(path.clone()))?
            .to_path_buf();
        let (to_worker, inbox) = mpsc::channel();
        let fs_tx = to_worker.clone();
        let mut watcher = notify::recommended_watcher(move |e| {
            let _ = fs_tx.send(Msg::Fs(e));
        })
        .map_err(|e| WatchError::Watch(dir.clone(), e))?;
        watcher
            .watch(&dir, RecursiveMode::NonRecursive)
            .map_err(|e| WatchError::Watch(dir.clone(), e))?;
        let worker = Worker {
            path: path.clone(),
            last: None,
            missing_reported: false,
            report: Box::new(report),
        };
        std::thread::Builder::new()
            .name("punos-shader-watch".into())
            .spawn(move || worker.run(inbox))
            .map_err(WatchError::Thread)?;
        Ok(FileWatch {
            path,
            to_worker,
            _watcher: watcher,
        })
    }

    /// Saves `text` with [`save_atomic`] on the watcher's thread, reported as `Saved` or
    /// `SaveFailed`; the save itself is not reported back as `Changed`. False when the
    /// watcher's thread has stopped (it only does when it panicked).
    pub fn save(&self, text: &str) -> bool {
        self.to_worker.send(Msg::Save(text.to_string())).is_ok()
    }
}

/// The native source of the window: a [`FileWatch`] whose events wait for `poll`.
pub struct FileSource {
    watch: FileWatch,
    from_worker: mpsc::Receiver<SourceEvent>,
}

impl FileSource {
    /// Starts watching `path`; its current text arrives as the first `Changed` (or
    /// `Unavailable`). `waker` is called whenever events are ready.
    pub fn new(path: &Path, waker: Waker) -> Result<FileSource, WatchError> {
        let (outbox, from_worker) = mpsc::channel();
        let watch = FileWatch::new(path, move |event| {
            if outbox.send(event).is_ok() {
                waker();
            }
        })?;
        Ok(FileSource { watch, from_worker })
    }
}

impl ShaderSource for FileSource {
    fn poll(&mut self) -> Vec<SourceEvent> {
        self.from_worker.try_iter().collect()
    }

    fn save(&mut self, text: &str) {
        if !self.watch.save(text) {
            // Say so instead of losing the save.
            let e = "the watcher thread stopped; the shader was not saved";
            let (tx, rx) = mpsc::channel();
            let _ = tx.send(SourceEvent::SaveFailed(e.into()));
            self.from_worker = rx;
        }
    }

    fn label(&self) -> String {
        self.watch.path.display().to_string()
    }
}

struct Worker {
    path: PathBuf,
    /// The text last reported or saved: a read that finds it again reports nothing.
    last: Option<String>,
    missing_reported: bool,
    report: Box<dyn Fn(SourceEvent) + Send>,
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
                Ok(Msg::Fs(Err(e))) => {
                    self.unavailable(format!("watching {}: {e}", self.path.display()))
                }
                Ok(Msg::Save(text)) => self.save(text),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    reread_at = None;
                    self.check(true);
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// Reports that the file cannot be read; the next text read is reported even if it is
    /// the last one again (the reader of the events has been told it is gone).
    fn unavailable(&mut self, why: String) {
        self.last = None;
        (self.report)(SourceEvent::Unavailable(why));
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
        let shown = self.path.display().to_string();
        match self.read() {
            Read::Text(text) => {
                self.missing_reported = false;
                if self.last.as_ref() != Some(&text) {
                    self.last = Some(text.clone());
                    (self.report)(SourceEvent::Changed(text));
                }
            }
            Read::Incomplete(why) => {
                if settled {
                    self.unavailable(format!("{shown}: {why}"));
                }
            }
            Read::Missing => {
                if !self.missing_reported {
                    self.missing_reported = true;
                    self.unavailable(format!(
                        "{shown} is gone; the last good shader keeps drawing until it is back"
                    ));
                }
            }
            Read::Failed(e) => self.unavailable(format!("{shown}: {e}")),
        }
    }

    fn save(&mut self, text: String) {
        match save_atomic(&self.path, text.as_bytes()) {
            Ok(()) => {
                // The rename fires watcher events; this makes them find nothing new.
                self.last = Some(text);
                self.missing_reported = false;
                (self.report)(SourceEvent::Saved);
            }
            Err(e) => (self.report)(SourceEvent::SaveFailed(format!(
                "saving {}: {e}",
                self.path.display()
            ))),
        }
    }
}
