//! What a frame costs: GPU time from timestamp queries where the adapter has them
//! (`TIMESTAMP_QUERY`, requested by [`super::Gpu::headless`]), and always the wall time of
//! submit-to-idle with the device polled ([`super::Renderer::render_timed`]). The window
//! and the benchmarks use the same calls.

use super::error::RenderError;
use super::readback::read_buffer;

/// The cost of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTiming {
    /// Time between the start and the end of the render pass on the GPU, from timestamp
    /// queries; None where the adapter has none.
    pub gpu_ms: Option<f64>,
    /// Submit until the device is idle again, measured on the CPU.
    pub wall_ms: f64,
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

    pub(super) fn pass_writes(&self) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: Some(1),
        }
    }

    pub(super) fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, QUERY_BYTES);
    }

    pub(super) fn read_ms(&self, device: &wgpu::Device) -> Result<Option<f64>, RenderError> {
        let bytes = read_buffer(device, &self.readback)?;
        let ticks: &[u64] = bytemuck::cast_slice(&bytes);
        // A driver that wrote nothing (or wrapped) gives no figure rather than a wrong one.
        Ok((ticks[1] > ticks[0]).then(|| (ticks[1] - ticks[0]) as f64 * self.period_ns * 1e-6))
    }
}
