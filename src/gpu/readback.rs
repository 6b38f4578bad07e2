//! Reading GPU buffers back to the CPU.

use super::error::RenderError;

/// Maps a MAP_READ buffer and copies it out.
#[cfg(target_arch = "wasm32")]
pub(crate) fn read_buffer(
    _device: &wgpu::Device,
    _buffer: &wgpu::Buffer,
) -> Result<Vec<u8>, RenderError> {
    Err(RenderError::Unsupported(
        "reading pictures back needs a blocking wait, which a browser does not allow",
    ))
}

/// Maps a MAP_READ buffer and copies it out.
#[cfg(not(target_arch = "wasm32"))]
pub(crate) fn read_buffer(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
) -> Result<Vec<u8>, RenderError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely())?;
    rx.recv().map_err(|_| RenderError::ReadBackLost)??;
    let bytes = buffer.get_mapped_range(..)?.to_vec();
    buffer.unmap();
    Ok(bytes)
}
