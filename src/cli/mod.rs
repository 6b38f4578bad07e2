//! The subcommands' bodies, and what several of them share: the shader and scene they work
//! with, the GPU, the error line.

pub mod app;
pub mod bake;
pub mod bench;
pub mod check;
pub mod probe;
pub mod progress;
pub mod render;
pub mod serve;
pub mod validate;

use anyhow::{Context, Result};
use clap::Args;
use punos::gpu::Gpu;
use punos::scene::Scene;
use punos::shader::{self, CompiledShader, Diagnostic};
use std::path::{Path, PathBuf};

#[derive(Args, Default)]
pub struct ShaderArg {
    /// Shader file; default `shaders/weave.wgsl` if present, else the built-in copy.
    #[arg(long)]
    pub shader: Option<PathBuf>,
}

#[derive(Args)]
pub struct ParamArgs {
    /// Any parameter of the weave file or the renderer, NAME=VALUE (repeatable), e.g.
    /// `--param r=0.5`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Any effect, NAME=VALUE (repeatable), e.g. `--effect parallax=on --effect aa_mode=bandlimit`
    /// (`--param` takes effects too).
    #[arg(long = "effect", value_name = "NAME=VALUE")]
    effects: Vec<String>,
}

/// `NAME=VALUE` split, or an error naming the flag.
fn name_value(flag: &str, text: &str) -> Result<(String, String)> {
    let (n, v) = text
        .split_once('=')
        .with_context(|| format!("--{flag} `{text}` is not NAME=VALUE"))?;
    Ok((n.trim().to_string(), v.to_string()))
}

impl ParamArgs {
    /// Applies every given value to `scene`, each checked against the shader's layout.
    pub fn apply(&self, shader: &CompiledShader, scene: &mut Scene) -> Result<()> {
        let mut pairs = Vec::new();
        let flagged = self.params.iter().map(|p| ("param", p));
        for (flag, text) in flagged.chain(self.effects.iter().map(|e| ("effect", e))) {
            pairs.push(name_value(flag, text)?);
        }
        for (name, text) in pairs {
            scene.set_text(&shader.layout, &name, &text)?;
        }
        Ok(())
    }
}

