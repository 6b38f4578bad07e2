//! The bake of material maps on the GPU: the shader's bake entry points drawn over tiles of
//! rows of a square map, each tile read back in turn. [`BakeKind::Maps`] writes the maps as
//! their files hold them in one pass (`bake_maps`); [`BakeKind::Moments`] the texels' float
//! moments (`bake_surface`, `bake_colour`), which the prefilter and the textured path's mip
//! levels average further. A [`BakeRun`] advances a tile at a time, so a window (and a
//! browser, which cannot wait for the GPU) keeps drawing while it runs; [`Renderer::bake`]
//! runs one to the end.

use super::error::RenderError;
use super::pipeline::{pipeline_layout, scope_error, uniforms_bind_group};
use super::readback::{PendingRead, TextureReadback};
use super::renderer::Renderer;
use super::FrameUniform;
use crate::scene::Scene;
use crate::shader::BAKE_ATTRIBUTES;
use wgpu::util::DeviceExt;
use wgpu::TextureFormat;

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

/// What a bake draws and reads back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeKind {
    /// Every texel's moments ([`BakeTexel`]): two passes of two 16-byte targets each, as the
    /// 32 bytes a sample may have everywhere cannot hold them in one.
    Moments,
    /// The surface's moments alone, slopes per repeat (the frequency set to one, so the same
    /// maps serve every mesh's snapped repeat): the prefilter's.
    PrefilterSurface,
    /// The maps themselves, as `bake_maps` writes them (`src/bake/maps.rs` is its twin): one
    /// pass, 16 bytes a texel, laid out as [`MapChannel::location`] says.
    Maps,
}

/// The moments' targets: the bits of 32-bit floats (`float_bits` in the shader), which every
/// adapter renders, float targets or not.
const MOMENT_TARGETS: &[TextureFormat] = &[TextureFormat::Rgba32Uint, TextureFormat::Rgba32Uint];

impl BakeKind {
    /// Each pass's entry point and targets.
    fn passes(self) -> &'static [(&'static str, &'static [TextureFormat])] {
        match self {
            BakeKind::Moments => &[
                ("bake_surface", MOMENT_TARGETS),
                ("bake_colour", MOMENT_TARGETS),
            ],
            BakeKind::PrefilterSurface => &[("bake_surface", MOMENT_TARGETS)],
            BakeKind::Maps => &[("bake_maps", &[TextureFormat::Rgba8Unorm; 4])],
        }
    }

    /// Bytes of a texel in its largest target, and in all.
    fn texel_bytes(self) -> (u64, u64) {
        let bytes = self
            .passes()
            .iter()
            .flat_map(|(_, formats)| formats.iter())
            .map(|f| f.block_copy_size(None).unwrap_or(16) as u64);
        (bytes.clone().max().unwrap_or(16), bytes.sum())
    }
}

/// A tile as read back: each target's texels, tightly packed, in pass order.
pub struct BakeTile {
    pub first_row: u32,
    targets: Vec<Vec<u8>>,
}

impl BakeTile {
    /// The tile's texels of a [`BakeKind::Moments`] or [`BakeKind::PrefilterSurface`] run
    /// (the latter's colour and normal zero).
    pub fn moments(&self) -> Vec<BakeTexel> {
        let values: Vec<Vec<[f32; 4]>> = self
            .targets
            .iter()
            .map(|t| bytemuck::pod_collect_to_vec(t))
            .collect();
        (0..values[0].len())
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
            .collect()
    }

    /// The bytes of target `target` of a [`BakeKind::Maps`] run: four a texel, laid out as
    /// [`MapChannel::location`] says.
    pub fn target(&self, target: usize) -> &[u8] {
        &self.targets[target]
    }
}

/// A channel of the maps a [`BakeKind::Maps`] run writes: the normal and the height in steps
/// of 1/65535, the base colour, the occlusion and the roughness in steps of 1/255.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapChannel {
    /// Channel 0..4 of the normal (x, y, z) and the height.
    NormalHeight(u8),
    /// The same, one minus it (DirectX's green).
    NormalHeightFlipped(u8),
    /// Channel 0..4 of the base colour (r, g, b) and the occlusion.
    ColourOcclusion(u8),
    Roughness,
    Zero,
}

/// Where a channel's bytes are in a tile: its target, its first byte in a texel's four, and
/// how it is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelBytes {
    /// Two bytes, the high first, in steps of 1/65535 (`flip`: one minus that).
    Sixteen {
        target: usize,
        at: usize,
        flip: bool,
    },
    /// One byte, in steps of 1/255.
    Eight {
        target: usize,
        at: usize,
    },
    Zero,
}

impl MapChannel {
    /// Where the channel's bytes lie in a tile, as `bake_maps` writes them.
    pub fn location(self) -> ChannelBytes {
        match self {
            MapChannel::NormalHeight(c) | MapChannel::NormalHeightFlipped(c) => {
                ChannelBytes::Sixteen {
                    target: c as usize / 2,
                    at: 2 * (c as usize % 2),
                    flip: matches!(self, MapChannel::NormalHeightFlipped(_)),
                }
            }
            MapChannel::ColourOcclusion(c) => ChannelBytes::Eight {
                target: 2,
                at: c as usize,
            },
            MapChannel::Roughness => ChannelBytes::Eight { target: 3, at: 0 },
            MapChannel::Zero => ChannelBytes::Zero,
        }
    }
}

