//! The parameter layout: what the user can tune, read from the shader itself.
//!
//! naga gives each `Params` field's name, type and byte offset; the `// @ui` comment above a
//! field (format documented at the top of `shaders/weave.wgsl`) gives its label, range,
//! default and kind of control. Effects are the shader's `override` constants with an
//! `// @effect` comment: switches fixed per pipeline rather than uniform values.

use super::Diagnostic;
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

/// A value that was refused, naming the parameter and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("parameter `{name}`: {reason}")]
pub struct ParamError {
    pub name: String,
    pub reason: String,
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
            (_, other) => Err(self.refuse(format!("{other:?} is not a value of this kind"))),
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

/// One parsed `// @ui` annotation, before it is matched with the field's type.
#[derive(Default)]
struct Annotation {
    label: Option<String>,
    range: Option<(f32, f32)>,
    default: Option<String>,
    options: Option<Vec<String>>,
    log: bool,
    toggle: bool,
    color: bool,
    /// `effect=NAME[:option]` on a parameter.
    effect: Option<(String, Option<String>)>,
    /// `tangents` (None inside) or `tangents=a|b` on an effect.
    tangents: Option<Option<Vec<String>>>,
}

/// Splits `key=value key="quoted value" flag` into pairs.
fn annotation_tokens(text: &str) -> Result<Vec<(String, Option<String>)>, String> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        let Some(_) = chars.peek() else { break };
        let key: String =
            std::iter::from_fn(|| chars.next_if(|c| !c.is_whitespace() && *c != '=')).collect();
        if key.is_empty() {
            return Err("expected a key before `=`".into());
        }
        if chars.next_if_eq(&'=').is_none() {
            out.push((key, None));
            continue;
        }
        let value: String = if chars.next_if_eq(&'"').is_some() {
            let v: String = std::iter::from_fn(|| chars.next_if(|c| *c != '"')).collect();
            if chars.next().is_none() {
                return Err(format!("unterminated quote in `{key}`"));
            }
            v
        } else {
            std::iter::from_fn(|| chars.next_if(|c| !c.is_whitespace())).collect()
        };
        out.push((key, Some(value)));
    }
    Ok(out)
}

fn parse_annotation(text: &str) -> Result<Annotation, String> {
    let mut a = Annotation::default();
    for (key, value) in annotation_tokens(text)? {
        let need = |v: Option<String>| v.ok_or_else(|| format!("`{key}` needs a value"));
        match key.as_str() {
            "label" => a.label = Some(need(value)?),
            "default" => a.default = Some(need(value)?),
            "range" => {
                let v = need(value)?;
                let (lo, hi) = v
                    .split_once("..")
                    .ok_or_else(|| format!("range `{v}` is not LO..HI"))?;
                let parse = |s: &str| s.parse::<f32>().ok().filter(|f| f.is_finite());
                match (parse(lo), parse(hi)) {
                    (Some(lo), Some(hi)) if lo <= hi => a.range = Some((lo, hi)),
                    _ => return Err(format!("range `{v}` needs finite LO <= HI")),
                }
            }
            "options" => {
                let v = need(value)?;
                let options: Vec<String> = v.split('|').map(str::to_string).collect();
                if options.iter().any(String::is_empty) {
                    return Err(format!("options `{v}` has an empty name"));
                }
                a.options = Some(options);
            }
            "log" => a.log = true,
            "toggle" => a.toggle = true,
            "color" => a.color = true,
            "effect" => {
                let v = need(value)?;
                a.effect = Some(match v.split_once(':') {
                    Some((name, option)) => (name.to_string(), Some(option.to_string())),
                    None => (v, None),
                });
            }
            "tangents" => {
                a.tangents = Some(value.map(|v| v.split('|').map(str::to_string).collect()))
            }
            _ => return Err(format!("unknown annotation key `{key}`")),
        }
    }
    Ok(a)
}

