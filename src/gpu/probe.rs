//! The probe: the shader's own `weave_sample`, evaluated on the GPU at given pattern points.

use super::error::RenderError;
use super::readback::read_buffer;
use super::renderer::{FrameUniform, ProbeParts, Renderer};
use crate::scene::Scene;
use crate::weave;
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

impl Renderer {
    /// Evaluates the current shader's `weave_sample` at `points` (pattern coordinates) with
    /// `scene`'s parameters, in order. No seam snapping: the probe has no mesh. A point whose
    /// phase is beyond what the reduction keeps (`weave::MAX_PHASE_CYCLES`) is refused.
    pub fn probe(
        &mut self,
        scene: &Scene,
        points: &[[f32; 2]],
    ) -> Result<Vec<ProbeSample>, RenderError> {
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let device = self.device().clone();
        let queue = self.queue().clone();
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        let k = scene
            .weave_params(&shader.layout)
            .cycles_per_unit()
            .map(|k| k.to_f64());
        for (i, point) in points.iter().enumerate() {
            for ((name, v), k) in ["x", "y"].iter().zip(point).zip(k) {
                weave::check_phase_reach(name, *v, k)
                    .map_err(|e| RenderError::Size(format!("probe point {i}: {e}")))?;
            }
        }
        let frame = FrameUniform::new(scene, &shader, 1.0, None);
        let ProbeParts {
            pipeline,
            io_layout,
            uniforms,
            params,
            frame: frame_buffer,
        } = self.probe_parts()?;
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
        Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&bytes)
            .iter()
            .map(|v| ProbeSample {
                height: v[0],
                dhdx: v[1],
                dhdy: v[2],
                phase: v[3],
            })
            .collect())
    }
}
