//! The native side of the app: files for screenshots, turntables, baked maps and presets. PNG encoding
//! of large pictures takes seconds, so it runs on a thread and reports back.

use crate::scene_file::{self, SceneFileError, ShotMetadata};
use crate::turntable::{self, TurntableError};
use punos_files::FileError;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Where presets are read from and saved to, relative to the working directory.
pub const PRESET_DIR: &str = "assets/presets";
/// Where screenshots go, relative to the working directory.
pub const SHOT_DIR: &str = "screenshots";

/// Why a screenshot or a preset was not saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error("`{0}` is not a preset name (use letters, digits, - and _)")]
    PresetName(String),
    #[error(transparent)]
    Encode(#[from] SceneFileError),
    #[error(transparent)]
    Turntable(#[from] TurntableError),
    #[error(transparent)]
    File(#[from] FileError),
}

/// Screenshot writes in flight; their outcomes come back as messages.
pub struct Writes {
    ctx: egui::Context,
    tx: mpsc::Sender<String>,
    rx: mpsc::Receiver<String>,
}

impl Writes {
    pub fn new(ctx: egui::Context) -> Writes {
        let (tx, rx) = mpsc::channel();
        Writes { ctx, tx, rx }
    }

    pub fn poll(&mut self) -> Vec<String> {
        self.rx.try_iter().collect()
    }

    pub fn screenshot(&self, image: image::RgbaImage, meta: ShotMetadata) {
        let (tx, ctx) = (self.tx.clone(), self.ctx.clone());
        std::thread::spawn(move || {
            let message = match write_screenshot(&image, &meta) {
                Ok(path) => format!(
                    "screenshot {}x{} saved to {}",
                    meta.width,
                    meta.height,
                    path.display()
                ),
                Err(e) => format!("screenshot not saved: {e}"),
            };
            let _ = tx.send(message);
            ctx.request_repaint();
        });
    }
}

/// Milliseconds since the epoch: names that sort by time.
fn stamp() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

/// A turntable frame on its way to the writer: its number, scene and picture.
pub type TurntableFrame = (u32, crate::scene::Scene, image::RgbaImage);

impl Writes {
    /// Starts writing a turntable into a new folder in [`SHOT_DIR`]; the frames go in, in
    /// order, through the returned channel (which holds two, so no more wait in memory).
    pub fn turntable(
        &self,
        first: &crate::scene::Scene,
        shader_hash: &str,
        spec: turntable::Spec,
    ) -> Result<mpsc::SyncSender<TurntableFrame>, SaveError> {
        let dir = Path::new(SHOT_DIR).join(format!("turntable-{}", stamp()));
        let mut writer =
            turntable::Writer::create(&dir, first, shader_hash, spec, turntable::DEFAULT_FPS)?;
        let (frames, incoming) = mpsc::sync_channel::<TurntableFrame>(2);
        let (tx, ctx) = (self.tx.clone(), self.ctx.clone());
        std::thread::spawn(move || {
            let written = incoming
                .iter()
                .try_for_each(|(k, scene, image)| writer.frame(k, &scene, &image).map(drop))
                .and_then(|()| writer.finish());
            let _ = tx.send(match written {
                Ok(_) => format!(
                    "turntable of {} frames saved to {}",
                    spec.frames,
                    dir.display()
                ),
                Err(e) => format!("turntable not saved: {e}"),
            });
            ctx.request_repaint();
        });
        Ok(frames)
    }
}

impl Writes {
    /// Writes a baked map set into a new folder in [`SHOT_DIR`], whole or not at all.
    pub fn bake(&self, set: crate::bake::MapSet) {
        let (tx, ctx) = (self.tx.clone(), self.ctx.clone());
        std::thread::spawn(move || {
            let dir = Path::new(SHOT_DIR).join(format!("maps-{}", stamp()));
            let _ = tx.send(match set.write(&dir) {
                Ok(()) => format!("maps saved to {}", dir.display()),
                Err(e) => format!("maps not saved: {e}"),
            });
            ctx.request_repaint();
        });
    }
}

fn write_screenshot(image: &image::RgbaImage, meta: &ShotMetadata) -> Result<PathBuf, SaveError> {
    let bytes = scene_file::encode_png(image, meta)?;
    std::fs::create_dir_all(SHOT_DIR).map_err(FileError::at(Path::new(SHOT_DIR)))?;
    let path = Path::new(SHOT_DIR).join(format!("punos-{}.png", stamp()));
    // The one atomic save: no reader sees half a PNG.
    punos_files::save_atomic(&path, &bytes).map_err(FileError::at(&path))?;
    Ok(path)
}

/// Adds the `.toml` files of [`PRESET_DIR`] (a file replaces a built-in of the same name).
pub fn add_preset_files(presets: &mut Vec<(String, String)>) {
    let Ok(dir) = std::fs::read_dir(PRESET_DIR) else {
        return;
    };
    let mut found: Vec<(String, String)> = dir
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter_map(|p| {
            let name = p.file_stem()?.to_string_lossy().into_owned();
            Some((name, std::fs::read_to_string(&p).ok()?))
        })
        .collect();
    found.sort();
    for (name, text) in found {
        presets.retain(|(n, _)| *n != name);
        presets.push((name, text));
    }
}

/// Writes a preset named `name` (letters, digits, `-`, `_`) into [`PRESET_DIR`].
pub fn save_preset(name: &str, text: &str) -> Result<PathBuf, SaveError> {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !ok {
        return Err(SaveError::PresetName(name.to_string()));
    }
    std::fs::create_dir_all(PRESET_DIR).map_err(FileError::at(Path::new(PRESET_DIR)))?;
    let path = Path::new(PRESET_DIR).join(format!("{name}.toml"));
    std::fs::write(&path, text).map_err(FileError::at(&path))?;
    Ok(path)
}