/// Bytes of a tile's read-backs (one per target): small enough that the host turns one tile
/// into maps while the GPU draws the next, so that little is left once the last is back.
const TILE_BYTES: u64 = 32 << 20;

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
/// change nothing of it), its targets (one tile's rows, drawn into again for each tile), the
/// next tile to draw and the one on its way back.
pub struct BakeRun {
    size: BakeSize,
    kind: BakeKind,
    rows_per_tile: u32,
    passes: Vec<wgpu::RenderPipeline>,
    targets: Vec<(wgpu::Texture, wgpu::TextureView)>,
    uniforms: wgpu::BindGroup,
    next: u32,
    pending: Option<(u32, Vec<PendingRead>)>,
}

impl Renderer {
    /// Starts baking `scene`'s pattern into a map of `size` (see [`BakeRun::step`]).
    pub fn start_bake(
        &mut self,
        scene: &Scene,
        size: BakeSize,
        kind: BakeKind,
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
        if kind == BakeKind::PrefilterSurface {
            frame.cycles_x = crate::phase::cycle_pieces(1.0);
            frame.cycles_y = crate::phase::cycle_pieces(1.0);
            frame.offset_cycles = [0.0; 4];
        }
        let constants = shader.layout.constants(&scene.effects);
        let constants: Vec<(&str, f64)> = constants.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let effects = self.bake_effects(&scene.effects)?;
        let mut passes = Vec::new();
        for &(entry, formats) in kind.passes() {
            passes.push(self.bake_pipeline(entry, &effects, |parts| {
                let layout = pipeline_layout(&device, &[parts.uniforms_layout]);
                let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
                let pipeline =
                    bake_pipeline(&device, &layout, parts.module, entry, formats, &constants);
                match scope_error(scope) {
                    Some(e) => Err(RenderError::Wgpu(e)),
                    None => Ok(pipeline),
                }
            })?);
        }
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
        let (largest, all) = kind.texel_bytes();
        let side = size.side as u64;
        let rows =
            (device.limits().max_buffer_size / (side * largest)).min(TILE_BYTES / (side * all));
        let rows_per_tile = (rows as u32).clamp(1, size.side);
        let targets = kind
            .passes()
            .iter()
            .flat_map(|(_, formats)| formats.iter())
            .map(|format| {
                let texture = super::texture_2d(
                    &device,
                    "bake target",
                    [size.side, rows_per_tile],
                    *format,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                    &[],
                );
                let view = texture.create_view(&Default::default());
                (texture, view)
            })
            .collect();
        Ok(BakeRun {
            size,
            kind,
            rows_per_tile,
            passes,
            targets,
            uniforms,
            next: 0,
            pending: None,
        })
    }

    /// Bakes `scene`'s pattern's moments into a map of `size`, tile by tile, waiting for
    /// each: `on_tile(first_row, texels)` with each tile's rows in order, row-major, row 0
    /// the map's top.
    pub fn bake(
        &mut self,
        scene: &Scene,
        size: BakeSize,
        on_tile: &mut dyn FnMut(u32, &[BakeTexel]),
    ) -> Result<(), RenderError> {
        let mut run = self.start_bake(scene, size, BakeKind::Moments)?;
        while !run.done() {
            if let Some(tile) = run.step(self, true)? {
                on_tile(tile.first_row, &tile.moments());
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
    /// (`wait`: wait for it, native only).
    pub fn step(
        &mut self,
        renderer: &Renderer,
        wait: bool,
    ) -> Result<Option<BakeTile>, RenderError> {
        if self.pending.is_none() && self.next < self.size.side {
            self.draw_next(renderer)?;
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
        let mut targets = Vec::with_capacity(reads.len());
        for read in reads {
            targets.push(
                read.poll(device, false)
                    .ok_or(RenderError::ReadBackLost)??,
            );
        }
        let first_row = *first;
        self.pending = None;
        // The next tile goes to the GPU before this one is handed over, so the GPU draws it
        // while the caller turns this one into maps (into the same targets: their copies to
        // this tile's buffers were submitted first).
        if self.next < self.size.side {
            self.draw_next(renderer)?;
        }
        Ok(Some(BakeTile { first_row, targets }))
    }

    /// Draws the next tile and starts its read-backs (one per target).
    fn draw_next(&mut self, renderer: &Renderer) -> Result<(), RenderError> {
        let (device, queue) = (renderer.device(), renderer.queue());
        let first = self.next;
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
        let mut encoder = device.create_command_encoder(&Default::default());
        let mut targets = self.targets.iter();
        for (pipeline, (_, formats)) in self.passes.iter().zip(self.kind.passes()) {
            let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = targets
                .by_ref()
                .take(formats.len())
                .map(|(_, view)| {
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
            // The last tile may be shorter than the targets: its rows alone are shaded.
            pass.set_scissor_rect(0, 0, self.size.side, rows);
            pass.draw(0..6, 0..1);
        }
        let formats = self.kind.passes().iter().flat_map(|(_, f)| f.iter());
        let readbacks = self
            .targets
            .iter()
            .zip(formats)
            .map(|((texture, _), format)| {
                TextureReadback::copy(
                    device,
                    &mut encoder,
                    texture,
                    *format,
                    [self.size.side, rows],
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        queue.submit([encoder.finish()]);
        self.pending = Some((
            first,
            readbacks.into_iter().map(TextureReadback::start).collect(),
        ));
        self.next += rows;
        Ok(())
    }
}

/// The pipeline of bake entry point `entry`, drawing into targets of `formats`.
fn bake_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    formats: &[TextureFormat],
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
    let formats: Vec<Option<wgpu::ColorTargetState>> =
        formats.iter().map(|f| Some((*f).into())).collect();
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
