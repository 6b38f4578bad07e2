//! The naga reflection: the parameter layout read from the shader itself.
//!
//! naga gives each `Params` field's name, type and byte offset; the `// @ui` comment above a
//! field ([`super::annotation`]) gives its label, range, default and kind of control. Effects
//! are the shader's `override` constants with an `// @effect` comment: switches fixed per
//! pipeline rather than uniform values.

use super::annotation::{
    annotations_in, effect_annotations, parse_annotation, Annotation, AnnotationError,
};
use super::compose::Composed;
use super::params::{
    EffectField, ParamField, ParamKind, ParamLayout, ParamValue, PATH_OVERRIDE, TANGENTS_OVERRIDE,
};
use super::Diagnostic;

/// What is wrong with one annotated field or effect (the caller adds where and which).
#[derive(Debug, thiserror::Error)]
enum FieldError {
    #[error(transparent)]
    Annotation(#[from] AnnotationError),
    #[error("`step` needs a range at least one step wide (`range=LO..HI`)")]
    StepWithoutRange,
    #[error("default must be a finite number inside the range")]
    DefaultOutOfRange,
    #[error("default is not one of the options")]
    DefaultNotAnOption,
    #[error("toggle default `{0}` is not true or false")]
    ToggleDefault(String),
    #[error("default is not an integer")]
    DefaultNotInteger,
    #[error("default needs {0} finite numbers (a colour: vec3<f32> in 0..1)")]
    VectorDefault(usize),
    #[error("unsupported type: use f32, u32, i32 or vecN<f32> (bool is not allowed in uniforms)")]
    UnsupportedType,
    #[error("`step` goes on an f32 slider")]
    StepNotOnSlider,
    #[error("an effect has the same name: scenes and the command line name both alike")]
    SameNameAsEffect,
    #[error("`effect={0}`: the shader has no such effect")]
    NoSuchEffect(String),
    #[error("`effect={0}`: a switch takes no option, a choice needs one of its options")]
    GateOption(String),
    #[error("needs a literal default: `= true` or `= false`")]
    SwitchDefault,
    #[error("needs a literal default below {0} (the number of options)")]
    ChoiceDefault(usize),
    #[error(
        "an effect is `override NAME: bool = ...` or `override NAME: u32 = ...` with `options=`"
    )]
    EffectType,
    #[error("`tangents={0}` is not one of the options")]
    TangentsOption(String),
    #[error("`tangents` goes on a switch; a choice names its options: `tangents=a|b`")]
    TangentsPlace,
}

/// The effects: every `override` but the renderer's own `with_tangents` and
/// `filter_path`, with its annotation. Defaults are the overrides' initialisers.
pub fn reflect_effects(
    program: &Composed,
    module: &naga::Module,
) -> Result<Vec<EffectField>, Vec<Diagnostic>> {
    let annotations = effect_annotations(&program.text);
    let mut effects = Vec::new();
    let mut errors = Vec::new();
    for (_, o) in module.overrides.iter() {
        let name = o.name.clone().unwrap_or_default();
        if name == TANGENTS_OVERRIDE || name == PATH_OVERRIDE {
            continue;
        }
        let (at, text) = annotations.get(&name).cloned().unwrap_or_else(|| {
            let at = program.text.find(&format!("override {name}")).unwrap_or(0);
            (at, String::new())
        });
        match reflect_effect(module, o, &name, &text) {
            Ok(effect) => effects.push(effect),
            Err(e) => errors.push(program.at(at, format!("effect `{name}`: {e}"))),
        }
    }
    if errors.is_empty() {
        Ok(effects)
    } else {
        Err(errors)
    }
}

/// One effect from its `override` and the text of its `// @effect` line.
fn reflect_effect(
    module: &naga::Module,
    o: &naga::Override,
    name: &str,
    annotation: &str,
) -> Result<EffectField, FieldError> {
    let ann = parse_annotation(annotation)?;
    let kind = effect_kind(module, o, &ann.options)?;
    let tangents = effect_tangents(&kind, &ann.tangents)?;
    Ok(EffectField {
        field: ParamField {
            label: ann.label.unwrap_or_else(|| name.to_string()),
            name: name.to_string(),
            offset: 0,
            kind,
            effect: None,
        },
        tangents,
    })
}

