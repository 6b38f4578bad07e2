//! Shader text to [`CompiledShader`]: naga parse and validate, the contract the renderer
//! relies on (entry points, `Params`, `Frame`), and the parameter layout.

mod annotation;
pub mod compose;
mod contract;
mod diagnostics;
mod params;
pub mod pattern_decl;
mod reflect;
pub mod specialise;
// naga writes WGSL only in native builds.
#[cfg(not(target_arch = "wasm32"))]
pub mod strip;

pub use compose::{Composed, SourceFile};
pub use contract::{CheckBand, BAKE_ATTRIBUTES};
pub use diagnostics::Diagnostic;
pub use params::{
    EffectField, ParamError, ParamField, ParamKind, ParamLayout, ParamValue, ParamValues,
    PATH_OVERRIDE, TANGENTS_OVERRIDE,
};
pub use pattern_decl::{Analytic, PatternDecl};

use sha2::{Digest, Sha256};

/// Entry points the renderer and the probe call, with their stages. `vs_plain` is the
/// vertex stage for effect sets that need no tangent frame (it reads no tangents);
/// `fs_depth` and `fs_classify` begin the split draw (see [`PATH_OVERRIDE`]);
/// `check_vertex` and `check_plain_weave` draw the comparison of the loaded pattern with the
/// plain weave's analytic filter; `bake_vertex` with `bake_maps` bakes the material maps,
/// with `bake_surface` and `bake_colour` their moments (the prefilter's and the mip levels'),
/// `fs_textured` draws them back; `probe_bandlimited`, `probe_prefiltered` and
/// `probe_quadrature` evaluate the filters and a quadrature of the pattern over footprints,
/// `probe_parallax` the parallax shift; `fs_main_bits`, `fs_depth_bits`, `fs_classify_bits`
/// and `fs_textured_bits` draw as their namesakes do into the unsigned target of the linear
/// read-back.
pub const ENTRY_POINTS: [(&str, naga::ShaderStage); 21] = [
    ("vs_main", naga::ShaderStage::Vertex),
    ("vs_plain", naga::ShaderStage::Vertex),
    ("fs_main", naga::ShaderStage::Fragment),
    ("fs_depth", naga::ShaderStage::Fragment),
    ("fs_classify", naga::ShaderStage::Fragment),
    ("probe", naga::ShaderStage::Compute),
    ("probe_bandlimited", naga::ShaderStage::Compute),
    ("probe_prefiltered", naga::ShaderStage::Compute),
    ("probe_quadrature", naga::ShaderStage::Compute),
    ("probe_parallax", naga::ShaderStage::Compute),
    ("check_vertex", naga::ShaderStage::Vertex),
    ("check_plain_weave", naga::ShaderStage::Fragment),
    ("bake_vertex", naga::ShaderStage::Vertex),
    ("bake_surface", naga::ShaderStage::Fragment),
    ("bake_colour", naga::ShaderStage::Fragment),
    ("bake_maps", naga::ShaderStage::Fragment),
    ("fs_textured", naga::ShaderStage::Fragment),
    ("fs_main_bits", naga::ShaderStage::Fragment),
    ("fs_depth_bits", naga::ShaderStage::Fragment),
    ("fs_classify_bits", naga::ShaderStage::Fragment),
    ("fs_textured_bits", naga::ShaderStage::Fragment),
];

/// The entry points of the bakes (the material maps, their moments, the prefilter's).
pub const BAKE_ENTRY_POINTS: [&str; 4] =
    ["bake_vertex", "bake_surface", "bake_colour", "bake_maps"];

/// The entry points of the prefilter's bake (the moments of the pattern alone).
pub const PREFILTER_ENTRY_POINTS: [&str; 2] = ["bake_vertex", "bake_surface"];

/// The entry point that checks the plain weave's analytic filter against the loaded pattern.
pub const PLAIN_WEAVE_CHECK: &str = "check_plain_weave";

/// The check's entry points.
pub const PLAIN_WEAVE_CHECK_ENTRY_POINTS: [&str; 2] = ["check_vertex", PLAIN_WEAVE_CHECK];

/// `Frame` as the renderer writes it: (member, offset); total size 160 bytes.
pub const FRAME_MEMBERS: [(&str, u32); 7] = [
    ("view_proj", 0),
    ("eye", 64),
    ("light", 80),
    ("cycles_x", 96),
    ("cycles_y", 112),
    ("offset_cycles", 128),
    ("pattern", 144),
];
pub const FRAME_SIZE: u32 = 160;

/// The largest shader text punos compiles: the file layer's limit, one for the watcher, the
/// server and the compiler.
pub use punos_files::MAX_SOURCE_BYTES;

