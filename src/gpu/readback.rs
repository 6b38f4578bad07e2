//! Reading GPU buffers and textures back to the CPU.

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

/// A texture copied into a buffer whose rows are padded to wgpu's copy alignment.
pub(crate) struct TextureReadback {
    buffer: wgpu::Buffer,
    /// Bytes of one row of texels, and of one row in the buffer.
    row: u32,
    padded: u32,
    height: u32,
}

impl TextureReadback {
    /// Allocates the buffer for `size` texels of `format` and records the copy of `texture`
    /// into it; refuses a buffer larger than the adapter allows.
    pub(crate) fn copy(
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        format: wgpu::TextureFormat,
        [width, height]: [u32; 2],
    ) -> Result<TextureReadback, RenderError> {
        let texel = format.block_copy_size(None).expect("colour format");
        let row = width * texel;
        let padded = row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let bytes = padded as u64 * height as u64;
        let limit = device.limits().max_buffer_size;
        if bytes > limit {
            return Err(RenderError::Size(format!(
                "a {width}x{height} picture needs a {:.0} MB read-back buffer; this adapter allows {:.0} MB",
                bytes as f64 / 1e6,
                limit as f64 / 1e6
            )));
        }
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("punos read-back"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        Ok(TextureReadback {
            buffer,
            row,
            padded,
            height,
        })
    }

    /// Waits for the copy (submitted by the caller) and returns the tightly packed rows.
    pub(crate) fn read(self, device: &wgpu::Device) -> Result<Vec<u8>, RenderError> {
        let bytes = read_buffer(device, &self.buffer)?;
        Ok(self.unpad(&bytes))
    }

    /// Starts mapping the buffer (the copy submitted by the caller) without waiting for it.
    pub(crate) fn start(self) -> PendingRead {
        let mapped = std::sync::Arc::new(std::sync::Mutex::new(None));
        let slot = mapped.clone();
        self.buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
            });
        PendingRead {
            readback: self,
            mapped,
        }
    }

    fn unpad(&self, bytes: &[u8]) -> Vec<u8> {
        let (row, padded) = (self.row as usize, self.padded as usize);
        let mut out = Vec::with_capacity(row * self.height as usize);
        for r in 0..self.height as usize {
            out.extend_from_slice(&bytes[r * padded..r * padded + row]);
        }
        out
    }
}

/// A read-back on its way: a browser cannot wait for the GPU, so the caller asks again on
/// a later frame.
pub(crate) struct PendingRead {
    readback: TextureReadback,
    mapped: std::sync::Arc<std::sync::Mutex<Option<Result<(), wgpu::BufferAsyncError>>>>,
}

impl PendingRead {
    /// Whether the buffer is mapped (or failed to be), without taking it; `wait` blocks
    /// until it is (native only).
    pub(crate) fn ready(&self, device: &wgpu::Device, wait: bool) -> Result<bool, RenderError> {
        loop {
            poll_device(device, wait)?;
            let mapped = self
                .mapped
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .is_some();
            if mapped || !wait || cfg!(target_arch = "wasm32") {
                return Ok(mapped);
            }
            // The GPU is done, but another thread's poll of the same device may be the one
            // running this buffer's callback: it lands in a moment.
            std::thread::yield_now();
        }
    }

    /// The rows once the buffer is mapped, None while it is not; `wait` blocks until it is
    /// (native only: a browser maps between frames, whatever is asked).
    pub(crate) fn poll(
        &self,
        device: &wgpu::Device,
        wait: bool,
    ) -> Option<Result<Vec<u8>, RenderError>> {
        if let Err(e) = self.ready(device, wait) {
            return Some(Err(e));
        }
        let mapped = self
            .mapped
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()?;
        Some(mapped.map_err(RenderError::from).and_then(|()| {
            let buffer = &self.readback.buffer;
            let rows = self.readback.unpad(&buffer.get_mapped_range(..)?);
            buffer.unmap();
            Ok(rows)
        }))
    }
}

/// Lets the device run its callbacks; `wait` blocks until its work is done (native only: a
/// browser maps between frames, whatever is asked).
fn poll_device(device: &wgpu::Device, wait: bool) -> Result<(), RenderError> {
    let kind = if wait && !cfg!(target_arch = "wasm32") {
        wgpu::PollType::wait_indefinitely()
    } else {
        wgpu::PollType::Poll
    };
    device.poll(kind)?;
    Ok(())
}