/// A `bool` override is a switch, a `u32` one with `options=` a choice; the default is the
/// override's literal initialiser.
fn effect_kind(
    module: &naga::Module,
    o: &naga::Override,
    options: &Option<Vec<String>>,
) -> Result<ParamKind, FieldError> {
    use naga::{Expression, Literal, ScalarKind, TypeInner};
    let init = o.init.map(|h| &module.global_expressions[h]);
    match (&module.types[o.ty].inner, init, options) {
        (TypeInner::Scalar(s), init, None) if s.kind == ScalarKind::Bool => match init {
            Some(Expression::Literal(Literal::Bool(b))) => Ok(ParamKind::Toggle { default: *b }),
            _ => Err(FieldError::SwitchDefault),
        },
        (TypeInner::Scalar(s), init, Some(options)) if s.kind == ScalarKind::Uint => match init {
            Some(Expression::Literal(Literal::U32(n))) if (*n as usize) < options.len() => {
                Ok(ParamKind::Choice {
                    options: options.clone(),
                    default: *n as usize,
                })
            }
            _ => Err(FieldError::ChoiceDefault(options.len())),
        },
        _ => Err(FieldError::EffectType),
    }
}

/// The values of an effect that need the mesh's tangents (`tangents` on a switch means on).
fn effect_tangents(
    kind: &ParamKind,
    tangents: &Option<Option<Vec<String>>>,
) -> Result<Vec<ParamValue>, FieldError> {
    match (kind, tangents) {
        (_, None) => Ok(Vec::new()),
        (ParamKind::Toggle { .. }, Some(None)) => Ok(vec![ParamValue::Bool(true)]),
        (ParamKind::Choice { options, .. }, Some(Some(needing))) => {
            if let Some(bad) = needing.iter().find(|n| !options.contains(n)) {
                return Err(FieldError::TangentsOption(bad.clone()));
            }
            Ok(needing.iter().cloned().map(ParamValue::Text).collect())
        }
        _ => Err(FieldError::TangentsPlace),
    }
}

/// The value of an effect that shows a parameter (`effect=NAME[:option]`).
fn effect_gate(
    effects: &[EffectField],
    (name, option): &(String, Option<String>),
) -> Result<(String, ParamValue), FieldError> {
    let e = effects
        .iter()
        .find(|e| e.field.name == *name)
        .ok_or_else(|| FieldError::NoSuchEffect(name.clone()))?;
    let value = match (&e.field.kind, option) {
        (ParamKind::Toggle { .. }, None) => ParamValue::Bool(true),
        (ParamKind::Choice { options, .. }, Some(o)) if options.contains(o) => {
            ParamValue::Text(o.clone())
        }
        _ => return Err(FieldError::GateOption(name.clone())),
    };
    Ok((name.clone(), value))
}

