//! The punos command line: the arguments, and each command handed to its module in `cli`.

mod cli;

use clap::{Parser, Subcommand};
use cli::app::AppArgs;
use cli::bench::BenchSize;
use cli::check::CheckArgs;
use cli::render::TurntableArgs;
use cli::validate::Format;
use cli::{ParamArgs, ShaderArg};
use punos::mesh::MeshSource;
use std::path::PathBuf;
use std::process::ExitCode;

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
        /// Surface: plane, cylinder, sphere, torus, or a mesh file (.gltf, .glb, .obj: a path,
        /// which is anything with an extension or a slash) [default: plane, or the one in
        /// --from].
        #[arg(long, value_parser = MeshSource::parse)]
        mesh: Option<MeshSource>,
        /// The picture (a name ending in .png), or with --turntable the folder for the frames.
        #[arg(long)]
        out: PathBuf,
        /// [default: 800, or the picture's own with --from a PNG]
        #[arg(long)]
        width: Option<u32>,
        /// [default: 600, or the picture's own with --from a PNG]
        #[arg(long)]
        height: Option<u32>,
        #[command(flatten)]
        turntable: TurntableArgs,
        #[command(flatten)]
        shader: ShaderArg,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Bake the weave into tileable material maps (and a glTF material) in a folder.
    Bake(cli::bake::BakeArgs),
    /// Evaluate the shader's weave function on the GPU at points from a CSV file, or a filter
    /// of it over footprints.
    Probe {
        /// CSV with header `x,y` (pattern coordinates); with --filter `x,y,dx_x,dx_y,dy_x,dy_y`
        /// (the point and the footprint's edges: the parallelogram p + s dx + t dy, s and t in
        /// [-1/2, 1/2]).
        #[arg(long)]
        points: PathBuf,
        /// CSV written with header `x,y,height,dhdx,dhdy`; with --filter the input's columns
        /// and `height,dhdx,dhdy,warp,cov_xx,cov_xy,cov_yy` (the means over the footprint and the
        /// gradient's covariance inside it).
        #[arg(long)]
        out: PathBuf,
        /// Take the pattern over each footprint: by a filter, or by a quadrature of it.
        #[arg(long, value_enum)]
        filter: Option<cli::probe::FilterArg>,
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
        /// Scenes to measure (repeatable): dense, dense-45, grazing, grazing-45, fill, sphere, specular, parallax; default all.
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
    /// The viewport's still frame against the frame drawn while dragging, at the preview
    /// scale the window picks (default: the linen preset, the band-limited sphere, 1050x810).
    Preview {
        /// The scene (preset TOML or punos PNG).
        #[arg(long, default_value = "assets/presets/linen.toml")]
        from: PathBuf,
        #[command(flatten)]
        size: BenchSize,
    },
    /// Loading a mesh file of about a million triangles, part by part (parse, checks,
    /// metric, tangents, upload), against the gltf crate's own read of it; the file is
    /// written into OUT.
    Mesh {
        #[arg(long, default_value = "bench-out")]
        out: PathBuf,
        /// Runs of each (the first is cold).
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
    /// A full set of material maps (`punos bake`) against a screenshot of the same size
    /// (`punos render`), whole processes, alternating.
    Bake {
        #[arg(long, default_value = "bench-out")]
        out: PathBuf,
        #[arg(long, default_value_t = 4096)]
        size: u32,
        #[arg(long, default_value_t = 3)]
        runs: usize,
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

fn main() -> ExitCode {
    #[cfg(unix)]
    cli::ensure_runtime_dir();
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::App(AppArgs {
        size: "1400x860".into(),
        ..Default::default()
    }));
    let result = match command {
        Command::App(args) => cli::app::run(args),
        Command::Validate { file, format } => return cli::validate::run(&file, format),
        Command::Check(args) => return cli::check::run(&args),
        Command::Bake(args) => cli::bake::run(&args),
        Command::Render {
            from,
            mesh,
            out,
            width,
            height,
            turntable,
            shader,
            params,
        } => cli::render::run(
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
            filter,
            shader,
            params,
        } => cli::probe::run(&points, &out, filter, &shader, &params),
        Command::Serve {
            port,
            shader,
            bundle,
        } => cli::serve::run(port, shader, bundle),
        Command::Bench(BenchCommand::Reload {
            saves,
            width,
            height,
        }) => cli::bench::reload(saves, width, height),
        Command::Bench(BenchCommand::Accuracy {
            scenes,
            out,
            quick,
            rounds,
            size,
            shader,
        }) => cli::bench::accuracy(scenes, quick, rounds, &size, &out, &shader),
        Command::Bench(BenchCommand::Effects {
            out,
            quick,
            rounds,
            size,
            emit,
            shader,
        }) => cli::bench::effects(quick, rounds, &size, emit, &out, &shader),
        Command::Bench(BenchCommand::Mesh { out, runs }) => cli::bench::mesh(&out, runs),
        Command::Bench(BenchCommand::Bake { out, size, runs }) => {
            cli::bench::bake(&out, size, runs)
        }
        Command::Bench(BenchCommand::Preview { from, size }) => cli::bench::preview(&from, &size),
        Command::Bench(BenchCommand::Phase { samples, shader }) => {
            cli::bench::phase(samples, &shader)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::report(&e));
            ExitCode::FAILURE
        }
    }
}
