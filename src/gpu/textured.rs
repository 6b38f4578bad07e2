//! The material maps on the GPU for the textured path (`fs_textured`): base colour, normal
//! and ORM as mipmapped textures with a repeating sampler, bound at group 2: anisotropic
//! for one tap a pixel, trilinear for the supersampled taps.

/// Maps to draw with: `levels[0]` is `side` x `side`, each next level half as wide, every
/// level three RGBA8 images (base colour sRGB-encoded, OpenGL normal, ORM).
pub struct MapImages {
    pub side: u32,
    /// Repeats of the pattern one side of the map spans.
    pub repeats: u32,
    pub levels: Vec<[Vec<u8>; 3]>,
}

/// The uploaded maps and the layout their pipelines are made with.
pub(super) struct MaterialMaps {
    pub(super) layout: wgpu::PipelineLayout,
    pub(super) empty: wgpu::BindGroup,
    /// The maps with a 16x anisotropic sampler: one tap filters the pixel's long footprint.
    pub(super) anisotropic: wgpu::BindGroup,
    /// The maps with a trilinear one, for n x n taps a pixel: each tap's footprint is 1/n of
    /// the pixel's and the taps cover its long axis. lavapipe (Mesa 22.3) filters an
    /// explicit-gradient tap anisotropically over far more than its gradient: 4 x 4 taps
    /// drew the plain weave's plane with RMSE 0.026 against its procedural picture
    /// anisotropic, 0.006 trilinear (`tests/suite/bake.rs`).
    pub(super) trilinear: wgpu::BindGroup,
    pub(super) repeats: f32,
}

impl MaterialMaps {
    pub(super) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        uniforms: &wgpu::BindGroupLayout,
        images: &MapImages,
    ) -> MaterialMaps {
        let maps_layout = super::pipeline::sampled_textures_layout(
            device,
            "punos maps",
            3,
            wgpu::ShaderStages::FRAGMENT,
        );
        let empty_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("punos nothing"),
            entries: &[],
        });
        let layout =
            super::pipeline::pipeline_layout(device, &[uniforms, &empty_layout, &maps_layout]);
        let sampler = |anisotropy_clamp: u16| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("punos maps"),
                address_mode_u: wgpu::AddressMode::Repeat,
                address_mode_v: wgpu::AddressMode::Repeat,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Linear,
                anisotropy_clamp,
                ..Default::default()
            })
        };
        let formats = [
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureFormat::Rgba8Unorm,
            wgpu::TextureFormat::Rgba8Unorm,
        ];
        let views: Vec<wgpu::TextureView> = formats
            .iter()
            .enumerate()
            .map(|(m, format)| {
                let texture = device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("punos map"),
                    size: wgpu::Extent3d {
                        width: images.side,
                        height: images.side,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: images.levels.len() as u32,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: *format,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                    view_formats: &[],
                });
                for (level, data) in images.levels.iter().enumerate() {
                    let side = (images.side >> level).max(1);
                    queue.write_texture(
                        wgpu::TexelCopyTextureInfo {
                            texture: &texture,
                            mip_level: level as u32,
                            origin: wgpu::Origin3d::ZERO,
                            aspect: wgpu::TextureAspect::All,
                        },
                        &data[m],
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(4 * side),
                            rows_per_image: Some(side),
                        },
                        wgpu::Extent3d {
                            width: side,
                            height: side,
                            depth_or_array_layers: 1,
                        },
                    );
                }
                texture.create_view(&Default::default())
            })
            .collect();
        let views: Vec<&wgpu::TextureView> = views.iter().collect();
        let group = |anisotropy_clamp: u16| {
            super::pipeline::sampled_textures_group(
                device,
                "punos maps",
                &maps_layout,
                &sampler(anisotropy_clamp),
                &views,
            )
        };
        let empty = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("punos nothing"),
            layout: &empty_layout,
            entries: &[],
        });
        MaterialMaps {
            layout,
            empty,
            anisotropic: group(16),
            trilinear: group(1),
            repeats: images.repeats as f32,
        }
    }
}
