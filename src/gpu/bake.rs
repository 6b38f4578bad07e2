//! The bake of material maps on the GPU: the shader's `bake_surface` and `bake_colour` drawn
//! over tiles of rows of a square map into float targets, each tile read back in turn. A
//! [`BakeRun`] advances a tile at a time, so a window (and a browser, which cannot wait for
//! the GPU) keeps drawing while it runs; [`Renderer::bake`] runs one to the end.

use super::error::RenderError;
use super::pipeline::{pipeline_layout, scope_error, uniforms_bind_group};
use super::readback::{PendingRead, TextureReadback};
use super::renderer::Renderer;
use super::FrameUniform;
use crate::scene::Scene;
use crate::shader::BAKE_ATTRIBUTES;
use wgpu::util::DeviceExt;

/// One texel of a baked map: averages over its footprint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeTexel {
    /// In [0, 1].
    pub height: f32,
    /// Per pattern unit (world unit) along x and y.
    pub gradient: [f32; 2],
    /// The grooves' occlusion (1: none).
    pub occlusion: f32,
    /// The gradient's second moments: xx, xy, yy.
    pub second: [f32; 3],
    /// The warp's share on top.
    pub warp: f32,
    /// Linear.
    pub albedo: [f32; 3],
    /// The mean of the unit bumped normals (tangent space, OpenGL's y): at most 1 long.
    pub normal: [f32; 3],
}

/// A map to bake: its side in texels and the repeats of the pattern one side spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BakeSize {
    pub side: u32,
    pub repeats: u32,
}

/// The bake's targets: 32-bit floats, two for the surface pass and two for the colour pass
/// (the 32 bytes a sample may have everywhere).
const BAKE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Bytes of one read-back buffer at most (four per tile).
const TILE_BYTES: u64 = 64 << 20;

/// Points of the Fibonacci lattice each texel averages over: 34 where a texel is 1/256 of a
/// repeat or more, fewer as texels get smaller (21, 13, 8 from 1/1024, 1/2048, 1/4096), as
/// the weave is smooth inside a small texel but where a jump or a crease crosses it (there
/// the texel's value is off by at most 1/points of the jump, in a band one texel wide).
fn lattice_points(size: BakeSize) -> u32 {
    match size.side / size.repeats.max(1) {
        0..=256 => 34,
        257..=1024 => 21,
        1025..=2048 => 13,
        _ => 8,
    }
}

/// A bake under way: its pipelines and uniforms (its own, so frames drawn between its tiles
/// change nothing of it), the next tile to draw and the one on its way back.
pub struct BakeRun {
    size: BakeSize,
    rows_per_tile: u32,
    surface: wgpu::RenderPipeline,
    /// The colour pass; none for the prefilter's bake, which reads the surface alone.
    colour: Option<wgpu::RenderPipeline>,
    uniforms: wgpu::BindGroup,
    next: u32,
    pending: Option<(u32, Vec<PendingRead>)>,
}

impl Renderer {
    /// Rows of a `side`-wide map one tile holds here.
    fn bake_tile_rows(&self, side: u32) -> u32 {
        let limit = self.device().limits().max_buffer_size.min(TILE_BYTES);
        ((limit / (side.max(1) as u64 * 16)) as u32).clamp(1, side.max(1))
    }

    /// Starts baking `scene`'s pattern into a map of `size` (see [`BakeRun::step`]).
    pub fn start_bake(&mut self, scene: &Scene, size: BakeSize) -> Result<BakeRun, RenderError> {
        self.start_bake_of(scene, size, false)
    }

    /// Starts baking `scene`'s pattern into a map of `size`; `per_repeat`: its slopes per
    /// repeat (the frequency set to one) and the surface pass alone, as the prefilter bakes.
    pub(super) fn start_bake_of(
        &mut self,
        scene: &Scene,
        size: BakeSize,
        per_repeat: bool,
    ) -> Result<BakeRun, RenderError> {
        let max = self.device().limits().max_texture_dimension_2d;
        if size.side == 0 || size.side > max {
            return Err(RenderError::Size(format!(
                "a map {} texels wide: this adapter draws 1..{max} in one row",
                size.side
            )));
        }
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        let device = self.device().clone();
        let mut frame = FrameUniform::new(scene, &shader, 1.0, [None, None]);
        if per_repeat {
            frame.cycles_x = crate::phase::cycle_pieces(1.0);
            frame.cycles_y = crate::phase::cycle_pieces(1.0);
            frame.offset_cycles = [0.0; 4];
        }
        let constants = shader.layout.constants(&scene.effects);
        let constants: Vec<(&str, f64)> = constants.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let parts = self.shader_parts()?;
        let buffer = |label, contents: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let mut params = shader.layout.encode(&scene.params);
        params.resize(params.len().max(16).next_multiple_of(16), 0);
        let params = buffer("bake params", &params);
        let frame = buffer("bake frame", bytemuck::bytes_of(&frame));
        let uniforms = uniforms_bind_group(&device, parts.uniforms_layout, &params, &frame);
        let layout = pipeline_layout(&device, &[parts.uniforms_layout]);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pipeline = |entry| bake_pipeline(&device, &layout, parts.module, entry, &constants);
        let surface = pipeline("bake_surface");
        let colour = (!per_repeat).then(|| pipeline("bake_colour"));
        if let Some(e) = scope_error(scope) {
            return Err(RenderError::Wgpu(e));
        }
        Ok(BakeRun {
            size,
            rows_per_tile: self.bake_tile_rows(size.side),
            surface,
            colour,
            uniforms,
            next: 0,
            pending: None,
        })
    }

