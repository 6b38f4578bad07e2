//! Turntables: a scene seen from N cameras spaced evenly around its target, for a numbered
//! PNG sequence or an animated PNG. Frame k turns the camera by k * 360 / N degrees, so the
//! frames close the circle without repeating frame 0: frame N would be frame 0 again, and
//! a looping animation has no double frame.

use crate::gpu::{RenderError, Renderer};
use crate::scene::Scene;
use crate::scene_file::SceneFileError;

/// What the light does while the camera turns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "wasm32"), derive(clap::ValueEnum))]
pub enum Light {
    /// The light stays where it is: the object turns in fixed light.
    #[default]
    Fixed,
    /// The light turns with the camera: the lighting on screen stays the same.
    Camera,
}

/// The largest number of frames (a 0.1-degree step): a bound on one run's time and disk.
pub const MAX_FRAMES: u32 = 3600;

/// Frame `k` of `frames`: `scene` with the camera turned by `k * 360 / frames` degrees about
/// its target (and the light with it, for [`Light::Camera`]).
pub fn frame(scene: &Scene, k: u32, frames: u32, light: Light) -> Scene {
    let step = 360.0 * k as f64 / frames.max(1) as f64;
    let turn = |angle: f32| ((angle as f64 + step) % 360.0) as f32;
    let mut out = scene.clone();
    out.camera.yaw = turn(scene.camera.yaw);
    if light == Light::Camera {
        out.light.azimuth = turn(scene.light.azimuth);
    }
    out
}

/// The file name of frame `k` of `frames`: `frame-007.png`, zero-padded so names sort.
pub fn frame_name(k: u32, frames: u32) -> String {
    let digits = frames.saturating_sub(1).to_string().len().max(3);
    format!("frame-{k:0digits$}.png")
}

#[derive(Debug, thiserror::Error)]
pub enum TurntableError {
    #[error("{frames} frames: a turntable has 1..={MAX_FRAMES}")]
    Frames { frames: u32 },
    #[error("{fps} frames per second: a turntable's animation shows 1..={MAX_FPS}")]
    Fps { fps: u32 },
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Png(#[from] SceneFileError),
    #[error(transparent)]
    File(#[from] punos_files::FileError),
}

/// A turntable to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spec {
    pub frames: u32,
    pub light: Light,
    pub width: u32,
    pub height: u32,
}

impl Spec {
    /// A frame count in `1..=MAX_FRAMES`, checked before anything is drawn or written.
    pub fn check(&self) -> Result<(), TurntableError> {
        if (1..=MAX_FRAMES).contains(&self.frames) {
            Ok(())
        } else {
            Err(TurntableError::Frames {
                frames: self.frames,
            })
        }
    }
}

/// Frames per second of a turntable's animated PNG unless asked otherwise.
pub const DEFAULT_FPS: u32 = 12;

/// The most frames per second: the animation's frame delay is in whole milliseconds.
pub const MAX_FPS: u32 = 1000;

/// A frame rate in `1..=MAX_FPS`, checked before anything is drawn or written.
pub fn check_fps(fps: u32) -> Result<(), TurntableError> {
    if (1..=MAX_FPS).contains(&fps) {
        Ok(())
    } else {
        Err(TurntableError::Fps { fps })
    }
}

/// Draws every frame of `spec` in order (as `render_image` does a screenshot, tiled where
/// large) and hands each to `on_frame` with its scene, so no more than one is kept.
pub fn render<E: From<TurntableError>>(
    renderer: &mut Renderer,
    scene: &Scene,
    spec: Spec,
    mut on_frame: impl FnMut(u32, Scene, image::RgbaImage) -> Result<(), E>,
) -> Result<(), E> {
    spec.check()?;
    for k in 0..spec.frames {
        let at = frame(scene, k, spec.frames, spec.light);
        let image = renderer
            .render_image(&at, spec.width, spec.height)
            .map_err(TurntableError::from)?;
        on_frame(k, at, image)?;
    }
    Ok(())
}

/// The animated PNG's name in a turntable folder.
#[cfg(not(target_arch = "wasm32"))]
pub const ANIMATION_NAME: &str = "turntable.png";

/// Writes a turntable's frames into a folder as they come: `frame-000.png`, ... each with
/// its scene in the metadata (like a screenshot), and all of them into [`ANIMATION_NAME`],
/// an animated PNG that carries frame 0's scene.
#[cfg(not(target_arch = "wasm32"))]
pub struct Writer {
    dir: std::path::PathBuf,
    frames: u32,
    shader_hash: String,
    animation: crate::scene_file::PngFrames<std::io::BufWriter<std::fs::File>>,
}

#[cfg(not(target_arch = "wasm32"))]
impl Writer {
    /// Creates `dir` and the animation file; `first` is frame 0's scene.
    pub fn create(
        dir: &std::path::Path,
        first: &Scene,
        shader_hash: &str,
        spec: Spec,
        fps: u32,
    ) -> Result<Writer, TurntableError> {
        use punos_files::FileError;
        spec.check()?;
        check_fps(fps)?;
        std::fs::create_dir_all(dir).map_err(FileError::at(dir))?;
        let path = dir.join(ANIMATION_NAME);
        let file = std::fs::File::create(&path).map_err(FileError::at(&path))?;
        let frame_ms = (1000 / fps) as u16;
        let animation = crate::scene_file::PngFrames::new(
            std::io::BufWriter::new(file),
            &Self::meta(first, shader_hash, spec.width, spec.height),
            Some((spec.frames, frame_ms)),
            &[],
        )?;
        Ok(Writer {
            dir: dir.to_path_buf(),
            frames: spec.frames,
            shader_hash: shader_hash.to_string(),
            animation,
        })
    }