/// A shader that passed every check: ready for the renderer.
#[derive(Clone, Debug)]
pub struct CompiledShader {
    /// The whole program: the weave file and the library, composed.
    pub source: String,
    /// The weave file's own text.
    pub user_source: String,
    pub layout: ParamLayout,
    /// The weave file's repeat and the analytic filter it claims.
    pub pattern: PatternDecl,
    /// SHA-256 of the program, hex: identifies the shader a picture was made with.
    pub hash: String,
}

/// Composes the weave file `source` (named `file` in diagnostics) with the library built
/// into punos, then parses, validates and reflects the program. Never panics: a panic inside
/// naga on hostile input becomes a diagnostic, so an editor session survives it.
pub fn compile(file: &str, source: &str) -> Result<CompiledShader, Vec<Diagnostic>> {
    let user = SourceFile {
        name: file.to_string(),
        text: source.to_string(),
    };
    compile_files(user, compose::library())
}

/// [`compile`] with the library beside the weave file `file` on disk where there is one
/// ([`compose::library_for`]): what the CLI and the window compile, so an edit of the library
/// is followed as one of the weave file is.
#[cfg(not(target_arch = "wasm32"))]
pub fn compile_beside(file: &str, source: &str) -> Result<CompiledShader, Vec<Diagnostic>> {
    let library = compose::library_for(std::path::Path::new(file)).map_err(|d| vec![d])?;
    let user = SourceFile {
        name: file.to_string(),
        text: source.to_string(),
    };
    compile_files(user, library)
}

/// [`compile`] with the library given: the library's own files, read from disk.
pub fn compile_files(
    user: SourceFile,
    library: Vec<SourceFile>,
) -> Result<CompiledShader, Vec<Diagnostic>> {
    let file = user.name.clone();
    std::panic::catch_unwind(|| compile_unguarded(user, library)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(vec![Diagnostic::at(
            &file,
            1,
            1,
            format!("internal error in the shader compiler (naga): {what}"),
        )])
    })
}

/// One pass down: compose, parse, validate, read the annotations into the parameter model,
/// then check the contract on that model.
fn compile_unguarded(
    user: SourceFile,
    library: Vec<SourceFile>,
) -> Result<CompiledShader, Vec<Diagnostic>> {
    if user.text.len() > MAX_SOURCE_BYTES {
        return Err(vec![Diagnostic::at(
            &user.name,
            1,
            1,
            format!(
                "the shader is {:.1} MB; punos compiles shaders up to {} KiB",
                user.text.len() as f64 / 1e6,
                MAX_SOURCE_BYTES / 1024
            ),
        )]);
    }
    let missing = contract::missing_interface(&user);
    if !missing.is_empty() {
        return Err(missing);
    }
    let user_source = user.text.clone();
    let program = Composed::new(user, library);
    let module = naga::front::wgsl::parse_str(&program.text)
        .map_err(|e| vec![Diagnostic::from_parse_error(&program, &e)])?;
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    validator
        .validate(&module)
        .map_err(|e| vec![Diagnostic::from_validation_error(&program, &e)])?;
    let (layout, pattern) = contract::check_contract(&program, &module)?;
    Ok(CompiledShader {
        hash: source_hash(&program.text),
        source: program.text,
        user_source,
        layout,
        pattern,
    })
}