/// Builds the layout of the uniform struct `ty` from the module and the annotations in the
/// program. A member that is itself a struct (`Params.weave: Weave`, the weave file's own)
/// contributes its fields, at their offsets inside it, with its own annotations.
pub fn reflect_params(
    program: &Composed,
    module: &naga::Module,
    ty: naga::Handle<naga::Type>,
    effects: Vec<EffectField>,
) -> Result<ParamLayout, Vec<Diagnostic>> {
    let naga::TypeInner::Struct { span, .. } = &module.types[ty].inner else {
        return Err(vec![program.at(0, "the parameter uniform must be a struct")]);
    };
    let mut fields = Vec::new();
    let mut errors = Vec::new();
    struct_fields(program, module, ty, 0, &effects, &mut fields, &mut errors);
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

/// The fields of struct `ty` placed at byte `base`, nested structs flattened into them.
fn struct_fields(
    program: &Composed,
    module: &naga::Module,
    ty: naga::Handle<naga::Type>,
    base: u32,
    effects: &[EffectField],
    fields: &mut Vec<ParamField>,
    errors: &mut Vec<Diagnostic>,
) {
    let t = &module.types[ty];
    let naga::TypeInner::Struct { members, .. } = &t.inner else {
        return;
    };
    let annotations = annotations_in(&program.text, t.name.as_deref().unwrap_or_default());
    for m in members {
        if matches!(module.types[m.ty].inner, naga::TypeInner::Struct { .. }) {
            struct_fields(
                program,
                module,
                m.ty,
                base + m.offset,
                effects,
                fields,
                errors,
            );
            continue;
        }
        let name = m.name.clone().unwrap_or_default();
        let (at, text) = annotations
            .get(&name)
            .cloned()
            .unwrap_or((0, String::new()));
        if fields.iter().any(|f| f.name == name) {
            errors.push(program.at(at, format!("field `{name}`: another parameter has this name (`Weave` and `Params` share one set of names)")));
            continue;
        }
        match reflect_field(module, m, &name, &text, effects) {
            Ok(mut field) => {
                field.offset += base;
                fields.push(field);
            }
            Err(e) => errors.push(program.at(at, format!("field `{name}`: {e}"))),
        }
    }
}

/// One `Params` member from its type and the text of its `// @ui` line.
fn reflect_field(
    module: &naga::Module,
    m: &naga::StructMember,
    name: &str,
    annotation: &str,
    effects: &[EffectField],
) -> Result<ParamField, FieldError> {
    let ann = parse_annotation(annotation)?;
    let kind = field_kind(&module.types[m.ty].inner, &ann)?;
    if ann.step.is_some() && !matches!(kind, ParamKind::Float { .. }) {
        return Err(FieldError::StepNotOnSlider);
    }
    if effects.iter().any(|e| e.field.name == name) {
        return Err(FieldError::SameNameAsEffect);
    }
    let effect = ann
        .effect
        .as_ref()
        .map(|g| effect_gate(effects, g))
        .transpose()?;
    Ok(ParamField {
        label: ann.label.unwrap_or_else(|| name.to_string()),
        name: name.to_string(),
        offset: m.offset,
        kind,
        effect,
    })
}

/// The control a member's type and annotation ask for.
fn field_kind(inner: &naga::TypeInner, ann: &Annotation) -> Result<ParamKind, FieldError> {
    use naga::{ScalarKind, TypeInner};
    match inner {
        TypeInner::Scalar(s) if s.kind == ScalarKind::Float && s.width == 4 => slider_kind(ann),
        TypeInner::Scalar(s)
            if s.kind == ScalarKind::Uint && s.width == 4 && ann.options.is_some() =>
        {
            choice_kind(ann)
        }
        TypeInner::Scalar(s) if s.kind == ScalarKind::Uint && s.width == 4 && ann.toggle => {
            toggle_kind(ann)
        }
        TypeInner::Scalar(s)
            if matches!(s.kind, ScalarKind::Uint | ScalarKind::Sint) && s.width == 4 =>
        {
            integer_kind(s.kind == ScalarKind::Sint, ann)
        }
        TypeInner::Vector { size, scalar }
            if scalar.kind == ScalarKind::Float && scalar.width == 4 =>
        {
            vector_kind(*size as usize, ann)
        }
        _ => Err(FieldError::UnsupportedType),
    }
}

/// An f32: a slider over its range (or a number field without one).
fn slider_kind(ann: &Annotation) -> Result<ParamKind, FieldError> {
    let default = match &ann.default {
        Some(d) => d.parse::<f32>().ok().filter(|f| f.is_finite()),
        None => Some(ann.range.map_or(0.0, |r| r.0)),
    };
    let step_fits = match (ann.step, ann.range) {
        (Some(s), Some((lo, hi))) => s <= hi - lo,
        (Some(_), None) => false,
        (None, _) => true,
    };
    if !step_fits {
        return Err(FieldError::StepWithoutRange);
    }
    match default {
        Some(d) if ann.range.is_none_or(|(lo, hi)| d >= lo && d <= hi) => Ok(ParamKind::Float {
            range: ann.range,
            default: d,
            log: ann.log,
            step: ann.step,
        }),
        _ => Err(FieldError::DefaultOutOfRange),
    }
}

/// A u32 with `options=`: the index of the chosen option.
fn choice_kind(ann: &Annotation) -> Result<ParamKind, FieldError> {
    let options = ann.options.clone().unwrap_or_default();
    let default = match &ann.default {
        Some(d) => options.iter().position(|o| o == d),
        None => Some(0),
    };
    let default = default.ok_or(FieldError::DefaultNotAnOption)?;
    Ok(ParamKind::Choice { options, default })
}

/// A u32 with `toggle`: 0 or 1.
fn toggle_kind(ann: &Annotation) -> Result<ParamKind, FieldError> {
    match ann.default.as_deref() {
        None | Some("false") => Ok(ParamKind::Toggle { default: false }),
        Some("true") => Ok(ParamKind::Toggle { default: true }),
        Some(d) => Err(FieldError::ToggleDefault(d.to_string())),
    }
}

/// Any other u32 or i32: an integer field.
fn integer_kind(signed: bool, ann: &Annotation) -> Result<ParamKind, FieldError> {
    ann.default
        .as_deref()
        .map_or(Some(0), |d| d.parse::<i64>().ok())
        .map(|default| ParamKind::Integer { signed, default })
        .ok_or(FieldError::DefaultNotInteger)
}

/// A vecN<f32>: a vector, or with `color` a vec3 colour in 0..1.
fn vector_kind(n: usize, ann: &Annotation) -> Result<ParamKind, FieldError> {
    let parsed: Option<Vec<f32>> = match &ann.default {
        Some(d) => d
            .split(',')
            .map(|p| p.trim().parse::<f32>().ok().filter(|f| f.is_finite()))
            .collect(),
        None => Some(vec![0.0; n]),
    };
    match parsed {
        Some(v)
            if v.len() == n && ann.color && n == 3 && v.iter().all(|c| (0.0..=1.0).contains(c)) =>
        {
            Ok(ParamKind::Color {
                default: [v[0], v[1], v[2]],
            })
        }
        Some(v) if v.len() == n && !ann.color => Ok(ParamKind::Vector { default: v }),
        _ => Err(FieldError::VectorDefault(n)),
    }
}

/// The `const` a shader names an option by: `FIELD_OPTION` in capitals (`NORMAL_MODE_FLAT`).
fn option_constant(field: &str, option: &str) -> String {
    let upper = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() {
                    c.to_ascii_uppercase()
                } else {
                    '_'
                }
            })
            .collect()
    };
    format!("{}_{}", upper(field), upper(option))
}

