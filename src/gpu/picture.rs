//! Pictures read back: a frame offscreen as texels, in tiles beyond what one texture holds,
//! and as unclamped linear floats.

use super::error::RenderError;
use super::frame::{TileWindow, MAX_PICTURE_SIDE};
use super::pipeline::{scope_error, LINEAR_FORMAT};
use super::readback::{PendingRead, TextureReadback};
use super::renderer::Renderer;
use crate::scene::Scene;

/// The format of the pictures [`Renderer::render_image`] returns.
const PICTURE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A picture on its way back from the GPU ([`Renderer::start_image`]).
pub struct PendingImage {
    read: PendingRead,
    width: u32,
    height: u32,
}

impl PendingImage {
    /// The picture once it is back, None while it is not; `wait` blocks until it is (native
    /// only).
    pub fn poll(
        &self,
        renderer: &Renderer,
        wait: bool,
    ) -> Option<Result<image::RgbaImage, RenderError>> {
        let rows = self.read.poll(renderer.device(), wait)?;
        Some(rows.map(|texels| {
            image::RgbaImage::from_raw(self.width, self.height, texels).expect("size matches")
        }))
    }
}

impl Renderer {
    /// Renders offscreen into `format` and returns the tightly packed texel rows.
    pub fn render_texels(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Vec<u8>, RenderError> {
        self.render_texels_in(scene, width, height, format, None)
    }

    fn render_texels_in(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        window: Option<&TileWindow>,
    ) -> Result<Vec<u8>, RenderError> {
        self.draw_for_readback(scene, width, height, format, window)?
            .read(self.device())
    }

    /// Draws offscreen and submits the copy of the picture into a read-back buffer, not yet
    /// mapped.
    fn draw_for_readback(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        window: Option<&TileWindow>,
    ) -> Result<TextureReadback, RenderError> {
        // A refused target or draw is the caller's error, not a picture of zeros.
        let out_of_memory = self
            .device()
            .push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let invalid = self
            .device()
            .push_error_scope(wgpu::ErrorFilter::Validation);
        let offscreen = self.offscreen(width, height, format)?;
        let mut encoder = self.device().create_command_encoder(&Default::default());
        self.encode_with(scene, &offscreen.target(), &mut encoder, None, window)?;
        let readback = TextureReadback::copy(
            self.device(),
            &mut encoder,
            &offscreen.texture,
            format,
            [width, height],
        )?;
        self.queue().submit([encoder.finish()]);
        // Popped innermost first.
        let invalid = scope_error(invalid);
        if let Some(err) = invalid.or(scope_error(out_of_memory)) {
            return Err(RenderError::Wgpu(err));
        }
        Ok(readback)
    }

    /// Starts an sRGB picture of `scene` without waiting for it: what a browser, which
    /// cannot wait for the GPU, takes screenshots with. One texture's worth (up to
    /// [`Renderer::tile_side`] a side); [`PendingImage::poll`] it on later frames.
    pub fn start_image(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<PendingImage, RenderError> {
        let side = self.tile_side();
        if width == 0 || height == 0 || width > side || height > side {
            return Err(RenderError::Size(format!(
                "{width}x{height}: a picture read back without waiting is 1..{side} pixels a side here"
            )));
        }
        let readback = self.draw_for_readback(scene, width, height, PICTURE_FORMAT, None)?;
        Ok(PendingImage {
            read: readback.start(),
            width,
            height,
        })
    }

    /// The largest square tile one texture and one read-back buffer hold here.
    pub fn tile_side(&self) -> u32 {
        let limits = self.device().limits();
        let by_buffer = ((limits.max_buffer_size / 4) as f64).sqrt() as u32;
        limits.max_texture_dimension_2d.min(by_buffer).max(64)
    }

    /// An sRGB picture of `scene`, in tiles where it is larger than [`Renderer::tile_side`]
    /// (up to [`MAX_PICTURE_SIDE`]).
    pub fn render_image(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        let tile = self.tile_side();
        self.render_image_tiled(scene, width, height, tile)
    }

    /// [`Renderer::render_image`], calling `on_tile(done, total)` after each tile: for
    /// progress on large pictures.
    pub fn render_image_progress(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        on_tile: &mut dyn FnMut(u32, u32),
    ) -> Result<image::RgbaImage, RenderError> {
        let tile = self.tile_side();
        self.render_tiles(scene, width, height, tile, on_tile)
    }

    /// [`Renderer::render_image`] with tiles of at most `tile` pixels a side.
    pub fn render_image_tiled(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        tile: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        self.render_tiles(scene, width, height, tile, &mut |_, _| {})
    }

    fn render_tiles(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        tile: u32,
        on_tile: &mut dyn FnMut(u32, u32),
    ) -> Result<image::RgbaImage, RenderError> {
        if width == 0 || height == 0 || width > MAX_PICTURE_SIDE || height > MAX_PICTURE_SIDE {
            return Err(RenderError::Size(format!(
                "{width}x{height}: pictures are 1..{MAX_PICTURE_SIDE} pixels a side"
            )));
        }
        let tile = tile.max(1);
        if width <= tile && height <= tile {
            let texels = self.render_texels(scene, width, height, PICTURE_FORMAT)?;
            return Ok(image::RgbaImage::from_raw(width, height, texels).expect("size matches"));
        }
        let mut out = image::RgbaImage::new(width, height);
        let total = width.div_ceil(tile) * height.div_ceil(tile);
        let mut done = 0;
        for y0 in (0..height).step_by(tile as usize) {
            for x0 in (0..width).step_by(tile as usize) {
                let (w, h) = (tile.min(width - x0), tile.min(height - y0));
                let window = TileWindow::new(width, height, x0, y0, w, h);
                let texels = self.render_texels_in(scene, w, h, PICTURE_FORMAT, Some(&window))?;
                let piece = image::RgbaImage::from_raw(w, h, texels).expect("size matches");
                image::imageops::replace(&mut out, &piece, x0 as i64, y0 as i64);
                done += 1;
                on_tile(done, total);
            }
        }
        Ok(out)
    }

    /// The linear colour of every pixel as f32 RGBA, unclamped: for tests that must see
    /// NaN, Inf or out-of-range values the 8-bit picture would hide. Drawn as the bits of its
    /// f32s ([`LINEAR_FORMAT`]), so every adapter renders it.
    pub fn render_linear(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<Vec<[f32; 4]>, RenderError> {
        let texels = self.render_texels(scene, width, height, LINEAR_FORMAT)?;
        Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&texels).to_vec())
    }
}
