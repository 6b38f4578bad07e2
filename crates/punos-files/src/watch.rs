//! The one file watcher: a shader file watched with notify, read once at the first event of a
//! burst and once more when the burst has settled. The window's shader source, `punos serve`
//! and `punos bench reload` all take their events from it.

use crate::save_atomic;
use notify::event::{AccessKind, AccessMode};
use notify::{EventKind, RecursiveMode, Watcher};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// After a burst of file events, the file is read once more this long after the last
/// one. The first event of a burst is read at once (no delay on a single save); this
/// trailing read catches the end of a write that arrived in pieces.
pub const SETTLE: Duration = Duration::from_millis(40);

/// What a [`FileWatch`] reports, in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileEvent {
    /// New text of the file (the first one is its text when the watch starts).
    Changed(String),
    /// The text given to [`FileWatch::save`] is stored.
    Saved,
    /// The save failed; the reason is for the user.
    SaveFailed(String),
    /// The file cannot be read right now (removed, unreadable, too big); the reader keeps
    /// the last text.
    Unavailable(String),
}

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
        report: impl Fn(FileEvent) + Send + 'static,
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

    /// The watched file, as an absolute path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

struct Worker {
    path: PathBuf,
    /// The text last reported or saved: a read that finds it again reports nothing.
    last: Option<String>,
    missing_reported: bool,
    report: Box<dyn Fn(FileEvent) + Send>,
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
        (self.report)(FileEvent::Unavailable(why));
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
            Ok(m) if m.len() > crate::MAX_SOURCE_BYTES as u64 => {
                return Read::Failed(format!(
                    "is {:.1} MB; punos reads shaders up to {} KiB (the last good shader keeps drawing)",
                    m.len() as f64 / 1e6,
                    crate::MAX_SOURCE_BYTES / 1024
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
                    (self.report)(FileEvent::Changed(text));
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
                (self.report)(FileEvent::Saved);
            }
            Err(e) => (self.report)(FileEvent::SaveFailed(format!(
                "saving {}: {e}",
                self.path.display()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::save::backup_path;

    struct Fixture {
        dir: PathBuf,
        path: PathBuf,
        watch: FileWatch,
        events: mpsc::Receiver<FileEvent>,
    }

    fn fixture(name: &str, initial: Option<&str>) -> Fixture {
        let dir = std::env::temp_dir().join(format!("punos-watch-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("weave.wgsl");
        if let Some(text) = initial {
            std::fs::write(&path, text).unwrap();
        }
        let (tx, events) = mpsc::channel();
        let watch = FileWatch::new(&path, move |event| {
            let _ = tx.send(event);
        })
        .unwrap();
        Fixture {
            dir,
            path,
            watch,
            events,
        }
    }

    impl Fixture {
        /// Every event until `quiet` passes without one.
        fn events(&mut self, quiet: Duration) -> Vec<FileEvent> {
            let mut out = Vec::new();
            let deadline = Instant::now() + Duration::from_secs(5);
            while let Ok(event) = self.events.recv_timeout(quiet) {
                out.push(event);
                if Instant::now() > deadline {
                    break;
                }
            }
            out
        }
        fn settle(&mut self) -> Vec<FileEvent> {
            self.events(Duration::from_millis(300))
        }
    }

    impl Drop for Fixture {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }

    fn changed(text: &str) -> FileEvent {
        FileEvent::Changed(text.to_string())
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
            matches!(events.as_slice(), [FileEvent::Unavailable(m)] if m.contains("gone")),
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
            matches!(events.as_slice(), [FileEvent::Unavailable(m)] if m.contains("UTF-8")),
            "{events:?}"
        );
        std::fs::write(&f.path, "fn ä()").unwrap();
        assert_eq!(f.settle(), [changed("fn ä()")]);
    }

    #[test]
    fn save_is_atomic_keeps_a_backup_and_is_not_reloaded() {
        let mut f = fixture("save", Some("old"));
        f.settle();
        assert!(f.watch.save("new"));
        assert_eq!(f.settle(), [FileEvent::Saved]);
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
            matches!(events.as_slice(), [FileEvent::Unavailable(_)]),
            "{events:?}"
        );
        std::fs::write(&f.path, "now").unwrap();
        assert_eq!(f.settle(), [changed("now")]);
        let err = FileWatch::new(Path::new("/no/such/dir/x.wgsl"), |_| ()).err();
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
        assert!(f.watch.save("text"));
        let events = f.settle();
        assert!(
            events
                .iter()
                .any(|e| matches!(e, FileEvent::SaveFailed(m) if m.contains("saving"))),
            "{events:?}"
        );
    }
}
