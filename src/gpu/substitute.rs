//! Effect values a frame is drawn without: what exists for the plain weave alone gives way
//! where the loaded pattern is not it.

use crate::shader::{ParamLayout, ParamValue, ParamValues};

/// An effect value a frame is drawn without, what it is drawn with instead, and why: the
/// plain weave's analytic filter and the paper's normal exist for that weave alone, so for any
/// other pattern they give way to what follows the loaded pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Substitution {
    pub effect: &'static str,
    pub asked: &'static str,
    pub drawn: &'static str,
    pub why: String,
}

impl std::fmt::Display for Substitution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "asked {}, drawn {}: {}",
            self.asked, self.drawn, self.why
        )
    }
}

/// The effect values that exist for the plain weave alone, and what each gives way to.
const PLAIN_WEAVE_ONLY: [(&str, &str, &str); 2] = [
    ("aa_mode", "bandlimit", "prefilter"),
    ("normal_mode", "paper", "analytic"),
];

/// The values of [`PLAIN_WEAVE_ONLY`] that `effects` asks for: (effect, asked, drawn).
pub(super) fn plain_weave_only(
    layout: &ParamLayout,
    effects: &ParamValues,
) -> Vec<(&'static str, &'static str, &'static str)> {
    PLAIN_WEAVE_ONLY
        .into_iter()
        .filter(|(effect, value, _)| {
            layout.effect_value(effects, effect) == Some(ParamValue::Text(value.to_string()))
        })
        .collect()
}

/// `effects` with each value of `asked` ([`plain_weave_only`]) given way to what it is drawn
/// with instead, and the substitutions, each for `why`.
pub(super) fn substitute(
    effects: &ParamValues,
    asked: Vec<(&'static str, &'static str, &'static str)>,
    why: &str,
) -> (ParamValues, Vec<Substitution>) {
    let mut effects = effects.clone();
    let substitutions = asked
        .into_iter()
        .map(|(effect, asked, drawn)| {
            effects.insert(effect.to_string(), ParamValue::Text(drawn.to_string()));
            Substitution {
                effect,
                asked,
                drawn,
                why: why.to_string(),
            }
        })
        .collect();
    (effects, substitutions)
}

/// What `value` ([`plain_weave_only`]) is drawn with while the check runs: supersampling
/// where it would give way to the general filter.
pub(super) fn while_checking(
    value: (&'static str, &'static str, &'static str),
) -> (&'static str, &'static str, &'static str) {
    match value {
        (effect, asked, "prefilter") => (effect, asked, "supersample"),
        other => other,
    }
}

/// The general filter while its maps are baked: drawn supersampled meanwhile.
pub(super) const PREFILTER_BAKING: (&str, &str, &str) = ("aa_mode", "prefilter", "supersample");

/// Whether `effects` filter with the prefilter's maps.
pub(super) fn prefilters(layout: &ParamLayout, effects: &ParamValues) -> bool {
    filters_with(layout, effects, "prefilter")
}

/// Whether `effects` shade n x n taps a pixel.
pub(super) fn supersamples(layout: &ParamLayout, effects: &ParamValues) -> bool {
    filters_with(layout, effects, "supersample")
}

fn filters_with(layout: &ParamLayout, effects: &ParamValues, mode: &str) -> bool {
    layout.effect_value(effects, "aa_mode") == Some(ParamValue::Text(mode.to_string()))
}
