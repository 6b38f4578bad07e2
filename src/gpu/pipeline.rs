//! The render pipelines of the weave: what each is specialised for (format, effect set, the
//! draw of a split frame, culling), its depth and stencil tests, the GPU side of a shader
//! build, and the layouts they share.

use super::error::{BuildError, RenderError};
use crate::mesh::{FrameVertex, MeshKind, PlainVertex, TANGENT_ATTRIBUTES};
use crate::scene::Scene;
use crate::shader::specialise::Reads;
use crate::shader::{CheckBand, ParamLayout, ParamValues};
use web_time::Instant;

/// What a render pipeline is specialised for: the target's colour format and the effect
/// set (`ParamLayout::effect_key`).
pub(super) type PipelineKey = (wgpu::TextureFormat, Vec<u32>, DrawPass, bool);

/// The pipeline of `pass` for `format`, an effect key and whether back faces are culled.
pub(super) fn pipeline_key(
    format: wgpu::TextureFormat,
    effect_key: &[u32],
    pass: DrawPass,
    cull_back: bool,
) -> PipelineKey {
    (format, effect_key.to_vec(), pass, cull_back)
}

/// What the depth test has to sort out in a frame of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) struct Surfaces {
    /// Back faces are culled: every one lies behind a front face ([`Scene::back_faces_hidden`]),
    /// so drawing them would only shade pixels that are drawn again.
    pub(super) cull_back: bool,
    /// At most one surface is drawn at each pixel: the split draw needs no depth of its own.
    pub(super) one_per_pixel: bool,
}

impl Surfaces {
    pub(super) fn of(scene: &Scene) -> Surfaces {
        let cull_back = scene.back_faces_hidden();
        Surfaces {
            cull_back,
            one_per_pixel: cull_back
                || scene
                    .mesh
                    .builtin()
                    .is_some_and(MeshKind::one_surface_per_pixel),
        }
    }
}

/// How a frame whose pixels take one of two paths (band-limiting: the wide filter or the cut;
/// the general filter: the taps or the pattern sampled on a grid) is drawn. A GPU runs a
/// branch only for the groups of pixels that take it, so one draw costs each pixel its own
/// path (`OneDraw`). A rasteriser that runs both sides of a branch
/// for a group (llvmpipe, on the CPU) makes every pixel pay for both; there `Split` draws
/// the depth alone, marks the long footprints in the stencil, then draws each path, compiled on
/// its own, where the stencil says; llvmpipe skips a group of pixels the stencil test
/// rejects before it shades them. Both give the same picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathDraw {
    OneDraw,
    Split,
}

impl PathDraw {
    /// `Split` on a CPU adapter, `OneDraw` elsewhere.
    pub fn for_adapter(info: &wgpu::AdapterInfo) -> PathDraw {
        if info.device_type == wgpu::DeviceType::Cpu {
            PathDraw::Split
        } else {
            PathDraw::OneDraw
        }
    }

    /// The draws of a frame of `surfaces` with `effects` by a shader with `layout`.
    pub(super) fn passes(
        self,
        layout: &ParamLayout,
        effects: &ParamValues,
        surfaces: Surfaces,
    ) -> &'static [DrawPass] {
        if self == PathDraw::Split && layout.has_two_paths(effects) {
            if surfaces.one_per_pixel {
                &SPLIT_ONE_SURFACE
            } else {
                &SPLIT_ON_DEPTH
            }
        } else {
            &[DrawPass::Whole]
        }
    }
}

/// One draw of a frame: the whole frame, or one of the split draw's. `on_depth`: after the
/// depth alone (`Depth`), keeping to the nearest surface; a mesh with one surface per pixel
/// needs no such draw (see [`Surfaces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum DrawPass {
    Whole,
    /// The material maps drawn back (`fs_textured`), in place of the weave.
    Textured,
    Depth,
    Classify {
        on_depth: bool,
    },
    /// The filter's long footprints (band-limiting's wide filter, the general filter's taps).
    Long {
        on_depth: bool,
    },
    /// Its short ones (the cut, the pattern sampled on the grid).
    Short {
        on_depth: bool,
    },
}

const SPLIT_ON_DEPTH: [DrawPass; 4] = [
    DrawPass::Depth,
    DrawPass::Classify { on_depth: true },
    DrawPass::Long { on_depth: true },
    DrawPass::Short { on_depth: true },
];

const SPLIT_ONE_SURFACE: [DrawPass; 3] = [
    DrawPass::Classify { on_depth: false },
    DrawPass::Long { on_depth: false },
    DrawPass::Short { on_depth: false },
];

