//! Shader text to [`CompiledShader`]: naga parse and validate, the contract the renderer
//! relies on (entry points, `Params`, `Frame`), and the parameter layout.

mod annotation;
mod diagnostics;
mod params;
mod reflect;
// naga writes WGSL only in native builds.
#[cfg(not(target_arch = "wasm32"))]
pub mod strip;

pub use diagnostics::Diagnostic;
pub use params::{
    EffectField, ParamError, ParamField, ParamKind, ParamLayout, ParamValue, ParamValues,
    PATH_OVERRIDE, TANGENTS_OVERRIDE,
};

use sha2::{Digest, Sha256};

/// Entry points the renderer and the probe call, with their stages. `vs_plain` is the
/// vertex stage for effect sets that need no tangent frame (it reads no tangents);
/// `fs_depth` and `fs_classify` begin the split draw (see [`PATH_OVERRIDE`]).
pub const ENTRY_POINTS: [(&str, naga::ShaderStage); 6] = [
    ("vs_main", naga::ShaderStage::Vertex),
    ("vs_plain", naga::ShaderStage::Vertex),
    ("fs_main", naga::ShaderStage::Fragment),
    ("fs_depth", naga::ShaderStage::Fragment),
    ("fs_classify", naga::ShaderStage::Fragment),
    ("probe", naga::ShaderStage::Compute),
];

/// Params fields the renderer itself reads (to derive the phase constants).
pub const REQUIRED_PARAMS: [&str; 4] = ["so", "sa", "se", "r"];

/// `Frame` as the renderer writes it: (member, offset); total size 144 bytes.
pub const FRAME_MEMBERS: [(&str, u32); 6] = [
    ("view_proj", 0),
    ("eye", 64),
    ("light", 80),
    ("cycles_x", 96),
    ("cycles_y", 112),
    ("offset_cycles", 128),
];
pub const FRAME_SIZE: u32 = 144;

/// The largest shader text punos compiles: the file layer's limit, one for the watcher, the
/// server and the compiler.
pub use punos_files::MAX_SOURCE_BYTES;

/// A shader that passed every check: ready for the renderer.
#[derive(Clone, Debug)]
pub struct CompiledShader {
    pub source: String,
    pub layout: ParamLayout,
    /// SHA-256 of the source, hex: identifies the shader a picture was made with.
    pub hash: String,
}

/// Parses, validates and reflects `source`. `file` names it in diagnostics. Never panics:
/// a panic inside naga on hostile input becomes a diagnostic, so an editor session survives it.
pub fn compile(file: &str, source: &str) -> Result<CompiledShader, Vec<Diagnostic>> {
    std::panic::catch_unwind(|| compile_unguarded(file, source)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(vec![Diagnostic::at(
            file,
            1,
            1,
            format!("internal error in the shader compiler (naga): {what}"),
        )])
    })
}

fn compile_unguarded(file: &str, source: &str) -> Result<CompiledShader, Vec<Diagnostic>> {
    if source.len() > MAX_SOURCE_BYTES {
        return Err(vec![Diagnostic::at(
            file,
            1,
            1,
            format!(
                "the shader is {:.1} MB; punos compiles shaders up to {} KiB",
                source.len() as f64 / 1e6,
                MAX_SOURCE_BYTES / 1024
            ),
        )]);
    }
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| vec![Diagnostic::from_parse_error(file, source, &e)])?;
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    validator
        .validate(&module)
        .map_err(|e| vec![Diagnostic::from_validation_error(file, source, &e)])?;
    let layout = check_contract(file, source, &module)?;
    Ok(CompiledShader {
        source: source.to_string(),
        layout,
        hash: source_hash(source),
    })
}

