//! The native source of the window: the one file watcher ([`punos_files::FileWatch`]) on the
//! weave file and on each library file, with their events held for `poll`.

use super::{ShaderSource, SourceEvent, Waker};
use crate::shader::SourceFile;
use punos_files::{FileEvent, FileWatch, WatchError};
use std::path::Path;
use std::sync::{mpsc, Arc, Mutex};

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

/// A shader file watched with [`FileWatch`], and the renderer's library beside it where
/// there is one ([`punos_files::library_beside`]), each file watched alike; their events
/// wait for `poll`.
pub struct FileSource {
    watch: FileWatch,
    _library: Vec<FileWatch>,
    from_worker: mpsc::Receiver<SourceEvent>,
}

impl FileSource {
    /// Starts watching `path` (and its library); its current text arrives as the first
    /// `Changed` (or `Unavailable`), the library's as the first `Library`. `waker` is called
    /// whenever events are ready.
    pub fn new(path: &Path, waker: Waker) -> Result<FileSource, WatchError> {
        let waker = Arc::new(waker);
        let (outbox, from_worker) = mpsc::channel();
        let (to_app, wake) = (outbox.clone(), waker.clone());
        let watch = FileWatch::new(path, move |event| {
            if to_app.send(SourceEvent::from(event)).is_ok() {
                wake();
            }
        })?;
        let paths = punos_files::library_beside(path).unwrap_or_default();
        // The latest text of each library file; the library is reported whole once each
        // has been read, and again after each change.
        let texts = Arc::new(Mutex::new(vec![None::<String>; paths.len()]));
        let names: Arc<Vec<String>> =
            Arc::new(paths.iter().map(|p| p.display().to_string()).collect());
        let library = paths
            .iter()
            .enumerate()
            .map(|(i, file)| {
                let (texts, names, outbox, waker) =
                    (texts.clone(), names.clone(), outbox.clone(), waker.clone());
                FileWatch::new(file, move |event| {
                    let FileEvent::Changed(text) = event else {
                        return;
                    };
                    let mut texts = texts.lock().unwrap_or_else(|p| p.into_inner());
                    texts[i] = Some(text);
                    let files: Option<Vec<SourceFile>> = texts
                        .iter()
                        .zip(names.iter())
                        .map(|(text, name)| {
                            Some(SourceFile {
                                name: name.clone(),
                                text: text.clone()?,
                            })
                        })
                        .collect();
                    if let Some(files) = files {
                        if outbox.send(SourceEvent::Library(files)).is_ok() {
                            waker();
                        }
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(FileSource {
            watch,
            _library: library,
            from_worker,
        })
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

    /// A source on `path` and the channel its wake-ups arrive on.
    fn watched(path: &Path) -> (FileSource, mpsc::Receiver<()>) {
        let (tx, woken) = mpsc::channel();
        let waker = Box::new(move || {
            let _ = tx.send(());
        });
        (FileSource::new(path, waker).unwrap(), woken)
    }

    /// The watcher's own behaviour is tested in punos-files; this is the wiring: events wake
    /// the UI and wait for `poll`, saves come back as `Saved`, the label is the file.
    #[test]
    fn events_wake_and_wait_for_poll() {
        let dir = std::env::temp_dir().join(format!("punos-source-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("weave.wgsl");
        std::fs::write(&path, "v1").unwrap();
        let (mut source, woken) = watched(&path);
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

    /// The library beside the weave file arrives whole, then again after an edit of one of
    /// its files; the weave file's own events are as before.
    #[test]
    fn the_library_beside_is_watched_too() {
        let dir = std::env::temp_dir().join(format!("punos-source-lib-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("lib")).unwrap();
        let path = dir.join("weave.wgsl");
        std::fs::write(&path, "v1").unwrap();
        for f in punos_files::LIBRARY_FILES {
            std::fs::write(dir.join("lib").join(f), format!("// {f}")).unwrap();
        }
        let (mut source, woken) = watched(&path);
        // Events until `done` says they hold what was awaited (or 5 s pass).
        let mut until = |done: &dyn Fn(&[SourceEvent]) -> bool| {
            let deadline = std::time::Instant::now() + Duration::from_secs(5);
            let mut all = Vec::new();
            while std::time::Instant::now() < deadline {
                let _ = woken.recv_timeout(Duration::from_millis(100));
                all.extend(source.poll());
                if done(&all) {
                    break;
                }
            }
            all
        };
        let library = |e: &SourceEvent| matches!(e, SourceEvent::Library(_));
        // The text and the library, in either order: each comes from its own file's event.
        let first = until(&|all| {
            all.contains(&SourceEvent::Changed("v1".into())) && all.iter().any(library)
        });
        assert!(
            first.contains(&SourceEvent::Changed("v1".into())),
            "{first:?}"
        );
        let Some(SourceEvent::Library(files)) = first.iter().rev().find(|e| library(e)) else {
            panic!("no library: {first:?}")
        };
        assert_eq!(files.len(), punos_files::LIBRARY_FILES.len());
        assert!(
            files[2].name.ends_with("lib/pattern.wgsl"),
            "{}",
            files[2].name
        );
        assert_eq!(files[2].text, "// pattern.wgsl");
        std::fs::write(dir.join("lib/shading.wgsl"), "// edited").unwrap();
        let next = until(
            &|all| matches!(all.last(), Some(SourceEvent::Library(f)) if f[4].text == "// edited"),
        );
        let Some(SourceEvent::Library(files)) = next.last() else {
            panic!("no library after the edit: {next:?}")
        };
        assert_eq!(files[4].text, "// edited");
        assert_eq!(files[2].text, "// pattern.wgsl");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
