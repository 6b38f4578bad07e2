//! Frame-time statistics: many timed frames of one scene reduced to medians.

use crate::gpu::{RenderError, Renderer};
use crate::scene::Scene;

/// Medians over many frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimingStats {
    pub frames: usize,
    pub gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

impl TimingStats {
    /// The figure to compare settings by: GPU time where measured, else wall time.
    pub fn best_ms(&self) -> f64 {
        self.gpu_ms.unwrap_or(self.wall_ms)
    }

    /// "GPU timestamps" or "wall time, device polled".
    pub fn source(&self) -> &'static str {
        if self.gpu_ms.is_some() {
            "GPU timestamps"
        } else {
            "wall time, device polled"
        }
    }
}

/// Renders `scene` offscreen at `width` x `height` `warmup` times untimed, then `frames`
/// times timed ([`Renderer::render_timed`]), and returns the medians.
pub fn measure_frames(
    renderer: &mut Renderer,
    scene: &Scene,
    width: u32,
    height: u32,
    warmup: usize,
    frames: usize,
) -> Result<TimingStats, RenderError> {
    if frames == 0 {
        return Err(RenderError::Size("timing needs at least one frame".into()));
    }
    let offscreen = renderer.offscreen(width, height, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    let target = offscreen.target();
    for _ in 0..warmup {
        renderer.render_timed(scene, &target)?;
    }
    let mut gpu = Vec::with_capacity(frames);
    let mut wall = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = renderer.render_timed(scene, &target)?;
        wall.push(t.wall_ms);
        gpu.extend(t.gpu_ms);
    }
    Ok(TimingStats {
        frames,
        // Only a complete set of timestamps makes a GPU figure.
        gpu_ms: (gpu.len() == frames).then(|| super::median(&gpu)),
        wall_ms: super::median(&wall),
    })
}
