//! The punos command line: thin wrappers over the library.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use punos::gpu::Gpu;
use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::shader::{self, CompiledShader, Diagnostic};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "punos", version, about = "A weave-shader playground")]
struct Cli {
    /// Without a command, punos opens the playground window.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the playground window (the default command).
    App(AppArgs),
    /// Check a shader the way the renderer needs it: naga parse + validate + contract.
    Validate {
        /// The shader file.
        #[arg(default_value = punos::DEFAULT_SHADER_PATH)]
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Visual regression gate: draw every golden PNG in a folder again from its own scene
    /// with the current shader and compare; then the numerics gate (the `check` view over
    /// the hard cases). Exit status 0: all pass, 1: any fails, 2: cannot run.
    Check(CheckArgs),
    /// Render a scene headless into a PNG, or a turntable into a folder.
    Render {
        /// Start from the scene in a punos screenshot (PNG) or a preset (TOML); flags given
        /// as well override it.
        #[arg(long)]
        from: Option<PathBuf>,
        /// Surface [default: plane, or the one in --from].
        #[arg(long, value_enum)]
        mesh: Option<MeshKind>,
        /// The PNG, or with --turntable the folder for the frames.
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 800)]
        width: u32,
        #[arg(long, default_value_t = 600)]
        height: u32,
        #[command(flatten)]
        turntable: TurntableArgs,
        #[command(flatten)]
        shader: ShaderArg,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Evaluate the shader's weave function on the GPU at points from a CSV file.
    Probe {
        /// CSV with header `x,y` (pattern coordinates).
        #[arg(long)]
        points: PathBuf,
        /// CSV written with header `x,y,height,dhdx,dhdy`.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        shader: ShaderArg,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Serve the web playground on 127.0.0.1: the page, the shader, live reload and saves.
    Serve {
        #[arg(long, default_value_t = punos::serve::DEFAULT_PORT)]
        port: u16,
        /// The shader file the page shows, reloads when it changes and saves to.
        #[arg(long, default_value = punos::DEFAULT_SHADER_PATH)]
        shader: PathBuf,
        /// The web bundle (built by `cargo xtask web`).
        #[arg(long, default_value = "web/dist")]
        bundle: PathBuf,
    },
    /// Measurements.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Time from a shader file save to the first frame drawn with it (p50/p95).
    Reload {
        /// Saves measured on each path, the app's and the serial baseline (at least 30 for
        /// the reported figures).
        #[arg(long, default_value_t = 40)]
        saves: usize,
        #[arg(long, default_value_t = 800)]
        width: u32,
        #[arg(long, default_value_t = 600)]
        height: u32,
    },
    /// Render every quality setting, time it, compare it with a reference; writes
    /// accuracy.md, accuracy.csv and accuracy.png. Default size 320x240 and 20 timed frames
    /// per setting after warm-up, the median of 3 rounds (quick: 96x72, 3 frames, 1 round).
    Accuracy {
        /// Scenes to measure (repeatable): dense, dense-45, grazing, grazing-45, fill, sphere; default all.
        #[arg(long = "scene")]
        scenes: Vec<String>,
        #[arg(long, default_value = "bench-out")]
        out: PathBuf,
        /// Small pictures, few frames, fewer settings: a sanity run.
        #[arg(long)]
        quick: bool,
        /// Rounds in which the settings are timed in turn (default 3, quick 1).
        #[arg(long)]
        rounds: Option<usize>,
        #[command(flatten)]
        size: BenchSize,
        #[command(flatten)]
        shader: ShaderArg,
    },
    /// Per effect: frame time on, off through specialisation, and with its code absent from
    /// the shader; writes effects.md. Default size 480x360 and 1 timed frame per round and
    /// variant (quick: 96x72, 2).
    Effects {
        #[arg(long, default_value = "bench-out")]
        out: PathBuf,
        /// Small pictures, one round: a sanity run.
        #[arg(long)]
        quick: bool,
        /// Rounds of on / off / absent measured in turn (default 81, quick 1).
        #[arg(long)]
        rounds: Option<usize>,
        #[command(flatten)]
        size: BenchSize,
        /// Write each code-absent shader as WGSL into OUT/absent/ to read.
        #[arg(long)]
        emit: bool,
        #[command(flatten)]
        shader: ShaderArg,
    },
    /// Phase error of naive and reduced evaluation on the GPU against f64, 1e2..1e6 rad.
    Phase {
        /// Random points per magnitude.
        #[arg(long, default_value_t = 8192)]
        samples: usize,
        #[command(flatten)]
        shader: ShaderArg,
    },
}

#[derive(Args, Default)]
struct AppArgs {
    /// The shader file to watch and edit.
    #[arg(long, default_value = punos::DEFAULT_SHADER_PATH)]
    shader: PathBuf,
    /// Open with the scene of a punos screenshot (PNG) or a preset (TOML).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Window inner size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1400x860")]
    size: String,
    /// Once the viewport first shows the scene, write its rectangle (window pixels) and the
    /// scene there as JSON: for scripts that photograph the window.
    #[arg(long)]
    ready_file: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    Text,
    Json,
    /// GitHub Actions workflow commands: `::error file=F,line=L,col=C::message`.
    Github,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CheckFormat {
    Text,
    /// Failures also as GitHub Actions workflow commands (`::error file=GOLDEN::...`).
    Github,
}

#[derive(Args)]
struct CheckArgs {
    /// The folder of golden PNGs (punos screenshots: each carries its scene).
    #[arg(long)]
    golden: PathBuf,
    /// Where heat maps and golden | now | diff pictures of failures go.
    #[arg(long, default_value = "check-out")]
    out: PathBuf,
    /// SSIM (worst channel) below which a golden fails.
    #[arg(long, default_value_t = punos::check::MIN_SSIM)]
    threshold: f64,
    /// RMSE (worst channel, 0..1) above which a golden fails.
    #[arg(long, default_value_t = punos::check::MAX_RMSE)]
    max_rmse: f64,
    /// Rewrite every golden from its scene with the current shader.
    #[arg(long)]
    bless: bool,
    #[arg(long, value_enum, default_value_t = CheckFormat::Text)]
    format: CheckFormat,
    #[command(flatten)]
    shader: ShaderArg,
}

#[derive(Args)]
struct TurntableArgs {
    /// Render N frames around the camera's target (frame k turned by k*360/N degrees) into
    /// the folder --out: frame-000.png ... each with its scene, and turntable.png animated.
    #[arg(long, value_name = "N")]
    turntable: Option<u32>,
    /// With --turntable: the light stays fixed, or turns with the camera.
    #[arg(long, value_enum, default_value_t = punos::turntable::Light::Fixed)]
    light: punos::turntable::Light,
    /// With --turntable: frames per second of the animated PNG.
    #[arg(long, default_value_t = punos::turntable::DEFAULT_FPS)]
    fps: u32,
}

#[derive(Args, Default)]
struct ShaderArg {
    /// Shader file; default `shaders/weave.wgsl` if present, else the built-in copy.
    #[arg(long)]
    shader: Option<PathBuf>,
}

#[derive(Args)]
struct ParamArgs {
    /// Overall scale s_o.
    #[arg(long, allow_hyphen_values = true)]
    so: Option<String>,
    /// Warp spacing s_a.
    #[arg(long, allow_hyphen_values = true)]
    sa: Option<String>,
    /// Weft width s_e.
    #[arg(long, allow_hyphen_values = true)]
    se: Option<String>,
    /// Weft roundness r.
    #[arg(long, allow_hyphen_values = true)]
    r: Option<String>,
    /// Any shader parameter, NAME=VALUE (repeatable), e.g. `--param r=0.5`.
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
    fn apply(&self, shader: &CompiledShader, scene: &mut Scene) -> Result<()> {
        let named = [
            ("so", &self.so),
            ("sa", &self.sa),
            ("se", &self.se),
            ("r", &self.r),
        ];
        let mut pairs: Vec<(String, String)> = named
            .iter()
            .filter_map(|(n, v)| v.as_ref().map(|v| (n.to_string(), v.clone())))
            .collect();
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
fn ensure_runtime_dir() {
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

/// A benchmark's picture size and timed frames; what is not given keeps the bench's default.
#[derive(Args)]
struct BenchSize {
    /// Picture width (default: see the command's description).
    #[arg(long)]
    width: Option<u32>,
    /// Picture height.
    #[arg(long)]
    height: Option<u32>,
    /// Timed frames (per setting, or per round and variant).
    #[arg(long)]
    frames: Option<usize>,
}

impl BenchSize {
    /// (width, height, frames), each given one replacing its default.
    fn or(&self, (width, height, frames): (u32, u32, usize)) -> (u32, u32, usize) {
        (
            self.width.unwrap_or(width),
            self.height.unwrap_or(height),
            self.frames.unwrap_or(frames),
        )
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    ensure_runtime_dir();
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::App(AppArgs {
        shader: punos::DEFAULT_SHADER_PATH.into(),
        size: "1400x860".into(),
        ..Default::default()
    }));
    let result = match command {
        Command::App(args) => app(args),
        Command::Bench(BenchCommand::Reload {
            saves,
            width,
            height,
        }) => bench_reload(saves, width, height),
        Command::Validate { file, format } => return validate(&file, format),
        Command::Check(args) => return check(&args),
        Command::Render {
            from,
            mesh,
            out,
            width,
            height,
            turntable,
            shader,
            params,
        } => render(
            from.as_deref(),
            mesh,
            &out,
            [width, height],
            &turntable,
            &shader,
            &params,
        ),
        Command::Probe {
            points,
            out,
            shader,
            params,
        } => probe(&points, &out, &shader, &params),
        Command::Bench(BenchCommand::Accuracy {
            scenes,
            out,
            quick,
            rounds,
            size,
            shader,
        }) => {
            let mut options = punos::bench::accuracy::Options::new(quick);
            options.scenes = scenes;
            options.rounds = rounds.unwrap_or(options.rounds).max(1);
            (options.width, options.height, options.frames) =
                size.or((options.width, options.height, options.frames));
            bench_accuracy(&options, &out, &shader)
        }
        Command::Bench(BenchCommand::Phase { samples, shader }) => bench_phase(samples, &shader),
        Command::Bench(BenchCommand::Effects {
            out,
            quick,
            rounds,
            size,
            emit,
            shader,
        }) => {
            let mut options = punos::bench::effects::Options::new(quick);
            options.rounds = rounds.unwrap_or(options.rounds).max(1);
            let (width, height, frames) = size.or((options.width, options.height, options.frames));
            (options.width, options.height, options.frames) =
                (width.max(1), height.max(1), frames.max(1));
            bench_effects(&options, &out, emit, &shader)
        }
        Command::Serve {
            port,
            shader,
            bundle,
        } => serve(port, shader, bundle),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", report(&e));
            ExitCode::FAILURE
        }
    }
}

fn print_diagnostics(diagnostics: &[Diagnostic], format: Format) {
    for d in diagnostics {
        match format {
            Format::Json => println!("{}", d.to_json()),
            Format::Text => println!("{d}"),
            Format::Github => println!("{}", punos::github::diagnostic(d)),
        }
    }
    if format == Format::Text {
        for d in diagnostics.iter().filter(|d| !d.snippet.is_empty()) {
            println!("\n{}", d.snippet);
        }
    }
}

fn validate(file: &Path, format: Format) -> ExitCode {
    let label = file.display().to_string();
    let started = Instant::now();
    let result = match std::fs::read(file) {
        Err(e) => Err(vec![Diagnostic::at(
            &label,
            1,
            1,
            format!("cannot read the shader: {e}"),
        )]),
        Ok(bytes) => match String::from_utf8(bytes) {
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(&e.as_bytes()[..at]).into_owned();
                let file = shader::SourceFile {
                    name: label.clone(),
                    text,
                };
                Err(vec![
                    shader::Composed::new(file, Vec::new()).at(at, "the shader is not valid UTF-8")
                ])
            }
            Ok(source) => shader::compile(&label, &source),
        },
    };
    match result {
        Ok(shader) => {
            if format == Format::Text {
                println!(
                    "{label}: valid ({} parameters, {} effects, {:.1} ms)",
                    shader.layout.fields.len(),
                    shader.layout.effects.len(),
                    started.elapsed().as_secs_f64() * 1e3
                );
            }
            ExitCode::SUCCESS
        }
        Err(diagnostics) => {
            print_diagnostics(&diagnostics, format);
            ExitCode::FAILURE
        }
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
    shader::compile(&label, &source).map_err(|diagnostics| not_compiled(&diagnostics))
}

fn gpu_with(shader: &CompiledShader) -> Result<(Gpu, punos::gpu::Renderer)> {
    let gpu = Gpu::headless()?;
    println!("adapter: {}", gpu.describe());
    let mut renderer = gpu.renderer();
    renderer.set_shader(shader)?;
    Ok((gpu, renderer))
}

/// The shader a scene file is drawn with where no `--shader` is given: the shipped weave it
/// names (its file in this checkout where there is one, else the copy built in), or the
/// default weave file.
fn shader_for_scene(path: &Path) -> Result<CompiledShader> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let Some(name) =
        punos::scene_file::pattern_named(&bytes).with_context(|| format!("{}", path.display()))?
    else {
        return load_shader(&ShaderArg::default());
    };
    let Some(pattern) = punos::Pattern::named(&name) else {
        let shipped: Vec<&str> = punos::PATTERNS.iter().map(|p| p.name).collect();
        anyhow::bail!(
            "{}: the scene names the weave `{name}`, which punos does not ship (it ships {})",
            path.display(),
            shipped.join(", ")
        );
    };
    let source =
        std::fs::read_to_string(pattern.path).unwrap_or_else(|_| pattern.source.to_string());
    shader::compile(pattern.path, &source).map_err(|diagnostics| not_compiled(&diagnostics))
}

/// The scene in a punos PNG or a TOML preset, checked against `shader`.
fn scene_from_file(path: &Path, shader: &CompiledShader) -> Result<Scene> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let shown = path.display();
    if bytes.starts_with(b"\x89PNG") {
        let meta = punos::scene_file::scene_from_png(&bytes, &shader.layout)
            .with_context(|| format!("{shown}"))?;
        if meta.shader_hash != shader.hash {
            eprintln!(
                "note: {shown} was drawn by another shader version ({}); using the current one",
                punos::shader::short_hash(&meta.shader_hash)
            );
        }
        Ok(meta.scene)
    } else {
        let text = String::from_utf8(bytes).with_context(|| format!("{shown}: not UTF-8"))?;
        Ok(punos::scene_file::from_toml(&text, &shader.layout)
            .with_context(|| format!("{shown}"))?)
    }
}

fn render(
    from: Option<&Path>,
    mesh: Option<MeshKind>,
    out: &Path,
    [width, height]: [u32; 2],
    turntable: &TurntableArgs,
    shader_arg: &ShaderArg,
    params: &ParamArgs,
) -> Result<()> {
    let shader = match (from, &shader_arg.shader) {
        (Some(path), None) => shader_for_scene(path)?,
        _ => load_shader(shader_arg)?,
    };
    let mut scene = match from {
        Some(path) => scene_from_file(path, &shader)?,
        None => Scene::new(mesh.unwrap_or(MeshKind::Plane)),
    };
    if let Some(mesh) = mesh {
        scene.mesh = mesh;
    }
    params.apply(&shader, &mut scene)?;
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    if let Some(frames) = turntable.turntable {
        return render_turntable(
            &mut renderer,
            &shader,
            &scene,
            frames,
            [width, height],
            turntable,
            out,
        );
    }
    // What the loaded pattern cannot be drawn with, said before the picture is made.
    let (_, substitutions) = renderer.drawn_effects(&scene)?;
    for s in &substitutions {
        eprintln!("{s}");
    }
    let started = Instant::now();
    let mut progress = Progress::new("tiles", 0);
    let image = renderer.render_image_progress(&scene, width, height, &mut |done, total| {
        progress.set_total(total as u64);
        progress.set(done as u64);
    })?;
    progress.finish();
    let render_ms = started.elapsed().as_secs_f64() * 1e3;
    // The picture carries its scene, so `render --from` and the app can restore it.
    let meta = punos::scene_file::ShotMetadata {
        scene: scene.clone(),
        shader_hash: shader.hash.clone(),
        width,
        height,
        drawn: substitutions.iter().map(ToString::to_string).collect(),
    };
    let png = punos::scene_file::encode_png(&image, &meta)?;
    std::fs::write(out, png).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "rendered {} {width}x{height} to {} in {render_ms:.1} ms (render and read-back)",
        scene.mesh.name(),
        out.display()
    );
    Ok(())
}

fn render_turntable(
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    scene: &Scene,
    frames: u32,
    [width, height]: [u32; 2],
    args: &TurntableArgs,
    out: &Path,
) -> Result<()> {
    use punos::turntable;
    let spec = turntable::Spec {
        frames,
        light: args.light,
        width,
        height,
    };
    let started = Instant::now();
    let first = turntable::frame(scene, 0, frames, args.light);
    let mut writer = turntable::Writer::create(out, &first, &shader.hash, spec, args.fps)?;
    let mut progress = Progress::new("frames", frames as u64);
    turntable::render(renderer, scene, spec, |k, at, image| -> Result<()> {
        writer.frame(k, &at, &image)?;
        progress.set(k as u64 + 1);
        Ok(())
    })?;
    progress.finish();
    let animation = writer.finish()?;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "turntable: {frames} frames {width}x{height} of {} in {} and {} in {seconds:.1} s \
         ({:.0} ms a frame: render, read-back, PNG encoding)",
        scene.mesh.name(),
        out.display(),
        animation.display(),
        1e3 * seconds / frames as f64
    );
    Ok(())
}

