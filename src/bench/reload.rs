//! `punos bench reload`: from a file save to the first frame drawn with the new shader, on
//! the app's own path (the file watcher, the reload state machine, the renderer), headless.
//!
//! Each save changes a constant the fragment shader uses, so every save is a new pipeline
//! for the driver, not a cache hit. As in the app, the text goes to the GPU as soon as it is
//! read (wgpu's parse and the pipeline build) while naga compiles it for punos on a second
//! thread; every other save takes the serial way instead (naga, then the GPU), the baseline
//! in the same run. The time splits into punos's share (the watcher, naga's time the GPU build
//! does not cover, the thread, installing the result) and wgpu's and the driver's (shader
//! module and pipeline build, then the first frame: draw and wait for the GPU).

use crate::gpu::{texture_2d, BuildTiming, Gpu, GpuError, RenderError, Renderer, Target};
use crate::mesh::MeshKind;
use crate::scene::Scene;
use crate::shader::CompiledShader;
use crate::source::reload::{Origin, Reload};
use crate::source::{FileSource, ShaderSource, SourceEvent};
use punos_files::{FileError, WatchError};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Why the reload benchmark stopped.
#[derive(Debug, thiserror::Error)]
pub enum ReloadBenchError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Watch(#[from] WatchError),
    #[error(transparent)]
    File(#[from] FileError),
    #[error("the built-in shader does not compile")]
    BuiltInShader,
    #[error("the nudged shader did not compile")]
    NudgedShader,
    #[error("{0}")]
    Unavailable(String),
    #[error("no file event within 5 s of the save")]
    NoEvent,
    #[error("the built-in shader fails the plain weave's check: {0}")]
    PlainWeaveCheck(String),
}

type Result<T, E = ReloadBenchError> = std::result::Result<T, E>;

pub struct Options {
    /// Saves measured on each path.
    pub saves: usize,
    pub warmup: usize,
    pub width: u32,
    pub height: u32,
}

/// How a save is taken in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// The app's: the GPU builds the text while naga checks it on a second thread.
    Overlapped,
    /// The baseline, in the same run: naga first, then the GPU build.
    Serial,
}

/// Milliseconds of each stage for one save.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub path: Path,
    /// Write call, file event, the watcher's read, hand-over to the app.
    pub event: f64,
    /// naga parse + validate + reflection (beside the GPU build when overlapped).
    pub naga: f64,
    /// wgpu's shader module and the pipeline build, driver included.
    pub pipeline: f64,
    /// Draw at the bench size and wait for the GPU (lavapipe compiles lazily: this holds it).
    pub frame: f64,
    /// From the save to the first frame done.
    pub total: f64,
}

impl Sample {
    /// What punos adds to the way from the save to the frame: everything but the GPU build
    /// and the frame (the watcher, naga where the GPU build does not cover it, the thread,
    /// installing the new shader).
    pub fn punos(&self) -> f64 {
        self.total - self.driver()
    }
    pub fn driver(&self) -> f64 {
        self.pipeline + self.frame
    }
}

pub struct Report {
    pub adapter: String,
    pub options: Options,
    pub samples: Vec<Sample>,
    /// The plain weave's GPU check (`Renderer::check_plain_weave`), milliseconds each: what a
    /// load or a parameter change adds to the next frame of a band-limited scene.
    pub check: Vec<f64>,
    /// The general filter's bake (`Renderer::prefilter_bake_time`), milliseconds each: what a
    /// load or a change of a parameter the pattern reads costs before a prefiltered scene
    /// draws with its maps.
    pub bake: Vec<f64>,
}

/// Runs of the plain weave's check, and of the prefilter's bake, timed after the saves.
const CHECK_RUNS: usize = 20;

/// The prefilter's bake timed `CHECK_RUNS` times, each run for a new weft roundness (a
/// parameter the pattern reads, so each frame bakes anew), as a user dragging its slider.
fn prefilter_bakes(renderer: &mut Renderer) -> Result<Vec<f64>> {
    let layout = renderer.layout()?;
    let mut scene = Scene::new(MeshKind::Plane);
    let set = |scene: &mut Scene, name: &str, text: &str| {
        scene
            .set_text(&layout, name, text)
            .map_err(|e| ReloadBenchError::Unavailable(e.to_string()))
    };
    set(&mut scene, "aa_mode", "prefilter")?;
    let mut bake = Vec::new();
    for i in 0..CHECK_RUNS {
        set(&mut scene, "r", &format!("{}", 1.0 + (i + 1) as f64 * 1e-3))?;
        renderer.render_image(&scene, 64, 48)?;
        let took = renderer.prefilter_bake_time().ok_or_else(|| {
            ReloadBenchError::Unavailable("the prefilter's maps did not bake".into())
        })?;
        bake.push(took.as_secs_f64() * 1e3);
    }
    Ok(bake)
}

