//! What each effect costs: frame time with the effect on, off through specialisation (the
//! override constant false), and with its code absent from the shader. The absent build is
//! made from the shader itself: the override becomes a `const`, naga parses that, every
//! branch on a constant condition is replaced by the branch taken, unused functions are
//! compacted away and the module is written back as WGSL. `punos bench effects` and the
//! app's effect panel use these calls.

use super::percentile;
use crate::gpu::{RenderError, Renderer, TimingStats};
use crate::scene::Scene;
use crate::shader::{self, CompiledShader, ParamKind, ParamLayout, ParamValue};
use naga::{Block, Expression, Literal, Statement};

#[derive(Debug, thiserror::Error)]
pub enum EffectsError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Param(#[from] crate::shader::ParamError),
    #[error("building the shader without `{effect}`: {reason}")]
    Strip { effect: String, reason: String },
}

/// An effect's value as WGSL source: `true`, `false` or the option's index (`2u`).
fn wgsl_value(kind: &ParamKind, value: &ParamValue) -> Option<String> {
    match (kind, value) {
        (ParamKind::Toggle { .. }, ParamValue::Bool(b)) => Some(b.to_string()),
        (ParamKind::Choice { options, .. }, ParamValue::Text(t)) => {
            options.iter().position(|o| o == t).map(|i| format!("{i}u"))
        }
        _ => None,
    }
}

/// The shader with effect `name` fixed at `value` and the code of its other values deleted:
/// "the shader without it", to compare the specialised pipeline with.
pub fn without_effect(
    shader: &CompiledShader,
    name: &str,
    value: &ParamValue,
) -> Result<CompiledShader, EffectsError> {
    let fail = |reason: String| EffectsError::Strip {
        effect: name.to_string(),
        reason,
    };
    let effect = shader
        .layout
        .effect(name)
        .ok_or_else(|| fail("the shader has no such effect".into()))?;
    let literal = wgsl_value(&effect.field.kind, &effect.field.check(value)?)
        .ok_or_else(|| fail(format!("{value:?} is not a value of this effect")))?;
    // `override NAME: T = V;` -> `const NAME: T = value;`
    let decl = format!("override {name}:");
    let start = shader
        .source
        .find(&decl)
        .ok_or_else(|| fail(format!("no `{decl}` declaration in the source")))?;
    let end = start
        + shader.source[start..]
            .find(';')
            .ok_or_else(|| fail("unterminated declaration".into()))?;
    let ty = shader.source[start + decl.len()..end]
        .split('=')
        .next()
        .unwrap_or_default()
        .trim();
    let source = format!(
        "{}const {name}: {ty} = {literal}{}",
        &shader.source[..start],
        &shader.source[end..]
    );
    let mut module =
        naga::front::wgsl::parse_str(&source).map_err(|e| fail(e.emit_to_string(&source)))?;
    let (constants, globals) = (&module.constants, &module.global_expressions);
    let functions = module
        .functions
        .iter_mut()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter_mut().map(|ep| &mut ep.function));
    for f in functions {
        prune_block(&mut f.body, &f.expressions, constants, globals);
        forget_dead_names(f);
    }
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| fail(format!("{e:?}")))?;
    let wgsl =
        naga::back::wgsl::write_string(&module, &info, naga::back::wgsl::WriterFlags::empty())
            .map_err(|e| fail(e.to_string()))?;
    // The layout stays the shader's, less the effect that is now a constant (the renderer
    // passes a value for every listed effect, and naga refuses unknown ones).
    let mut layout = shader.layout.clone();
    layout.effects.retain(|e| e.field.name != name);
    Ok(CompiledShader {
        hash: shader::source_hash(&wgsl),
        source: wgsl,
        layout,
    })
}

/// The value of a boolean expression made only of literals and constants (`!c`, `c == 2u`).
fn const_bool(
    h: naga::Handle<Expression>,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) -> Option<bool> {
    match const_literal(&exprs[h], exprs, constants, globals)? {
        Literal::Bool(b) => Some(b),
        _ => None,
    }
}

fn const_literal(
    e: &Expression,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) -> Option<Literal> {
    use naga::{BinaryOperator as B, UnaryOperator as U};
    let sub = |h: naga::Handle<Expression>| const_literal(&exprs[h], exprs, constants, globals);
    match e {
        Expression::Literal(l) => Some(*l),
        Expression::Constant(c) => {
            const_literal(&globals[constants[*c].init], globals, constants, globals)
        }
        Expression::Unary {
            op: U::LogicalNot,
            expr,
        } => match sub(*expr)? {
            Literal::Bool(b) => Some(Literal::Bool(!b)),
            _ => None,
        },
        Expression::Binary { op, left, right } => {
            let (l, r) = (sub(*left)?, sub(*right)?);
            match (op, l, r) {
                (B::Equal, l, r) => Some(Literal::Bool(l == r)),
                (B::NotEqual, l, r) => Some(Literal::Bool(l != r)),
                (B::LogicalAnd, Literal::Bool(a), Literal::Bool(b)) => Some(Literal::Bool(a && b)),
                (B::LogicalOr, Literal::Bool(a), Literal::Bool(b)) => Some(Literal::Bool(a || b)),
                _ => None,
            }
        }
        _ => None,
    }
}