    fn meta(
        scene: &Scene,
        shader_hash: &str,
        width: u32,
        height: u32,
    ) -> crate::scene_file::ShotMetadata {
        crate::scene_file::ShotMetadata {
            scene: scene.clone(),
            shader_hash: shader_hash.to_string(),
            width,
            height,
            drawn: Vec::new(),
        }
    }

    /// Writes frame `k` and appends it to the animation.
    pub fn frame(
        &mut self,
        k: u32,
        scene: &Scene,
        image: &image::RgbaImage,
    ) -> Result<std::path::PathBuf, TurntableError> {
        let meta = Self::meta(scene, &self.shader_hash, image.width(), image.height());
        let png = crate::scene_file::encode_png(image, &meta)?;
        let path = self.dir.join(frame_name(k, self.frames));
        std::fs::write(&path, png).map_err(punos_files::FileError::at(&path))?;
        self.animation.frame(image)?;
        Ok(path)
    }

    /// Ends the animation; the path of it.
    pub fn finish(self) -> Result<std::path::PathBuf, TurntableError> {
        self.animation.finish()?;
        Ok(self.dir.join(ANIMATION_NAME))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::MeshKind;

    #[test]
    fn frames_step_evenly_and_close_the_circle() {
        let mut scene = Scene::new(MeshKind::Sphere);
        scene.camera.yaw = 350.0;
        let n = 24;
        let yaws: Vec<f32> = (0..n)
            .map(|k| frame(&scene, k, n, Light::Fixed).camera.yaw)
            .collect();
        assert_eq!(yaws[0], 350.0);
        assert_eq!(yaws[1], 5.0);
        assert_eq!(frame(&scene, n, n, Light::Fixed).camera.yaw, 350.0);
        for k in 0..n {
            let f = frame(&scene, k, n, Light::Fixed);
            assert_eq!(f.light, scene.light, "fixed light");
            let turned = frame(&scene, k, n, Light::Camera);
            let expect = (scene.light.azimuth + 15.0 * k as f32) % 360.0;
            assert!((turned.light.azimuth - expect).abs() < 1e-3);
        }
    }

    #[test]
    fn frame_rates_outside_the_range_are_refused() {
        for fps in [1, DEFAULT_FPS, MAX_FPS] {
            assert!(check_fps(fps).is_ok(), "{fps}");
        }
        for fps in [0, MAX_FPS + 1] {
            let e = check_fps(fps).unwrap_err().to_string();
            assert!(e.contains(&format!("{fps} frames per second")), "{e}");
            assert!(e.contains("1..=1000"), "{e}");
        }
    }

    #[test]
    fn frame_names_sort() {
        assert_eq!(frame_name(7, 24), "frame-007.png");
        assert_eq!(frame_name(999, 1000), "frame-999.png");
        assert_eq!(frame_name(1000, 1001), "frame-1000.png");
        assert_eq!(frame_name(0, 1), "frame-000.png");
    }
}
