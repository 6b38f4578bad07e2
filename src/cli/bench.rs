//! `punos bench`: the measurements, each printed with the adapter it ran on.

use super::progress::Progress;
use super::{gpu_with, load_shader, ShaderArg};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::Path;

/// A benchmark's picture size and timed frames; what is not given keeps the bench's default.
#[derive(Args)]
pub struct BenchSize {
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

pub fn preview(from: &Path, size: &BenchSize) -> Result<()> {
    let shader = load_shader(&ShaderArg::default())?;
    let scene = super::scene_from_file(from, &shader)?;
    let (width, height, frames) = size.or((1050, 810, 5));
    let (gpu, mut renderer) = gpu_with(&shader)?;
    let report = punos::bench::preview::run(&mut renderer, &scene, [width, height], frames)?;
    report.print(&gpu.describe(), &from.display().to_string());
    Ok(())
}

pub fn mesh(out: &Path, runs: usize) -> Result<()> {
    use punos::bench::mesh;
    let shader = load_shader(&ShaderArg::default())?;
    let (gpu, mut renderer) = gpu_with(&shader)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = mesh::write_large(out).with_context(|| format!("writing into {}", out.display()))?;
    let report = mesh::run(&mut renderer, &path, runs).map_err(anyhow::Error::msg)?;
    report.print(&gpu.describe());
    Ok(())
}

/// `punos bake` of every map against `punos render` of a picture as large, each a whole
/// process of this binary (start-up, device, shader, GPU work, encoding, files), in turns.
pub fn bake(out: &Path, size: u32, runs: usize) -> Result<()> {
    let exe = std::env::current_exe().context("finding the punos binary")?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let (maps, shot) = (out.join("bake-maps"), out.join("bake-shot.png"));
    let side = size.to_string();
    let timed = |args: &[&std::ffi::OsStr]| -> Result<f64> {
        let started = std::time::Instant::now();
        let o = std::process::Command::new(&exe).args(args).output()?;
        if !o.status.success() {
            bail!("punos {args:?}: {}", String::from_utf8_lossy(&o.stderr));
        }
        Ok(started.elapsed().as_secs_f64())
    };
    let (mut baked, mut rendered) = (Vec::new(), Vec::new());
    for _ in 0..runs.max(1) {
        baked.push(timed(&[
            "bake".as_ref(),
            "--out".as_ref(),
            maps.as_os_str(),
            "--size".as_ref(),
            side.as_ref(),
            "--gltf".as_ref(),
        ])?);
        rendered.push(timed(&[
            "render".as_ref(),
            "--out".as_ref(),
            shot.as_os_str(),
            "--width".as_ref(),
            side.as_ref(),
            "--height".as_ref(),
            side.as_ref(),
        ])?);
    }
    let gpu = punos::gpu::Gpu::headless()?;
    let (b, r) = (
        punos::measure::median(&baked),
        punos::measure::median(&rendered),
    );
    let bytes: u64 = std::fs::read_dir(&maps)?
        .filter_map(|e| e.ok()?.metadata().ok())
        .map(|m| m.len())
        .sum();
    println!("adapter: {}", gpu.describe());
    println!(
        "{size}x{size}, default scene, whole processes, medians of {} runs each, in turns",
        baked.len()
    );
    println!(
        "punos bake (6 maps + glTF)  {b:8.2} s   {:.1} MB",
        bytes as f64 / 1e6
    );
    println!(
        "punos render (screenshot)   {r:8.2} s   {:.1} MB",
        std::fs::metadata(&shot)?.len() as f64 / 1e6
    );
    println!(
        "bake / screenshot           {:8.2}x   (goal <= 1.5x)",
        b / r
    );
    Ok(())
}

pub fn reload(saves: usize, width: u32, height: u32) -> Result<()> {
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

pub fn accuracy(
    scenes: Vec<String>,
    quick: bool,
    rounds: Option<usize>,
    size: &BenchSize,
    out: &Path,
    shader_arg: &ShaderArg,
) -> Result<()> {
    use punos::bench::{accuracy, plot};
    let mut options = accuracy::Options::new(quick);
    options.scenes = scenes;
    options.rounds = rounds.unwrap_or(options.rounds).max(1);
    (options.width, options.height, options.frames) =
        size.or((options.width, options.height, options.frames));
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
    let report = accuracy::run(&mut renderer, &gpu.describe(), &options, |r| {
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

pub fn effects(
    quick: bool,
    rounds: Option<usize>,
    size: &BenchSize,
    emit: bool,
    out: &Path,
    shader_arg: &ShaderArg,
) -> Result<()> {
    use punos::bench::effects;
    let mut options = effects::Options::new(quick);
    options.rounds = rounds.unwrap_or(options.rounds).max(1);
    let (width, height, frames) = size.or((options.width, options.height, options.frames));
    (options.width, options.height, options.frames) = (width.max(1), height.max(1), frames.max(1));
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
        &options,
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

pub fn phase(samples: usize, shader_arg: &ShaderArg) -> Result<()> {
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
