//! Shared set-up for the GPU tests: one device per test binary (lavapipe in CI).

use punos::gpu::{Gpu, Renderer};
use punos::shader::{self, CompiledShader};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard, OnceLock, TryLockError};
use std::time::{Duration, Instant};

pub struct Shared {
    pub gpu: Gpu,
    /// A renderer for each test the harness runs at once, so that one test's pipelines are
    /// built while another's draw (lavapipe builds a pipeline on one core).
    renderers: Vec<Mutex<Renderer>>,
    pub shader: CompiledShader,
}

pub fn shared() -> &'static Shared {
    static SHARED: OnceLock<Shared> = OnceLock::new();
    SHARED.get_or_init(|| {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("{e}"));
        eprintln!("adapter: {}", gpu.describe());
        let shader =
            shader::compile("weave.wgsl", punos::DEFAULT_SHADER).expect("shipped shader compiles");
        let threads = std::env::var("RUST_TEST_THREADS")
            .ok()
            .and_then(|n| n.parse().ok())
            .or_else(|| std::thread::available_parallelism().ok().map(|n| n.get()))
            .unwrap_or(1)
            .max(1);
        // Each gets the shipped shader when first handed out (`renderer`).
        let renderers = (0..threads).map(|_| Mutex::new(gpu.renderer())).collect();
        Shared {
            gpu,
            renderers,
            shader,
        }
    })
}

/// The renderer, with the shipped shader drawing (put back where a test before left another).
pub fn renderer() -> MutexGuard<'static, Renderer> {
    let shared = shared();
    // Whichever frees first. Each test holds one at a time (one that needs a second builds it
    // from `gpu`); a test that breaks this fails here instead of hanging the run.
    let deadline = Instant::now() + Duration::from_secs(600);
    let mut guard = loop {
        let free = shared.renderers.iter().find_map(|r| match r.try_lock() {
            Ok(guard) => Some(guard),
            Err(TryLockError::Poisoned(p)) => Some(p.into_inner()),
            Err(TryLockError::WouldBlock) => None,
        });
        if let Some(guard) = free {
            break guard;
        }
        assert!(
            Instant::now() < deadline,
            "no renderer came free in 10 min: does a test hold two?"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    if guard.shader().map(|s| &s.hash) != Some(&shared.shader.hash) {
        guard
            .set_shader(&shared.shader)
            .expect("shader builds on the GPU");
    }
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

/// The `punos` binary run in the checkout with `args`.
pub fn punos(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_punos"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("punos runs")
}

/// What a run printed, stdout then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A scratch path of this test binary.
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("punos-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The shipped shader with one line broken; returns its path and the broken line number.
pub fn broken_shader() -> (PathBuf, usize) {
    let src =
        punos::DEFAULT_SHADER.replacen("let r = params.weave.r;", "let r = params.weave.r - ;", 1);
    let line = src.lines().position(|l| l.contains("r - ;")).unwrap() + 1;
    let path = temp("broken.wgsl");
    std::fs::write(&path, src).unwrap();
    (path, line)
}

/// An EXR file's first layer, every channel's samples as stored.
pub type ExrLayer =
    exr::image::Image<exr::image::Layer<exr::image::AnyChannels<exr::image::FlatSamples>>>;

/// The first layer of the EXR file in `bytes`.
pub fn read_exr(bytes: &[u8]) -> ExrLayer {
    use exr::prelude::*;
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .expect("a readable EXR")
}
