//! The probes: the shader's own `weave_sample`, evaluated on the GPU at given pattern points,
//! its filters over given footprints beside a quadrature of the pattern, and its parallax
//! shift; and the check that the plain weave's analytic filter is the loaded pattern.

use super::check::{check_bands, CheckState, CHECK_COLUMNS, CHECK_FORMAT, UNDRAWN};
use super::error::RenderError;
use super::readback::{read_buffer, TextureReadback};
use super::renderer::{CheckParts, FrameUniform, ProbeParts, Renderer};
use crate::phase::{self, Repeat};
use crate::scene::Scene;
use wgpu::util::DeviceExt;

/// f_wn and its gradient at one point, as the GPU computed them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeSample {
    pub height: f32,
    pub dhdx: f32,
    pub dhdy: f32,
    /// The phase of `a` in cycles, in [0, 1), as the shader feeds it to sin (reduced or
    /// naive per `phase_mode`; without the box-wave shift).
    pub phase: f32,
}

const WORKGROUP: u32 = 64;

/// What gives the pattern over a footprint in [`Renderer::probe_filtered`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootprintFilter {
    /// The plain weave's analytic filter (`aa_mode = bandlimit`), with the scene's harmonics.
    Bandlimit,
    /// The general filter (`aa_mode = prefilter`): the scene's bake of the loaded pattern.
    Prefilter,
    /// A Fibonacci lattice of 10,946 points of the loaded pattern itself over the
    /// footprint, on the GPU: the truth the filters are held to.
    Quadrature,
}

impl FootprintFilter {
    fn entry(self) -> &'static str {
        match self {
            FootprintFilter::Bandlimit => "probe_bandlimited",
            FootprintFilter::Prefilter => "probe_prefiltered",
            FootprintFilter::Quadrature => "probe_quadrature",
        }
    }
}

/// A pixel's footprint in pattern units: the parallelogram point + s dx + t dy, s and t in
/// [-1/2, 1/2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatternFootprint {
    pub point: [f32; 2],
    pub dx: [f32; 2],
    pub dy: [f32; 2],
}

/// The pattern over a footprint: the means of the height, the gradient (per pattern unit)
/// and the warp's share, and the gradient's covariance inside it (xx, xy, yy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredSample {
    pub height: f32,
    pub gradient: [f32; 2],
    pub warp: f32,
    pub covariance: [f32; 3],
}

impl Renderer {
    /// Evaluates the current shader's `weave_sample` at `points` (pattern coordinates) with
    /// `scene`'s parameters, in order. No seam snapping: the probe has no mesh. A point whose
    /// phase is beyond what the reduction keeps (`phase::MAX_PHASE_CYCLES`) is refused.
    pub fn probe(
        &mut self,
        scene: &Scene,
        points: &[[f32; 2]],
    ) -> Result<Vec<ProbeSample>, RenderError> {
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        let k = Repeat::of(&shader, &scene.params).frequency_f64();
        for (i, point) in points.iter().enumerate() {
            for ((name, v), k) in ["x", "y"].iter().zip(point).zip(k) {
                phase::check_phase_reach(name, *v, k)
                    .map_err(|e| RenderError::Size(format!("probe point {i}: {e}")))?;
            }
        }
        Ok(self
            .run_points("probe", scene, points, None)?
            .iter()
            .map(|v| ProbeSample {
                height: v[0],
                dhdx: v[1],
                dhdy: v[2],
                phase: v[3],
            })
            .collect())
    }

    /// The loaded pattern over each of `footprints` as `filter` gives it, with `scene`'s
    /// parameters. The prefilter bakes `scene` first (as a frame drawn with it would);
    /// band-limiting is refused where the plain weave's check finds the loaded pattern is not
    /// the one it filters (as a frame draws the general filter instead).
    pub fn probe_filtered(
        &mut self,
        scene: &Scene,
        filter: FootprintFilter,
        footprints: &[PatternFootprint],
    ) -> Result<Vec<FilteredSample>, RenderError> {
        if footprints.is_empty() {
            return Ok(Vec::new());
        }
        if filter == FootprintFilter::Bandlimit {
            self.check_plain_weave(scene)?
                .map_err(RenderError::NotThePlainWeave)?;
        }
        let maps = match filter {
            FootprintFilter::Prefilter => Some(self.prefilter_baked(scene)?),
            _ => None,
        };
        let points: Vec<[f32; 2]> = footprints
            .iter()
            .flat_map(|f| [f.point, f.dx, f.dy])
            .collect();
        let values = self.run_points(filter.entry(), scene, &points, maps.as_ref())?;
        Ok(values
            .chunks_exact(3)
            .map(|v| FilteredSample {
                height: v[0][0],
                gradient: [v[0][1], v[0][2]],
                warp: v[0][3],
                covariance: [v[1][0], v[1][1], v[1][2]],
            })
            .collect())
    }

    /// Where parallax (`parallax_shift`, `scene`'s depth and steps) moves each point seen
    /// from its direction to the eye (tangent frame, z along the normal), on a flat frame of
    /// unit tangents, the height point-sampled.
    pub fn probe_parallax(
        &mut self,
        scene: &Scene,
        rays: &[([f32; 2], [f32; 3])],
    ) -> Result<Vec<[f32; 2]>, RenderError> {
        if rays.is_empty() {
            return Ok(Vec::new());
        }
        let points: Vec<[f32; 2]> = rays
            .iter()
            .flat_map(|(p, v)| [*p, [v[0], v[1]], [v[2], 0.0]])
            .collect();
        let maps = self.no_prefilter_group();
        let values = self.run_points("probe_parallax", scene, &points, Some(&maps))?;
        Ok(values.chunks_exact(3).map(|v| [v[0][0], v[0][1]]).collect())
    }