pub fn source_hash(source: &str) -> String {
    Sha256::digest(source.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The hash a weave file's program has when composed with the library built into punos:
/// what [`CompiledShader::hash`] is for it.
pub fn program_hash(user_source: &str) -> String {
    source_hash(&program_text(user_source))
}

/// The program a weave file makes with the library built into punos (what the GPU builds).
pub fn program_text(user_source: &str) -> String {
    let user = SourceFile {
        name: String::new(),
        text: user_source.to_string(),
    };
    Composed::new(user, compose::library()).text
}

/// A shader hash as people read it: its first 12 hex digits.
pub fn short_hash(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-based number of the first line of `src` that contains `needle`.
    fn line_of(src: &str, needle: &str) -> u32 {
        src.lines().position(|l| l.contains(needle)).unwrap() as u32 + 1
    }

    /// The library with `from` replaced by `to` in `file`, and that file's new text.
    fn library_with(file: &str, from: &str, to: &str) -> (Vec<SourceFile>, String) {
        let library = compose::library_edited(file, from, to)
            .unwrap_or_else(|| panic!("{from:?} not in {file}"));
        let text = library
            .iter()
            .find(|f| f.name.ends_with(file))
            .unwrap()
            .text
            .clone();
        (library, text)
    }

    fn seed() -> SourceFile {
        SourceFile {
            name: "shaders/weave.wgsl".into(),
            text: crate::DEFAULT_SHADER.into(),
        }
    }

    /// The shipped weave file with the library edited.
    fn compile_library_edit(
        file: &str,
        from: &str,
        to: &str,
    ) -> (Result<CompiledShader, Vec<Diagnostic>>, String) {
        let (library, text) = library_with(file, from, to);
        (compile_files(seed(), library), text)
    }

    #[test]
    fn shipped_shader_compiles_with_its_layout() {
        let shader =
            compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap_or_else(|e| panic!("{e:#?}"));
        let so = shader.layout.field("so").unwrap();
        assert_eq!(so.offset, 0);
        assert!(matches!(so.kind, ParamKind::Float { log: true, .. }));
        // The library's fields follow the weave's (three vec4 slots: s_o..r, two colours).
        assert_eq!(shader.layout.field("bump").unwrap().offset, 48);
        assert_eq!(shader.pattern.threads, [2, 2]);
        assert!(shader.pattern.analytic.is_some());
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
            "    r: f32,\n",
            "    r: f32,\n    // @ui label=\"Fuzz\" range=0..2 default=0.5\n    fuzz: f32,\n",
        );
        let shader = compile("weave.wgsl", &src).unwrap();
        let fuzz = shader.layout.field("fuzz").unwrap();
        let last = shader.layout.field("r").unwrap();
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
        let src = format!(
            "{}\n// @effect label=\"Fuzz\"\noverride fuzz: bool = false;\n",
            crate::DEFAULT_SHADER
        );
        let shader = compile("weave.wgsl", &src).unwrap();
        let fuzz = shader.layout.effect("fuzz").unwrap();
        assert_eq!(fuzz.field.label, "Fuzz");
        assert_eq!(fuzz.field.kind, ParamKind::Toggle { default: false });

        let (errs, lib) = compile_library_edit(
            "bindings.wgsl",
            "override aa_mode: u32 = 0u;",
            "override aa_mode: u32 = 7u;",
        );
        let errs = errs.unwrap_err();
        assert_eq!(errs[0].file, "shaders/lib/bindings.wgsl", "{errs:?}");
        assert_eq!(
            errs[0].line,
            line_of(&lib, "options=none|bandlimit"),
            "{errs:?}"
        );
        assert!(errs[0].message.contains("aa_mode"), "{errs:?}");

        let src = crate::DEFAULT_SHADER.replace("effect=thread_colors", "effect=nothing");
        let errs = compile("weave.wgsl", &src).unwrap_err();
        assert!(errs[0].message.contains("no such effect"), "{errs:?}");
        assert_eq!(errs[0].file, "weave.wgsl", "{errs:?}");
        assert_eq!(errs[0].line, line_of(&src, "effect=nothing"), "{errs:?}");
    }

    #[test]
    fn option_constants_must_match_the_options() {
        // A constant that drifted from its option's index.
        let (errs, lib) = compile_library_edit(
            "bindings.wgsl",
            "const FRAME_MODE_DUFF: u32 = 2u;",
            "const FRAME_MODE_DUFF: u32 = 7u;",
        );
        let errs = errs.unwrap_err();
        assert_eq!(errs.len(), 1, "{errs:?}");
        assert_eq!(errs[0].line, line_of(&lib, "const FRAME_MODE_DUFF"));
        assert_eq!(errs[0].column, 1);
        assert!(errs[0].message.contains("must be 2u"), "{errs:?}");
        // An option renamed in the list but not in the shader (and the other way round).
        let (errs, lib) =
            compile_library_edit("bindings.wgsl", "|duff default=uv", "|duf default=uv");
        let errs = errs.unwrap_err();
        assert!(
            errs.iter()
                .any(|e| e.message.contains("`FRAME_MODE_DUFF` names no option")
                    && e.line == line_of(&lib, "const FRAME_MODE_DUFF")),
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
    fn errors_land_in_the_file_that_has_them() {
        // In the weave file: its own name, line and column, and its own line quoted.
        let src = crate::DEFAULT_SHADER.replacen(
            "let r = params.weave.r;",
            "let r = params.weave.r - ;",
            1,
        );
        let errs = compile("shaders/weave.wgsl", &src).unwrap_err();
        assert_eq!(errs[0].file, "shaders/weave.wgsl", "{errs:?}");
        assert_eq!(errs[0].line, line_of(&src, "params.weave.r - ;"));
        assert_eq!(
            errs[0].column,
            1 + src
                .lines()
                .nth(errs[0].line as usize - 1)
                .unwrap()
                .find("- ;")
                .unwrap() as u32
                + 2
        );
        assert!(
            errs[0].snippet.contains("params.weave.r - ;"),
            "{}",
            errs[0].snippet
        );
        // In a library module: that module's name and line.
        let (errs, lib) =
            compile_library_edit("waves.wgsl", "let x_lo = x - x_hi;", "let x_lo = x - ;");
        let errs = errs.unwrap_err();
        assert_eq!(errs[0].file, "shaders/lib/waves.wgsl", "{errs:?}");
        assert_eq!(errs[0].line, line_of(&lib, "x - ;"));
        assert!(errs[0].snippet.contains("x - ;"), "{}", errs[0].snippet);
        // A validation error (an unknown name) in the weave file.
        let src = crate::DEFAULT_SHADER.replacen("abs(e.x)", "abs(e.q)", 1);
        let errs = compile("shaders/weave.wgsl", &src).unwrap_err();
        assert_eq!(
            (errs[0].file.as_str(), errs[0].line),
            ("shaders/weave.wgsl", line_of(&src, "abs(e.q)")),
            "{errs:?}"
        );
    }

    #[test]
    fn the_pattern_declaration_is_checked() {
        let drop = |from: &str, to: &str| {
            let src = crate::DEFAULT_SHADER.replacen(from, to, 1);
            let errs = compile("w.wgsl", &src).unwrap_err();
            (errs, src)
        };
        let (errs, _) = drop("\n// @pattern", "\n// pattern");
        assert!(errs[0].message.contains("@pattern"), "{errs:?}");
        // A renamed parameter that the frequency still names.
        let (errs, src) = drop("    so: f32,", "    scale: f32,");
        let line = line_of(&src, "// @pattern frequency_x");
        // At the name itself: the column of `so` in the line's first expression.
        let column = src
            .lines()
            .nth(line as usize - 1)
            .unwrap()
            .find("\"so ")
            .unwrap() as u32
            + 2;
        assert!(
            errs.iter()
                .any(|e| e.message.contains("`so` is not an f32 field")
                    && (e.line, e.column) == (line, column)),
            "{errs:?}"
        );
        // Renamed in both places, it compiles, and the frequency follows the new name.
        let src = crate::DEFAULT_SHADER
            .replacen("    so: f32,", "    scale: f32,", 1)
            .replace("so / (tau", "scale / (tau")
            .replace("params.weave.so", "params.weave.scale");
        let shader = compile("w.wgsl", &src).unwrap();
        assert!(shader.layout.field("scale").is_some());
    }

    #[test]
    fn contract_violations_are_reported() {
        let (errs, _) = compile_library_edit("entry.wgsl", "fn probe(", "fn probe2(");
        let errs = errs.unwrap_err();
        assert!(
            errs.iter().any(|e| e.message.contains("`probe`")),
            "{errs:?}"
        );
        let (errs, lib) = compile_library_edit(
            "bindings.wgsl",
            "// @ui label=\"Bump strength\" range=0..10",
            "// @ui label=\"Bump strength\" range=10..0",
        );
        let errs = errs.unwrap_err();
        let line = line_of(&lib, "range=10..0");
        assert_eq!(
            (errs[0].file.as_str(), errs[0].line),
            ("shaders/lib/bindings.wgsl", line),
            "{errs:?}"
        );
    }

    #[test]
    fn vertex_inputs_and_probe_bindings_are_part_of_the_contract() {
        let (errs, lib) = compile_library_edit(
            "entry.wgsl",
            "@location(4) metric: vec2<f32>,",
            "@location(5) metric: vec2<f32>,",
        );
        let errs = errs.unwrap_err();
        assert!(
            errs.iter().any(|e| e
                .message
                .contains("`vs_main` must read the renderer's vertex buffers")
                && e.file == "shaders/lib/entry.wgsl"
                && e.line == line_of(&lib, "fn vs_main")),
            "{errs:?}"
        );
        let (errs, _) = compile_library_edit(
            "entry.wgsl",
            "@location(3) pattern: vec2<f32>,\n}",
            "@location(5) pattern: vec2<f32>,\n}",
        );
        let errs = errs.unwrap_err();
        assert!(
            errs.iter().any(|e| e.message.contains("`vs_plain`")),
            "{errs:?}"
        );
        let (errs, _) = compile_library_edit(
            "entry.wgsl",
            "var<storage, read_write> probe_values: array<vec4<f32>>",
            "var<storage, read_write> probe_values: array<vec2<f32>>",
        );
        // The probe writes vec4s: naga refuses the store itself, or the contract the binding.
        assert!(errs.is_err());
        let (errs, _) = compile_library_edit(
            "entry.wgsl",
            "@group(1) @binding(0) var<storage, read> probe_points",
            "@group(1) @binding(2) var<storage, read> probe_points",
        );
        let errs = errs.unwrap_err();
        assert!(
            errs.iter().any(|e| e
                .message
                .contains("@binding(0) var<storage, read> probe_points")),
            "{errs:?}"
        );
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
