//! The native source of the window: the one file watcher ([`punos_files::FileWatch`]) with
//! its events held for `poll`.

use super::{ShaderSource, SourceEvent, Waker};
use punos_files::{FileEvent, FileWatch, WatchError};
use std::path::Path;
use std::sync::mpsc;

impl From<FileEvent> for SourceEvent {
    fn from(event: FileEvent) -> SourceEvent {
        match event {
            FileEvent::Changed(text) => SourceEvent::Changed(text),
            FileEvent::Saved => SourceEvent::Saved,
            FileEvent::SaveFailed(why) => SourceEvent::SaveFailed(why),
            FileEvent::Unavailable(why) => SourceEvent::Unavailable(why),
        }
    }
}

/// A shader file watched with [`FileWatch`]; its events wait for `poll`.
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
            if outbox.send(SourceEvent::from(event)).is_ok() {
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
        self.watch.path().display().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The watcher's own behaviour is tested in punos-files; this is the wiring: events wake
    /// the UI and wait for `poll`, saves come back as `Saved`, the label is the file.
    #[test]
    fn events_wake_and_wait_for_poll() {
        let dir = std::env::temp_dir().join(format!("punos-source-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("weave.wgsl");
        std::fs::write(&path, "v1").unwrap();
        let (tx, woken) = mpsc::channel();
        let mut source = FileSource::new(
            &path,
            Box::new(move || {
                let _ = tx.send(());
            }),
        )
        .unwrap();
        let wait = Duration::from_secs(5);
        woken
            .recv_timeout(wait)
            .expect("the first text wakes the UI");
        assert_eq!(source.poll(), [SourceEvent::Changed("v1".into())]);
        source.save("v2");
        woken.recv_timeout(wait).expect("the save wakes the UI");
        assert_eq!(source.poll(), [SourceEvent::Saved]);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "v2");
        assert!(source.label().ends_with("weave.wgsl"), "{}", source.label());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
