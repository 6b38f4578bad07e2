//! What a frame costs: GPU time from timestamp queries where the adapter has them
//! (`TIMESTAMP_QUERY`, requested by [`super::Gpu::headless`]), and always the wall time of
//! submit-to-idle with the device polled. The window and the benchmarks use the same calls.

use super::renderer::{read_buffer, RenderError, Renderer, Target};
use crate::scene::Scene;
use std::time::Instant;

/// The cost of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTiming {
    /// Time between the start and the end of the render pass on the GPU, from timestamp
    /// queries; None where the adapter has none.
    pub gpu_ms: Option<f64>,
    /// Submit until the device is idle again, measured on the CPU.
    pub wall_ms: f64,
}

/// Medians over many frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimingStats {
    pub frames: usize,
    pub gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

impl TimingStats {
    /// The figure to compare settings by: GPU time where measured, else wall time.
    pub fn best_ms(&self) -> f64 {
        self.gpu_ms.unwrap_or(self.wall_ms)
    }

    /// "gpu timestamps" or "wall time (device polled)".
    pub fn source(&self) -> &'static str {
        if self.gpu_ms.is_some() {
            "GPU timestamps"
        } else {
            "wall time, device polled"
        }
    }
}

/// Two timestamps around the render pass, resolved and read back after each frame.
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period_ns: f64,
}

const QUERY_BYTES: u64 = 2 * wgpu::QUERY_SIZE as u64;

impl GpuTimer {
    /// A timer, or None where the device was created without `TIMESTAMP_QUERY`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Option<GpuTimer> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let queries = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("punos frame timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 2,
        });
        let buffer = |label, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: QUERY_BYTES,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(GpuTimer {
            queries,
            resolve: buffer(
                "punos timestamps",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "punos timestamps read-back",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            period_ns: queue.get_timestamp_period() as f64,
        })
    }

    fn pass_writes(&self) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: Some(1),
        }
    }

    fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, QUERY_BYTES);
    }

    fn read_ms(&self, device: &wgpu::Device) -> Result<Option<f64>, RenderError> {
        let bytes = read_buffer(device, &self.readback)?;
        let ticks: &[u64] = bytemuck::cast_slice(&bytes);
        // A driver that wrote nothing (or wrapped) gives no figure rather than a wrong one.
        Ok((ticks[1] > ticks[0]).then(|| (ticks[1] - ticks[0]) as f64 * self.period_ns * 1e-6))
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

impl Renderer {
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
        let mut encoder = self.device().create_command_encoder(&Default::default());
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
        self.queue().submit([encoder.finish()]);
        self.device()
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let wall_ms = started.elapsed().as_secs_f64() * 1e3;
        let gpu_ms = match timer {
            Some(t) => t.read_ms(self.device())?,
            None => None,
        };
        Ok(FrameTiming { gpu_ms, wall_ms })
    }

    /// Whether [`Renderer::render_timed`] reports GPU time on this device.
    pub fn has_gpu_timer(&self) -> bool {
        self.timer.is_some()
    }

    /// Renders `scene` offscreen at `width` x `height` `warmup` times untimed, then `frames`
    /// times timed, and returns the medians.
    pub fn measure(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        warmup: usize,
        frames: usize,
    ) -> Result<TimingStats, RenderError> {
        if frames == 0 {
            return Err(RenderError::Size("timing needs at least one frame".into()));
        }
        let offscreen = self.offscreen(width, height, wgpu::TextureFormat::Rgba8UnormSrgb)?;
        let target = offscreen.target();
        for _ in 0..warmup {
            self.render_timed(scene, &target)?;
        }
        let mut gpu = Vec::with_capacity(frames);
        let mut wall = Vec::with_capacity(frames);
        for _ in 0..frames {
            let t = self.render_timed(scene, &target)?;
            wall.push(t.wall_ms);
            gpu.extend(t.gpu_ms);
        }
        Ok(TimingStats {
            frames,
            // Only a complete set of timestamps makes a GPU figure.
            gpu_ms: (gpu.len() == frames).then(|| median(&mut gpu)),
            wall_ms: median(&mut wall),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
