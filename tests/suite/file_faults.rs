//! File faults on a live app (egui_kittest, a real watched file): the shader deleted,
//! replaced by a folder, unreadable, not UTF-8, huge, rewritten 100 times a second; Save on
//! a full or read-only disk. Each time: a clear message, the last good shader drawing, the
//! user's text kept, the app running.

use egui_kittest::Harness;
use punos::app::PunosApp;
use punos::shader;
use punos::source::FileSource;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

struct Fixture {
    dir: PathBuf,
    path: PathBuf,
    h: Harness<'static, PunosApp>,
}

fn fixture(name: &str, dir: Option<PathBuf>) -> Fixture {
    let dir = dir.unwrap_or_else(|| {
        let d = std::env::temp_dir().join(format!("punos-faults-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    });
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("weave.wgsl");
    std::fs::write(&path, punos::DEFAULT_SHADER).unwrap();
    let watched = path.clone();
    let h = Harness::builder()
        .with_size([1280.0, 800.0])
        .with_step_dt(0.05)
        .wgpu()
        .build_eframe(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let source =
                FileSource::new(&watched, Box::new(move || ctx.request_repaint())).unwrap();
            PunosApp::new(cc, Box::new(source))
        });
    let mut f = Fixture { dir, path, h };
    f.settle(|_| true);
    f
}

impl Fixture {
    /// Steps the app until `done` holds (or 5 s pass), letting the watcher report.
    fn settle(&mut self, done: impl Fn(&PunosApp) -> bool) -> bool {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(30));
            self.h.step();
            if done(self.h.state()) {
                // A little longer, so trailing events are handled too.
                std::thread::sleep(Duration::from_millis(80));
                self.h.step();
                return true;
            }
        }
        false
    }

    fn drawing(&self) -> Option<String> {
        self.h.state().renderer_shader_hash()
    }

    fn problem(&self) -> String {
        self.h
            .state()
            .source_problem()
            .unwrap_or_default()
            .to_string()
    }

    fn assert_problem(&mut self, what: &str, needle: &str) {
        let needle_owned = needle.to_string();
        let seen = self.settle(|a| {
            a.source_problem()
                .is_some_and(|p| p.contains(&needle_owned))
        });
        assert!(
            seen,
            "{what}: expected a message with `{needle}`, got `{}`",
            self.problem()
        );
    }

    /// The good shader comes back: the message clears and the new text draws.
    fn assert_recovers(&mut self, what: &str) {
        let text = punos::DEFAULT_SHADER.replace(
            "default=0.62,0.52,0.26 effect",
            "default=0.63,0.52,0.26 effect",
        );
        std::fs::write(&self.path, &text).unwrap();
        let want = shader::program_hash(&text);
        let ok = self.settle(|a| a.renderer_shader_hash() == Some(want.clone()));
        assert!(ok, "{what}: the fixed file did not reload");
        assert!(
            self.h.state().source_problem().is_none(),
            "{what}: message stays"
        );
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn shipped_hash() -> Option<String> {
    Some(shader::program_hash(punos::DEFAULT_SHADER))
}

#[test]
fn a_deleted_shader_keeps_the_last_good_one_drawing() {
    let mut f = fixture("deleted", None);
    std::fs::remove_file(&f.path).unwrap();
    f.assert_problem("deleted", "is gone");
    assert_eq!(f.drawing(), shipped_hash());
    f.assert_recovers("deleted");
}

#[test]
fn a_folder_in_place_of_the_shader_is_reported() {
    let mut f = fixture("folder", None);
    std::fs::remove_file(&f.path).unwrap();
    std::fs::create_dir(&f.path).unwrap();
    f.assert_problem("folder", "not a regular file");
    assert_eq!(f.drawing(), shipped_hash());
    std::fs::remove_dir(&f.path).unwrap();
    f.assert_recovers("folder");
}

#[test]
fn an_unreadable_shader_is_reported() {
    // Permission bits do not stop root (CI runs as root); a symlink loop cannot be read by
    // anyone.
    let mut f = fixture("unreadable", None);
    std::fs::remove_file(&f.path).unwrap();
    let other = f.dir.join("other.wgsl");
    std::os::unix::fs::symlink(&other, &f.path).unwrap();
    std::os::unix::fs::symlink(&f.path, &other).unwrap();
    f.assert_problem("unreadable", "symbolic links");
    assert_eq!(f.drawing(), shipped_hash());
    std::fs::remove_file(&f.path).unwrap();
    f.assert_recovers("unreadable");
}

#[test]
fn a_shader_that_is_not_utf8_is_reported() {
    let mut f = fixture("utf8", None);
    let mut bytes = punos::DEFAULT_SHADER.as_bytes().to_vec();
    bytes[100] = 0xff;
    std::fs::write(&f.path, &bytes).unwrap();
    f.assert_problem("not UTF-8", "not valid UTF-8 (byte 100)");
    assert_eq!(f.drawing(), shipped_hash());
    f.assert_recovers("not UTF-8");
}

#[test]
fn a_huge_shader_is_refused_without_reading_it() {
    let mut f = fixture("huge", None);
    let file = std::fs::File::create(&f.path).unwrap();
    file.set_len(100 * 1024 * 1024).unwrap();
    drop(file);
    f.assert_problem("100 MB", "104.9 MB");
    assert_eq!(f.drawing(), shipped_hash());
    f.assert_recovers("100 MB");
}

#[test]
fn a_hundred_changes_in_a_second_end_on_the_last() {
    let mut f = fixture("burst", None);
    let texts: Vec<String> = (0..100)
        .map(|i| format!("{}\n// save {i}\n", punos::DEFAULT_SHADER))
        .collect();
    let last = texts.last().unwrap().clone();
    let path = f.path.clone();
    // The writer saves 100 times in about a second while the app keeps running.
    let writer = std::thread::spawn(move || {
        let start = Instant::now();
        for text in &texts {
            std::fs::write(&path, text).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        start.elapsed()
    });
    while !writer.is_finished() {
        f.h.step();
    }
    let took = writer.join().unwrap();
    assert!(took < Duration::from_secs(2), "100 saves took {took:?}");
    let want = shader::program_hash(&last);
    assert!(
        f.settle(|a| a.renderer_shader_hash() == Some(want.clone())),
        "the last of 100 saves draws"
    );
    assert!(f.h.state().errors().is_empty());
}

/// A small tmpfs of its own, unmounted on drop; None where mounting is not allowed.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(name: &str) -> Option<SmallDisk> {
        let dir = std::env::temp_dir().join(format!("punos-disk-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
            .arg(&dir)
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(SmallDisk(dir))
    }

    fn remount_read_only(&self) {
        let ok = Command::new("mount")
            .args(["-o", "remount,ro"])
            .arg(&self.0)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "remount read-only");
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn fill(dir: &Path) {
    use std::io::Write;
    let mut f = std::fs::File::create(dir.join("filler")).unwrap();
    let chunk = vec![0u8; 4096];
    while f.write_all(&chunk).and_then(|_| f.flush()).is_ok() {}
}

/// Types an edit, saves, and checks it was refused with `needle` while the file and the
/// editor each kept their text.
fn save_refused(f: &mut Fixture, needle: &str) {
    let edit = punos::DEFAULT_SHADER.replace(
        "default=0.62,0.52,0.26 effect",
        "default=0.5,0.52,0.26 effect",
    );
    f.h.state_mut().type_in_editor(&edit);
    f.h.state_mut().save_editor();
    let needle_owned = needle.to_string();
    let refused = f.settle(|a| {
        a.messages()
            .last()
            .is_some_and(|m| m.starts_with("not saved") && m.contains(&needle_owned))
    });
    assert!(
        refused,
        "save refused with `{needle}`: {:?}",
        f.h.state().messages()
    );
    assert_eq!(f.h.state().editor_text(), edit, "the edit is kept");
    assert_eq!(
        std::fs::read_to_string(&f.path).unwrap(),
        punos::DEFAULT_SHADER
    );
}

#[test]
fn save_on_a_full_or_read_only_disk_loses_nothing() {
    let Some(disk) = SmallDisk::mount("save") else {
        panic!("this test mounts a 256 KiB tmpfs (CI runs as root); mounting was refused");
    };
    let mut f = fixture("disk", Some(disk.0.clone()));
    fill(&disk.0);
    save_refused(&mut f, "No space left on device");
    std::fs::remove_file(disk.0.join("filler")).unwrap();
    disk.remount_read_only();
    save_refused(&mut f, "Read-only file system");
    // The app still draws and still reloads from elsewhere: nothing is stuck.
    assert_eq!(f.drawing(), shipped_hash());
    drop(f);
    drop(disk);
}
