//! What the viewport's preview scale buys: a scene's still frame at full size against the
//! frame drawn while the user interacts, at the scale the window would pick from the still
//! frames' cost (`gpu::preview`), both timed submit to done on the same renderer.

use crate::gpu::preview::{self, PreviewScale, INTERACTIVE_FPS};
use crate::gpu::{RenderError, Renderer};
use crate::measure::median;
use crate::scene::Scene;

pub struct Report {
    pub size: [u32; 2],
    pub still_ms: f64,
    pub scale: f32,
    pub preview_size: [u32; 2],
    pub preview_ms: f64,
}

/// Times `frames` frames of each, after one of each to build the pipelines.
fn time(
    renderer: &mut Renderer,
    scene: &Scene,
    size: [u32; 2],
    frames: usize,
) -> Result<Vec<f64>, RenderError> {
    let target = renderer.offscreen(size[0], size[1], wgpu::TextureFormat::Rgba8UnormSrgb)?;
    renderer.render_timed(scene, &target.target())?;
    (0..frames.max(1))
        .map(|_| Ok(renderer.render_timed(scene, &target.target())?.wall_ms))
        .collect()
}

pub fn run(
    renderer: &mut Renderer,
    scene: &Scene,
    size: [u32; 2],
    frames: usize,
) -> Result<Report, RenderError> {
    let still = time(renderer, scene, size, frames)?;
    let mut cost = PreviewScale::default();
    for ms in &still {
        cost.record(size, *ms);
    }
    let scale = cost.scale(size);
    let preview_size = preview::scaled(size, scale);
    let interactive = time(renderer, scene, preview_size, frames)?;
    Ok(Report {
        size,
        still_ms: median(&still),
        scale,
        preview_size,
        preview_ms: median(&interactive),
    })
}

impl Report {
    pub fn print(&self, adapter: &str, what: &str) {
        println!("adapter: {adapter}");
        println!("scene: {what}; frames timed submit to done, medians");
        let fps = |ms: f64| 1e3 / ms;
        println!(
            "still frame   {:>5}x{:<5} {:>8.1} ms  {:>6.1} frames/s",
            self.size[0],
            self.size[1],
            self.still_ms,
            fps(self.still_ms)
        );
        println!(
            "while dragging {:>4}x{:<5} {:>8.1} ms  {:>6.1} frames/s  (scale {:.0} %, goal {INTERACTIVE_FPS} frames/s: {})",
            self.preview_size[0],
            self.preview_size[1],
            self.preview_ms,
            fps(self.preview_ms),
            100.0 * self.scale,
            if fps(self.preview_ms) >= INTERACTIVE_FPS { "met" } else { "missed" }
        );
    }
}
