//! GPU side: device setup, the renderer and its pipelines, read-back, the probe, frame timing
//! and the errors.

pub mod bake;
mod check;
mod error;
mod frame;
mod meshes;
mod picture;
mod pipeline;
mod prefilter;
pub mod preview;
mod probe;
mod readback;
mod renderer;
mod srgb_encode;
mod substitute;
pub mod textured;
mod timing;

pub use error::{BuildError, RenderError};
pub use frame::{FrameUniform, MAX_PICTURE_SIDE};
pub use picture::PendingImage;
pub use pipeline::{BuildTiming, PathDraw, ShaderBuild};
pub use probe::{FilteredSample, FootprintFilter, PatternFootprint, ProbeSample};
pub use renderer::{DrawnWith, Offscreen, Renderer, Target};
pub use srgb_encode::SrgbEncode;
pub use substitute::Substitution;
pub use timing::FrameTiming;

/// A single-level 2D texture: every texture punos makes (depth, offscreen targets, the
/// viewport's) is one.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    [width, height]: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    view_formats: &[wgpu::TextureFormat],
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats,
    })
}

/// A device and queue with the adapter they came from.
pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found ({0}).\n\
         punos renders with any wgpu adapter; without a GPU, install a software Vulkan driver:\n\
         \x20 Debian/Ubuntu: sudo apt-get install mesa-vulkan-drivers   (gives lavapipe, \"llvmpipe\")"
    )]
    NoAdapter(String),
    #[error("the adapter refused to create a device: {0}")]
    Device(String),
}

impl Gpu {
    /// An adapter for offscreen work (CLI, tests, benchmarks). `WGPU_BACKEND` and
    /// `WGPU_ADAPTER_NAME` select one as wgpu documents. (The web gets its device from the
    /// page's canvas instead.)
    #[cfg(not(target_arch = "wasm32"))]
    pub fn headless() -> Result<Gpu, GpuError> {
        pollster::block_on(Self::headless_async())
    }

    #[cfg(not(target_arch = "wasm32"))]
    async fn headless_async() -> Result<Gpu, GpuError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        // Debug builds ask for shader debug info, which naga's SPIR-V writer places by scanning
        // the program's text up to each statement (a tenth of the CPU the edits test took on
        // lavapipe), for graphics debuggers punos does not use. WGPU_DEBUG=1 asks for it again.
        descriptor.flags.remove(wgpu::InstanceFlags::DEBUG);
        let instance = wgpu::Instance::new(descriptor.with_env());
        let adapter = wgpu::util::initialize_adapter_from_env_or_default(&instance, None)
            .await
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let required_features = optional_features(&adapter);
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("punos"),
                required_features,
                required_limits: wgpu::Limits::downlevel_defaults()
                    .using_resolution(adapter.limits()),
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::Device(e.to_string()))?;
        // wgpu's default for an error nobody scoped is to panic. The calls that can fail
        // (shader builds, big read-backs) are scoped and return errors; anything else (a lost
        // device) is reported here and surfaces as a failed read-back, not a crash.
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            eprintln!("punos: GPU error: {e}");
        }));
        Ok(Gpu {
            adapter,
            device,
            queue,
        })
    }

    /// "name (backend, device type)", as the CLI prints it.
    pub fn describe(&self) -> String {
        describe_adapter(&self.adapter.get_info())
    }

    pub fn renderer(&self) -> Renderer {
        Renderer::new(
            &self.device,
            &self.queue,
            PathDraw::for_adapter(&self.adapter.get_info()),
        )
    }
}

/// What punos asks of an adapter where it has it: timestamp queries (the frame-cost figures)
/// and filtering of 32-bit float textures (the prefilter's maps in full precision).
pub fn optional_features(adapter: &wgpu::Adapter) -> wgpu::Features {
    adapter.features() & (wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::FLOAT32_FILTERABLE)
}

pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    format!(
        "{} ({:?}, {:?}, driver {})",
        info.name, info.backend, info.device_type, info.driver_info
    )
}