    /// Bakes `scene`'s pattern into a map of `size`, tile by tile, waiting for each:
    /// `on_tile(first_row, texels)` with each tile's rows in order, row-major, row 0 the
    /// map's top.
    pub fn bake(
        &mut self,
        scene: &Scene,
        size: BakeSize,
        on_tile: &mut dyn FnMut(u32, &[BakeTexel]),
    ) -> Result<(), RenderError> {
        let mut run = self.start_bake(scene, size)?;
        while !run.done() {
            if let Some((first, texels)) = run.step(self, true)? {
                on_tile(first, &texels);
            }
        }
        Ok(())
    }
}

impl BakeRun {
    /// Whether every tile has come back.
    pub fn done(&self) -> bool {
        self.next >= self.size.side && self.pending.is_none()
    }

    /// Rows back so far (handed over by [`BakeRun::step`]).
    pub fn rows_done(&self) -> u32 {
        self.pending.as_ref().map_or(self.next, |(first, _)| *first)
    }

    /// Draws the next tile where none is on its way; returns a tile once it is back
    /// (`wait`: wait for it, native only), with its first row.
    pub fn step(
        &mut self,
        renderer: &Renderer,
        wait: bool,
    ) -> Result<Option<(u32, Vec<BakeTexel>)>, RenderError> {
        if self.pending.is_none() && self.next < self.size.side {
            let first = self.next;
            self.pending = Some((first, self.draw(renderer, first)?));
            self.next += self.rows_per_tile.min(self.size.side - first);
        }
        let Some((first, reads)) = &self.pending else {
            return Ok(None);
        };
        let device = renderer.device();
        for read in reads {
            if !read.ready(device, wait)? {
                return Ok(None);
            }
        }
        let mut values = Vec::with_capacity(reads.len());
        for read in reads {
            let bytes = read
                .poll(device, false)
                .ok_or(RenderError::ReadBackLost)??;
            values.push(bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&bytes));
        }
        let first = *first;
        self.pending = None;
        // The next tile goes to the GPU before this one is handed over, so the GPU draws it
        // while the caller turns this one into maps.
        if self.next < self.size.side {
            let next = self.next;
            self.pending = Some((next, self.draw(renderer, next)?));
            self.next += self.rows_per_tile.min(self.size.side - next);
        }
        let texels = (0..values[0].len())
            .map(|i| {
                let colour = |v: usize| values.get(v).map_or([0.0; 4], |v| v[i]);
                let (s, m, c, n) = (values[0][i], values[1][i], colour(2), colour(3));
                BakeTexel {
                    height: s[0],
                    gradient: [s[1], s[2]],
                    occlusion: s[3],
                    second: [m[0], m[1], m[2]],
                    warp: m[3],
                    albedo: [c[0], c[1], c[2]],
                    normal: [n[0], n[1], n[2]],
                }
            })
            .collect();
        Ok(Some((first, texels)))
    }

    /// Draws the tile from row `first` and starts its read-backs (two per pass).
    fn draw(&self, renderer: &Renderer, first: u32) -> Result<Vec<PendingRead>, RenderError> {
        let (device, queue) = (renderer.device(), renderer.queue());
        let rows = self.rows_per_tile.min(self.size.side - first);
        let tile = [
            self.size.side as f32,
            self.size.repeats as f32,
            first as f32,
            lattice_points(self.size) as f32,
        ];
        let instance = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bake tile"),
            contents: bytemuck::cast_slice(&tile),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let extent = [self.size.side, rows];
        let passes: Vec<&wgpu::RenderPipeline> =
            std::iter::once(&self.surface).chain(&self.colour).collect();
        let targets: Vec<wgpu::Texture> = (0..2 * passes.len())
            .map(|_| {
                super::texture_2d(
                    device,
                    "bake target",
                    extent,
                    BAKE_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                    &[],
                )
            })
            .collect();
        let views: Vec<wgpu::TextureView> = targets
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let mut encoder = device.create_command_encoder(&Default::default());
        for (pipeline, views) in passes.into_iter().zip(views.chunks(2)) {
            let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
                .iter()
                .map(|view| {
                    Some(wgpu::RenderPassColorAttachment {
                        view,
                        resolve_target: None,
                        depth_slice: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("bake"),
                color_attachments: &attachments,
                ..Default::default()
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &self.uniforms, &[]);
            pass.set_vertex_buffer(0, instance.slice(..));
            pass.draw(0..6, 0..1);
        }
        let readbacks = targets
            .iter()
            .map(|t| TextureReadback::copy(device, &mut encoder, t, BAKE_FORMAT, extent))
            .collect::<Result<Vec<_>, _>>()?;
        queue.submit([encoder.finish()]);
        Ok(readbacks.into_iter().map(TextureReadback::start).collect())
    }
}

/// The pipeline of bake entry point `entry` (two float targets).
fn bake_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    let options = wgpu::PipelineCompilationOptions {
        constants,
        ..Default::default()
    };
    let instance = [Some(wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &BAKE_ATTRIBUTES,
    })];
    let formats = [Some(BAKE_FORMAT.into()), Some(BAKE_FORMAT.into())];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("bake_vertex"),
            compilation_options: options.clone(),
            buffers: &instance,
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: options,
            targets: &formats,
        }),
        multiview_mask: None,
        cache: None,
    })
}
