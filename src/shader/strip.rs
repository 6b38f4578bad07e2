//! The shader without an effect's code: the override becomes a `const`, naga parses that,
//! every branch on a constant condition is replaced by the branch taken and unused functions
//! are compacted away ([`super::specialise`]), and the module is written back as WGSL. `punos bench effects` compares the
//! specialised pipeline with this build.

use super::specialise::prune_module;
use super::{CompiledShader, ParamError, ParamKind, ParamValue};

#[derive(Debug, thiserror::Error)]
pub enum StripError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("building the shader without `{effect}`: {reason}")]
    Build { effect: String, reason: String },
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
) -> Result<CompiledShader, StripError> {
    let fail = |reason: String| StripError::Build {
        effect: name.to_string(),
        reason,
    };
    let effect = shader
        .layout
        .effect(name)
        .ok_or_else(|| fail("the shader has no such effect".into()))?;
    let literal = wgsl_value(&effect.field.kind, &effect.field.check(value)?)
        .ok_or_else(|| fail(format!("{value} is not a value of this effect")))?;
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
    prune_module(&mut module);
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| fail(format!("{e:?}")))?;
    let wgsl =
        naga::back::wgsl::write_string(&module, &info, naga::back::wgsl::WriterFlags::empty())
            .map_err(|e| fail(e.to_string()))?;
    // The layout stays the shader's, less the effect that is now a constant and those only
    // its deleted code read (`normal_mode` without bump mapping): the renderer passes a
    // value for every listed effect, and naga refuses unknown ones.
    let mut layout = shader.layout.clone();
    layout.effects.retain(|e| {
        e.field.name != name
            && module
                .overrides
                .iter()
                .any(|(_, o)| o.name.as_deref() == Some(e.field.name.as_str()))
    });
    Ok(CompiledShader {
        hash: super::source_hash(&wgsl),
        source: wgsl,
        user_source: shader.user_source.clone(),
        layout,
        pattern: shader.pattern.clone(),
    })
}
