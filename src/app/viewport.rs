//! The hand-off between the renderer and egui: the renderer draws the scene into an
//! offscreen texture, egui shows that texture as an image. Nothing else in the app touches
//! wgpu.

use crate::gpu::{RenderError, Renderer, Target};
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
    /// How many times the scene was drawn (render on demand: this stays put while idle).
    pub draws: u64,
    /// CPU time of the last draw (uniform upload, encode and submit).
    pub last_cpu: Option<Duration>,
    /// GPU time of the last weave pass, from timestamp queries (None: the adapter has none).
    pub last_gpu_ms: Option<f64>,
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
            srgb: None,
            drawn: None,
            draws: 0,
            last_cpu: None,
            last_gpu_ms: None,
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
                    self.last_gpu_ms = self.renderer.render_timed(scene, &target(&view))?.gpu_ms;
                }
                #[cfg(target_arch = "wasm32")]
                self.renderer.render(scene, &target(&view))?;
            }
            Some(srgb) => {
                let device = &self.render_state.device;
                let mut encoder = device.create_command_encoder(&Default::default());
                self.renderer
                    .encode(scene, &target(&srgb.view), &mut encoder)?;
                srgb.encode(texture, &mut encoder);
                self.render_state.queue.submit([encoder.finish()]);
            }
        }
        self.last_cpu = Some(started.elapsed());
        self.draws += 1;
        self.drawn = Some(want);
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
        self.srgb = (!views).then(|| SrgbEncode::new(device, size));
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

/// For devices that cannot view one texture in two formats (WebGL2): the scene is drawn into
/// an sRGB texture of its own, and one full-screen pass copies it into the RGBA8 texture egui
/// samples, sRGB-encoding by hand.
struct SrgbEncode {
    view: wgpu::TextureView,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
}

const SRGB_ENCODE: &str = r"
@group(0) @binding(0) var drawn: texture_2d<f32>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(drawn, vec2<i32>(p.xy), 0);
    let low = c.rgb * 12.92;
    let high = 1.055 * pow(c.rgb, vec3<f32>(1.0 / 2.4)) - 0.055;
    return vec4<f32>(select(high, low, c.rgb <= vec3<f32>(0.0031308)), c.a);
}
";

impl SrgbEncode {
    fn new(device: &wgpu::Device, size: [u32; 2]) -> SrgbEncode {
        let texture = crate::gpu::texture_2d(
            device,
            "punos viewport (sRGB)",
            size,
            DRAW,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            &[],
        );
        let view = texture.create_view(&Default::default());
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("punos sRGB encode"),
            source: wgpu::ShaderSource::Wgsl(SRGB_ENCODE.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("punos sRGB encode"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("punos sRGB encode"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("punos sRGB encode"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("punos sRGB encode"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(STORAGE.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        SrgbEncode {
            view,
            pipeline,
            bind_group,
        }
    }

    fn encode(&self, out: &wgpu::Texture, encoder: &mut wgpu::CommandEncoder) {
        let view = out.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("punos sRGB encode"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