/// wgpu's GL backend asks EGL for a Wayland display, and libwayland prints "error:
/// XDG_RUNTIME_DIR is invalid or not set in the environment." when that variable is missing
/// (over ssh, in containers), although a headless render needs no display at all. A private
/// runtime folder, as a login session would give, answers libwayland's question; real errors
/// still print. Runs first, before any thread exists.
#[cfg(unix)]
pub fn ensure_runtime_dir() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let usable = |dir: &Path| std::fs::metadata(dir).is_ok_and(|m| m.is_dir());
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| usable(Path::new(&d))) {
        return;
    }
    let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("punos-runtime-{uid}"));
    let _ = std::fs::create_dir(&dir);
    // Only a folder of our own, closed to others, as the XDG spec asks.
    let ours = std::fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir() && m.uid() == uid)
        && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok();
    if ours {
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// The shader file a command works with, as `(label, source)`.
fn shader_source(arg: &ShaderArg) -> Result<(String, String)> {
    Ok(match &arg.shader {
        Some(path) => (
            path.display().to_string(),
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
        ),
        None if Path::new(punos::DEFAULT_SHADER_PATH).exists() => (
            punos::DEFAULT_SHADER_PATH.to_string(),
            std::fs::read_to_string(punos::DEFAULT_SHADER_PATH)
                .with_context(|| format!("reading {}", punos::DEFAULT_SHADER_PATH))?,
        ),
        None => (
            "built-in weave.wgsl".to_string(),
            punos::DEFAULT_SHADER.to_string(),
        ),
    })
}

fn not_compiled(diagnostics: &[Diagnostic]) -> anyhow::Error {
    let lines: Vec<String> = diagnostics.iter().map(ToString::to_string).collect();
    anyhow::anyhow!("the shader does not compile:\n{}", lines.join("\n"))
}

/// The shader a command works with, compiled; its diagnostics as the error otherwise.
fn load_shader(arg: &ShaderArg) -> Result<CompiledShader> {
    let (label, source) = shader_source(arg)?;
    shader::compile_beside(&label, &source).map_err(|diagnostics| not_compiled(&diagnostics))
}

/// Records in `scene` which shipped weave draws it where `--shader` named the file, so that
/// `render --from` and the window draw the picture with that weave again: the shipped weave
/// whose file this is or whose text it has, else none (the weave file loaded). Without
/// `--shader` the scene keeps the weave it came with.
fn record_pattern(arg: &ShaderArg, shader: &CompiledShader, scene: &mut Scene) {
    let Some(path) = &arg.shader else {
        return;
    };
    let same_file = |shipped: &str| {
        let (Ok(a), Ok(b)) = (path.canonicalize(), Path::new(shipped).canonicalize()) else {
            return false;
        };
        a == b
    };
    scene.pattern = punos::PATTERNS
        .iter()
        .find(|p| p.source == shader.user_source || same_file(p.path))
        .filter(|p| p.path != punos::DEFAULT_SHADER_PATH)
        .map(|p| p.name.to_string());
}

fn gpu_with(shader: &CompiledShader) -> Result<(Gpu, punos::gpu::Renderer)> {
    let gpu = Gpu::headless()?;
    println!("adapter: {}", gpu.describe());
    let mut renderer = gpu.renderer();
    renderer.set_shader(shader)?;
    Ok((gpu, renderer))
}

/// The scene in a punos PNG or a TOML preset, checked against `shader`.
fn scene_from_file(path: &Path, shader: &CompiledShader) -> Result<Scene> {
    Ok(scene_file_read(path, shader)?.scene)
}

/// A scene file as read: its scene, and a picture's own size (a preset has none).
struct SceneFile {
    scene: Scene,
    size: Option<[u32; 2]>,
}

fn scene_file_read(path: &Path, shader: &CompiledShader) -> Result<SceneFile> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let shown = path.display();
    if bytes.starts_with(b"\x89PNG") {
        let meta = punos::scene_file::scene_from_png(&bytes, &shader.layout)
            .with_context(|| format!("{shown}"))?;
        if meta.shader_hash != shader.hash {
            eprintln!(
                "note: {shown} was drawn by another shader version ({}); drawing it with the one \
                 loaded now (--shader FILE names another)",
                punos::shader::short_hash(&meta.shader_hash)
            );
        }
        Ok(SceneFile {
            scene: meta.scene,
            size: Some([meta.width, meta.height]),
        })
    } else {
        let text = String::from_utf8(bytes).with_context(|| format!("{shown}: not UTF-8"))?;
        Ok(SceneFile {
            scene: punos::scene_file::from_toml(&text, &shader.layout)
                .with_context(|| format!("{shown}"))?,
            size: None,
        })
    }
}

/// An error and its causes on one line. The library's errors often name their cause in
/// their own message already (`path: reason`); a cause said once is not repeated.
pub fn report(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !line.contains(&cause) {
            line.push_str(": ");
            line.push_str(&cause);
        }
    }
    line
}

/// The shipped weave a scene file (preset or screenshot) names, if it names one; a name punos
/// does not ship is an error listing those it does.
pub fn scene_pattern(path: &Path) -> Result<Option<&'static punos::Pattern>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let Some(name) =
        punos::scene_file::pattern_named(&bytes).with_context(|| format!("{}", path.display()))?
    else {
        return Ok(None);
    };
    match punos::Pattern::named(&name) {
        Some(pattern) => Ok(Some(pattern)),
        None => {
            let shipped: Vec<&str> = punos::PATTERNS.iter().map(|p| p.name).collect();
            anyhow::bail!(
                "{}: the scene names the weave `{name}`, which punos does not ship (it ships {})",
                path.display(),
                shipped.join(", ")
            )
        }
    }
}