/// The weave file with its yarn colour nudged by `i` (a new pipeline every save, the same
/// picture to the eye).
fn variant(i: usize) -> String {
    let needle = "return select(params.weave.weft_color, params.weave.warp_color, warp);";
    assert!(crate::DEFAULT_SHADER.contains(needle), "bench marker moved");
    crate::DEFAULT_SHADER.replacen(
        needle,
        &format!(
            "return select(params.weave.weft_color, params.weave.warp_color, warp) * (1.0 + {}e-9);",
            i + 1
        ),
        1,
    )
}

pub fn run(options: Options) -> Result<Report> {
    let gpu = Gpu::headless()?;
    let mut renderer = gpu.renderer();
    let dir = std::env::temp_dir().join(format!("punos-bench-reload-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(FileError::at(&dir))?;
    let path = dir.join("weave.wgsl");
    std::fs::write(&path, crate::DEFAULT_SHADER).map_err(FileError::at(&path))?;
    let result = (|| -> Result<Vec<Sample>> {
        let (wake_tx, wake_rx) = mpsc::channel();
        let mut source = FileSource::new(
            &path,
            Box::new(move || {
                let _ = wake_tx.send(());
            }),
        )?;
        let mut wait_for = |text: &str| wait_for_text(&mut source, &wake_rx, text);
        wait_for(crate::DEFAULT_SHADER)?;
        let label = path.display().to_string();
        let initial = crate::shader::compile(&label, crate::DEFAULT_SHADER)
            .map_err(|_| ReloadBenchError::BuiltInShader)?;
        renderer.set_shader(&initial)?;
        let mut reload = Reload::new(&label, initial);
        // The first frame builds the pipeline for the target's format; each later shader
        // gets its own when it is installed (`finish_build`), as in the app.
        let texture = texture_2d(
            &gpu.device,
            "bench frame",
            [options.width, options.height],
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        let view = texture.create_view(&Default::default());
        let target = Target {
            view: &view,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            width: options.width,
            height: options.height,
        };
        let scene = Scene::new(MeshKind::Plane);
        let frame = |renderer: &mut Renderer| -> Result<()> {
            renderer.render(&scene, &target)?;
            gpu.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(RenderError::from)?;
            Ok(())
        };
        frame(&mut renderer)?;
        let mut samples = Vec::new();
        for i in 0..options.warmup + 2 * options.saves {
            let text = variant(i);
            let t0 = Instant::now();
            std::fs::write(&path, &text).map_err(FileError::at(&path))?;
            wait_for(&text)?;
            let t_event = Instant::now();
            // Saves alternate between the two paths, so both see the same machine.
            let path = if i % 2 == 0 {
                Path::Overlapped
            } else {
                Path::Serial
            };
            let (candidate, gpu) = take_in(path, &mut reload, &mut renderer, &text)?;
            reload.accept(candidate);
            let t_installed = Instant::now();
            frame(&mut renderer)?;
            let t_frame = Instant::now();
            let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
            if i >= options.warmup {
                samples.push(Sample {
                    path,
                    event: ms(t0, t_event),
                    naga: reload.compile_time().unwrap_or_default().as_secs_f64() * 1e3,
                    pipeline: ms(gpu.started, gpu.finished),
                    frame: ms(t_installed, t_frame),
                    total: ms(t0, t_frame),
                });
            }
            // Saves a person makes are apart; let the watcher's trailing read pass.
            std::thread::sleep(Duration::from_millis(80));
        }
        Ok(samples)
    })();
    let _ = std::fs::remove_dir_all(&dir);
    let samples = result?;
    let mut check = Vec::new();
    let scene = Scene::new(MeshKind::Plane);
    for _ in 0..CHECK_RUNS {
        let t0 = Instant::now();
        renderer
            .check_plain_weave(&scene)?
            .map_err(ReloadBenchError::PlainWeaveCheck)?;
        check.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let bake = prefilter_bakes(&mut renderer)?;
    Ok(Report {
        adapter: gpu.describe(),
        options,
        samples,
        check,
        bake,
    })
}

/// Waits until `source` reports `text` (the save just made), at most 5 s.
fn wait_for_text(source: &mut FileSource, woken: &mpsc::Receiver<()>, text: &str) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        for event in source.poll() {
            match event {
                SourceEvent::Changed(t) if t == text => return Ok(()),
                SourceEvent::Unavailable(why) => return Err(ReloadBenchError::Unavailable(why)),
                _ => {}
            }
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(ReloadBenchError::NoEvent);
        }
        let _ = woken.recv_timeout(left);
    }
}

/// Compiles and installs `text` the `path` way: the compiled shader (for the reload to
/// accept) and when the GPU side built it.
fn take_in(
    path: Path,
    reload: &mut Reload,
    renderer: &mut Renderer,
    text: &str,
) -> Result<(CompiledShader, BuildTiming)> {
    let candidate = match path {
        Path::Overlapped => {
            let gpu_side = &*renderer;
            let (candidate, build) = reload
                .offer_while(text, Origin::File, || {
                    gpu_side.start_build(&crate::shader::program_text(text))
                })
                .ok_or(ReloadBenchError::NudgedShader)?;
            let gpu = renderer.finish_build(&candidate, build)?;
            return Ok((candidate, gpu));
        }
        Path::Serial => reload
            .offer(text, Origin::File)
            .ok_or(ReloadBenchError::NudgedShader)?,
    };
    let build = renderer.start_build(&crate::shader::program_text(text));
    let gpu = renderer.finish_build(&candidate, build)?;
    Ok((candidate, gpu))
}

/// Reads one stage's milliseconds from a sample.
type Stage = fn(&Sample) -> f64;

impl Report {
    pub fn samples(&self, path: Path) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(move |s| s.path == path)
    }

    pub fn print(&self) {
        use crate::measure::percentile;
        let o = &self.options;
        let overlapped = self.samples(Path::Overlapped).count();
        println!("adapter: {}", self.adapter);
        println!(
            "reload: {} saves at {}x{} ({} warm-up saves not counted); milliseconds",
            self.samples.len(),
            o.width,
            o.height,
            o.warmup
        );
        println!(
            "{overlapped} saves the app's way (the GPU builds while naga checks on a second thread), \
             {} the serial way (naga, then the GPU), alternating",
            self.samples.len() - overlapped
        );
        println!("{:<58} {:>8} {:>8} {:>8}", "stage", "p50", "p95", "max");
        let rows: [(&str, Path, Stage); 9] = [
            (
                "save -> file event -> read (watcher)",
                Path::Overlapped,
                |s| s.event,
            ),
            (
                "naga parse + validate + reflect (beside the GPU build)",
                Path::Overlapped,
                |s| s.naga,
            ),
            (
                "punos share: watcher + naga overrun + thread + install",
                Path::Overlapped,
                Sample::punos,
            ),
            (
                "wgpu + driver: shader module + pipeline build",
                Path::Overlapped,
                |s| s.pipeline,
            ),
            (
                "wgpu + driver: first frame (draw + wait for GPU)",
                Path::Overlapped,
                |s| s.frame,
            ),
            (
                "driver share: pipeline + first frame",
                Path::Overlapped,
                Sample::driver,
            ),
            ("total: save -> first frame done", Path::Overlapped, |s| {
                s.total
            }),
            (
                "serial baseline: punos share (watcher + naga + install)",
                Path::Serial,
                Sample::punos,
            ),
            ("serial baseline: total", Path::Serial, |s| s.total),
        ];
        let print_row = |name: &str, v: &[f64]| {
            let max = v.iter().copied().fold(f64::NAN, f64::max);
            println!(
                "{name:<58} {:>8.2} {:>8.2} {:>8.2}",
                percentile(v, 0.5),
                percentile(v, 0.95),
                max
            );
        };
        for (name, path, f) in rows {
            let v: Vec<f64> = self.samples(path).map(f).collect();
            print_row(name, &v);
        }
        // Not on the reload's path: only a band-limited scene runs it, on its next frame.
        print_row(
            "plain weave's GPU check (band-limited scenes only)",
            &self.check,
        );
        // Nor is the bake: a window draws supersampled until its maps are back.
        print_row(
            "general filter's bake (prefiltered scenes only)",
            &self.bake,
        );
    }
}