/// A progress bar on stderr with an estimate, for work that may take more than a moment:
/// drawn only on a terminal, and only once the work has taken a second.
struct Progress {
    bar: indicatif::ProgressBar,
    started: Instant,
    shown: bool,
}

impl Progress {
    fn new(unit: &str, total: u64) -> Progress {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(total),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "[{{bar:32}}] {{pos}}/{{len}} {unit}, {{elapsed}} so far, about {{eta}} to go"
            ))
            .expect("a valid template")
            .progress_chars("=> "),
        );
        Progress {
            bar,
            started: Instant::now(),
            shown: false,
        }
    }

    fn set_total(&self, total: u64) {
        self.bar.set_length(total);
    }

    fn set(&mut self, done: u64) {
        self.bar.set_position(done);
        if !self.shown && self.started.elapsed().as_secs_f64() > 1.0 {
            use std::io::IsTerminal;
            self.shown = true;
            if std::io::stderr().is_terminal() {
                self.bar
                    .set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
        }
    }

    /// Prints a line on stdout without tearing the bar.
    fn println(&self, line: &str) {
        self.bar.suspend(|| println!("{line}"));
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// An error and its causes on one line. The library's errors often name their cause in
/// their own message already (`path: reason`); a cause said once is not repeated.
fn report(e: &anyhow::Error) -> String {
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

fn check(args: &CheckArgs) -> ExitCode {
    match run_check(args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            let message = report(&e);
            if args.format == CheckFormat::Github {
                let at = punos::github::Location {
                    title: Some("punos check cannot run".into()),
                    ..Default::default()
                };
                println!(
                    "{}",
                    punos::github::command(punos::github::Level::Error, &at, &message)
                );
            }
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

/// The gate; `Ok(false)` where a golden or a hard case fails.
fn run_check(args: &CheckArgs) -> Result<bool> {
    use punos::check;
    use punos::github::{self, Level, Location};
    if !(args.threshold > 0.0 && args.threshold <= 1.0) {
        bail!("--threshold {}: an SSIM floor is in (0, 1]", args.threshold);
    }
    if !(0.0..=1.0).contains(&args.max_rmse) {
        bail!("--max-rmse {}: an RMSE bound is in [0, 1]", args.max_rmse);
    }
    let floors = check::Floors {
        min_ssim: args.threshold,
        max_rmse: args.max_rmse,
    };
    let (label, source) = shader_source(&args.shader)?;
    let shader = shader::compile(&label, &source).map_err(|diagnostics| {
        if args.format == CheckFormat::Github {
            print_diagnostics(&diagnostics, Format::Github);
        }
        not_compiled(&diagnostics)
    })?;
    let paths = check::golden_paths(&args.golden)?;
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    let annotate = |file: &Path, title: &str, message: &str| {
        if args.format == CheckFormat::Github {
            let at = Location {
                file: Some(file.display().to_string()),
                title: Some(title.to_string()),
                ..Default::default()
            };
            println!("{}", github::command(Level::Error, &at, message));
        }
    };
    let failed = check_goldens(args, &mut renderer, &shader, &paths, floors, &annotate)?;
    let bad = numerics_gate(&mut renderer, &shader, &label, &annotate)?;
    Ok(failed == 0 && bad == 0)
}

/// Where `check` reports a failure: a workflow command under `--format github`.
type Annotate<'a> = dyn Fn(&Path, &str, &str) + 'a;

/// Re-renders (or, with `--bless`, rewrites) every golden; returns how many failed.
fn check_goldens(
    args: &CheckArgs,
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    paths: &[PathBuf],
    floors: punos::check::Floors,
    annotate: &Annotate,
) -> Result<usize> {
    use punos::check::{self, CheckError, Golden};
    let started = Instant::now();
    let mut failed = 0;
    let mut progress = Progress::new("goldens", paths.len() as u64);
    for (i, path) in paths.iter().enumerate() {
        let golden = match Golden::read(path, &shader.layout) {
            Ok(golden) => golden,
            // The shader no longer takes the golden's scene: the change broke it.
            Err(CheckError::Scene {
                source: source @ punos::scene_file::SceneFileError::Invalid(_),
                ..
            }) => {
                failed += 1;
                let message = format!(
                    "{}: FAILED, its scene does not fit the shader: {source}",
                    path.display()
                );
                progress.println(&message);
                annotate(path, "visual regression", &message);
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        if args.bless {
            check::bless(renderer, shader, &golden)?;
            progress.println(&format!("{}: blessed", path.display()));
        } else {
            let outcome = check::check_golden(renderer, shader, &golden, floors, &args.out)?;
            let mut line = outcome.summary(floors);
            if let (Some(diff), Some(side)) = (&outcome.heatmap, &outcome.side_by_side) {
                line.push_str(&format!(
                    "; heat map {}, golden | now | diff {}",
                    diff.display(),
                    side.display()
                ));
            }
            progress.println(&line);
            if !outcome.passed {
                failed += 1;
                annotate(path, "visual regression", &line);
            }
        }
        progress.set(i as u64 + 1);
    }
    progress.finish();
    let goldens_s = started.elapsed().as_secs_f64();
    let verb = if args.bless { "blessed" } else { "checked" };
    println!(
        "{verb} {} goldens in {goldens_s:.1} s{}",
        paths.len(),
        if failed > 0 {
            format!(": {failed} FAILED (pictures in {})", args.out.display())
        } else {
            String::new()
        }
    );

    Ok(failed)
}

/// The `check` view over the hard-case grid; returns how many cases had a bad pixel.
fn numerics_gate(
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    label: &str,
    annotate: &Annotate,
) -> Result<usize> {
    use punos::check;
    let started = Instant::now();
    let cases = check::numerics_cases(shader)?;
    let mut bad = Vec::new();
    let mut progress = Progress::new("hard cases", cases.len() as u64);
    for (i, case) in cases.iter().enumerate() {
        if let Some(b) = check::numerics_case(renderer, shader, case)? {
            bad.push(b);
        }
        progress.set(i as u64 + 1);
    }
    progress.finish();
    for b in &bad {
        let message = format!(
            "{}: {} pixels non-finite or out of range in the check view",
            b.what, b.bad_pixels
        );
        println!("numerics gate FAILED: {message}");
        annotate(Path::new(label), "numerics gate", &message);
    }
    println!(
        "numerics gate: {} hard cases through the check view in {:.1} s, {}",
        cases.len(),
        started.elapsed().as_secs_f64(),
        if bad.is_empty() {
            "all clean".to_string()
        } else {
            format!("{} FAILED", bad.len())
        }
    );
    Ok(bad.len())
}

fn probe(points_path: &Path, out: &Path, shader_arg: &ShaderArg, params: &ParamArgs) -> Result<()> {
    let shader = load_shader(shader_arg)?;
    let mut scene = Scene::new(MeshKind::Plane);
    params.apply(&shader, &mut scene)?;
    let file = std::fs::File::open(points_path)
        .with_context(|| format!("reading {}", points_path.display()))?;
    let k = punos::phase::Repeat::of(&shader, &scene.params).frequency_f64();
    let points = punos::points::read_points(file, &points_path.display().to_string(), k)?;
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    let samples = renderer.probe(&scene, &points)?;
    let mut writer =
        csv::Writer::from_path(out).with_context(|| format!("writing {}", out.display()))?;
    writer.write_record(["x", "y", "height", "dhdx", "dhdy"])?;
    for (p, s) in points.iter().zip(&samples) {
        writer.write_record([p[0], p[1], s.height, s.dhdx, s.dhdy].map(|v| v.to_string()))?;
    }
    writer.flush()?;
    println!("probed {} points into {}", points.len(), out.display());
    Ok(())
}

fn serve(port: u16, shader: PathBuf, bundle: PathBuf) -> Result<()> {
    Ok(punos::serve::run(punos::serve::Config {
        bundle,
        shader,
        port,
    })?)
}

fn parse_size(text: &str) -> Result<[f32; 2]> {
    let (w, h) = text
        .split_once('x')
        .with_context(|| format!("size `{text}` is not WIDTHxHEIGHT"))?;
    let side = |s: &str| -> Result<f32> {
        let v: f32 = s.trim().parse().with_context(|| format!("size `{text}`"))?;
        if !(100.0..=16384.0).contains(&v) {
            bail!("size `{text}`: each side must be in 100..16384");
        }
        Ok(v)
    };
    Ok([side(w)?, side(h)?])
}

fn app(args: AppArgs) -> Result<()> {
    use punos::source::FileSource;
    let size = parse_size(&args.size)?;
    let mut options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("punos")
            .with_inner_size(size)
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        centered: true,
        ..Default::default()
    };
    // Timestamp queries where the adapter has them, so the status line shows GPU pass time.
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(setup) = &mut options.wgpu_options.wgpu_setup {
        let base = setup.device_descriptor.clone();
        setup.device_descriptor = std::sync::Arc::new(move |adapter| {
            let mut descriptor = base(adapter);
            descriptor.required_features |= adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
            descriptor
        });
    }
    eframe::run_native(
        "punos",
        options,
        Box::new(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let source = FileSource::new(&args.shader, Box::new(move || ctx.request_repaint()))?;
            let mut app = punos::app::PunosApp::new(cc, Box::new(source));
            if let Some(path) = &args.scene {
                let shader = app.shader().clone();
                app.set_scene(scene_from_file(path, &shader)?)?;
            }
            if let Some(path) = args.ready_file.clone() {
                app.on_shown(move |shown| {
                    let json = serde_json::to_string(shown).expect("serialises");
                    if let Err(e) = std::fs::write(&path, json) {
                        eprintln!("error: writing {}: {e}", path.display());
                    }
                });
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window did not open: {e}"))
}

fn bench_reload(saves: usize, width: u32, height: u32) -> Result<()> {
    if saves < 30 {
        eprintln!("note: {saves} saves; the reported figures use at least 30");
    }
    let report = punos::bench::reload::run(punos::bench::reload::Options {
        saves,
        warmup: 3,
        width,
        height,
    })?;
    report.print();
    Ok(())
}

fn bench_accuracy(
    options: &punos::bench::accuracy::Options,
    out: &Path,
    shader_arg: &ShaderArg,
) -> Result<()> {
    use punos::bench::{accuracy, plot};
    let shader = load_shader(shader_arg)?;
    let (gpu, mut renderer) = gpu_with(&shader)?;
    println!("reference: {}", accuracy::REFERENCE);
    println!("error: {}", accuracy::METRIC);
    println!(
        "timing: {}",
        if renderer.has_gpu_timer() {
            "GPU timestamps"
        } else {
            "wall time with the device polled (no timestamp queries on this adapter)"
        }
    );
    let scenes = if options.scenes.is_empty() {
        accuracy::scenes(&shader.layout)?.len()
    } else {
        options.scenes.len()
    };
    let rows = scenes * (1 + accuracy::settings(options.quick).len());
    let mut progress = Progress::new("settings", rows as u64);
    let mut done = 0;
    let report = accuracy::run(&mut renderer, &gpu.describe(), options, |r| {
        done += 1;
        progress.set(done);
        progress.println(&format!(
            "{:8} {:28} {:9.3} ms  1-SSIM {:.5}  RMSE {:.5}{}",
            r.scene,
            r.setting,
            r.timing.best_ms(),
            r.error.dssim,
            r.error.rmse,
            if r.bad_pixels > 0 {
                format!("  {} BAD PIXELS", r.bad_pixels)
            } else {
                String::new()
            }
        ))
    })?;
    progress.finish();
    print!("{}", report.goals());
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let write = |name: &str, text: &str| -> Result<()> {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write("accuracy.md", &report.markdown())?;
    write("accuracy.csv", &report.csv()?)?;
    plot::pareto_png(&report, &out.join("accuracy.png"))?;
    println!(
        "wrote accuracy.md, accuracy.csv, accuracy.png in {}",
        out.display()
    );
    let problems = report.problems();
    if !problems.is_empty() {
        bail!("sanity checks failed:\n{}", problems.join("\n"));
    }
    Ok(())
}

fn bench_effects(
    options: &punos::bench::effects::Options,
    out: &Path,
    emit: bool,
    shader_arg: &ShaderArg,
) -> Result<()> {
    use punos::bench::effects;
    let shader = load_shader(shader_arg)?;
    let (gpu, _) = gpu_with(&shader)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if emit {
        let dir = out.join("absent");
        std::fs::create_dir_all(&dir)?;
        for e in &shader.layout.effects {
            let off =
                punos::measure::effects::off_value(&e.field.kind).context("an effect kind")?;
            let stripped = punos::shader::strip::without_effect(&shader, &e.field.name, &off)?;
            std::fs::write(
                dir.join(format!("without-{}.wgsl", e.field.name)),
                &stripped.source,
            )?;
        }
        println!("code-absent shaders in {}", dir.display());
    }
    println!(
        "{:28} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "effect", "on ms", "off ms", "absent ms", "on-cost", "off-cost"
    );
    let report = effects::run(
        &shader,
        &gpu.describe(),
        options,
        || gpu.renderer(),
        |r| {
            println!(
                "{:28} {:10.3} {:10.3} {:10.3} {:+8.1}% {:+8.1}%",
                format!("{} = {}", r.effect, r.value),
                r.on_ms,
                r.off_ms,
                r.absent_ms,
                100.0 * r.on_cost,
                100.0 * r.off_cost
            )
        },
    )?;
    println!(
        "timing: {}; noise between identical builds: {:.1} %",
        report.timing,
        100.0 * report.noise
    );
    print!("{}", report.goal());
    let path = out.join("effects.md");
    std::fs::write(&path, report.markdown())
        .with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn bench_phase(samples: usize, shader_arg: &ShaderArg) -> Result<()> {
    use punos::bench::phase;
    if samples == 0 {
        bail!("--samples must be at least 1");
    }
    let shader = load_shader(shader_arg)?;
    let (gpu, mut renderer) = gpu_with(&shader)?;
    let rows = phase::measure(&mut renderer, &[1e2, 1e3, 1e4, 1e5, 1e6], samples)?;
    println!("\n{}", phase::markdown(&gpu.describe(), &rows));
    let ends = phase::measure_range_ends(&mut renderer, samples)?;
    println!("\n{}", phase::range_ends_markdown(&ends));
    Ok(())
}
