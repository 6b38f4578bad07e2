//! The one renderer: draws a [`Scene`] with the current shader into any colour target, with
//! a depth and stencil buffer, and reads pictures back. The window, screenshots, tests,
//! benchmarks and the web build all use it.

use super::check::CheckState;
use super::error::{BuildError, RenderError};
use super::frame::TileWindow;
use super::meshes::MeshStore;
use super::pipeline::{
    build_on_gpu, create_weave_pipeline, pipeline_key, pipeline_layout, scoped_weave_pipeline,
    uniform_entry, uniforms_bind_group, BuildTiming, DrawPass, GpuBuild, PathDraw, PipelineKey,
    PipelineSpec, ShaderBuild, Surfaces, WeaveIr, DEPTH_FORMAT,
};
use super::prefilter::{prefilter_group, prefilter_layout, PrefilterState};
use super::substitute::{self, Substitution};
use super::textured::{MapImages, MaterialMaps};
use super::timing::{FrameTiming, GpuTimer};
use crate::mesh::load::LoadedMesh;
use crate::mesh::MeshKind;
use crate::scene::Scene;
use crate::shader::specialise::Reads;
use crate::shader::{
    CompiledShader, ParamLayout, ParamValues, BAKE_ENTRY_POINTS, PLAIN_WEAVE_CHECK_ENTRY_POINTS,
    PREFILTER_ENTRY_POINTS,
};
pub use drawn::DrawnWith;
// pub(super): the probe imports the frame uniform from here.
pub(super) use super::frame::FrameUniform;

mod drawn;
mod parts;
use std::collections::HashMap;
use std::sync::{Arc, OnceLock};
use web_time::Instant;

/// A texture to render into and read back, with its view.
pub struct Offscreen {
    pub(super) texture: wgpu::Texture,
    view: wgpu::TextureView,
    format: wgpu::TextureFormat,
}

impl Offscreen {
    pub fn target(&self) -> Target<'_> {
        Target {
            view: &self.view,
            format: self.format,
            width: self.texture.width(),
            height: self.texture.height(),
        }
    }
}

/// Where a frame goes: any texture view with its format and size.
pub struct Target<'a> {
    pub view: &'a wgpu::TextureView,
    pub format: wgpu::TextureFormat,
    pub width: u32,
    pub height: u32,
}

/// The shader that draws, with everything built from it.
struct Active {
    shader: CompiledShader,
    module: wgpu::ShaderModule,
    /// What each weave pipeline's own program is specialised from.
    ir: Option<WeaveIr>,
    params: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Render pipelines built so far for this shader: toggling an effect back is a lookup.
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    /// What the bakes' programs, the prefilter's and the plain weave's check read (`None`:
    /// naga could not say, so every effect and parameter): a change of anything else keeps
    /// their pipelines and answers. Each is worked out on its first use: done at install,
    /// the three took 1.8-3.8 ms of every save's way to its first frame (2 cores, release).
    bake_reads: OnceLock<Option<Reads>>,
    prefilter_reads: OnceLock<Option<Reads>>,
    check_reads: OnceLock<Option<Reads>>,
    /// Bake pipelines built so far for this shader, by entry point and the values of the
    /// effects the bake reads: a bake at parameters changed is a lookup.
    bake_pipelines: HashMap<(&'static str, BakeEffects), wgpu::RenderPipeline>,
    /// Compute pipelines built so far (the probe), by entry point.
    compute: HashMap<&'static str, wgpu::ComputePipeline>,
    /// The plain weave's check, built on its first use.
    check: Option<wgpu::RenderPipeline>,
    /// The plain weave's check at the last parameter values it ran for (their uniform
    /// bytes).
    plain_weave: Option<(Vec<u8>, CheckState)>,
    /// The general filter's maps at the last parameter values a scene filtered with (their
    /// uniform bytes).
    prefilter: Option<(Vec<u8>, PrefilterState)>,
    /// The prefilter's last maps that came back for this shader: drawn with while the next
    /// bake runs in a renderer that does not wait (a slider dragged), a frame or two behind.
    prefilter_shown: Option<wgpu::BindGroup>,
    /// How many bakes' maps have come back for this shader: a frame drawn after a bake came
    /// back may show what the one before it did not.
    maps_shown: u64,
}

impl Active {
    /// What the program of `entry_points` reads, from `cell` once worked out.
    fn reads_of<'a>(
        &'a self,
        cell: &'a OnceLock<Option<Reads>>,
        entry_points: &[&str],
    ) -> Option<&'a Reads> {
        cell.get_or_init(|| self.ir.as_ref().map(|ir| ir.reads(entry_points)))
            .as_ref()
    }

    fn bake_reads(&self) -> Option<&Reads> {
        self.reads_of(&self.bake_reads, &BAKE_ENTRY_POINTS)
    }

    fn prefilter_reads(&self) -> Option<&Reads> {
        self.reads_of(&self.prefilter_reads, &PREFILTER_ENTRY_POINTS)
    }

    fn check_reads(&self) -> Option<&Reads> {
        self.reads_of(&self.check_reads, &PLAIN_WEAVE_CHECK_ENTRY_POINTS)
    }
}

