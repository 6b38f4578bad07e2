//! What each effect costs: frame time with the effect on, off through specialisation (the
//! override constant false), and with its code absent from the shader
//! ([`crate::shader::strip::without_effect`]).

use crate::gpu::{RenderError, Renderer};
use crate::measure::effects::off_value;
use crate::measure::timing::{measure_frames, TimingStats};
use crate::measure::{median, MeasureError};
use crate::scene::Scene;
use crate::shader::strip::{without_effect, StripError};
use crate::shader::{CompiledShader, ParamKind, ParamLayout, ParamValue};

#[derive(Debug, thiserror::Error)]
pub enum EffectsError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Param(#[from] crate::shader::ParamError),
    #[error(transparent)]
    Strip(#[from] StripError),
    #[error(transparent)]
    Measure(#[from] MeasureError),
}

/// `punos bench effects` settings.
#[derive(Clone, Debug)]
pub struct Options {
    pub width: u32,
    pub height: u32,
    /// Timed frames per measurement.
    pub frames: usize,
    /// Rounds: the variants (on, off, absent, absent again) take turns this many times and
    /// the median of each one's rounds is reported, so drift of a noisy machine hits them
    /// alike.
    pub rounds: usize,
}

impl Options {
    pub fn new(quick: bool) -> Options {
        if quick {
            Options {
                width: 96,
                height: 72,
                frames: 2,
                rounds: 1,
            }
        } else {
            Options {
                width: 480,
                height: 360,
                frames: 1,
                rounds: 81,
            }
        }
    }
}

/// One row: an effect value, timed three ways.
#[derive(Clone, Debug)]
pub struct Row {
    pub effect: String,
    pub value: String,
    /// Medians over the rounds.
    pub on_ms: f64,
    pub off_ms: f64,
    pub absent_ms: f64,
    /// Median over the rounds of on / absent - 1, each ratio from one round (the variants
    /// of a round run back to back, so a slow spell of the machine cancels out).
    pub on_cost: f64,
    /// The same for off through specialisation: the goal is <= 2 %.
    pub off_cost: f64,
    /// The same for the absent build against itself: what noise alone gives.
    pub noise: f64,
}

pub struct Report {
    pub adapter: String,
    pub timing: &'static str,
    pub scene: String,
    pub options: Options,
    pub rows: Vec<Row>,
    /// The same pipeline measured as two variants: how far apart noise alone puts them.
    pub noise: f64,
}

/// The scene measured: a plane filling the picture (every pixel shaded) with every switch
/// on but parallax, so each effect is measured among the others. Parallax costs more than
/// all the rest together and would hide their costs; its own row turns it on.
pub fn bench_scene(layout: &ParamLayout) -> Result<Scene, EffectsError> {
    let mut scene = super::accuracy::scenes(layout)
        .map_err(EffectsError::Param)?
        .into_iter()
        .find(|s| s.name == "fill")
        .expect("the accuracy benchmark has a fill scene")
        .scene;
    for e in &layout.effects {
        if matches!(e.field.kind, ParamKind::Toggle { .. }) {
            let on = e.field.name != "parallax";
            scene.set_effect(layout, &e.field.name, &ParamValue::Bool(on))?;
        }
    }
    Ok(scene)
}

/// One variant of a row: its own renderer (so its pipeline stays warm), its scene, and the
/// time of each round.
struct Variant {
    renderer: Renderer,
    scene: Scene,
    times: Vec<f64>,
}

impl Variant {
    fn new(
        mut renderer: Renderer,
        shader: &CompiledShader,
        scene: Scene,
    ) -> Result<Self, EffectsError> {
        renderer.set_shader(shader)?;
        Ok(Variant {
            renderer,
            scene,
            times: Vec::new(),
        })
    }

    fn warm_up(&mut self, o: &Options) -> Result<(), EffectsError> {
        measure_frames(&mut self.renderer, &self.scene, o.width, o.height, 2, 1)?;
        Ok(())
    }

    /// One untimed frame, then the timed ones: the first frame after another variant's
    /// carries the switch.
    fn measure(&mut self, o: &Options) -> Result<TimingStats, EffectsError> {
        let t = measure_frames(
            &mut self.renderer,
            &self.scene,
            o.width,
            o.height,
            1,
            o.frames,
        )?;
        self.times.push(t.best_ms());
        Ok(t)
    }

    fn median(&self) -> f64 {
        median(&self.times)
    }
}

/// Runs the benchmark; `new_renderer` makes a renderer on the device to measure (one per
/// variant, so each keeps its pipelines warm). `progress` sees each finished row.
pub fn run(
    shader: &CompiledShader,
    adapter: &str,
    options: &Options,
    mut new_renderer: impl FnMut() -> Renderer,
    mut progress: impl FnMut(&Row),
) -> Result<Report, EffectsError> {
    let layout = &shader.layout;
    let base = bench_scene(layout)?;
    let mut rows = Vec::new();
    let mut timing = "";
    let mut noise = 0.0;
    // The measured values: every switch, and each option of a choice but its first.
    let mut cases: Vec<(String, ParamValue)> = Vec::new();
    for e in &layout.effects {
        match &e.field.kind {
            ParamKind::Toggle { .. } => cases.push((e.field.name.clone(), ParamValue::Bool(true))),
            ParamKind::Choice { options, .. } => cases.extend(
                options[1..]
                    .iter()
                    .map(|o| (e.field.name.clone(), ParamValue::Text(o.clone()))),
            ),
            _ => {}
        }
    }
    for (name, on_value) in cases {
        let effect = layout.effect(&name).expect("listed");
        let off_value = off_value(&effect.field.kind).expect("a switch or a choice");
        let mut on_scene = base.clone();
        on_scene.set_effect(layout, &name, &on_value)?;
        let mut off_scene = base.clone();
        off_scene.set_effect(layout, &name, &off_value)?;
        let absent = without_effect(shader, &name, &off_value)?;
        let mut variants = [
            Variant::new(new_renderer(), shader, on_scene)?,
            Variant::new(new_renderer(), shader, off_scene.clone())?,
            Variant::new(new_renderer(), &absent, off_scene.clone())?,
            // The absent build once more: the spread between two identical variants.
            Variant::new(new_renderer(), &absent, off_scene)?,
        ];
        for v in variants.iter_mut() {
            v.warm_up(options)?;
        }
        // The variants take turns, each round starting one further along: on lavapipe the
        // frame after another pipeline's can be slower, and so no variant always follows the
        // same one (the expensive `on` would otherwise slow `off` in every round).
        let n = variants.len();
        for round in 0..options.rounds {
            for k in 0..n {
                let v = &mut variants[(round + k) % n];
                timing = v.measure(options)?.source();
            }
        }
        let paired = |a: &Variant, b: &Variant| {
            let ratios: Vec<f64> = a
                .times
                .iter()
                .zip(&b.times)
                .map(|(x, y)| x / y - 1.0)
                .collect();
            median(&ratios)
        };
        let (on_cost, off_cost, row_noise) = (
            paired(&variants[0], &variants[2]),
            paired(&variants[1], &variants[2]),
            paired(&variants[3], &variants[2]),
        );
        noise = f64::max(noise, row_noise.abs());
        let [on, off, absent, _] = variants.map(|v| v.median());
        let value = match &on_value {
            ParamValue::Bool(_) => "on".to_string(),
            ParamValue::Text(t) => t.clone(),
            other => format!("{other:?}"),
        };
        let row = Row {
            effect: name,
            value,
            on_ms: on,
            off_ms: off,
            absent_ms: absent,
            on_cost,
            off_cost,
            noise: row_noise,
        };
        progress(&row);
        rows.push(row);
    }
    Ok(Report {
        adapter: adapter.to_string(),
        timing,
        scene: format!(
            "plane filling {}x{} from above (s_o = 120), every switch on but parallax; each row sets one effect",
            options.width, options.height
        ),
        options: options.clone(),
        rows,
        noise,
    })
}

impl Report {
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "Adapter: {}. Timing: {}, median of {} rounds x {} frames. Scene: {}.\n\n\
             | effect | on (ms) | off, specialised (ms) | code absent (ms) | on-cost | off-cost | absent vs itself |\n\
             |---|---:|---:|---:|---:|---:|---:|\n",
            self.adapter, self.timing, self.options.rounds, self.options.frames, self.scene
        );
        for r in &self.rows {
            out += &format!(
                "| {} = {} | {:.3} | {:.3} | {:.3} | {:+.1} % | {:+.1} % | {:+.1} % |\n",
                r.effect,
                r.value,
                r.on_ms,
                r.off_ms,
                r.absent_ms,
                100.0 * r.on_cost,
                100.0 * r.off_cost,
                100.0 * r.noise
            );
        }
        out += &format!(
            "\nCosts are medians of per-round ratios to the code-absent build. Noise: the code-absent build measured twice differs by up to {:.1} %.\n",
            100.0 * self.noise
        );
        out
    }

    /// The goal line: every off-cost within 2 %.
    pub fn goal(&self) -> String {
        let worst = self
            .rows
            .iter()
            .max_by(|a, b| a.off_cost.total_cmp(&b.off_cost));
        match worst {
            None => "goal: no effects measured\n".into(),
            Some(w) => format!(
                "goal: an effect that is off costs <= 2 % over the shader without its code: worst {} = {} at {:+.1} % ({}; noise {:.1} %)\n",
                w.effect,
                w.value,
                100.0 * w.off_cost,
                if w.off_cost <= 0.02 { "met" } else { "MISSED" },
                100.0 * self.noise
            ),
        }
    }
}