    /// Whether the plain weave's analytic filter is the loaded pattern at `scene`'s
    /// parameters, waiting for the answer: see [`Renderer::start_plain_weave_check`].
    pub fn check_plain_weave(&mut self, scene: &Scene) -> Result<Result<(), String>, RenderError> {
        match self.start_plain_weave_check(scene)? {
            CheckState::Done(verdict) => Ok(verdict),
            CheckState::Running(read) => loop {
                if let Some(verdict) = super::check::finish_check(self.device(), &read, true)? {
                    return Ok(verdict);
                }
            },
        }
    }

    /// Starts the check that the plain weave's analytic filter is the loaded pattern at
    /// `scene`'s parameters: `check_vertex` and `check_plain_weave` compare them on the GPU
    /// at a grid of phases over one repeat at zero width and, at the footprints of
    /// [`FOOTPRINTS`], against a quadrature of the weave file's own pattern. A fragment
    /// pass into a target of f32 bits, so it runs on every backend (WebGL2 has no compute,
    /// desktop GL may render no float target).
    pub(super) fn start_plain_weave_check(
        &mut self,
        scene: &Scene,
    ) -> Result<CheckState, RenderError> {
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        if shader.pattern.analytic.is_none() {
            return Ok(CheckState::Done(Err(
                "the weave file claims no analytic filter (`@pattern analytic=`)".into(),
            )));
        }
        let device = self.device().clone();
        let queue = self.queue().clone();
        let frame = FrameUniform::new(scene, &shader, 1.0, [None, None]);
        let bands = check_bands();
        let rows = bands.last().map_or(0, |b| (b.rows[0] + b.rows[1]) as u32);
        let size = [CHECK_COLUMNS, rows];
        let CheckParts {
            pipeline,
            uniforms,
            params,
            frame: frame_buffer,
        } = self.check_parts()?;
        queue.write_buffer(frame_buffer, 0, bytemuck::bytes_of(&frame));
        queue.write_buffer(params, 0, &shader.layout.encode(&scene.params));
        let instances = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("check bands"),
            contents: bytemuck::cast_slice(&bands),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let texture = super::texture_2d(
            &device,
            "check values",
            size,
            CHECK_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            &[],
        );
        let view = texture.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("check"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    resolve_target: None,
                    depth_slice: None,
                    ops: wgpu::Operations {
                        // A texel no band draws keeps this, and fails the verdict (an
                        // unsigned target clears to the integer, here UNDRAWN's bits).
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: UNDRAWN.to_bits() as f64,
                            g: UNDRAWN.to_bits() as f64,
                            b: UNDRAWN.to_bits() as f64,
                            a: UNDRAWN.to_bits() as f64,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, uniforms, &[]);
            pass.set_vertex_buffer(0, instances.slice(..));
            pass.draw(0..6, 0..bands.len() as u32);
        }
        let readback = TextureReadback::copy(&device, &mut encoder, &texture, CHECK_FORMAT, size)?;
        queue.submit([encoder.finish()]);
        Ok(CheckState::Running(readback.start()))
    }

    /// Runs compute entry point `entry` over `points` with `scene`'s uniforms (and `maps`, the
    /// prefilter's, at group 3): one vec4 out per point.
    fn run_points(
        &mut self,
        entry: &'static str,
        scene: &Scene,
        points: &[[f32; 2]],
        maps: Option<&wgpu::BindGroup>,
    ) -> Result<Vec<[f32; 4]>, RenderError> {
        let device = self.device().clone();
        let queue = self.queue().clone();
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        let frame = FrameUniform::new(scene, &shader, 1.0, [None, None]);
        let ProbeParts {
            pipeline,
            io_layout,
            uniforms,
            params,
            frame: frame_buffer,
        } = self.probe_parts(entry, maps.is_some())?;
        queue.write_buffer(frame_buffer, 0, bytemuck::bytes_of(&frame));
        queue.write_buffer(params, 0, &shader.layout.encode(&scene.params));

        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe points"),
            contents: bytemuck::cast_slice(points),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let size = (points.len() * 16) as u64;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe values"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe read-back"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let io = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe io"),
            layout: io_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, uniforms, &[]);
            pass.set_bind_group(1, &io, &[]);
            if let Some(maps) = maps {
                pass.set_bind_group(3, maps, &[]);
            }
            let groups = (points.len() as u32).div_ceil(WORKGROUP);
            // Large inputs go in rows of workgroups: one dimension is limited to 65535.
            let max = device.limits().max_compute_workgroups_per_dimension;
            if groups > max {
                return Err(RenderError::Size(format!(
                    "{} points exceed one dispatch ({} max)",
                    points.len(),
                    max as u64 * WORKGROUP as u64
                )));
            }
            pass.dispatch_workgroups(groups, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
        queue.submit([encoder.finish()]);
        let bytes = read_buffer(&device, &readback)?;
        Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).to_vec())
    }
}
