//! The parameter layout: what the user can tune and the values scenes store, as the host
//! sees them. [`super::reflect`] builds it from the shader.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How a field is edited and what values it accepts.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamKind {
    /// f32. `range` is the documented valid range (inclusive).
    Float {
        range: Option<(f32, f32)>,
        default: f32,
        log: bool,
        /// The slider's step (`step=S`), at most the width of the range.
        step: Option<f32>,
    },
    /// u32 or i32 without options.
    Integer { signed: bool, default: i64 },
    /// u32 holding 0 or 1.
    Toggle { default: bool },
    /// u32 holding the index of one of `options`.
    Choice {
        options: Vec<String>,
        default: usize,
    },
    /// vec3<f32> in linear RGB, each channel in [0, 1].
    Color { default: [f32; 3] },
    /// vecN<f32> without a colour annotation.
    Vector { default: Vec<f32> },
}

#[derive(Clone, Debug, PartialEq)]
pub struct ParamField {
    pub name: String,
    pub label: String,
    /// Byte offset in the uniform buffer, from naga. (Effects have none: 0.)
    pub offset: u32,
    pub kind: ParamKind,
    /// The effect this field belongs to (`effect=NAME` or `effect=NAME:option`): its control
    /// shows only while that effect has that value (on, for a switch).
    pub effect: Option<(String, ParamValue)>,
}

/// An `override` constant the scene chooses: a switch (bool, `ParamKind::Toggle`) or one of
/// a few options (u32, `ParamKind::Choice`).
#[derive(Clone, Debug, PartialEq)]
pub struct EffectField {
    pub field: ParamField,
    /// The values with which this effect needs the mesh's tangent frame.
    pub tangents: Vec<ParamValue>,
}

/// The `Params` struct and the effects, as the host sees them.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamLayout {
    pub fields: Vec<ParamField>,
    /// Size of the uniform buffer in bytes (the struct's span).
    pub size: u32,
    pub effects: Vec<EffectField>,
}

/// The override the renderer sets itself: whether the tangent frame is bound.
pub const TANGENTS_OVERRIDE: &str = "with_tangents";

/// The other override the renderer sets: which of a filter's two paths a draw takes (0 each
/// pixel its own, 1 the long footprints' path: band-limiting's wide filter, the general
/// filter's taps; 2 the short ones': the cut, the pattern sampled on the grid), for the
/// split draw.
pub const PATH_OVERRIDE: &str = "filter_path";

/// The effect values whose pixels take one of two paths, the draws that the renderer may
/// split (`PATH_OVERRIDE`): the two filters.
pub const TWO_PATHS: (&str, &[&str]) = ("aa_mode", &["bandlimit", "prefilter"]);

/// A parameter value as scenes store it: numbers, names of options, booleans, vectors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    Bool(bool),
    Number(f64),
    Text(String),
    Vector(Vec<f64>),
}

pub type ParamValues = BTreeMap<String, ParamValue>;

/// A value as a preset writes it (`"big"`, `0.5`, `[0.1, 0.5, 0.9]`), for messages.
impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Number(v) => write!(f, "{v}"),
            ParamValue::Text(t) => write!(f, "{t:?}"),
            ParamValue::Vector(vs) => {
                let parts: Vec<String> = vs.iter().map(f64::to_string).collect();
                write!(f, "[{}]", parts.join(", "))
            }
        }
    }
}

impl ParamKind {
    /// What a value of this kind is, for messages: `a number`, `true or false`.
    fn expected(&self) -> String {
        match self {
            ParamKind::Float { .. } => "a number".into(),
            ParamKind::Integer { .. } => "an integer".into(),
            ParamKind::Toggle { .. } => "true or false".into(),
            ParamKind::Choice { options, .. } => format!("one of {}", options.join(", ")),
            ParamKind::Color { .. } => "a colour of 3 numbers in 0..1".into(),
            ParamKind::Vector { default } => format!("a list of {} numbers", default.len()),
        }
    }
}

/// A value that was refused, naming the parameter (or effect) and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{what} `{name}`: {reason}", what = if *.effect { "effect" } else { "parameter" })]
pub struct ParamError {
    pub name: String,
    pub reason: String,
    /// Whether `name` is an effect (an `override` of the shader), not a parameter.
    pub effect: bool,
}

impl ParamError {
    /// The same refusal, of an effect.
    pub fn of_effect(self) -> ParamError {
        ParamError {
            effect: true,
            ..self
        }
    }
}

impl ParamField {
    pub fn default_value(&self) -> ParamValue {
        match &self.kind {
            ParamKind::Float { default, .. } => ParamValue::Number(*default as f64),
            ParamKind::Integer { default, .. } => ParamValue::Number(*default as f64),
            ParamKind::Toggle { default } => ParamValue::Bool(*default),
            ParamKind::Choice { options, default } => ParamValue::Text(options[*default].clone()),
            ParamKind::Color { default } => {
                ParamValue::Vector(default.iter().map(|&v| v as f64).collect())
            }
            ParamKind::Vector { default } => {
                ParamValue::Vector(default.iter().map(|&v| v as f64).collect())
            }
        }
    }