impl DrawPass {
    /// The shader's `filter_path` for this draw.
    fn path(self) -> f64 {
        match self {
            DrawPass::Long { .. } => 1.0,
            DrawPass::Short { .. } => 2.0,
            _ => 0.0,
        }
    }

    /// The fragment stage: the `_bits` one where the target holds the bits of f32s in
    /// unsigned integers ([`LINEAR_FORMAT`]).
    fn fragment_entry(self, bits: bool) -> &'static str {
        match (self, bits) {
            (DrawPass::Depth, false) => "fs_depth",
            (DrawPass::Depth, true) => "fs_depth_bits",
            (DrawPass::Classify { .. }, false) => "fs_classify",
            (DrawPass::Classify { .. }, true) => "fs_classify_bits",
            (DrawPass::Textured, false) => "fs_textured",
            (DrawPass::Textured, true) => "fs_textured_bits",
            (_, false) => "fs_main",
            (_, true) => "fs_main_bits",
        }
    }

    /// Whether the draw writes colour.
    fn shades(self) -> bool {
        !matches!(self, DrawPass::Depth | DrawPass::Classify { .. })
    }
}

/// The target of the unclamped linear read-back ([`super::Renderer::render_linear`]): the bits
/// of the f32 colour (`float_bits` in the shader), which every adapter renders; desktop GL
/// without `GL_ARB_color_buffer_float` renders no float target.
pub(super) const LINEAR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;

/// What a render pipeline is made of besides the shader module.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct PipelineSpec {
    format: wgpu::TextureFormat,
    /// The effect set as override constants, `with_tangents` included.
    constants: Vec<(String, f64)>,
    /// Reads the tangent buffer (`vs_main`) or not (`vs_plain`).
    tangents: bool,
    pub(super) pass: DrawPass,
    pub(super) cull_back: bool,
}

impl PipelineSpec {
    pub(super) fn new(
        layout: &ParamLayout,
        format: wgpu::TextureFormat,
        effects: &ParamValues,
        pass: DrawPass,
        cull_back: bool,
    ) -> PipelineSpec {
        let mut constants = layout.constants(effects);
        constants.push((crate::shader::PATH_OVERRIDE.to_string(), pass.path()));
        PipelineSpec {
            format,
            constants,
            // The textured path reads the mesh's tangents, as an engine does.
            tangents: layout.needs_tangents(effects) || pass == DrawPass::Textured,
            pass,
            cull_back,
        }
    }
}

/// The weave program in naga's IR, parsed once per text: each pipeline's own program is
/// specialised from it ([`crate::shader::specialise::specialised`]).
pub(super) struct WeaveIr {
    module: naga::Module,
    info: naga::valid::ModuleInfo,
}

impl WeaveIr {
    /// What the program of `entry_points` reads (see [`crate::shader::specialise::reads`]).
    pub(super) fn reads(&self, entry_points: &[&str]) -> Reads {
        crate::shader::specialise::reads(&self.module, entry_points)
    }

    /// `None` where naga refuses the text: wgpu's build of the same text says why.
    pub(super) fn parse(source: &str) -> Option<WeaveIr> {
        let module = naga::front::wgsl::parse_str(source).ok()?;
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .ok()?;
        Some(WeaveIr { module, info })
    }
}