/// The `// @ui` line above each field of `struct <name>`, by field name, with the byte
/// offset of the annotation text (for error locations).
fn annotations_in(source: &str, struct_name: &str) -> BTreeMap<String, (usize, String)> {
    let mut found = BTreeMap::new();
    let header = format!("struct {struct_name}");
    let mut offset = 0;
    let mut inside = false;
    let mut pending: Option<(usize, String)> = None;
    for line in source.split_inclusive('\n') {
        let trimmed = line.trim();
        if !inside {
            if trimmed.starts_with(&header) && trimmed[header.len()..].trim_start().starts_with('{')
            {
                inside = true;
            }
        } else if trimmed.starts_with('}') {
            break;
        } else if let Some(rest) = trimmed.strip_prefix("// @ui") {
            let start = offset + line.find("// @ui").unwrap_or(0) + "// @ui".len();
            pending = Some((start, rest.to_string()));
        } else if let Some((name, _)) = trimmed.split_once(':') {
            if !trimmed.starts_with("//") {
                if let Some(p) = pending.take() {
                    found.insert(name.trim().to_string(), p);
                }
            }
        }
        offset += line.len();
    }
    found
}

/// The `// @effect` line above each `override` declaration, by name, with the byte offset of
/// the annotation text.
fn effect_annotations(source: &str) -> BTreeMap<String, (usize, String)> {
    let mut found = BTreeMap::new();
    let mut offset = 0;
    let mut pending: Option<(usize, String)> = None;
    for line in source.split_inclusive('\n') {
        let trimmed = line.trim();
        if let Some(rest) = trimmed.strip_prefix("// @effect") {
            let start = offset + line.find("// @effect").unwrap_or(0) + "// @effect".len();
            pending = Some((start, rest.to_string()));
        } else if let Some(rest) = trimmed.strip_prefix("override ") {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if let Some(p) = pending.take() {
                found.insert(name, p);
            }
        } else if !trimmed.starts_with("//") {
            pending = None;
        }
        offset += line.len();
    }
    found
}

/// The effects: every `override` but the renderer's own `with_tangents`, with its
/// annotation. Defaults are the overrides' initialisers.
pub fn reflect_effects(
    file: &str,
    source: &str,
    module: &naga::Module,
) -> Result<Vec<EffectField>, Vec<Diagnostic>> {
    use naga::{Expression, Literal, ScalarKind, TypeInner};
    let annotations = effect_annotations(source);
    let mut effects = Vec::new();
    let mut errors = Vec::new();
    for (_, o) in module.overrides.iter() {
        let name = o.name.clone().unwrap_or_default();
        if name == TANGENTS_OVERRIDE {
            continue;
        }
        let (at, text) = annotations.get(&name).cloned().unwrap_or_else(|| {
            let at = source.find(&format!("override {name}")).unwrap_or(0);
            (at, String::new())
        });
        let err_at = |msg: String| {
            Diagnostic::at_offset(file, source, at, format!("effect `{name}`: {msg}"))
        };
        let ann = match parse_annotation(&text) {
            Ok(a) => a,
            Err(e) => {
                errors.push(err_at(e));
                continue;
            }
        };
        let init = o.init.map(|h| &module.global_expressions[h]);
        let kind = match (&module.types[o.ty].inner, init, &ann.options) {
            (TypeInner::Scalar(s), init, None) if s.kind == ScalarKind::Bool => {
                let default = match init {
                    Some(Expression::Literal(Literal::Bool(b))) => *b,
                    _ => {
                        errors.push(err_at(
                            "needs a literal default: `= true` or `= false`".into(),
                        ));
                        continue;
                    }
                };
                ParamKind::Toggle { default }
            }
            (TypeInner::Scalar(s), init, Some(options)) if s.kind == ScalarKind::Uint => {
                let default = match init {
                    Some(Expression::Literal(Literal::U32(n))) if (*n as usize) < options.len() => {
                        *n as usize
                    }
                    _ => {
                        errors.push(err_at(format!(
                            "needs a literal default below {} (the number of options)",
                            options.len()
                        )));
                        continue;
                    }
                };
                ParamKind::Choice {
                    options: options.clone(),
                    default,
                }
            }
            _ => {
                errors.push(err_at(
                    "an effect is `override NAME: bool = ...` or `override NAME: u32 = ...` with `options=`"
                        .into(),
                ));
                continue;
            }
        };
        let tangents = match (&kind, &ann.tangents) {
            (_, None) => Vec::new(),
            (ParamKind::Toggle { .. }, Some(None)) => vec![ParamValue::Bool(true)],
            (ParamKind::Choice { options, .. }, Some(Some(needing))) => {
                if let Some(bad) = needing.iter().find(|n| !options.contains(n)) {
                    errors.push(err_at(format!(
                        "`tangents={bad}` is not one of the options"
                    )));
                    continue;
                }
                needing.iter().cloned().map(ParamValue::Text).collect()
            }
            _ => {
                errors.push(err_at(
                    "`tangents` goes on a switch; a choice names its options: `tangents=a|b`"
                        .into(),
                ));
                continue;
            }
        };
        effects.push(EffectField {
            field: ParamField {
                label: ann.label.unwrap_or_else(|| name.clone()),
                name,
                offset: 0,
                kind,
                effect: None,
            },
            tangents,
        });
    }
    if errors.is_empty() {
        Ok(effects)
    } else {
        Err(errors)
    }
}