    fn refuse(&self, reason: impl Into<String>) -> ParamError {
        ParamError {
            name: self.name.clone(),
            reason: reason.into(),
            effect: false,
        }
    }

    /// Checks a value for this field and returns it in canonical form (option names for
    /// choices, booleans for toggles). Non-finite numbers, values outside the documented
    /// range and values f32 cannot hold are refused: nothing non-finite reaches the GPU.
    pub fn check(&self, value: &ParamValue) -> Result<ParamValue, ParamError> {
        let finite32 = |v: f64| -> Result<f32, ParamError> {
            let f = v as f32;
            if f.is_finite() {
                Ok(f)
            } else {
                Err(self.refuse(format!("{v} is not a finite number")))
            }
        };
        match (&self.kind, value) {
            (ParamKind::Float { range, .. }, ParamValue::Number(v)) => {
                let f = finite32(*v)?;
                if let Some((lo, hi)) = range {
                    if !(f >= *lo && f <= *hi) {
                        return Err(
                            self.refuse(format!("{v} is outside the valid range {lo}..{hi}"))
                        );
                    }
                }
                Ok(ParamValue::Number(f as f64))
            }
            (ParamKind::Integer { signed, .. }, ParamValue::Number(v)) => {
                let (lo, hi) = if *signed {
                    (i32::MIN as f64, i32::MAX as f64)
                } else {
                    (0.0, u32::MAX as f64)
                };
                if v.fract() != 0.0 || !(*v >= lo && *v <= hi) {
                    return Err(self.refuse(format!("{v} is not an integer in {lo}..{hi}")));
                }
                Ok(ParamValue::Number(*v))
            }
            (ParamKind::Toggle { .. }, ParamValue::Bool(b)) => Ok(ParamValue::Bool(*b)),
            (ParamKind::Toggle { .. }, ParamValue::Number(v)) if *v == 0.0 || *v == 1.0 => {
                Ok(ParamValue::Bool(*v == 1.0))
            }
            (ParamKind::Choice { options, .. }, ParamValue::Text(t)) => {
                if options.iter().any(|o| o == t) {
                    Ok(ParamValue::Text(t.clone()))
                } else {
                    Err(self.refuse(format!("`{t}` is not one of {}", options.join(", "))))
                }
            }
            (ParamKind::Choice { options, .. }, ParamValue::Number(v))
                if v.fract() == 0.0 && *v >= 0.0 && (*v as usize) < options.len() =>
            {
                Ok(ParamValue::Text(options[*v as usize].clone()))
            }
            (ParamKind::Color { .. }, ParamValue::Vector(v)) => {
                if v.len() != 3 {
                    return Err(self.refuse(format!("a colour has 3 channels, got {}", v.len())));
                }
                for &c in v {
                    let f = finite32(c)?;
                    if !(0.0..=1.0).contains(&f) {
                        return Err(self.refuse(format!("colour channel {c} is outside 0..1")));
                    }
                }
                Ok(value.clone())
            }
            (ParamKind::Vector { default }, ParamValue::Vector(v)) => {
                if v.len() != default.len() {
                    return Err(self.refuse(format!(
                        "expected {} components, got {}",
                        default.len(),
                        v.len()
                    )));
                }
                for &c in v {
                    finite32(c)?;
                }
                Ok(value.clone())
            }
            (kind, other) => Err(self.refuse(format!("{other} is not {}", kind.expected()))),
        }
    }

    /// Parses a value typed on a command line or in a text field.
    pub fn parse_text(&self, text: &str) -> Result<ParamValue, ParamError> {
        let text = text.trim();
        let value = match &self.kind {
            ParamKind::Choice { .. } => ParamValue::Text(text.to_string()),
            ParamKind::Toggle { .. } => match text {
                "true" | "on" | "1" => ParamValue::Bool(true),
                "false" | "off" | "0" => ParamValue::Bool(false),
                _ => return Err(self.refuse(format!("`{text}` is not true or false"))),
            },
            ParamKind::Color { .. } | ParamKind::Vector { .. } => {
                let parts: Result<Vec<f64>, _> =
                    text.split(',').map(|p| p.trim().parse::<f64>()).collect();
                ParamValue::Vector(parts.map_err(|_| {
                    self.refuse(format!("`{text}` is not a comma-separated list of numbers"))
                })?)
            }
            ParamKind::Float { .. } | ParamKind::Integer { .. } => ParamValue::Number(
                text.parse::<f64>()
                    .map_err(|_| self.refuse(format!("`{text}` is not a number")))?,
            ),
        };
        self.check(&value)
    }