/// Every `const` named `<FIELD>_<OPTION>` for a field or effect with `options=` must hold
/// that option's index, and a `const` with such a prefix must name one of its options: the
/// shader's names for the modes and the `options=` lists cannot drift apart.
pub fn check_option_constants(
    program: &Composed,
    module: &naga::Module,
    layout: &ParamLayout,
) -> Vec<Diagnostic> {
    use naga::{Expression, Literal};
    let choices = layout
        .fields
        .iter()
        .chain(layout.effects.iter().map(|e| &e.field))
        .filter_map(|f| match &f.kind {
            ParamKind::Choice { options, .. } => Some((f.name.as_str(), options)),
            _ => None,
        });
    let mut errors = Vec::new();
    for (field, options) in choices {
        let prefix = option_constant(field, "");
        for (_, c) in module.constants.iter() {
            let Some(name) = c.name.as_deref().filter(|n| n.starts_with(&prefix)) else {
                continue;
            };
            let at = program.text.find(&format!("const {name}")).unwrap_or(0);
            let err = |msg: String| program.at(at, msg);
            let Some(index) = options
                .iter()
                .position(|o| option_constant(field, o) == name)
            else {
                errors.push(err(format!(
                    "`{name}` names no option of `{field}` (options: {})",
                    options.join(", ")
                )));
                continue;
            };
            match module.global_expressions[c.init] {
                Expression::Literal(Literal::U32(v)) if v as usize == index => {}
                Expression::Literal(Literal::U32(v)) => errors.push(err(format!(
                    "`{name}` is {v}u, but `{}` is option {index} of `{field}`: it must be {index}u",
                    options[index]
                ))),
                _ => errors.push(err(format!(
                    "`{name}` must be the u32 literal {index}u (the index of `{}` in `{field}`'s options)",
                    options[index]
                ))),
            }
        }
    }
    errors
}
