//! Accuracy against cost: every quality knob of the shader rendered, timed and compared with
//! a reference of much higher quality ([`crate::measure::error`] says which and how).

use crate::gpu::{PathDraw, RenderError, Renderer};
use crate::measure::error::compare_images;
use crate::measure::timing::{measure_frames, TimingStats};
use crate::measure::{median, MeasureError};
use crate::scene::Scene;
use crate::shader::ParamError;

// The benchmark's vocabulary, defined with the measurements the app shares.
pub use crate::measure::error::{
    bad_pixels, error_against_reference, reference_setting, Comparison, ErrorFigures, Setting,
    METRIC, REFERENCE,
};

use super::scenes::supersample;
pub use super::scenes::{scenes, BenchScene};

fn normals(aa: &'static str, normal: &'static str) -> Setting {
    Setting::new(
        &format!("{normal}/{aa}"),
        &[
            ("aa_mode", aa),
            ("normal_mode", normal),
            ("phase_mode", "reduced"),
        ],
    )
}

/// Band-limiting with `count` exact harmonics of the square wave (`bl_harmonics`).
fn harmonics(count: &'static str) -> Setting {
    Setting::new(
        &format!("analytic/bandlimit/h{count}"),
        &[
            ("aa_mode", "bandlimit"),
            ("bl_harmonics", count),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
}

/// Band-limiting with `grid` sigma points (`bl_sigma_points`).
fn sigma_points(grid: &'static str) -> Setting {
    Setting::new(
        &format!("analytic/bandlimit/s{grid}"),
        &[
            ("aa_mode", "bandlimit"),
            ("bl_sigma_points", grid),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
}

/// The general filter with a nearly resolved footprint sampled on a `grid` (`pf_grid`).
fn prefilter_grid(grid: &'static str) -> Setting {
    Setting::new(
        &format!("analytic/prefilter/{grid}"),
        &[
            ("aa_mode", "prefilter"),
            ("pf_grid", grid),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
}

/// A filter's two paths drawn in one draw, with analytic normals.
fn one_draw(filter: &'static str) -> Setting {
    Setting::new(
        &format!("analytic/{filter}/one-draw"),
        &[
            ("aa_mode", filter),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
    .drawn(PathDraw::OneDraw)
}

/// The settings measured, in order; `quick` keeps the cheap ones and a supersampling ladder.
pub fn settings(quick: bool) -> Vec<Setting> {
    let mut out = vec![
        normals("none", "analytic"),
        normals("bandlimit", "analytic"),
        normals("prefilter", "analytic"),
    ];
    if !quick {
        out.extend(["0", "1", "2", "8", "16"].map(harmonics));
        out.push(sigma_points("2x2"));
        out.extend(["2x2", "3x3", "5x5", "8x8"].map(prefilter_grid));
        // Both paths in one draw, where the renderer would split them (same pictures).
        for filter in ["bandlimit", "prefilter"] {
            out.push(one_draw(filter));
        }
    }
    let grids: &[&'static str] = if quick {
        &["2x2", "3x3", "4x4"]
    } else {
        &["2x2", "3x3", "4x4", "5x5", "6x6", "7x7", "8x8"]
    };
    out.extend(grids.iter().map(|n| supersample(n)));
    for normal in ["flat", "paper", "central", "screen"] {
        out.push(normals("none", normal));
        if !quick {
            out.push(normals("bandlimit", normal));
        }
    }
    out.push(Setting::new(
        "analytic/none/naive-phase",
        &[
            ("aa_mode", "none"),
            ("normal_mode", "analytic"),
            ("phase_mode", "naive"),
        ],
    ));
    out
}

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error(transparent)]
    Measure(#[from] MeasureError),
    #[error("no scene `{wanted}` (there are: {known})")]
    UnknownScene { wanted: String, known: String },
    #[error("writing the CSV: {0}")]
    Csv(#[from] csv::Error),
    #[error("writing the CSV: {0}")]
    CsvFlush(#[source] std::io::Error),
    #[error("the CSV is not UTF-8: {0}")]
    CsvText(#[from] std::string::FromUtf8Error),
}

/// One measured point.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: &'static str,
    pub setting: String,
    /// The median round's frame times.
    pub timing: TimingStats,
    /// Each round's frame time (`TimingStats::best_ms`), in the order the rounds ran.
    pub round_ms: Vec<f64>,
    pub error: ErrorFigures,
    pub bad_pixels: usize,
}

impl Row {
    /// How many times less time this row takes than `base`: the median of the rounds' ratios,
    /// each from one round in which both took their turn, so a slow spell of the machine
    /// hits both sides of a ratio alike.
    pub fn speedup_over(&self, base: &Row) -> f64 {
        if self.round_ms.len() != base.round_ms.len() || self.round_ms.is_empty() {
            return base.timing.best_ms() / self.timing.best_ms();
        }
        let ratios: Vec<f64> = base
            .round_ms
            .iter()
            .zip(&self.round_ms)
            .map(|(b, t)| b / t)
            .collect();
        median(&ratios)
    }
}

#[derive(Clone, Debug)]
pub struct Options {
    pub scenes: Vec<String>,
    pub width: u32,
    pub height: u32,
    pub warmup: usize,
    pub frames: usize,
    /// Rounds in which a scene's settings are timed in turn; a setting's time is its median
    /// round (see [`run`]).
    pub rounds: usize,
    pub quick: bool,
}

impl Options {
    /// The full benchmark (or the quick one: tiny pictures, few frames, fewer settings).
    pub fn new(quick: bool) -> Self {
        if quick {
            Options {
                scenes: Vec::new(),
                width: 96,
                height: 72,
                warmup: 1,
                frames: 3,
                rounds: 1,
                quick,
            }
        } else {
            Options {
                scenes: Vec::new(),
                width: 320,
                height: 240,
                warmup: 5,
                frames: 20,
                rounds: 3,
                quick,
            }
        }
    }
}

pub struct Report {
    pub adapter: String,
    pub options: Options,
    pub scenes: Vec<BenchScene>,
    pub rows: Vec<Row>,
    /// The cost of the normal methods, measured interleaved (see [`normal_cost`]).
    pub normal_cost: Option<NormalCost>,
    /// The general filter's last bake (the last scene's), from its start to its maps'
    /// upload, where a setting prefiltered.
    pub prefilter_bake_ms: Option<f64>,
}

/// Frame times of the normal methods on one scene, each the median over `rounds` of the
/// per-round median, the methods interleaved round by round so that load on the machine
/// hits them alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalCost {
    pub scene: &'static str,
    pub rounds: usize,
    pub flat_ms: f64,
    pub analytic_ms: f64,
    pub central_ms: f64,
}

impl NormalCost {
    /// (analytic - flat) / (central - flat): the goal is at most 1/3.
    pub fn ratio(&self) -> f64 {
        (self.analytic_ms - self.flat_ms) / (self.central_ms - self.flat_ms)
    }
}

/// Measures flat, analytic and central normals on `bench` interleaved.
pub fn normal_cost(
    renderer: &mut Renderer,
    bench: &BenchScene,
    options: &Options,
    rounds: usize,
) -> Result<NormalCost, BenchError> {
    let layout = renderer.layout()?;
    let methods = ["flat", "analytic", "central"];
    let scenes: Vec<Scene> = methods
        .iter()
        .map(|m| normals("none", m).apply(&bench.scene, &layout))
        .collect::<Result<_, _>>()?;
    let mut times = vec![Vec::new(); methods.len()];
    for _ in 0..rounds.max(1) {
        for (scene, t) in scenes.iter().zip(&mut times) {
            let stats = measure_frames(
                renderer,
                scene,
                options.width,
                options.height,
                options.warmup,
                options.frames,
            )?;
            t.push(stats.best_ms());
        }
    }
    Ok(NormalCost {
        scene: bench.name,
        rounds: rounds.max(1),
        flat_ms: median(&times[0]),
        analytic_ms: median(&times[1]),
        central_ms: median(&times[2]),
    })
}

/// The round with the median frame time.
fn median_round(mut rounds: Vec<TimingStats>) -> TimingStats {
    rounds.sort_by(|a, b| a.best_ms().total_cmp(&b.best_ms()));
    rounds[(rounds.len() - 1) / 2]
}

/// Runs the benchmark; `progress` hears about each row as it is measured. A scene's settings
/// are rendered and compared first, then timed in `rounds` rounds, each setting in turn: on
/// a software rasteriser a setting's first frames after another's can run at half speed, and
/// a slow spell of the machine then hits one round of every setting rather than one setting.
pub fn run(
    renderer: &mut Renderer,
    adapter: &str,
    options: &Options,
    mut progress: impl FnMut(&Row),
) -> Result<Report, BenchError> {
    let layout = renderer.layout()?;
    let all = scenes(&layout)?;
    for wanted in &options.scenes {
        if !all.iter().any(|s| s.name == wanted) {
            let names: Vec<_> = all.iter().map(|s| s.name).collect();
            return Err(BenchError::UnknownScene {
                wanted: wanted.clone(),
                known: names.join(", "),
            });
        }
    }
    let chosen: Vec<BenchScene> = all
        .into_iter()
        .filter(|s| options.scenes.is_empty() || options.scenes.iter().any(|w| w == s.name))
        .collect();
    let (w, h) = (options.width, options.height);
    let own_draw = renderer.path_draw();
    let mut rows = Vec::new();
    for bench in &chosen {
        let reference_scene = bench.reference.apply(&bench.scene, &layout)?;
        let reference = renderer.render_image(&reference_scene, w, h)?;
        let mut list = vec![bench.reference.clone()];
        list.extend(settings(options.quick));
        if !options.quick {
            list.extend(bench.extra.iter().cloned());
        }
        let mut measured = Vec::new();
        for setting in &list {
            let scene = setting.apply(&bench.scene, &layout)?;
            renderer.set_path_draw(setting.paths.unwrap_or(own_draw));
            let image = renderer.render_image(&scene, w, h)?;
            let linear = renderer.render_linear(&scene, w, h)?;
            let error = compare_images(&image, &reference)?;
            measured.push((setting, scene, error, bad_pixels(&linear), Vec::new()));
        }
        for round in 0..options.rounds.max(1) {
            for (i, (setting, scene, _, _, times)) in measured.iter_mut().enumerate() {
                // The reference (first) is for comparison, not a choice: a few frames of
                // one round time it.
                if i == 0 && round > 0 {
                    continue;
                }
                let (warmup, frames) = if i == 0 {
                    (1, options.frames.min(3))
                } else {
                    (options.warmup, options.frames)
                };
                renderer.set_path_draw(setting.paths.unwrap_or(own_draw));
                times.push(measure_frames(renderer, scene, w, h, warmup, frames)?);
            }
        }
        renderer.set_path_draw(own_draw);
        for (setting, _, error, bad_pixels, times) in measured {
            let row = Row {
                scene: bench.name,
                setting: setting.name.clone(),
                round_ms: times.iter().map(TimingStats::best_ms).collect(),
                timing: median_round(times),
                error,
                bad_pixels,
            };
            progress(&row);
            rows.push(row);
        }
    }
    // Where shading dominates the frame: the scene that covers every pixel.
    let cost_scene = chosen
        .iter()
        .find(|s| s.name == "fill")
        .unwrap_or(&chosen[0]);
    let normal_cost = normal_cost(
        renderer,
        cost_scene,
        options,
        if options.quick { 1 } else { 5 },
    )?;
    Ok(Report {
        adapter: adapter.to_string(),
        options: options.clone(),
        scenes: chosen,
        rows,
        normal_cost: Some(normal_cost),
        prefilter_bake_ms: renderer
            .prefilter_bake_time()
            .map(|d| d.as_secs_f64() * 1e3),
    })
}

impl Report {
    pub(super) fn row(&self, scene: &str, setting: &str) -> Option<&Row> {
        self.rows
            .iter()
            .find(|r| r.scene == scene && r.setting == setting)
    }

    /// What must hold whatever the adapter: the reference reproduces itself, more
    /// supersamples never give clearly more error, no setting leaves a bad pixel.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for bench in &self.scenes {
            let s = bench.name;
            if let Some(r) = self.row(s, "reference") {
                if r.error.dssim != 0.0 || r.error.rmse != 0.0 {
                    out.push(format!(
                        "{s}: the reference differs from itself: {:?}",
                        r.error
                    ));
                }
            }
            let ladder: Vec<&Row> = self
                .rows
                .iter()
                .filter(|r| r.scene == s && r.setting.starts_with("ss"))
                .collect();
            for pair in ladder.windows(2) {
                // "Clearly": beyond 10% plus a floor of metric noise.
                if pair[1].error.rmse > pair[0].error.rmse * 1.1 + 2e-3 {
                    out.push(format!(
                        "{s}: {} has more error than {} (RMSE {:.4} > {:.4})",
                        pair[1].setting, pair[0].setting, pair[1].error.rmse, pair[0].error.rmse
                    ));
                }
            }
        }
        for r in self.rows.iter().filter(|r| r.bad_pixels > 0) {
            out.push(format!(
                "{}/{}: {} non-finite or magenta pixels",
                r.scene, r.setting, r.bad_pixels
            ));
        }
        out
    }

    /// How the timings were taken.
    pub fn timing_source(&self) -> &'static str {
        self.rows.first().map_or("none", |r| r.timing.source())
    }

    pub fn markdown(&self) -> String {
        let o = &self.options;
        let mut md = format!(
            "Adapter: {}\n\nSize {}x{}; time: median of {} frames after {} warm-up ({}), the median \
             of {} rounds in which a scene's settings take turns.\n\
             Reference: {REFERENCE}.\nError: {METRIC}.\n\n",
            self.adapter,
            o.width,
            o.height,
            o.frames,
            o.warmup,
            self.timing_source(),
            o.rounds
        );
        md += &format!("Goals:\n\n{}\n", self.goals());
        for bench in &self.scenes {
            md += &format!(
                "### {}: {}\n\n| setting | time (ms) | wall (ms) | 1 - SSIM | RMSE |\n|---|---:|---:|---:|---:|\n",
                bench.name, bench.description
            );
            for r in self.rows.iter().filter(|r| r.scene == bench.name) {
                md += &format!(
                    "| {} | {:.3} | {:.3} | {:.5} | {:.5} |\n",
                    r.setting,
                    r.timing.best_ms(),
                    r.timing.wall_ms,
                    r.error.dssim,
                    r.error.rmse
                );
            }
            md += "\n";
        }
        md
    }

    pub fn csv(&self) -> Result<String, BenchError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "scene",
            "setting",
            "gpu_ms",
            "wall_ms",
            "dssim",
            "rmse",
            "bad_pixels",
            "width",
            "height",
            "frames",
        ])?;
        for r in &self.rows {
            w.write_record([
                r.scene.to_string(),
                r.setting.clone(),
                r.timing.gpu_ms.map_or(String::new(), |v| format!("{v:.4}")),
                format!("{:.4}", r.timing.wall_ms),
                format!("{:.6}", r.error.dssim),
                format!("{:.6}", r.error.rmse),
                r.bad_pixels.to_string(),
                self.options.width.to_string(),
                self.options.height.to_string(),
                self.options.frames.to_string(),
            ])?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| BenchError::CsvFlush(e.into_error()))?;
        Ok(String::from_utf8(bytes)?)
    }

    /// Per scene, the settings no other setting beats in both time and error (1 - SSIM).
    pub fn pareto(&self, scene: &str) -> Vec<&Row> {
        let mut rows: Vec<&Row> = self
            .rows
            .iter()
            .filter(|r| r.scene == scene && r.setting != "reference")
            .collect();
        rows.sort_by(|a, b| a.timing.best_ms().total_cmp(&b.timing.best_ms()));
        let mut front = Vec::new();
        let mut best = f64::INFINITY;
        for r in rows {
            if r.error.dssim < best {
                best = r.error.dssim;
                front.push(r);
            }
        }
        front
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A row of `dense` timed `round_ms` in its rounds.
    pub(in crate::bench) fn row(round_ms: &[f64]) -> Row {
        Row {
            scene: "dense",
            setting: "s".into(),
            timing: TimingStats {
                frames: 1,
                gpu_ms: Some(median(round_ms)),
                wall_ms: median(round_ms),
            },
            round_ms: round_ms.to_vec(),
            error: ErrorFigures {
                dssim: 0.0,
                rmse: 0.0,
            },
            bad_pixels: 0,
        }
    }

    #[test]
    fn a_speedup_pairs_the_rounds() {
        // A slow spell in round 2 hits both settings: the paired ratios are 4, 4 and 3, where
        // the medians' ratio, 4.2 / 1.4, would be 3.
        let base = row(&[4.0, 8.0, 4.2]);
        let fast = row(&[1.0, 2.0, 1.4]);
        assert_eq!(fast.speedup_over(&base), 4.0);
        // Rounds that do not pair (the reference is timed once) fall back to the medians.
        assert_eq!(row(&[2.1]).speedup_over(&base), 2.0);
    }
}