/// The weave pipeline for `spec`, and without the tangent buffer (`vs_plain`) when no
/// effect needs the frame. Its program is the effect set's alone where `ir` is given (every
/// effect decided in naga's IR before the driver sees it: lavapipe builds the default
/// scene's pipeline about 5x faster so); otherwise `module` with every effect an override
/// constant.
pub(super) fn create_weave_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    ir: Option<&WeaveIr>,
    spec: &PipelineSpec,
) -> wgpu::RenderPipeline {
    let vertex_entry = if spec.tangents { "vs_main" } else { "vs_plain" };
    let fragment_entry = spec.pass.fragment_entry(spec.format == LINEAR_FORMAT);
    let specialised = ir.and_then(|ir| {
        crate::shader::specialise::specialised(
            &ir.module,
            &ir.info,
            &spec.constants,
            &[vertex_entry, fragment_entry],
        )
        .inspect_err(|e| {
            // Drawn all the same, from the whole program; a weave file should never get here.
            let message = format!("punos: a pipeline's program was not specialised: {e}");
            #[cfg(not(target_arch = "wasm32"))]
            eprintln!("{message}");
            #[cfg(target_arch = "wasm32")]
            log::warn!("{message}");
        })
        .ok()
    });
    let own = specialised.map(|program| {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("weave.wgsl, specialised"),
            source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(program)),
        })
    });
    let (module, constants): (&wgpu::ShaderModule, Vec<(&str, f64)>) = match &own {
        Some(own) => (own, Vec::new()),
        None => (
            module,
            spec.constants
                .iter()
                .map(|(n, v)| (n.as_str(), *v))
                .collect(),
        ),
    };
    let options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        ..Default::default()
    };
    let plain = Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<PlainVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &PlainVertex::ATTRIBUTES,
    });
    let tangent = Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<FrameVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &TANGENT_ATTRIBUTES,
    });
    let buffers = if spec.tangents {
        vec![plain, tangent]
    } else {
        vec![plain]
    };
    let targets = [Some(wgpu::ColorTargetState {
        format: spec.format,
        blend: None,
        write_mask: if spec.pass.shades() {
            wgpu::ColorWrites::ALL
        } else {
            wgpu::ColorWrites::empty()
        },
    })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("punos weave"),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vertex_entry),
            compilation_options: options.clone(),
            buffers: &buffers,
        },
        primitive: wgpu::PrimitiveState {
            // Both faces but where back faces are hidden (`Surfaces`): the open cylinder
            // shows its inside; the shader flips the normal on back faces.
            cull_mode: spec.cull_back.then_some(wgpu::Face::Back),
            ..Default::default()
        },
        depth_stencil: Some(depth_stencil(spec.pass)),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment_entry),
            compilation_options: options,
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The plain weave's check (`check_vertex`, `check_plain_weave`): one instance per band of
/// its target, no depth.
pub(super) fn check_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
) -> wgpu::RenderPipeline {
    let instances = [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<CheckBand>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &CheckBand::ATTRIBUTES,
    })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(crate::shader::PLAIN_WEAVE_CHECK),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("check_vertex"),
            compilation_options: Default::default(),
            buffers: &instances,
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(crate::shader::PLAIN_WEAVE_CHECK),
            compilation_options: Default::default(),
            targets: &[Some(super::check::CHECK_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The compute pipeline of the probe's entry point `entry`.
pub(super) fn probe_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// The depth and stencil tests of a draw. The split draw marks the long footprints in the
/// stencil (1), then draws each path where the stencil gives it its pixels. After the depth
/// alone every draw keeps to the nearest surface (depth equal) and writes no depth; on a
/// mesh with one surface per pixel the classification needs no depth test and the paths
/// test and write it as one draw would.
fn depth_stencil(pass: DrawPass) -> wgpu::DepthStencilState {
    let face = |compare, pass_op| wgpu::StencilFaceState {
        compare,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op,
    };
    let keep = wgpu::StencilOperation::Keep;
    // A path's draw after the depth alone, or as one draw would test and write it.
    let later = |on_depth: bool| {
        if on_depth {
            (false, wgpu::CompareFunction::Equal)
        } else {
            (true, wgpu::CompareFunction::Less)
        }
    };
    let ((depth_write, depth_compare), stencil) = match pass {
        DrawPass::Whole | DrawPass::Textured | DrawPass::Depth => {
            ((true, wgpu::CompareFunction::Less), None)
        }
        DrawPass::Classify { on_depth } => (
            (
                false,
                if on_depth {
                    wgpu::CompareFunction::Equal
                } else {
                    wgpu::CompareFunction::Always
                },
            ),
            Some(face(
                wgpu::CompareFunction::Always,
                wgpu::StencilOperation::Replace,
            )),
        ),
        DrawPass::Long { on_depth } => (
            later(on_depth),
            Some(face(wgpu::CompareFunction::Equal, keep)),
        ),
        DrawPass::Short { on_depth } => (
            later(on_depth),
            Some(face(wgpu::CompareFunction::NotEqual, keep)),
        ),
    };
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(depth_write),
        depth_compare: Some(depth_compare),
        stencil: stencil.map_or_else(Default::default, |f| wgpu::StencilState {
            front: f,
            back: f,
            read_mask: 0xff,
            write_mask: 0xff,
        }),
        bias: Default::default(),
    }
}

/// [`create_weave_pipeline`] inside an error scope: wgpu's verdict on it.
pub(super) fn scoped_weave_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    ir: Option<&WeaveIr>,
    spec: &PipelineSpec,
) -> Result<wgpu::RenderPipeline, RenderError> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let pipeline = create_weave_pipeline(device, layout, module, ir, spec);
    match scope_error(scope) {
        None => Ok(pipeline),
        Some(err) => Err(RenderError::Wgpu(err)),
    }
}

