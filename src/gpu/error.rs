//! What can go wrong on the GPU side, with wgpu's own error kept as the cause.

/// Why a frame, a read-back, a probe or a shader install failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no shader has compiled yet")]
    NoShader,
    /// What an error scope caught (validation, out of memory).
    #[error("GPU error: {0}")]
    Wgpu(#[from] wgpu::Error),
    #[error("GPU error: the shader did not build: {0}")]
    Build(#[from] BuildError),
    #[error("GPU error: waiting for the device: {0}")]
    Poll(#[from] wgpu::PollError),
    #[error("GPU error: mapping a read-back buffer: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
    #[error("GPU error: reading a mapped buffer: {0}")]
    MapRange(#[from] wgpu::MapRangeError),
    #[error("GPU error: the device dropped a read-back before it finished")]
    ReadBackLost,
    /// Something this adapter or platform cannot do at all.
    #[error("GPU error: {0}")]
    Unsupported(&'static str),
    #[error("{0}")]
    Size(String),
    #[error("the mesh {0} is not loaded")]
    MeshNotLoaded(String),
    /// Band-limiting asked of a pattern it does not filter (the plain weave's check failed).
    #[error("band-limiting filters the plain weave, not the loaded pattern: {0}")]
    NotThePlainWeave(String),
}

/// Why wgpu could not build a shader text into a module (and the pipeline of the last frame).
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("the shader text is too large to build")]
    TooLarge,
    #[error("wgpu panicked on this shader text")]
    Panicked,
    #[error("{0}")]
    Refused(wgpu::Error),
}
