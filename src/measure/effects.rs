//! What each effect that is on costs in a scene: the app's effect panel.

use super::timing::measure_frames;
use super::MeasureError;
use crate::gpu::Renderer;
use crate::scene::Scene;
use crate::shader::{ParamKind, ParamValue};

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
) -> Result<Vec<EffectCost>, MeasureError> {
    let layout = renderer.layout()?;
    let base = measure_frames(renderer, scene, width, height, 2, frames)?;
    let mut out = Vec::new();
    for e in &layout.effects {
        let name = &e.field.name;
        let value = layout.effect_value(&scene.effects, name).expect("listed");
        let Some(off) = off_value(&e.field.kind).filter(|off| *off != value) else {
            continue;
        };
        let mut without = scene.clone();
        without.set_effect(&layout, name, &off)?;
        let t = measure_frames(renderer, &without, width, height, 2, frames)?;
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
