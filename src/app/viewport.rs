//! The hand-off between the renderer and egui: the renderer draws the scene into an
//! offscreen texture, egui shows that texture as an image. Nothing else in the app touches
//! wgpu.

use crate::gpu::{RenderError, Renderer, Target};
use crate::scene::Scene;
use eframe::egui_wgpu;
use std::time::{Duration, Instant};

/// The scene as last drawn: when nothing in it changed, nothing is drawn again.
#[derive(Clone, PartialEq)]
struct Drawn {
    scene: Scene,
    shader: String,
    size: [u32; 2],
}

pub struct Viewport {
    render_state: egui_wgpu::RenderState,
    pub renderer: Renderer,
    texture: Option<(wgpu::Texture, egui::TextureId)>,
    drawn: Option<Drawn>,
    /// How many times the scene was drawn (render on demand: this stays put while idle).
    pub draws: u64,
    /// CPU time of the last draw (uniform upload, encode and submit).
    pub last_cpu: Option<Duration>,
}

/// The texture is stored as plain RGBA8 (what egui samples for native textures) and drawn
/// through an sRGB view, so it holds sRGB-encoded bytes, which egui treats as colours.
const STORAGE: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DRAW: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

impl Viewport {
    pub fn new(render_state: egui_wgpu::RenderState) -> Viewport {
        let renderer = Renderer::new(&render_state.device, &render_state.queue);
        Viewport {
            render_state,
            renderer,
            texture: None,
            drawn: None,
            draws: 0,
            last_cpu: None,
        }
    }

    pub fn adapter_info(&self) -> wgpu::AdapterInfo {
        self.render_state.adapter.get_info()
    }

    /// The largest side the renderer draws in one piece on this adapter.
    pub fn max_side(&self) -> u32 {
        self.render_state.device.limits().max_texture_dimension_2d
    }

    /// The texture showing `scene` at `size` pixels, drawn only if something changed.
    pub fn texture_for(
        &mut self,
        scene: &Scene,
        size: [u32; 2],
    ) -> Result<egui::TextureId, RenderError> {
        let size = [
            size[0].clamp(1, self.max_side()),
            size[1].clamp(1, self.max_side()),
        ];
        let shader = self
            .renderer
            .shader()
            .map(|s| s.hash.clone())
            .ok_or(RenderError::NoShader)?;
        let want = Drawn {
            scene: scene.clone(),
            shader,
            size,
        };
        if let (Some((_, id)), true) = (&self.texture, self.drawn.as_ref() == Some(&want)) {
            return Ok(*id);
        }
        let resized = self
            .texture
            .as_ref()
            .is_none_or(|(t, _)| [t.width(), t.height()] != size);
        if resized {
            self.make_texture(size);
        }
        let (texture, id) = self.texture.as_ref().expect("made above");
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(DRAW),
            ..Default::default()
        });
        let started = Instant::now();
        self.renderer.render(
            scene,
            &Target {
                view: &view,
                format: DRAW,
                width: size[0],
                height: size[1],
            },
        )?;
        self.last_cpu = Some(started.elapsed());
        self.draws += 1;
        self.drawn = Some(want);
        Ok(*id)
    }

    fn make_texture(&mut self, size: [u32; 2]) {
        let device = &self.render_state.device;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("punos viewport"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: STORAGE,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[DRAW],
        });
        let view = texture.create_view(&Default::default());
        let mut egui_renderer = self.render_state.renderer.write();
        let id = match &self.texture {
            Some((_, id)) => {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    device,
                    &view,
                    wgpu::FilterMode::Linear,
                    *id,
                );
                *id
            }
            None => egui_renderer.register_native_texture(device, &view, wgpu::FilterMode::Linear),
        };
        drop(egui_renderer);
        self.texture = Some((texture, id));
    }
}
