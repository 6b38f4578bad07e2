//! The general filter's maps (`aa_mode = prefilter`, `shaders/lib/prefilter.wgsl`): one repeat
//! of the loaded pattern baked by `bake_surface`, the material maps' own bake, into a mip chain
//! of its moments, and how such a bake stands for one set of parameter values. The chain's
//! levels are exact averages of the level below, so every level holds the exact averages of
//! the pattern over its texels (the base level's to its lattice's accuracy).

use super::bake::{BakeKind, BakeRun, BakeSize, BakeTexel};
use super::error::RenderError;
use crate::scene::Scene;
use web_time::{Duration, Instant};

/// Texels per side of the base level: one repeat. A pixel whose footprint spans a texel or two
/// reads the pattern itself (see `PREFILTER_DIRECT_UP_TO`), so finer texels would only move
/// that point.
pub(super) const PREFILTER_SIDE: u32 = 256;

// The split draw's long path reads the taps alone (`prefilter_taps`): a footprint of two threads
// and more, two at least of the base level's texels, from which the taps alone shade a pixel.
const _: () = assert!(2 * PREFILTER_SIDE / crate::shader::pattern_decl::MAX_THREADS >= 2);

/// How the prefilter stands for one set of parameter values.
pub(super) enum PrefilterState {
    /// The base level on its way back.
    Baking {
        run: BakeRun,
        texels: Vec<BakeTexel>,
        started: Instant,
    },
    /// Drawn with; `took` from the bake's start to the maps' upload.
    Ready {
        group: wgpu::BindGroup,
        took: Duration,
    },
}

/// The moments' format: 32-bit floats where the adapter filters them, else 16-bit (whose
/// 11-bit mantissa costs the slope variance some precision where the pixel is nearly resolved).
pub(super) fn prefilter_format(device: &wgpu::Device) -> wgpu::TextureFormat {
    if device
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE)
    {
        wgpu::TextureFormat::Rgba32Float
    } else {
        wgpu::TextureFormat::Rgba16Float
    }
}

/// The layout of group 3 of the weave pipelines: the sampler and the two moment textures.
pub(super) fn prefilter_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    // The filter's probe reads the maps from a compute stage, where the adapter has one.
    let computes = device.limits().max_compute_workgroups_per_dimension > 0;
    let visibility = if computes {
        wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE
    } else {
        wgpu::ShaderStages::FRAGMENT
    };
    super::pipeline::sampled_textures_layout(device, "punos prefilter", 2, visibility)
}

/// One level of the chain: the surface (height, slope x, y, occlusion) and the moments
/// (xx, xy, yy, warp) of each texel, row-major.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct PrefilterLevel {
    pub side: u32,
    pub surface: Vec<[f32; 4]>,
    pub moments: Vec<[f32; 4]>,
}

/// The chain from the baked base level (`side` x `side` texels) down to one texel, each
/// level's texel the mean of the four below it.
pub(super) fn mip_chain(texels: &[BakeTexel], side: u32) -> Vec<PrefilterLevel> {
    let mut levels = vec![PrefilterLevel {
        side,
        surface: texels
            .iter()
            .map(|t| [t.height, t.gradient[0], t.gradient[1], t.occlusion])
            .collect(),
        moments: texels
            .iter()
            .map(|t| [t.second[0], t.second[1], t.second[2], t.warp])
            .collect(),
    }];
    while let Some(below) = levels.last().filter(|l| l.side > 1) {
        let side = below.side / 2;
        let n = below.side as usize;
        let mean = |values: &[[f32; 4]], x: usize, y: usize| {
            let at = |dx, dy| values[(2 * y + dy) * n + 2 * x + dx];
            let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
            std::array::from_fn(|i| 0.25 * (a[i] + b[i] + c[i] + d[i]))
        };
        let level = |values: &[[f32; 4]]| -> Vec<[f32; 4]> {
            (0..side as usize)
                .flat_map(|y| (0..side as usize).map(move |x| (x, y)))
                .map(|(x, y)| mean(values, x, y))
                .collect()
        };
        let next = PrefilterLevel {
            side,
            surface: level(&below.surface),
            moments: level(&below.moments),
        };
        levels.push(next);
    }
    levels
}

