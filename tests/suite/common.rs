//! Shared set-up for the GPU tests: one device per test binary (lavapipe in CI).

use punos::gpu::{Gpu, Renderer};
use punos::shader::{self, CompiledShader};
use std::sync::{Mutex, MutexGuard, OnceLock};

pub struct Shared {
    pub gpu: Gpu,
    pub renderer: Mutex<Renderer>,
    pub shader: CompiledShader,
}

pub fn shared() -> &'static Shared {
    static SHARED: OnceLock<Shared> = OnceLock::new();
    SHARED.get_or_init(|| {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("{e}"));
        eprintln!("adapter: {}", gpu.describe());
        let shader =
            shader::compile("weave.wgsl", punos::DEFAULT_SHADER).expect("shipped shader compiles");
        let mut renderer = gpu.renderer();
        renderer
            .set_shader(&shader)
            .expect("shader builds on the GPU");
        Shared {
            gpu,
            renderer: Mutex::new(renderer),
            shader,
        }
    })
}

/// The renderer, with the shipped shader drawing.
pub fn renderer() -> MutexGuard<'static, Renderer> {
    let guard = shared().renderer.lock().unwrap_or_else(|p| p.into_inner());
    guard
}

/// The shipped weave file composed with a library whose `module` has `from` replaced by `to`.
pub fn with_library_edit(module: &str, from: &str, to: &str) -> CompiledShader {
    let library = shader::compose::library_edited(module, from, to)
        .unwrap_or_else(|| panic!("{from:?} is not in {module}"));
    let user = shader::SourceFile {
        name: "shaders/weave.wgsl".into(),
        text: punos::DEFAULT_SHADER.into(),
    };
    shader::compile_files(user, library).unwrap_or_else(|e| panic!("{e:?}"))
}
