//! punos: a weave-shader playground.
//!
//! One shader (`shaders/weave.wgsl`), one scene type ([`scene::Scene`]) and one renderer
//! ([`gpu::Renderer`]). Shader text becomes a [`shader::CompiledShader`] (or diagnostics);
//! the renderer draws a scene with it into any texture; everything else (CLI, window, web,
//! benchmarks, tests) drives that same path.

pub mod app;
pub mod bake;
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
pub mod phase;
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

/// A weave file shipped with punos: its name, where it lives in a checkout, its text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pattern {
    pub name: &'static str,
    pub path: &'static str,
    pub source: &'static str,
}

/// The weaves shipped with punos, the seed's plain weave first: each a weave file against
/// the same pattern interface (`shaders/lib/bindings.wgsl`).
pub const PATTERNS: [Pattern; 5] = [
    Pattern {
        name: "plain",
        path: DEFAULT_SHADER_PATH,
        source: DEFAULT_SHADER,
    },
    Pattern {
        name: "twill_2_2",
        path: "shaders/patterns/twill_2_2.wgsl",
        source: include_str!("../shaders/patterns/twill_2_2.wgsl"),
    },
    Pattern {
        name: "twill_3_1",
        path: "shaders/patterns/twill_3_1.wgsl",
        source: include_str!("../shaders/patterns/twill_3_1.wgsl"),
    },
    Pattern {
        name: "basket_2_2",
        path: "shaders/patterns/basket_2_2.wgsl",
        source: include_str!("../shaders/patterns/basket_2_2.wgsl"),
    },
    Pattern {
        name: "satin_5",
        path: "shaders/patterns/satin_5.wgsl",
        source: include_str!("../shaders/patterns/satin_5.wgsl"),
    },
];

impl Pattern {
    /// The shipped weave called `name`.
    pub fn named(name: &str) -> Option<&'static Pattern> {
        PATTERNS.iter().find(|p| p.name == name)
    }
}