/// The effects a bake reads, by override name, each value's bits.
pub(super) type BakeEffects = Vec<(String, u64)>;

/// What a pass of the shader's own entry points builds on ([`Renderer::shader_parts`]).
pub(super) struct ShaderParts<'a> {
    pub module: &'a wgpu::ShaderModule,
    pub uniforms_layout: &'a wgpu::BindGroupLayout,
}

/// What the plain weave's check needs from the renderer ([`Renderer::check_parts`]).
pub(super) struct CheckParts<'a> {
    pub pipeline: &'a wgpu::RenderPipeline,
    /// Group 0: the shader's parameters and the frame uniform.
    pub uniforms: &'a wgpu::BindGroup,
    pub params: &'a wgpu::Buffer,
    pub frame: &'a wgpu::Buffer,
}

/// What the probe dispatch needs from the renderer ([`Renderer::probe_parts`]).
pub(super) struct ProbeParts<'a> {
    pub pipeline: &'a wgpu::ComputePipeline,
    /// Layout of group 1: the points in, the samples out.
    pub io_layout: &'a wgpu::BindGroupLayout,
    /// Group 0: the shader's parameters and the frame uniform.
    pub uniforms: &'a wgpu::BindGroup,
    pub params: &'a wgpu::Buffer,
    pub frame: &'a wgpu::Buffer,
}

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    uniforms_layout: wgpu::BindGroupLayout,
    /// The layout of the passes over the uniforms alone (the check), made once.
    draw_layout: wgpu::PipelineLayout,
    /// The layout of every weave pipeline: the uniforms and the prefilter's maps (group 3).
    weave_layout: wgpu::PipelineLayout,
    prefilter_layout: wgpu::BindGroupLayout,
    /// Group 3 where the scene does not prefilter: one zero texel.
    no_prefilter: wgpu::BindGroup,
    /// Built on the first probe: storage buffers do not exist on every backend (WebGL2).
    probe_layout: Option<wgpu::BindGroupLayout>,
    frame: wgpu::Buffer,
    meshes: MeshStore,
    depth: Option<(u32, u32, wgpu::TextureView)>,
    active: Option<Active>,
    /// Render pipelines created since the renderer was made (cache misses).
    pipelines_built: u64,
    /// Whether each weave pipeline gets a program of its effect set's code alone (see
    /// [`Renderer::set_specialised`]).
    specialised: bool,
    /// The colour format, effect set and surfaces of the last frame drawn.
    last_drawn: Option<(wgpu::TextureFormat, ParamValues, Surfaces)>,
    /// Frame timestamps, where the device has them (see `timing`).
    timer: Option<GpuTimer>,
    paths: PathDraw,
    /// What the last frame was drawn with instead of what its scene asks.
    substituted: Vec<Substitution>,
    /// What the last frame was drawn with (see [`Renderer::drawn_with`]).
    last_drawn_with: Option<DrawnWith>,
    wait_for_checks: bool,
    /// Material maps drawn instead of the weave (the textured path), where set.
    maps: Option<MaterialMaps>,
    /// Whether the last frame asked for the prefilter (its bake, where running, is waited on).
    prefilter_wanted: bool,
}