/// The value of an effect that shows a parameter (`effect=NAME[:option]`).
fn effect_gate(
    effects: &[EffectField],
    (name, option): &(String, Option<String>),
) -> Result<(String, ParamValue), String> {
    let e = effects
        .iter()
        .find(|e| e.field.name == *name)
        .ok_or_else(|| format!("`effect={name}`: the shader has no such effect"))?;
    let value = match (&e.field.kind, option) {
        (ParamKind::Toggle { .. }, None) => ParamValue::Bool(true),
        (ParamKind::Choice { options, .. }, Some(o)) if options.contains(o) => {
            ParamValue::Text(o.clone())
        }
        _ => {
            return Err(format!(
                "`effect={name}`: a switch takes no option, a choice needs one of its options"
            ))
        }
    };
    Ok((name.clone(), value))
}

/// Builds the layout of `struct_name` from the module and the annotations in `source`.
pub fn reflect_params(
    file: &str,
    source: &str,
    module: &naga::Module,
    ty: naga::Handle<naga::Type>,
    effects: Vec<EffectField>,
) -> Result<ParamLayout, Vec<Diagnostic>> {
    use naga::{ScalarKind, TypeInner};
    let t = &module.types[ty];
    let struct_name = t.name.clone().unwrap_or_default();
    let TypeInner::Struct { members, span } = &t.inner else {
        return Err(vec![Diagnostic::at(
            file,
            1,
            1,
            "the parameter uniform must be a struct",
        )]);
    };
    let annotations = annotations_in(source, &struct_name);
    let mut fields = Vec::new();
    let mut errors = Vec::new();
    for m in members {
        let name = m.name.clone().unwrap_or_default();
        let (at, text) = annotations
            .get(&name)
            .cloned()
            .unwrap_or((0, String::new()));
        let err_at =
            |msg: String| Diagnostic::at_offset(file, source, at, format!("field `{name}`: {msg}"));
        let ann = match parse_annotation(&text) {
            Ok(a) => a,
            Err(e) => {
                errors.push(err_at(e));
                continue;
            }
        };
        let inner = &module.types[m.ty].inner;
        let kind = match (inner, &ann) {
            (TypeInner::Scalar(s), _) if s.kind == ScalarKind::Float && s.width == 4 => {
                let default = match &ann.default {
                    Some(d) => d.parse::<f32>().ok().filter(|f| f.is_finite()),
                    None => Some(ann.range.map_or(0.0, |r| r.0)),
                };
                match default {
                    Some(d) if ann.range.is_none_or(|(lo, hi)| d >= lo && d <= hi) => {
                        ParamKind::Float {
                            range: ann.range,
                            default: d,
                            log: ann.log,
                        }
                    }
                    _ => {
                        errors.push(err_at(
                            "default must be a finite number inside the range".into(),
                        ));
                        continue;
                    }
                }
            }
            (TypeInner::Scalar(s), a)
                if s.kind == ScalarKind::Uint && s.width == 4 && a.options.is_some() =>
            {
                let options = a.options.clone().unwrap_or_default();
                let default = match &a.default {
                    Some(d) => options.iter().position(|o| o == d),
                    None => Some(0),
                };
                let Some(default) = default else {
                    errors.push(err_at("default is not one of the options".into()));
                    continue;
                };
                ParamKind::Choice { options, default }
            }
            (TypeInner::Scalar(s), a) if s.kind == ScalarKind::Uint && s.width == 4 && a.toggle => {
                match a.default.as_deref() {
                    None | Some("false") => ParamKind::Toggle { default: false },
                    Some("true") => ParamKind::Toggle { default: true },
                    Some(d) => {
                        errors.push(err_at(format!("toggle default `{d}` is not true or false")));
                        continue;
                    }
                }
            }
            (TypeInner::Scalar(s), a)
                if matches!(s.kind, ScalarKind::Uint | ScalarKind::Sint) && s.width == 4 =>
            {
                let signed = s.kind == ScalarKind::Sint;
                match a
                    .default
                    .as_deref()
                    .map_or(Some(0), |d| d.parse::<i64>().ok())
                {
                    Some(default) => ParamKind::Integer { signed, default },
                    None => {
                        errors.push(err_at("default is not an integer".into()));
                        continue;
                    }
                }
            }
            (TypeInner::Vector { size, scalar }, a)
                if scalar.kind == ScalarKind::Float && scalar.width == 4 =>
            {
                let n = *size as usize;
                let parsed: Option<Vec<f32>> = match &a.default {
                    Some(d) => d
                        .split(',')
                        .map(|p| p.trim().parse::<f32>().ok().filter(|f| f.is_finite()))
                        .collect(),
                    None => Some(vec![0.0; n]),
                };
                match parsed {
                    Some(v)
                        if v.len() == n
                            && a.color
                            && n == 3
                            && v.iter().all(|c| (0.0..=1.0).contains(c)) =>
                    {
                        ParamKind::Color {
                            default: [v[0], v[1], v[2]],
                        }
                    }
                    Some(v) if v.len() == n && !a.color => ParamKind::Vector { default: v },
                    _ => {
                        errors.push(err_at(format!(
                            "default needs {n} finite numbers (a colour: vec3<f32> in 0..1)"
                        )));
                        continue;
                    }
                }
            }
            _ => {
                errors.push(err_at(
                    "unsupported type: use f32, u32, i32 or vecN<f32> (bool is not allowed in uniforms)".into(),
                ));
                continue;
            }
        };
        if effects.iter().any(|e| e.field.name == name) {
            errors.push(err_at(
                "an effect has the same name: scenes and the command line name both alike".into(),
            ));
            continue;
        }
        let effect = match ann.effect.as_ref().map(|g| effect_gate(&effects, g)) {
            None => None,
            Some(Ok(gate)) => Some(gate),
            Some(Err(e)) => {
                errors.push(err_at(e));
                continue;
            }
        };
        fields.push(ParamField {
            label: ann.label.unwrap_or_else(|| name.clone()),
            name,
            offset: m.offset,
            kind,
            effect,
        });
    }
    if errors.is_empty() {
        Ok(ParamLayout {
            fields,
            size: *span,
            effects,
        })
    } else {
        Err(errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_handle_quotes_and_flags() {
        let t = annotation_tokens(r#"label="Overall scale" range=0..1 log"#).unwrap();
        assert_eq!(t[0], ("label".into(), Some("Overall scale".into())));
        assert_eq!(t[1], ("range".into(), Some("0..1".into())));
        assert_eq!(t[2], ("log".into(), None));
        assert!(annotation_tokens(r#"label="open"#).is_err());
    }

    #[test]
    fn bad_annotations_are_errors() {
        assert!(parse_annotation("range=5..1").is_err());
        assert!(parse_annotation("range=0..inf").is_err());
        assert!(parse_annotation("colour").is_err());
        assert!(parse_annotation("options=a||b").is_err());
    }
}