pub fn source_hash(source: &str) -> String {
    Sha256::digest(source.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A shader hash as people read it: its first 12 hex digits.
pub fn short_hash(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// The uniform at @group(0) @binding(n), with its type.
fn uniform_at(module: &naga::Module, binding: u32) -> Option<naga::Handle<naga::Type>> {
    module.global_variables.iter().find_map(|(_, gv)| {
        let at = gv.binding.as_ref()?;
        (at.group == 0 && at.binding == binding && gv.space == naga::AddressSpace::Uniform)
            .then_some(gv.ty)
    })
}

/// Location of the first `needle` in `source`, for contract errors.
fn locate(file: &str, source: &str, needle: &str, message: String) -> Diagnostic {
    let offset = source.find(needle).unwrap_or(0);
    Diagnostic::at_offset(file, source, offset, message)
}

/// Everything the renderer relies on: the entry points, the `Frame` uniform, the tangents
/// override, and the `Params` layout with the effects. All errors are reported at once.
fn check_contract(
    file: &str,
    source: &str,
    module: &naga::Module,
) -> Result<ParamLayout, Vec<Diagnostic>> {
    let mut errors = check_entry_points(file, source, module);
    errors.extend(check_frame_uniform(file, source, module));
    errors.extend(check_renderer_override(
        file,
        module,
        TANGENTS_OVERRIDE,
        naga::ScalarKind::Bool,
        "whether the mesh's tangents are bound",
    ));
    errors.extend(check_renderer_override(
        file,
        module,
        PATH_OVERRIDE,
        naga::ScalarKind::Uint,
        "the band-limiting path a draw takes: 0 each pixel's own, 1 the wide filter, 2 the cut",
    ));
    let effects = match reflect::reflect_effects(file, source, module) {
        Ok(e) => e,
        Err(mut e) => {
            errors.append(&mut e);
            Vec::new()
        }
    };
    let layout = match reflect_layout(file, source, module, effects) {
        Ok(layout) => {
            errors.extend(required_params(file, source, &layout));
            errors.extend(reflect::check_option_constants(
                file, source, module, &layout,
            ));
            Some(layout)
        }
        Err(mut e) => {
            errors.append(&mut e);
            None
        }
    };
    match layout {
        Some(layout) if errors.is_empty() => Ok(layout),
        _ => Err(errors),
    }
}

/// Each of [`ENTRY_POINTS`] present, with its stage.
fn check_entry_points(file: &str, source: &str, module: &naga::Module) -> Vec<Diagnostic> {
    let mut errors = Vec::new();
    for (name, stage) in ENTRY_POINTS {
        match module.entry_points.iter().find(|e| e.name == name) {
            None => errors.push(Diagnostic::at(
                file,
                1,
                1,
                format!("missing entry point `{name}` ({stage:?})"),
            )),
            Some(e) if e.stage != stage => errors.push(locate(
                file,
                source,
                &format!("fn {name}"),
                format!(
                    "entry point `{name}` must be a {stage:?} shader, found {:?}",
                    e.stage
                ),
            )),
            Some(_) => {}
        }
    }
    errors
}

/// The `Frame` uniform at binding 1, member for member as the renderer writes it.
fn check_frame_uniform(file: &str, source: &str, module: &naga::Module) -> Option<Diagnostic> {
    let Some(ty) = uniform_at(module, 1) else {
        return Some(Diagnostic::at(
            file,
            1,
            1,
            "missing `var<uniform> frame: Frame` at @group(0) @binding(1)",
        ));
    };
    let ok = match &module.types[ty].inner {
        naga::TypeInner::Struct { members, span } => {
            *span == FRAME_SIZE
                && members.len() == FRAME_MEMBERS.len()
                && members
                    .iter()
                    .zip(FRAME_MEMBERS)
                    .all(|(m, (name, offset))| {
                        m.name.as_deref() == Some(name) && m.offset == offset
                    })
        }
        _ => false,
    };
    if ok {
        return None;
    }
    let expected: Vec<String> = FRAME_MEMBERS
        .iter()
        .map(|(n, o)| format!("{n}@{o}"))
        .collect();
    Some(locate(
        file,
        source,
        "struct Frame",
        format!(
            "`Frame` must match the renderer: members {} and size {FRAME_SIZE}",
            expected.join(", ")
        ),
    ))
}

/// An override the renderer sets itself (`name`, of scalar `kind`: what it says is `what`).
fn check_renderer_override(
    file: &str,
    module: &naga::Module,
    name: &str,
    kind: naga::ScalarKind,
    what: &str,
) -> Option<Diagnostic> {
    let ok = module.overrides.iter().any(|(_, o)| {
        o.name.as_deref() == Some(name)
            && matches!(module.types[o.ty].inner, naga::TypeInner::Scalar(s) if s.kind == kind)
    });
    let ty = match kind {
        naga::ScalarKind::Bool => "bool",
        _ => "u32",
    };
    (!ok).then(|| {
        Diagnostic::at(
            file,
            1,
            1,
            format!("missing `override {name}: {ty}` (the renderer sets it: {what})"),
        )
    })
}

/// The `Params` uniform at binding 0, reflected with `effects`.
fn reflect_layout(
    file: &str,
    source: &str,
    module: &naga::Module,
    effects: Vec<EffectField>,
) -> Result<ParamLayout, Vec<Diagnostic>> {
    let Some(ty) = uniform_at(module, 0) else {
        return Err(vec![Diagnostic::at(
            file,
            1,
            1,
            "missing `var<uniform> params: Params` at @group(0) @binding(0)",
        )]);
    };
    reflect::reflect_params(file, source, module, ty, effects)
}

/// The f32 fields of [`REQUIRED_PARAMS`], which the weave model reads.
fn required_params(file: &str, source: &str, layout: &ParamLayout) -> Vec<Diagnostic> {
    REQUIRED_PARAMS
        .iter()
        .filter(|name| {
            !matches!(
                layout.field(name).map(|f| &f.kind),
                Some(ParamKind::Float { .. })
            )
        })
        .map(|name| {
            locate(
                file,
                source,
                "struct Params",
                format!("`Params` needs the f32 field `{name}` (the weave model's parameters)"),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-based number of the first line of `src` that contains `needle`.
    fn line_of(src: &str, needle: &str) -> u32 {
        src.lines().position(|l| l.contains(needle)).unwrap() as u32 + 1
    }

    #[test]
    fn shipped_shader_compiles_with_its_layout() {
        let shader =
            compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap_or_else(|e| panic!("{e:#?}"));
        let so = shader.layout.field("so").unwrap();
        assert_eq!(so.offset, 0);
        assert!(matches!(so.kind, ParamKind::Float { log: true, .. }));
        let normal = &shader.layout.effect("normal_mode").unwrap().field;
        match &normal.kind {
            ParamKind::Choice { options, default } => {
                assert_eq!(options, &["analytic", "paper", "central", "screen", "flat"]);
                assert_eq!(*default, 0);
            }
            k => panic!("{k:?}"),
        }
        assert!(matches!(
            shader.layout.field("warp_color").unwrap().kind,
            ParamKind::Color { .. }
        ));
    }

    #[test]
    fn a_new_field_is_reflected_with_its_offset() {
        let src = crate::DEFAULT_SHADER.replace(
            "    bl_sigma_points: u32,\n}",
            "    bl_sigma_points: u32,\n    // @ui label=\"Fuzz\" range=0..2 default=0.5\n    fuzz: f32,\n}",
        );
        let shader = compile("weave.wgsl", &src).unwrap();
        let fuzz = shader.layout.field("fuzz").unwrap();
        let last = shader.layout.field("bl_sigma_points").unwrap();
        assert_eq!(fuzz.offset, last.offset + 4);
        assert_eq!(fuzz.label, "Fuzz");
        let bytes = shader.layout.encode(&shader.layout.defaults());
        let at = fuzz.offset as usize;
        assert_eq!(
            f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()),
            0.5
        );
    }

    #[test]
    fn effects_are_reflected_from_the_overrides() {
        let shader = compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap();
        let layout = &shader.layout;
        let names: Vec<&str> = layout
            .effects
            .iter()
            .map(|e| e.field.name.as_str())
            .collect();
        assert!(
            names.contains(&"bump_mapping") && names.contains(&"aa_mode"),
            "{names:?}"
        );
        assert!(!names.contains(&TANGENTS_OVERRIDE) && !names.contains(&PATH_OVERRIDE));
        let bump = layout.effect("bump_mapping").unwrap();
        assert_eq!(bump.field.kind, ParamKind::Toggle { default: true });
        assert_eq!(bump.tangents, [ParamValue::Bool(true)]);
        let view = layout.effect("debug_view").unwrap();
        assert_eq!(view.tangents, [ParamValue::Text("tangent".into())]);
        // Defaults need the frame (bump mapping is on); everything off does not.
        let none = ParamValues::new();
        assert!(layout.needs_tangents(&none));
        let off: ParamValues = layout
            .effects
            .iter()
            .filter(|e| matches!(e.field.kind, ParamKind::Toggle { .. }))
            .map(|e| (e.field.name.clone(), ParamValue::Bool(false)))
            .collect();
        assert!(!layout.needs_tangents(&off));
        let constants = layout.constants(&off);
        assert!(constants.contains(&(TANGENTS_OVERRIDE.to_string(), 0.0)));
        assert!(constants.contains(&("bump_mapping".to_string(), 0.0)));
        // A parameter gated by an effect shows only while it is on.
        let spec = layout.field("specular").unwrap();
        assert!(layout.field_active(spec, &none));
        assert!(!layout.field_active(spec, &off));
    }

    #[test]
    fn an_added_override_becomes_an_effect_and_bad_ones_are_located() {
        let src = crate::DEFAULT_SHADER.replace(
            "override diffuse: bool = true;",
            "override diffuse: bool = true;\n// @effect label=\"Fuzz\"\noverride fuzz: bool = false;",
        );
        let shader = compile("weave.wgsl", &src).unwrap();
        let fuzz = shader.layout.effect("fuzz").unwrap();
        assert_eq!(fuzz.field.label, "Fuzz");
        assert_eq!(fuzz.field.kind, ParamKind::Toggle { default: false });

        let src = crate::DEFAULT_SHADER
            .replace("override aa_mode: u32 = 0u;", "override aa_mode: u32 = 7u;");
        let errs = compile("weave.wgsl", &src).unwrap_err();
        let line = line_of(&src, "options=none|bandlimit");
        assert_eq!(errs[0].line, line, "{errs:?}");
        assert!(errs[0].message.contains("aa_mode"), "{errs:?}");

        let src = crate::DEFAULT_SHADER.replace("effect=groove_occlusion", "effect=nothing");
        let errs = compile("weave.wgsl", &src).unwrap_err();
        assert!(errs[0].message.contains("no such effect"), "{errs:?}");
    }

    #[test]
    fn option_constants_must_match_the_options() {
        // A constant that drifted from its option's index.
        let src = crate::DEFAULT_SHADER.replace(
            "const FRAME_MODE_DUFF: u32 = 2u;",
            "const FRAME_MODE_DUFF: u32 = 7u;",
        );
        let errs = compile("weave.wgsl", &src).unwrap_err();
        assert_eq!(errs.len(), 1, "{errs:?}");
        assert_eq!(errs[0].line, line_of(&src, "const FRAME_MODE_DUFF"));
        assert_eq!(errs[0].column, 1);
        assert!(errs[0].message.contains("must be 2u"), "{errs:?}");
        // An option renamed in the list but not in the shader (and the other way round).
        let src = crate::DEFAULT_SHADER.replace("|duff default=uv", "|duf default=uv");
        let errs = compile("weave.wgsl", &src).unwrap_err();
        assert!(
            errs.iter()
                .any(|e| e.message.contains("`FRAME_MODE_DUFF` names no option")
                    && e.line == line_of(&src, "const FRAME_MODE_DUFF")),
            "{errs:?}"
        );
    }

    #[test]
    fn a_slider_step_is_read_and_checked_against_the_range() {
        let with = |step: &str| {
            crate::DEFAULT_SHADER.replace(
                "range=0..100 default=1\n",
                &format!("range=0..100 default=1 step={step}\n"),
            )
        };
        let shader = compile("weave.wgsl", &with("0.5")).unwrap();
        assert!(matches!(
            shader.layout.field("r").unwrap().kind,
            ParamKind::Float {
                step: Some(0.5),
                ..
            }
        ));
        for bad in ["0", "-1", "inf", "101"] {
            let src = with(bad);
            let errs = compile("weave.wgsl", &src).unwrap_err();
            let line = line_of(&src, "default=1 step=");
            assert_eq!(errs[0].line, line, "{bad}: {errs:?}");
        }
    }

    #[test]
    fn errors_carry_line_and_column() {
        let src = crate::DEFAULT_SHADER.replacen("let x_lo = x - x_hi;", "let x_lo = x - ;", 1);
        let errs = compile("weave.wgsl", &src).unwrap_err();
        let line = line_of(&src, "x - ;");
        assert_eq!(errs[0].line, line);
        assert!(errs[0].column > 1);
        assert!(errs[0].snippet.contains("x - ;"));
    }

    #[test]
    fn contract_violations_are_reported() {
        let src = crate::DEFAULT_SHADER.replace("fn probe(", "fn probe2(");
        let errs = compile("weave.wgsl", &src).unwrap_err();
        assert!(
            errs.iter().any(|e| e.message.contains("`probe`")),
            "{errs:?}"
        );
        let src = crate::DEFAULT_SHADER.replace(
            "// @ui label=\"Bump strength\" range=0..10",
            "// @ui label=\"Bump strength\" range=10..0",
        );
        let errs = compile("weave.wgsl", &src).unwrap_err();
        let line = line_of(&src, "range=10..0");
        assert_eq!(errs[0].line, line, "{errs:?}");
    }

    #[test]
    fn values_are_checked() {
        let shader = compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap();
        let so = shader.layout.field("so").unwrap();
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e39, 1e6] {
            let e = so.check(&ParamValue::Number(bad)).unwrap_err();
            assert_eq!(e.name, "so");
        }
        assert!(so.check(&ParamValue::Number(40.0)).is_ok());
        let mode = shader.layout.field("phase_mode").unwrap();
        assert_eq!(
            mode.parse_text("naive").unwrap(),
            ParamValue::Text("naive".into())
        );
        assert!(mode.parse_text("bogus").is_err());
    }
}