    /// Writes a checked value into `buf` at this field's offset.
    fn encode(&self, value: &ParamValue, buf: &mut [u8]) {
        let at = self.offset as usize;
        let mut put =
            |i: usize, bytes: [u8; 4]| buf[at + 4 * i..at + 4 * i + 4].copy_from_slice(&bytes);
        match (&self.kind, value) {
            (ParamKind::Float { .. }, ParamValue::Number(v)) => put(0, (*v as f32).to_le_bytes()),
            (ParamKind::Integer { signed: true, .. }, ParamValue::Number(v)) => {
                put(0, (*v as i32).to_le_bytes())
            }
            (ParamKind::Integer { signed: false, .. }, ParamValue::Number(v)) => {
                put(0, (*v as u32).to_le_bytes())
            }
            (ParamKind::Toggle { .. }, ParamValue::Bool(b)) => put(0, (*b as u32).to_le_bytes()),
            (ParamKind::Choice { options, .. }, ParamValue::Text(t)) => {
                let index = options.iter().position(|o| o == t).unwrap_or(0) as u32;
                put(0, index.to_le_bytes())
            }
            (ParamKind::Color { .. } | ParamKind::Vector { .. }, ParamValue::Vector(v)) => {
                for (i, c) in v.iter().enumerate() {
                    put(i, (*c as f32).to_le_bytes());
                }
            }
            _ => unreachable!("encode is only called with checked values"),
        }
    }
}

impl ParamLayout {
    pub fn field(&self, name: &str) -> Option<&ParamField> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The uniform buffer contents for `values`; a missing or unusable value (one that a
    /// previous shader accepted but this one does not) takes the field's default.
    pub fn encode(&self, values: &ParamValues) -> Vec<u8> {
        let mut buf = vec![0u8; self.size as usize];
        for field in &self.fields {
            let value = values
                .get(&field.name)
                .and_then(|v| field.check(v).ok())
                .unwrap_or_else(|| field.default_value());
            field.encode(&value, &mut buf);
        }
        buf
    }

    /// The value a scene gets for `name`: its own if valid for this layout, else the default.
    pub fn value(&self, values: &ParamValues, name: &str) -> Option<ParamValue> {
        let field = self.field(name)?;
        Some(
            values
                .get(name)
                .and_then(|v| field.check(v).ok())
                .unwrap_or_else(|| field.default_value()),
        )
    }

    /// A float parameter's effective value.
    pub fn float(&self, values: &ParamValues, name: &str) -> Option<f32> {
        match self.value(values, name)? {
            ParamValue::Number(v) => Some(v as f32),
            _ => None,
        }
    }

    pub fn defaults(&self) -> ParamValues {
        self.fields
            .iter()
            .map(|f| (f.name.clone(), f.default_value()))
            .collect()
    }

    pub fn effect(&self, name: &str) -> Option<&EffectField> {
        self.effects.iter().find(|e| e.field.name == name)
    }

    /// An effect's value in `effects`: its own if valid, else the shader's default.
    pub fn effect_value(&self, effects: &ParamValues, name: &str) -> Option<ParamValue> {
        let e = self.effect(name)?;
        Some(
            effects
                .get(name)
                .and_then(|v| e.field.check(v).ok())
                .unwrap_or_else(|| e.field.default_value()),
        )
    }

    /// Every effect's value as the pipeline gets it: a switch as 0 / 1, a choice as the
    /// index of its option. In layout order, so equal sets give equal keys.
    pub fn effect_key(&self, effects: &ParamValues) -> Vec<u32> {
        self.effects
            .iter()
            .map(|e| {
                match (
                    &e.field.kind,
                    self.effect_value(effects, &e.field.name)
                        .expect("listed effect"),
                ) {
                    (ParamKind::Choice { options, .. }, ParamValue::Text(t)) => {
                        options.iter().position(|o| *o == t).unwrap_or(0) as u32
                    }
                    (_, ParamValue::Bool(b)) => b as u32,
                    _ => 0,
                }
            })
            .collect()
    }

    /// Whether an effect set's pixels take one of two paths ([`TWO_PATHS`]).
    pub fn has_two_paths(&self, effects: &ParamValues) -> bool {
        self.effect_value(effects, TWO_PATHS.0)
            .is_some_and(|v| matches!(v, ParamValue::Text(t) if TWO_PATHS.1.contains(&t.as_str())))
    }

    /// Whether an effect set needs the mesh's tangent frame.
    pub fn needs_tangents(&self, effects: &ParamValues) -> bool {
        self.effects.iter().any(|e| {
            let v = self
                .effect_value(effects, &e.field.name)
                .expect("listed effect");
            e.tangents.contains(&v)
        })
    }

    /// The pipeline constants for an effect set (the key, named, plus `with_tangents`).
    pub fn constants(&self, effects: &ParamValues) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = self
            .effects
            .iter()
            .zip(self.effect_key(effects))
            .map(|(e, v)| (e.field.name.clone(), v as f64))
            .collect();
        out.push((
            TANGENTS_OVERRIDE.to_string(),
            self.needs_tangents(effects) as u32 as f64,
        ));
        out
    }

    /// Whether `field`'s effect (if it has one) has the value that shows the field.
    pub fn field_active(&self, field: &ParamField, effects: &ParamValues) -> bool {
        match &field.effect {
            None => true,
            Some((name, value)) => self.effect_value(effects, name).as_ref() == Some(value),
        }
    }
}