/// When the GPU side of a shader build started and ended.
#[derive(Clone, Copy, Debug)]
pub struct BuildTiming {
    pub started: Instant,
    pub finished: Instant,
}

/// What wgpu made of a shader text: its module, and the pipelines of the last frame's draws
/// when there was one.
pub(super) struct GpuBuild {
    pub(super) module: wgpu::ShaderModule,
    pub(super) ir: Option<WeaveIr>,
    pub(super) pipelines: Vec<(PipelineSpec, Result<wgpu::RenderPipeline, RenderError>)>,
    pub(super) timing: BuildTiming,
}

/// The GPU side of a shader build; see [`Renderer::start_build`].
///
/// [`Renderer::start_build`]: super::Renderer::start_build
pub(super) fn build_on_gpu(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    source: &str,
    specialised: bool,
    specs: Vec<PipelineSpec>,
) -> Result<GpuBuild, BuildError> {
    let started = Instant::now();
    // One parse: wgpu takes the IR the pipelines are specialised from, or the text itself
    // where naga refuses it (wgpu then says why, with the text's lines).
    let ir = specialised.then(|| WeaveIr::parse(source)).flatten();
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("weave.wgsl"),
        source: match &ir {
            Some(ir) => wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(ir.module.clone())),
            None => wgpu::ShaderSource::Wgsl(source.into()),
        },
    });
    if let Some(err) = scope_error(scope) {
        return Err(BuildError::Refused(err));
    }
    let pipelines = specs
        .into_iter()
        .map(|spec| {
            let pipeline = scoped_weave_pipeline(device, layout, &module, ir.as_ref(), &spec);
            (spec, pipeline)
        })
        .collect();
    Ok(GpuBuild {
        module,
        ir,
        pipelines,
        timing: BuildTiming {
            started,
            finished: Instant::now(),
        },
    })
}

/// What the GPU made of a shader text ([`Renderer::start_build`]), waiting for punos's own
/// verdict on the same text. `None`: not built yet (in a browser).
///
/// [`Renderer::start_build`]: super::Renderer::start_build
pub struct ShaderBuild {
    pub(super) source: String,
    pub(super) built: Option<Result<GpuBuild, BuildError>>,
}

pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

pub(super) fn pipeline_layout(
    device: &wgpu::Device,
    groups: &[&wgpu::BindGroupLayout],
) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().copied().map(Some).collect();
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("punos"),
        bind_group_layouts: &groups,
        immediate_size: 0,
    })
}

/// The bind group of the uniforms: the shader's parameters (binding 0) and the frame (1).
pub(super) fn uniforms_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    params: &wgpu::Buffer,
    frame: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("punos uniforms"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: params.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: frame.as_entire_binding(),
            },
        ],
    })
}

pub(super) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The layout of a filtering sampler (binding 0) and `textures` filterable 2D float
/// textures (bindings 1..) read by the fragment stage: the material maps', the prefilter's.
pub(super) fn sampled_textures_layout(
    device: &wgpu::Device,
    label: &str,
    textures: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayout {
    let sampler = wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    };
    let texture = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    };
    let entries: Vec<wgpu::BindGroupLayoutEntry> = std::iter::once(sampler)
        .chain((1..=textures).map(texture))
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// The bind group of a [`sampled_textures_layout`]: `sampler` at binding 0, `views` after it.
pub(super) fn sampled_textures_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    sampler: &wgpu::Sampler,
    views: &[&wgpu::TextureView],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> =
        std::iter::once(wgpu::BindingResource::Sampler(sampler))
            .chain(views.iter().map(|v| wgpu::BindingResource::TextureView(v)))
            .enumerate()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: binding as u32,
                resource,
            })
            .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

pub(super) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// What an error scope caught. Native waits for the answer; a browser cannot block, so there
/// the answer goes to the log when it comes (naga has validated the shader before, so a
/// GPU-side refusal is rare).
pub(super) fn scope_error(scope: wgpu::ErrorScopeGuard) -> Option<wgpu::Error> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        pollster::block_on(scope.pop())
    }
    #[cfg(target_arch = "wasm32")]
    {
        let popped = scope.pop();
        wasm_bindgen_futures::spawn_local(async move {
            if let Some(e) = popped.await {
                log::error!("GPU error: {e}");
            }
        });
        None
    }
}
