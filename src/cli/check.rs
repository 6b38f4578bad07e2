//! `punos check`: the visual regression gate over goldens, then the numerics gate.

use super::progress::Progress;
use super::validate::{print_diagnostics, Format};
use super::{gpu_with, not_compiled, report, shader_source, ShaderArg};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use punos::shader::{self, CompiledShader};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CheckFormat {
    Text,
    /// Failures also as GitHub Actions workflow commands (`::error file=GOLDEN::...`).
    Github,
}

#[derive(Args)]
pub struct CheckArgs {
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
    /// The goldens alone, without the numerics gate (its hard cases take most of a check's
    /// time): a quick look while editing. CI runs both.
    #[arg(long)]
    goldens_only: bool,
    /// The numerics gate over the hard cases whose name (as the gate prints it, for
    /// example `Sphere`, `"so", "100000"`) contains TEXT: a failed case again, quickly.
    #[arg(long, value_name = "TEXT", conflicts_with = "goldens_only")]
    cases: Option<String>,
    #[arg(long, value_enum, default_value_t = CheckFormat::Text)]
    format: CheckFormat,
    #[command(flatten)]
    shader: ShaderArg,
}

/// Exit status 0: all pass, 1: any fails, 2: cannot run.
pub fn run(args: &CheckArgs) -> ExitCode {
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
    let shader = shader::compile_beside(&label, &source).map_err(|diagnostics| {
        if args.format == CheckFormat::Github {
            print_diagnostics(&diagnostics, Format::Github);
        }
        not_compiled(&diagnostics)
    })?;
    let paths = check::golden_paths(&args.golden)?;
    let (gpu, mut renderer) = gpu_with(&shader)?;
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
    let bad = if args.goldens_only {
        println!("numerics gate: not run (--goldens-only)");
        0
    } else {
        numerics_gate(
            &gpu,
            &mut renderer,
            &shader,
            args.cases.as_deref(),
            &label,
            &annotate,
        )?
    };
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
        let mut golden = match Golden::read(path, &shader.layout) {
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
            // A blessed golden names the shipped weave it was drawn with, so `render --from`
            // draws it with that weave again.
            super::record_pattern(&args.shader, shader, &mut golden.meta.scene);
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

/// The `check` view over the hard-case grid (the cases named with `only`, where given);
/// returns how many cases had a bad pixel. Two renderers take a half each on threads of
/// their own: lavapipe draws a frame this small on one of its threads, so one renderer
/// leaves the other core idle.
fn numerics_gate(
    gpu: &punos::gpu::Gpu,
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    only: Option<&str>,
    label: &str,
    annotate: &Annotate,
) -> Result<usize> {
    use punos::check;
    use std::sync::atomic::{AtomicU64, Ordering};
    let started = Instant::now();
    let all = check::numerics_cases(shader)?;
    let total = all.len();
    let cases: Vec<_> = match only {
        Some(text) => all.into_iter().filter(|c| c.what.contains(text)).collect(),
        None => all,
    };
    if cases.is_empty() {
        // A filter that matches nothing must not pass as a clean gate.
        bail!(
            "--cases {:?}: none of the {total} hard cases is named so",
            only.unwrap_or_default()
        );
    }
    let of_all = if cases.len() < total {
        format!(" (of {total}, --cases)")
    } else {
        String::new()
    };
    let (first, second) = cases.split_at(cases.len() / 2);
    let mut other = gpu.renderer();
    other.set_shader(shader)?;
    // Values, not speed: band-limiting's two paths in one draw (the same pictures as the
    // split a CPU adapter draws, `tests/suite/draws.rs`), one pipeline an effect set instead
    // of four to build.
    for r in [&mut *renderer, &mut other] {
        r.set_path_draw(punos::gpu::PathDraw::OneDraw);
    }
    let done = AtomicU64::new(0);
    // `shown` runs after each case: the progress bar, on the thread that owns it.
    let run = |renderer: &mut punos::gpu::Renderer,
               cases: &[punos::robustness::HardCase],
               shown: &mut dyn FnMut(u64)| {
        let mut bad = Vec::new();
        for case in cases {
            bad.extend(check::numerics_case(renderer, shader, case)?);
            shown(done.fetch_add(1, Ordering::Relaxed) + 1);
        }
        Ok::<_, anyhow::Error>(bad)
    };
    let mut progress = Progress::new("hard cases", cases.len() as u64);
    let bad = std::thread::scope(|scope| {
        let later = scope.spawn(|| run(&mut other, second, &mut |_| {}));
        let mut bad = run(renderer, first, &mut |n| progress.set(n))?;
        bad.extend(later.join().expect("the gate's second half panicked")?);
        progress.set(cases.len() as u64);
        Ok::<_, anyhow::Error>(bad)
    })?;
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
        "numerics gate: {}{of_all} hard cases through the check view in {:.1} s, {}",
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