impl Renderer {
    /// A renderer on `device`; `paths` says how it draws a frame of two paths (see
    /// [`PathDraw::for_adapter`]).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, paths: PathDraw) -> Self {
        let uniforms_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("punos uniforms"),
            entries: &[uniform_entry(0), uniform_entry(1)],
        });
        let frame = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("punos frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let prefilter_layout = prefilter_layout(device);
        let weave_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("punos weave"),
            bind_group_layouts: &[Some(&uniforms_layout), None, None, Some(&prefilter_layout)],
            immediate_size: 0,
        });
        Renderer {
            device: device.clone(),
            queue: queue.clone(),
            draw_layout: pipeline_layout(device, &[&uniforms_layout]),
            weave_layout,
            no_prefilter: prefilter_group(device, queue, &prefilter_layout, &[]),
            prefilter_layout,
            uniforms_layout,
            probe_layout: None,
            frame,
            meshes: MeshStore::new(device),
            depth: None,
            active: None,
            pipelines_built: 0,
            specialised: true,
            last_drawn: None,
            timer: GpuTimer::new(device, queue),
            paths,
            substituted: Vec::new(),
            last_drawn_with: None,
            wait_for_checks: true,
            maps: None,
            prefilter_wanted: false,
        }
    }

    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    pub fn path_draw(&self) -> PathDraw {
        self.paths
    }

    /// Draws frames of two paths as `paths` says from now on (the benchmark compares both).
    pub fn set_path_draw(&mut self, paths: PathDraw) {
        self.paths = paths;
    }

    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// What the last frame encoded was drawn with instead of what its scene asks, and why.
    pub fn substitutions(&self) -> &[Substitution] {
        &self.substituted
    }

    /// How many render pipelines have been created: a scene drawn again with an effect set
    /// seen before builds none.
    pub fn pipelines_built(&self) -> u64 {
        self.pipelines_built
    }

    /// Whether the shaders installed from here on build each weave pipeline from a program
    /// of its effect set's code alone (the default) or from the whole program with the
    /// effects as override constants. Both draw the same picture; the first builds several
    /// times faster on a driver that compiles every function before it folds a constant.
    pub fn set_specialised(&mut self, specialised: bool) {
        self.specialised = specialised;
    }

    /// The drawing shader's parameter and effect layout.
    pub fn layout(&self) -> Result<ParamLayout, RenderError> {
        Ok(self.shader().ok_or(RenderError::NoShader)?.layout.clone())
    }

    /// The shader that is drawing (the last one that built), if any.
    pub fn shader(&self) -> Option<&CompiledShader> {
        self.active.as_ref().map(|a| &a.shader)
    }

    /// Makes `shader` the one that draws. On a GPU-side failure the previous shader keeps
    /// drawing and the error is returned.
    pub fn set_shader(&mut self, shader: &CompiledShader) -> Result<(), RenderError> {
        self.install(shader, None).map(|_| ())
    }

    /// Hands a program (a weave file composed with the library: `Reload::program`,
    /// `shader::program_text`) to the GPU before punos has checked it: wgpu's own parse and
    /// validation, and the pipeline of the last frame, while naga compiles the same text on
    /// another thread (`Reload::offer_while`: a reload waits for the slower of the two, not
    /// for both in turn). The pipeline is specialised for the drawing shader's effects; a
    /// text that changes them gets its own in [`Renderer::finish_build`]. A browser has no
    /// second thread to overlap with: there the work waits for `finish_build`, so a text naga
    /// refuses never reaches the page's GPU.
    pub fn start_build(&self, program: &str) -> ShaderBuild {
        let specs = self
            .active
            .as_ref()
            .map(|a| self.last_specs(&a.shader))
            .unwrap_or_default();
        ShaderBuild {
            source: program.to_string(),
            built: (!cfg!(target_arch = "wasm32")).then(|| self.build_now(program, specs)),
        }
    }

    /// The pipelines of the last frame's draws, for `shader`'s effects.
    fn last_specs(&self, shader: &CompiledShader) -> Vec<PipelineSpec> {
        let Some((format, effects, surfaces)) = self.last_drawn.as_ref() else {
            return Vec::new();
        };
        self.paths
            .passes(&shader.layout, effects, *surfaces)
            .iter()
            .map(|&pass| {
                PipelineSpec::new(&shader.layout, *format, effects, pass, surfaces.cull_back)
            })
            .collect()
    }

    fn build_now(&self, source: &str, specs: Vec<PipelineSpec>) -> Result<GpuBuild, BuildError> {
        if source.len() > crate::shader::MAX_SOURCE_BYTES {
            return Err(BuildError::TooLarge);
        }
        // wgpu sees texts naga has not vetted: a panic in its parser must not take the editor
        // session down (the error scope pops itself on the way out).
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            build_on_gpu(
                &self.device,
                &self.weave_layout,
                source,
                self.specialised,
                specs,
            )
        }))
        .unwrap_or_else(|_| Err(BuildError::Panicked))
    }

    /// Makes `shader`, the compiled text of `build`, the one that draws. On a GPU-side
    /// failure the previous shader keeps drawing and the error is returned.
    pub fn finish_build(
        &mut self,
        shader: &CompiledShader,
        build: ShaderBuild,
    ) -> Result<BuildTiming, RenderError> {
        let built = build.built.filter(|_| build.source == shader.source);
        self.install(shader, built)
    }

    /// Makes `shader` the one that draws, with what the GPU already built of it, if anything.
    fn install(
        &mut self,
        shader: &CompiledShader,
        built: Option<Result<GpuBuild, BuildError>>,
    ) -> Result<BuildTiming, RenderError> {
        let built = match built {
            Some(built) => built,
            None => self.build_now(&shader.source, self.last_specs(shader)),
        };
        let gpu = built?;
        let params = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("punos params"),
            size: (shader.layout.size as u64).max(16).next_multiple_of(16),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group =
            uniforms_bind_group(&self.device, &self.uniforms_layout, &params, &self.frame);
        let mut next = Active {
            shader: shader.clone(),
            module: gpu.module,
            bake_reads: OnceLock::new(),
            prefilter_reads: OnceLock::new(),
            check_reads: OnceLock::new(),
            ir: gpu.ir,
            params,
            bind_group,
            bake_pipelines: HashMap::new(),
            pipelines: HashMap::new(),
            compute: HashMap::new(),
            check: None,
            plain_weave: None,
            prefilter: None,
            prefilter_shown: None,
            maps_shown: 0,
        };
        // The pipelines of the last frame are ready, so the switch costs no frame later;
        // other effect sets are built when a scene asks for them again.
        if let Some((format, effects, _)) = self.last_drawn.clone() {
            let mut built = gpu.pipelines;
            let effect_key = shader.layout.effect_key(&effects);
            for spec in self.last_specs(shader) {
                let pipeline = match built.iter().position(|(b, _)| *b == spec) {
                    Some(i) => built.swap_remove(i).1?,
                    // The text changed the effects: its own pipeline, here.
                    None => scoped_weave_pipeline(
                        &self.device,
                        &self.weave_layout,
                        &next.module,
                        next.ir.as_ref(),
                        &spec,
                    )?,
                };
                self.pipelines_built += 1;
                next.pipelines.insert(
                    pipeline_key(format, &effect_key, spec.pass, spec.cull_back),
                    pipeline,
                );
            }
        }
        self.active = Some(next);
        Ok(gpu.timing)
    }

    /// Drops every mesh file and its GPU buffers (the built-ins stay); returns the files.
    pub fn forget_meshes(&mut self) -> Vec<Arc<LoadedMesh>> {
        self.meshes.forget_files()
    }

    /// Makes a mesh file drawable: a scene whose `mesh_hash` is its hash draws it.
    /// Adding it again (with new tangents, say) replaces what is on the GPU.
    pub fn add_mesh(&mut self, mesh: Arc<LoadedMesh>) {
        self.meshes.add_file(mesh);
    }

    /// Puts the mesh `scene` draws on the GPU now, with its tangents, and waits until it is
    /// there (otherwise the first frame that draws it does this).
    pub fn upload_mesh(&mut self, scene: &Scene) -> Result<(), RenderError> {
        let key = self.meshes.key(scene)?;
        self.meshes.on_gpu(&key, true);
        self.queue.submit([]);
        self.device.poll(wgpu::PollType::wait_indefinitely())?;
        Ok(())
    }

    /// Whether `kind`'s tangents are on the GPU (they go up only when an effect needs them).
    pub fn tangents_uploaded(&self, kind: MeshKind) -> bool {
        self.meshes.tangents_uploaded(kind)
    }

    fn depth_view(&mut self, width: u32, height: u32) -> wgpu::TextureView {
        match &self.depth {
            Some((w, h, view)) if *w == width && *h == height => view.clone(),
            _ => {
                let texture = super::texture_2d(
                    &self.device,
                    "punos depth",
                    [width, height],
                    DEPTH_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                    &[],
                );
                let view = texture.create_view(&Default::default());
                self.depth = Some((width, height, view.clone()));
                view
            }
        }
    }

    /// Draws the material maps `images` through the textured path (`fs_textured`, as an
    /// engine draws them) instead of the weave from now on; None: the weave again.
    pub fn set_material_maps(&mut self, images: Option<&MapImages>) {
        self.maps =
            images.map(|i| MaterialMaps::new(&self.device, &self.queue, &self.uniforms_layout, i));
    }

    /// Writes the uniforms for `scene` and records its draw into `encoder`.
    pub fn encode(
        &mut self,
        scene: &Scene,
        target: &Target,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<(), RenderError> {
        self.encode_with(scene, target, encoder, None, None)
    }

    /// The draw passes of a frame of `scene` drawn with `effects` into `format`, and the key
    /// of each one's pipeline.
    fn frame_pipelines(
        &self,
        effects: &ParamValues,
        scene: &Scene,
        format: wgpu::TextureFormat,
    ) -> Result<(&'static [DrawPass], Vec<PipelineKey>), RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        let effect_key = active.shader.layout.effect_key(effects);
        let surfaces = Surfaces::of(scene);
        let passes: &'static [DrawPass] = match self.maps {
            Some(_) => &[DrawPass::Textured],
            None => self.paths.passes(&active.shader.layout, effects, surfaces),
        };
        let keys = passes
            .iter()
            .map(|&pass| pipeline_key(format, &effect_key, pass, surfaces.cull_back))
            .collect();
        Ok((passes, keys))
    }

    /// How many pipelines the next frame of `scene` into `format` builds: none where its
    /// effect set was drawn before. A browser compiles a pipeline in the frame that makes
    /// it, holding the page meanwhile (seconds on a software GPU), so the page says so a
    /// frame before.
    pub fn pipelines_to_build(
        &mut self,
        scene: &Scene,
        format: wgpu::TextureFormat,
    ) -> Result<usize, RenderError> {
        let (effects, _) = self.drawn_effects(scene)?;
        let (_, keys) = self.frame_pipelines(&effects, scene, format)?;
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        Ok(keys
            .iter()
            .filter(|k| !active.pipelines.contains_key(*k))
            .count())
    }

    /// [`Renderer::encode`] with timestamps written around the render pass, and optionally
    /// as one tile of a larger frame.
    pub(super) fn encode_with(
        &mut self,
        scene: &Scene,
        target: &Target,
        encoder: &mut wgpu::CommandEncoder,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites>,
        window: Option<&TileWindow>,
    ) -> Result<(), RenderError> {
        let mesh_key = self.meshes.key(scene)?;
        let (effects, substituted) = self.drawn_effects(scene)?;
        self.last_drawn_with = Some(self.drawn_with_of(&effects, &substituted));
        self.substituted = substituted;
        let (passes, keys) = self.frame_pipelines(&effects, scene, target.format)?;
        let surfaces = Surfaces::of(scene);
        let Some(mut active) = self.active.take() else {
            return Err(RenderError::NoShader);
        };
        let tangents = active.shader.layout.needs_tangents(&effects) || self.maps.is_some();
        for (&pass, key) in passes.iter().zip(&keys) {
            if !active.pipelines.contains_key(key) {
                let spec = PipelineSpec::new(
                    &active.shader.layout,
                    target.format,
                    &effects,
                    pass,
                    surfaces.cull_back,
                );
                let layout = self.maps.as_ref().map_or(&self.weave_layout, |m| &m.layout);
                let pipeline = create_weave_pipeline(
                    &self.device,
                    layout,
                    &active.module,
                    active.ir.as_ref(),
                    &spec,
                );
                self.pipelines_built += 1;
                active.pipelines.insert(key.clone(), pipeline);
            }
        }
        self.active = Some(active);
        self.last_drawn = Some((target.format, effects.clone(), surfaces));
        let wrap = self.meshes.on_gpu(&mesh_key, tangents).wrap;
        let depth = self.depth_view(target.width, target.height);
        let active = self.active.as_ref().expect("put back above");
        let aspect = window.map_or(target.width as f32 / target.height.max(1) as f32, |w| {
            w.aspect
        });
        let mut frame = FrameUniform::new(scene, &active.shader, aspect, wrap);
        if let Some(maps) = &self.maps {
            frame.pattern[3] = maps.repeats;
        }
        if let Some(w) = window {
            frame.view_proj =
                (w.clip * glam::Mat4::from_cols_array_2d(&frame.view_proj)).to_cols_array_2d();
        }
        self.queue
            .write_buffer(&self.frame, 0, bytemuck::bytes_of(&frame));
        self.queue.write_buffer(
            &active.params,
            0,
            &active.shader.layout.encode(&scene.params),
        );

        let mesh = self.meshes.uploaded(&mesh_key);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("punos weave"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(background(target.format)),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0),
                    store: wgpu::StoreOp::Discard,
                }),
            }),
            timestamp_writes,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &active.bind_group, &[]);
        match &self.maps {
            Some(maps) => {
                pass.set_bind_group(1, &maps.empty, &[]);
                let group = if substitute::supersamples(&active.shader.layout, &effects) {
                    &maps.trilinear
                } else {
                    &maps.anisotropic
                };
                pass.set_bind_group(2, group, &[]);
            }
            None => pass.set_bind_group(3, self.prefilter_drawn(&effects), &[]),
        }
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        if tangents {
            let t = mesh.tangents.as_ref().expect("uploaded by `mesh`");
            pass.set_vertex_buffer(1, t.slice(..));
        }
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.set_stencil_reference(1);
        for key in &keys {
            pass.set_pipeline(&active.pipelines[key]);
            pass.draw_indexed(0..mesh.index_count, 0, 0..1);
        }
        Ok(())
    }

    /// Draws `scene` into `target` and submits.
    pub fn render(
        &mut self,
        scene: &Scene,
        target: &Target,
    ) -> Result<wgpu::SubmissionIndex, RenderError> {
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.encode(scene, target, &mut encoder)?;
        Ok(self.queue.submit([encoder.finish()]))
    }

    fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Size(format!(
                "{width}x{height} is outside what this adapter renders in one piece (1..{max} per side)"
            )));
        }
        Ok(())
    }

    /// A render target of the given size that can be read back.
    pub fn offscreen(
        &self,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Offscreen, RenderError> {
        self.check_size(width, height)?;
        let texture = super::texture_2d(
            &self.device,
            "punos offscreen",
            [width, height],
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            &[],
        );
        Ok(Offscreen {
            view: texture.create_view(&Default::default()),
            texture,
            format,
        })
    }

    /// Draws `scene` into `target`, waits until the GPU is done, and says what it cost.
    pub fn render_timed(
        &mut self,
        scene: &Scene,
        target: &Target,
    ) -> Result<FrameTiming, RenderError> {
        let timer = self.timer.take();
        let result = self.render_timed_with(timer.as_ref(), scene, target);
        self.timer = timer;
        result
    }

    fn render_timed_with(
        &mut self,
        timer: Option<&GpuTimer>,
        scene: &Scene,
        target: &Target,
    ) -> Result<FrameTiming, RenderError> {
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.encode_with(
            scene,
            target,
            &mut encoder,
            timer.map(GpuTimer::pass_writes),
            None,
        )?;
        if let Some(t) = timer {
            t.resolve(&mut encoder);
        }
        let started = Instant::now();
        self.queue.submit([encoder.finish()]);
        self.device.poll(wgpu::PollType::wait_indefinitely())?;
        let wall_ms = started.elapsed().as_secs_f64() * 1e3;
        let gpu_ms = match timer {
            Some(t) => t.read_ms(&self.device)?,
            None => None,
        };
        Ok(FrameTiming { gpu_ms, wall_ms })
    }

    /// Whether [`Renderer::render_timed`] reports GPU time on this device.
    pub fn has_gpu_timer(&self) -> bool {
        self.timer.is_some()
    }

    /// The values of `effects` that the bake's programs read, by override name: all a bake
    /// of the loaded pattern depends on among the effects.
    pub(super) fn bake_effects(&self, effects: &ParamValues) -> Result<BakeEffects, RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        Ok(effects_read(
            active.bake_reads(),
            &active.shader.layout,
            effects,
        ))
    }

    /// The bake pipeline of `entry` at `effects` (see [`Renderer::bake_effects`]), built
    /// by `build` where this shader has none yet.
    pub(super) fn bake_pipeline(
        &mut self,
        entry: &'static str,
        effects: &BakeEffects,
        build: impl FnOnce(&ShaderParts) -> Result<wgpu::RenderPipeline, RenderError>,
    ) -> Result<wgpu::RenderPipeline, RenderError> {
        let key = (entry, effects.clone());
        if let Some(p) = self
            .active
            .as_ref()
            .and_then(|a| a.bake_pipelines.get(&key))
        {
            return Ok(p.clone());
        }
        let pipeline = build(&self.shader_parts()?)?;
        self.pipelines_built += 1;
        let active = self.active.as_mut().ok_or(RenderError::NoShader)?;
        active.bake_pipelines.insert(key, pipeline.clone());
        Ok(pipeline)
    }

    /// What a pass of the drawing shader's own entry points (the bake) builds its pipelines
    /// and its own uniforms on.
    pub(super) fn shader_parts(&self) -> Result<ShaderParts<'_>, RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        Ok(ShaderParts {
            module: &active.module,
            uniforms_layout: &self.uniforms_layout,
        })
    }
}

/// The values of `effects` that a program reading `reads` (every effect where `None`)
/// depends on, by override name, each value's bits.
pub(super) fn effects_read(
    reads: Option<&Reads>,
    layout: &ParamLayout,
    effects: &ParamValues,
) -> BakeEffects {
    layout
        .constants(effects)
        .into_iter()
        .filter(|(name, _)| reads.is_none_or(|r| r.overrides.contains(name)))
        .map(|(name, value)| (name, value.to_bits()))
        .collect()
}

/// What a frame is cleared to: a dark blue-grey, in the linear read-back as its f32s' bits
/// (which the drivers cast to u32 exactly).
fn background(format: wgpu::TextureFormat) -> wgpu::Color {
    const LINEAR: [f32; 4] = [0.06, 0.065, 0.075, 1.0];
    let channel: fn(f32) -> f64 = if format == super::pipeline::LINEAR_FORMAT {
        |c| f64::from(c.to_bits())
    } else {
        f64::from
    };
    let [r, g, b, a] = LINEAR.map(channel);
    wgpu::Color { r, g, b, a }
}
