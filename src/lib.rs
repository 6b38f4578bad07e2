//! punos: a weave-shader playground.
//!
//! One shader (`shaders/weave.wgsl`), one scene type ([`scene::Scene`]) and one renderer
//! ([`gpu::Renderer`]). Shader text becomes a [`shader::CompiledShader`] (or diagnostics);
//! the renderer draws a scene with it into any texture; everything else (CLI, window, web,
//! benchmarks, tests) drives that same path.

pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod check;
pub mod double_double;
pub mod github;
pub mod gpu;
#[cfg(not(target_arch = "wasm32"))]
pub mod measure;
pub mod mesh;
pub mod points;
#[cfg(not(target_arch = "wasm32"))]
pub mod robustness;
pub mod scene;
pub mod scene_file;
/// `punos serve`, a crate of its own so the playground's server builds without the app.
#[cfg(not(target_arch = "wasm32"))]
pub use punos_serve as serve;
pub mod shader;
pub mod source;
pub mod turntable;
pub mod weave;
#[cfg(target_arch = "wasm32")]
pub mod web;

/// The shader shipped with punos, embedded so the binary works from any directory.
pub const DEFAULT_SHADER: &str = include_str!("../shaders/weave.wgsl");

/// Where the shader lives in a checkout; the default for commands that take a shader file.
pub const DEFAULT_SHADER_PATH: &str = "shaders/weave.wgsl";