/// The bind group of group 3 for `levels` (or a single zero texel where there are none: the
/// weave pipelines always bind group 3, whether or not the scene filters).
pub(super) fn prefilter_group(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    levels: &[PrefilterLevel],
) -> wgpu::BindGroup {
    let format = prefilter_format(device);
    let zero = [PrefilterLevel {
        side: 1,
        surface: vec![[0.0; 4]],
        moments: vec![[0.0; 4]],
    }];
    let levels = if levels.is_empty() { &zero[..] } else { levels };
    let upload = |values: &dyn Fn(&PrefilterLevel) -> &[[f32; 4]]| {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("punos prefilter"),
            size: wgpu::Extent3d {
                width: levels[0].side,
                height: levels[0].side,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (mip, level) in levels.iter().enumerate() {
            let texels = values(level);
            let (bytes, texel_bytes) = match format {
                wgpu::TextureFormat::Rgba32Float => (bytemuck::cast_slice(texels).to_vec(), 16),
                _ => {
                    let halves: Vec<half::f16> = texels
                        .iter()
                        .flatten()
                        .map(|&v| half::f16::from_f32(v))
                        .collect();
                    (bytemuck::cast_slice(&halves).to_vec(), 8)
                }
            };
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: mip as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                &bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(texel_bytes * level.side),
                    rows_per_image: Some(level.side),
                },
                wgpu::Extent3d {
                    width: level.side,
                    height: level.side,
                    depth_or_array_layers: 1,
                },
            );
        }
        texture.create_view(&Default::default())
    };
    let surface = upload(&|l| &l.surface);
    let moments = upload(&|l| &l.moments);
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("punos prefilter"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    super::pipeline::sampled_textures_group(
        device,
        "punos prefilter",
        layout,
        &sampler,
        &[&surface, &moments],
    )
}

/// The size of the prefilter's bake: one repeat, [`PREFILTER_SIDE`] texels a side.
pub(super) const PREFILTER_BAKE: BakeSize = BakeSize {
    side: PREFILTER_SIDE,
    repeats: 1,
};

impl super::Renderer {
    /// Starts the prefilter's bake of `scene`'s pattern: one repeat, its slopes per repeat,
    /// the surface pass alone.
    pub(super) fn start_prefilter_bake(&mut self, scene: &Scene) -> Result<BakeRun, RenderError> {
        self.start_bake(scene, PREFILTER_BAKE, BakeKind::PrefilterSurface)
    }
}

impl PrefilterState {
    /// Advances a bake: the maps once its texels are all back (`wait`: waits for them,
    /// native only); Ok(false) while they are not.
    pub(super) fn advance(
        &mut self,
        renderer: &super::Renderer,
        wait: bool,
    ) -> Result<bool, RenderError> {
        let PrefilterState::Baking {
            run,
            texels,
            started,
        } = self
        else {
            return Ok(true);
        };
        loop {
            if run.done() {
                break;
            }
            match run.step(renderer, wait)? {
                Some(tile) => {
                    let tile_texels = tile.moments();
                    let at = (tile.first_row * PREFILTER_SIDE) as usize;
                    texels[at..at + tile_texels.len()].copy_from_slice(&tile_texels);
                }
                None if !wait => return Ok(false),
                None => {}
            }
        }
        let levels = mip_chain(texels, PREFILTER_SIDE);
        let group = renderer.prefilter_group_of(&levels);
        *self = PrefilterState::Ready {
            group,
            took: started.elapsed(),
        };
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_level_is_the_mean_of_the_one_below_down_to_one_texel() {
        let side = 8u32;
        let texels: Vec<BakeTexel> = (0..side * side)
            .map(|i| BakeTexel {
                height: (i % 7) as f32 / 7.0,
                gradient: [i as f32, -(i as f32) * 0.5],
                second: [(i * i) as f32, 1.0, 2.0],
                warp: (i % 2) as f32,
                ..Default::default()
            })
            .collect();
        let levels = mip_chain(&texels, side);
        assert_eq!(
            levels.iter().map(|l| l.side).collect::<Vec<_>>(),
            [8, 4, 2, 1]
        );
        // The last level is the mean of the whole base, channel by channel.
        let n = texels.len() as f64;
        let mean_height = texels.iter().map(|t| t.height as f64).sum::<f64>() / n;
        let mean_xx = texels.iter().map(|t| t.second[0] as f64).sum::<f64>() / n;
        let top = &levels[3];
        assert!((top.surface[0][0] as f64 - mean_height).abs() < 1e-6);
        assert!((top.moments[0][0] as f64 - mean_xx).abs() < 1e-3);
        assert_eq!(top.moments[0][3], 0.5);
        // A texel of level 1 is its four texels of level 0.
        let l0 = &levels[0].surface;
        let expect = (l0[2][1] + l0[3][1] + l0[10][1] + l0[11][1]) / 4.0;
        assert_eq!(levels[1].surface[1][1], expect);
    }
}
