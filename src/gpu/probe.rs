//! The probe: the shader's own `weave_sample`, evaluated on the GPU at given pattern points;
//! and the check that the plain weave's analytic filter is the loaded pattern.

use super::error::RenderError;
use super::readback::read_buffer;
use super::renderer::{FrameUniform, ProbeParts, Renderer};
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
            .run_points("probe", scene, points)?
            .iter()
            .map(|v| ProbeSample {
                height: v[0],
                dhdx: v[1],
                dhdy: v[2],
                phase: v[3],
            })
            .collect())
    }

    /// Whether the plain weave's analytic filter is the loaded pattern at `scene`'s
    /// parameters: `check_plain_weave` compares them on the GPU at a grid of phases over one
    /// repeat. `Err(why)` names the first point where they differ, or why the check cannot
    /// apply.
    pub fn check_plain_weave(&mut self, scene: &Scene) -> Result<Result<(), String>, RenderError> {
        let shader = self.shader().ok_or(RenderError::NoShader)?.clone();
        if shader.pattern.analytic.is_none() {
            return Ok(Err(
                "the weave file claims no analytic filter (`@pattern analytic=`)".into(),
            ));
        }
        let points = check_points();
        let diffs = match self.run_points(crate::shader::PLAIN_WEAVE_CHECK, scene, &points) {
            Ok(d) => d,
            Err(RenderError::Unsupported(why)) => {
                return Ok(Err(format!(
                    "the check of the analytic filter cannot run here: {why}"
                )))
            }
            Err(e) => return Err(e),
        };
        Ok(plain_weave_verdict(&points, &diffs))
    }

    /// Runs compute entry point `entry` over `points` with `scene`'s uniforms: one vec4 out
    /// per point.
    fn run_points(
        &mut self,
        entry: &'static str,
        scene: &Scene,
        points: &[[f32; 2]],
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
        } = self.probe_parts(entry)?;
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
        Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).to_vec())
    }
}

/// How far the pattern and the analytic filter at zero width may differ and still be one
/// weave: height in [0, 1] and the warp's share to 2e-3, the slope per repeat (about 2 pi
/// at most for the plain weave) to 2e-2. f32 rounding of the two formulations stays below
/// 1e-4; an edit that moves the weave moves it by far more at some point of the grid.
const SAME_HEIGHT: f32 = 2e-3;
const SAME_SLOPE: f32 = 2e-2;

/// Cells per axis of the check's grid of phases over one repeat.
const CHECK_GRID: usize = 64;

/// The check's phases: cell centres nudged off the plain weave's jump lines (every half
/// repeat), where f32 rounding may put the two formulations on either side.
fn check_points() -> Vec<[f32; 2]> {
    let n = CHECK_GRID;
    (0..n * n)
        .map(|i| {
            let (col, row) = (i % n, i / n);
            [
                (col as f32 + 0.37) / n as f32,
                (row as f32 + 0.61) / n as f32,
            ]
        })
        .collect()
}

/// The verdict on the check's differences (height, slope x, slope y, warp) at `points`.
fn plain_weave_verdict(points: &[[f32; 2]], diffs: &[[f32; 4]]) -> Result<(), String> {
    let bad = points.iter().zip(diffs).find(|(_, d)| {
        !(d[0].abs() <= SAME_HEIGHT
            && d[1].abs() <= SAME_SLOPE
            && d[2].abs() <= SAME_SLOPE
            && d[3].abs() <= SAME_HEIGHT)
    });
    match bad {
        None => Ok(()),
        Some((t, d)) => Err(format!(
            "the loaded pattern is not the plain weave the analytic filter is exact for: at phase \
             ({:.3}, {:.3}) of a repeat they differ by {:.3} in height, ({:.3}, {:.3}) in slope \
             and {:.3} in the warp's share",
            t[0], t[1], d[0], d[1], d[2], d[3]
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_names_the_first_point_that_differs() {
        let points = check_points();
        assert_eq!(points.len(), CHECK_GRID * CHECK_GRID);
        // No phase lies on a jump line (t = 0 or 1/2 of a repeat).
        assert!(points.iter().flatten().all(|t| (t * 2.0).fract() > 1e-3));
        let mut diffs = vec![[1e-5f32; 4]; points.len()];
        assert_eq!(plain_weave_verdict(&points, &diffs), Ok(()));
        diffs[70][2] = 0.5;
        let why = plain_weave_verdict(&points, &diffs).unwrap_err();
        assert!(why.contains("0.500) in slope"), "{why}");
        diffs[70][2] = f32::NAN;
        assert!(plain_weave_verdict(&points, &diffs).is_err());
    }
}