/// Drops the names of expressions whose statements were pruned: compaction keeps named
/// expressions, and the validator refuses one that no statement evaluates any more.
fn forget_dead_names(f: &mut naga::Function) {
    fn defined(block: &Block, out: &mut std::collections::HashSet<naga::Handle<Expression>>) {
        for statement in block.iter() {
            match statement {
                Statement::Emit(range) => out.extend(range.clone()),
                Statement::Call {
                    result: Some(r), ..
                } => {
                    out.insert(*r);
                }
                Statement::Block(b) => defined(b, out),
                Statement::If { accept, reject, .. } => {
                    defined(accept, out);
                    defined(reject, out);
                }
                Statement::Loop {
                    body, continuing, ..
                } => {
                    defined(body, out);
                    defined(continuing, out);
                }
                Statement::Switch { cases, .. } => {
                    for case in cases {
                        defined(&case.body, out);
                    }
                }
                _ => {}
            }
        }
    }
    let mut live = std::collections::HashSet::new();
    defined(&f.body, &mut live);
    let exprs = &f.expressions;
    f.named_expressions
        .retain(|h, _| live.contains(h) || exprs[*h].needs_pre_emit());
}

/// Replaces every `if` on a constant condition by the branch it takes, recursively.
fn prune_block(
    block: &mut Block,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) {
    let old = std::mem::take(block);
    for (statement, span) in old.span_into_iter() {
        let statement = match statement {
            Statement::If {
                condition,
                mut accept,
                mut reject,
            } => match const_bool(condition, exprs, constants, globals) {
                Some(taken) => {
                    let mut kept = if taken { accept } else { reject };
                    prune_block(&mut kept, exprs, constants, globals);
                    Statement::Block(kept)
                }
                None => {
                    prune_block(&mut accept, exprs, constants, globals);
                    prune_block(&mut reject, exprs, constants, globals);
                    Statement::If {
                        condition,
                        accept,
                        reject,
                    }
                }
            },
            Statement::Block(mut b) => {
                prune_block(&mut b, exprs, constants, globals);
                Statement::Block(b)
            }
            Statement::Loop {
                mut body,
                mut continuing,
                break_if,
            } => {
                prune_block(&mut body, exprs, constants, globals);
                prune_block(&mut continuing, exprs, constants, globals);
                Statement::Loop {
                    body,
                    continuing,
                    break_if,
                }
            }
            Statement::Switch {
                selector,
                mut cases,
            } => {
                for case in &mut cases {
                    prune_block(&mut case.body, exprs, constants, globals);
                }
                Statement::Switch { selector, cases }
            }
            other => other,
        };
        let ends = always_leaves(&statement);
        block.push(statement, span);
        if ends {
            // What follows can never run: it is code of the pruned branch's other side.
            break;
        }
    }
}

/// Whether a statement always returns or discards (what follows it is unreachable).
fn always_leaves(statement: &Statement) -> bool {
    match statement {
        Statement::Return { .. } | Statement::Kill => true,
        Statement::Block(b) => b.last().is_some_and(always_leaves),
        Statement::If { accept, reject, .. } => {
            accept.last().is_some_and(always_leaves) && reject.last().is_some_and(always_leaves)
        }
        _ => false,
    }
}

/// The effect values that count as "off" for the cost of `value`: false for a switch, the
/// first option for a choice.
pub fn off_value(kind: &ParamKind) -> Option<ParamValue> {
    match kind {
        ParamKind::Toggle { .. } => Some(ParamValue::Bool(false)),
        ParamKind::Choice { options, .. } => Some(ParamValue::Text(options[0].clone())),
        _ => None,
    }
}

/// One effect's cost in the current scene: its frame with the effect as the scene has it
/// and with it off, both specialised.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectCost {
    pub effect: String,
    /// The scene's value ("on", or the option).
    pub value: ParamValue,
    pub with_ms: f64,
    pub without_ms: f64,
    pub source: &'static str,
}

/// For the app: what each effect that is on costs in `scene` (the scene's frame against the
/// same frame with that one effect off), at `width` x `height`.
pub fn effect_costs(
    renderer: &mut Renderer,
    scene: &Scene,
    width: u32,
    height: u32,
    frames: usize,
) -> Result<Vec<EffectCost>, EffectsError> {
    let layout = renderer.layout()?;
    let base = renderer.measure(scene, width, height, 2, frames)?;
    let mut out = Vec::new();
    for e in &layout.effects {
        let name = &e.field.name;
        let value = layout.effect_value(&scene.effects, name).expect("listed");
        let Some(off) = off_value(&e.field.kind).filter(|off| *off != value) else {
            continue;
        };
        let mut without = scene.clone();
        without.set_effect(&layout, name, &off)?;
        let t = renderer.measure(&without, width, height, 2, frames)?;
        out.push(EffectCost {
            effect: name.clone(),
            value,
            with_ms: base.best_ms(),
            without_ms: t.best_ms(),
            source: base.source(),
        });
    }
    Ok(out)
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
        self.renderer
            .measure(&self.scene, o.width, o.height, 2, 1)?;
        Ok(())
    }

    fn measure(&mut self, o: &Options) -> Result<TimingStats, EffectsError> {
        let t = self
            .renderer
            .measure(&self.scene, o.width, o.height, 0, o.frames)?;
        self.times.push(t.best_ms());
        Ok(t)
    }

    fn median(&self) -> f64 {
        percentile(&self.times, 0.5)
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
        for _ in 0..options.rounds {
            for v in variants.iter_mut() {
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
            percentile(&ratios, 0.5)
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
