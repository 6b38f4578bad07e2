//! The hand-off between the renderer and egui: the renderer draws the scene into an
//! offscreen texture, egui shows that texture as an image. Nothing else in the app touches
//! wgpu.

use crate::gpu::preview::{self, PreviewScale};
use crate::gpu::{DrawnWith, PathDraw, RenderError, Renderer, SrgbEncode, Target};
use crate::scene::Scene;
use eframe::egui_wgpu;
// web_time: std::time::Instant panics in the browser; on native it is std's.
use web_time::{Duration, Instant};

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
    /// Where the scene is drawn when the device cannot view the texture as sRGB (WebGL2).
    srgb: Option<SrgbEncode>,
    drawn: Option<Drawn>,
    /// The last frame drawn while a check or a bake ran, and what it was drawn with.
    waiting: Option<(Drawn, DrawnWith)>,
    /// How many times the scene was drawn (render on demand: this stays put while idle).
    pub draws: u64,
    /// CPU time of the last draw (uniform upload, encode and submit).
    pub last_cpu: Option<Duration>,
    /// GPU time of the last weave pass, from timestamp queries (None: the adapter has none).
    pub last_gpu_ms: Option<f64>,
    /// What frames cost here, for the scale to draw at while the user interacts.
    preview: PreviewScale,
    /// The size of the frame drawn last, and whether it was a preview (below full size).
    pub drawn_size: [u32; 2],
    pub previewing: bool,
    /// A frame whose cost is known only from the time to the next frame (the browser does
    /// not wait for the GPU): its size.
    timed_by_next_frame: Option<[u32; 2]>,
    /// Whether the frame shown stands while the next one's pipelines are built: a browser
    /// builds them in that frame, holding the page, so the page says so a frame before.
    pub building: bool,
}

/// The texture is stored as plain RGBA8 (what egui samples for native textures) and drawn
/// through an sRGB view, so it holds sRGB-encoded bytes, which egui treats as colours.
const STORAGE: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DRAW: wgpu::TextureFormat = SrgbEncode::DRAWN;

impl Viewport {
    pub fn new(render_state: egui_wgpu::RenderState) -> Viewport {
        let mut renderer = Renderer::new(
            &render_state.device,
            &render_state.queue,
            PathDraw::for_adapter(&render_state.adapter.get_info()),
        );
        // The viewport keeps drawing while the plain weave's check runs (and says so), so a
        // reload or a slider's step never waits for it; the frame after its answer draws
        // what it allows.
        renderer.wait_for_checks(false);
        Viewport {
            render_state,
            renderer,
            texture: None,
            srgb: None,
            drawn: None,
            waiting: None,
            draws: 0,
            last_cpu: None,
            last_gpu_ms: None,
            preview: PreviewScale::default(),
            drawn_size: [0, 0],
            previewing: false,
            timed_by_next_frame: None,
            building: false,
        }
    }

    /// The scale a frame of `size` is drawn at while the user interacts.
    pub fn preview_scale(&self, size: [u32; 2]) -> f32 {
        self.preview.scale(size)
    }

    pub fn adapter_info(&self) -> wgpu::AdapterInfo {
        self.render_state.adapter.get_info()
    }

    /// The largest side the renderer draws in one piece on this adapter.
    pub fn max_side(&self) -> u32 {
        self.render_state.device.limits().max_texture_dimension_2d
    }

    /// The texture showing `scene` for a viewport of `size` pixels, drawn only if something
    /// changed: at full size, or while the user is `interacting` at the preview scale
    /// ([`preview`]). `frame_ms` is the time since the last frame began: where the frame
    /// drawn then could not be timed on its own (the browser), it is that frame's cost.
    pub fn texture_for(
        &mut self,
        scene: &Scene,
        size: [u32; 2],
        interacting: bool,
        frame_ms: f64,
    ) -> Result<egui::TextureId, RenderError> {
        if let Some(drawn) = self.timed_by_next_frame.take() {
            self.preview.record(drawn, frame_ms);
        }
        let full = [
            size[0].clamp(1, self.max_side()),
            size[1].clamp(1, self.max_side()),
        ];
        let scale = if interacting {
            self.preview.scale(full)
        } else {
            1.0
        };
        let size = preview::scaled(full, scale);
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
        // While a check or a bake runs, the frame stands until what it is drawn with changes
        // (the check's answer, the bake's maps): advance them, and draw only then. A software
        // adapter would otherwise shade the whole supersampled frame again at every step of
        // the bake.
        if let (Some((_, id)), Some((scene_drawn, with))) = (&self.texture, &self.waiting) {
            if *scene_drawn == want && self.renderer.drawn_with(scene)? == *with {
                return Ok(*id);
            }
        }
        #[cfg(target_arch = "wasm32")]
        if let Some((_, id)) = &self.texture {
            if !self.building && self.renderer.pipelines_to_build(scene, DRAW)? > 0 {
                // Shown with the frame before; the next frame builds and draws.
                self.building = true;
                return Ok(*id);
            }
        }
        self.building = false;
        let resized = self
            .texture
            .as_ref()
            .is_none_or(|(t, _)| [t.width(), t.height()] != size);
        if resized {
            self.make_texture(size);
        }
        let (texture, id) = self.texture.as_ref().expect("made above");
        let started = Instant::now();
        let target = |view| Target {
            view,
            format: DRAW,
            width: size[0],
            height: size[1],
        };
        match &self.srgb {
            None => {
                let view = texture.create_view(&wgpu::TextureViewDescriptor {
                    format: Some(DRAW),
                    ..Default::default()
                });
                // Render on demand: waiting for this one frame is what makes its GPU time
                // readable, and nothing redraws while the scene stands still. The browser
                // cannot wait for the GPU, so the page draws untimed.
                #[cfg(not(target_arch = "wasm32"))]
                {
                    let timing = self.renderer.render_timed(scene, &target(&view))?;
                    self.last_gpu_ms = timing.gpu_ms;
                    self.preview.record(size, timing.wall_ms);
                }
                #[cfg(target_arch = "wasm32")]
                {
                    self.renderer.render(scene, &target(&view))?;
                    self.timed_by_next_frame = Some(size);
                }
            }
            Some(srgb) => {
                let device = &self.render_state.device;
                let mut encoder = device.create_command_encoder(&Default::default());
                self.renderer
                    .encode(scene, &target(&srgb.view), &mut encoder)?;
                srgb.encode(texture, &mut encoder);
                self.render_state.queue.submit([encoder.finish()]);
                self.timed_by_next_frame = Some(size);
            }
        }
        self.drawn_size = size;
        self.previewing = size != full;
        self.last_cpu = Some(started.elapsed());
        self.draws += 1;
        // Drawn again once the check's answer or the bake's maps are back.
        let checking = self.renderer.checking();
        self.waiting = checking
            .then(|| self.renderer.last_drawn_with().cloned())
            .flatten()
            .map(|with| (want.clone(), with));
        self.drawn = (!checking).then_some(want);
        Ok(*id)
    }

    fn make_texture(&mut self, size: [u32; 2]) {
        let device = &self.render_state.device;
        let views = self
            .render_state
            .adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::VIEW_FORMATS);
        self.srgb = (!views).then(|| SrgbEncode::new(device, size, STORAGE));
        let texture = crate::gpu::texture_2d(
            device,
            "punos viewport",
            size,
            STORAGE,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            if views { &[DRAW] } else { &[] },
        );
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
