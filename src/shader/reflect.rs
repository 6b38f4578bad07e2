//! The naga reflection: the parameter layout read from the shader itself.
//!
//! naga gives each `Params` field's name, type and byte offset; the `// @ui` comment above a
//! field ([`super::annotation`]) gives its label, range, default and kind of control. Effects
//! are the shader's `override` constants with an `// @effect` comment: switches fixed per
//! pipeline rather than uniform values.

use super::annotation::{annotations_in, effect_annotations, parse_annotation};
use super::params::{
    EffectField, ParamField, ParamKind, ParamLayout, ParamValue, TANGENTS_OVERRIDE,
};
use super::Diagnostic;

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
                let step_fits = match (ann.step, ann.range) {
                    (Some(s), Some((lo, hi))) => s <= hi - lo,
                    (Some(_), None) => false,
                    (None, _) => true,
                };
                if !step_fits {
                    errors.push(err_at(
                        "`step` needs a range at least one step wide (`range=LO..HI`)".into(),
                    ));
                    continue;
                }
                match default {
                    Some(d) if ann.range.is_none_or(|(lo, hi)| d >= lo && d <= hi) => {
                        ParamKind::Float {
                            range: ann.range,
                            default: d,
                            log: ann.log,
                            step: ann.step,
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
        if ann.step.is_some() && !matches!(kind, ParamKind::Float { .. }) {
            errors.push(err_at("`step` goes on an f32 slider".into()));
            continue;
        }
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
    file: &str,
    source: &str,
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
            let at = source.find(&format!("const {name}")).unwrap_or(0);
            let err = |msg: String| Diagnostic::at_offset(file, source, at, msg);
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
