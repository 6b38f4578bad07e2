//! The contract the renderer relies on, checked on the compiled program: the pattern
//! interface the weave file declares, the entry points and their inputs, the probe's
//! bindings, the `Frame` uniform, the renderer's overrides, the parameters and effects, and
//! the `@pattern` line.

use super::*;

/// What the library calls in the weave file (`shaders/lib/bindings.wgsl` says what each is).
const INTERFACE: [(&str, &str); 3] = [
    (
        "struct Weave",
        "struct Weave { ... }: the weave's parameters",
    ),
    (
        "fn weave_pattern",
        "fn weave_pattern(t: vec2<f32>) -> Yarn: the weave over one repeat",
    ),
    (
        "fn yarn_colour",
        "fn yarn_colour(warp: bool) -> vec3<f32>: a thread's colour",
    ),
];

/// The parts of the pattern interface the weave file does not declare, each an error in it
/// (caught before naga, which would report them where the library uses them).
pub(super) fn missing_interface(user: &SourceFile) -> Vec<Diagnostic> {
    let declares = |needle: &str| {
        user.text.lines().any(|line| {
            let code = line.split("//").next().unwrap_or_default();
            code.match_indices(needle).any(|(at, _)| {
                let next = code[at + needle.len()..].chars().next();
                !next.is_some_and(|c| c.is_alphanumeric() || c == '_')
            })
        })
    };
    INTERFACE
        .iter()
        .filter(|(needle, _)| !declares(needle))
        .map(|(_, what)| {
            Diagnostic::at(
                &user.name,
                1,
                1,
                format!("the weave file must declare `{what}` (see the top of shaders/weave.wgsl)"),
            )
        })
        .collect()
}

/// The uniform at @group(0) @binding(n), with its type.
fn uniform_at(module: &naga::Module, binding: u32) -> Option<naga::Handle<naga::Type>> {
    module.global_variables.iter().find_map(|(_, gv)| {
        let at = gv.binding.as_ref()?;
        (at.group == 0 && at.binding == binding && gv.space == naga::AddressSpace::Uniform)
            .then_some(gv.ty)
    })
}

/// Location of the first `needle` (in the weave file if it is there), for contract errors.
fn locate(program: &Composed, needle: &str, message: String) -> Diagnostic {
    program.at(program.find(needle).unwrap_or(0), message)
}

/// Everything the renderer relies on: the entry points, the `Frame` uniform, the renderer's
/// overrides, the `Params` layout with the effects, and the weave file's `@pattern`. All
/// errors are reported at once.
pub(super) fn check_contract(
    program: &Composed,
    module: &naga::Module,
) -> Result<(ParamLayout, PatternDecl), Vec<Diagnostic>> {
    let mut errors = check_entry_points(program, module);
    errors.extend(check_vertex_inputs(program, module));
    errors.extend(check_probe_bindings(program, module));
    errors.extend(check_frame_uniform(program, module));
    errors.extend(check_renderer_override(
        program,
        module,
        TANGENTS_OVERRIDE,
        naga::ScalarKind::Bool,
        "whether the mesh's tangents are bound",
    ));
    errors.extend(check_renderer_override(
        program,
        module,
        PATH_OVERRIDE,
        naga::ScalarKind::Uint,
        "the band-limiting path a draw takes: 0 each pixel's own, 1 the wide filter, 2 the cut",
    ));
    let effects = match reflect::reflect_effects(program, module) {
        Ok(e) => e,
        Err(mut e) => {
            errors.append(&mut e);
            Vec::new()
        }
    };
    let layout = match reflect_layout(program, module, effects) {
        Ok(layout) => {
            errors.extend(reflect::check_option_constants(program, module, &layout));
            Some(layout)
        }
        Err(mut e) => {
            errors.append(&mut e);
            None
        }
    };
    let pattern = layout
        .as_ref()
        .and_then(|layout| match pattern_declaration(program, layout) {
            Ok(p) => Some(p),
            Err(e) => {
                errors.push(e);
                None
            }
        });
    match (layout, pattern) {
        (Some(layout), Some(pattern)) if errors.is_empty() => Ok((layout, pattern)),
        _ => Err(errors),
    }
}

/// The weave file's `// @pattern` line, its names checked against the f32 parameters.
fn pattern_declaration(
    program: &Composed,
    layout: &ParamLayout,
) -> Result<PatternDecl, Diagnostic> {
    let user = &program.user().text;
    let (at, text) = pattern_decl::pattern_line(user)
        .map_err(|e| program.at(program.find("fn weave_pattern").unwrap_or(0), e.to_string()))?;
    let is_float = |name: &str| {
        matches!(
            layout.field(name).map(|f| &f.kind),
            Some(ParamKind::Float { .. })
        )
    };
    PatternDecl::parse(&text, is_float).map_err(|e| {
        let place = at + e.offset_in(&text).unwrap_or(0);
        program.at(place, format!("@pattern: {e}"))
    })
}

/// Each of [`ENTRY_POINTS`] present, with its stage.
fn check_entry_points(program: &Composed, module: &naga::Module) -> Vec<Diagnostic> {
    let mut errors = Vec::new();
    for (name, stage) in ENTRY_POINTS {
        match module.entry_points.iter().find(|e| e.name == name) {
            None => errors.push(program.at(0, format!("missing entry point `{name}` ({stage:?})"))),
            Some(e) if e.stage != stage => errors.push(locate(
                program,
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

/// The vertex format of a naga type, as wgpu names it (None: not a vertex attribute type).
fn vertex_format(inner: &naga::TypeInner) -> Option<wgpu::VertexFormat> {
    use naga::{ScalarKind, TypeInner, VectorSize};
    match inner {
        TypeInner::Scalar(s) if s.kind == ScalarKind::Float && s.width == 4 => {
            Some(wgpu::VertexFormat::Float32)
        }
        TypeInner::Vector { size, scalar }
            if scalar.kind == ScalarKind::Float && scalar.width == 4 =>
        {
            Some(match size {
                VectorSize::Bi => wgpu::VertexFormat::Float32x2,
                VectorSize::Tri => wgpu::VertexFormat::Float32x3,
                VectorSize::Quad => wgpu::VertexFormat::Float32x4,
            })
        }
        _ => None,
    }
}

/// The (location, format) pairs an entry point reads, its struct arguments flattened.
fn entry_inputs(
    module: &naga::Module,
    entry: &naga::EntryPoint,
) -> Vec<(u32, Option<wgpu::VertexFormat>)> {
    let mut out = Vec::new();
    let mut add = |binding: &Option<naga::Binding>, ty: naga::Handle<naga::Type>| {
        if let Some(naga::Binding::Location { location, .. }) = binding {
            out.push((*location, vertex_format(&module.types[ty].inner)));
        }
    };
    for arg in &entry.function.arguments {
        match &module.types[arg.ty].inner {
            naga::TypeInner::Struct { members, .. } => {
                for m in members {
                    add(&m.binding, m.ty);
                }
            }
            _ => add(&arg.binding, arg.ty),
        }
    }
    out.sort_by_key(|(l, _)| *l);
    out
}

/// `bake_vertex`'s one input: the tile (side, repeats, first row, lattice points).
pub const BAKE_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x4];

/// One band of the plain weave's check (`check_vertex`), an instance: a footprint and the
/// rows of the target it fills.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CheckBand {
    /// The footprint's edges dx (0, 1) and dy (2, 3), in repeats.
    pub footprint: [f32; 4],
    /// The band's first row and rows, the target's columns and rows.
    pub rows: [f32; 4],
    /// The quadrature's points and its lattice's step, the shear of the phase in y per
    /// column, and 0.
    pub lattice: [f32; 4],
}

impl CheckBand {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 3] =
        wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];
}

/// The vertex stages read exactly what the renderer's vertex buffers hold: `vs_plain` the
/// plain vertex (`mesh::PlainVertex::ATTRIBUTES`), `vs_main` that and the tangent buffer,
/// `check_vertex` a [`CheckBand`].
fn check_vertex_inputs(program: &Composed, module: &naga::Module) -> Vec<Diagnostic> {
    use crate::mesh::{PlainVertex, TANGENT_ATTRIBUTES};
    let plain: Vec<_> = PlainVertex::ATTRIBUTES.to_vec();
    let full: Vec<_> = plain.iter().chain(&TANGENT_ATTRIBUTES).copied().collect();
    let mut errors = Vec::new();
    for (name, attributes) in [
        ("vs_plain", plain),
        ("vs_main", full),
        ("check_vertex", CheckBand::ATTRIBUTES.to_vec()),
        ("bake_vertex", BAKE_ATTRIBUTES.to_vec()),
    ] {
        let Some(entry) = module.entry_points.iter().find(|e| e.name == name) else {
            continue;
        };
        let mut want: Vec<_> = attributes
            .iter()
            .map(|a| (a.shader_location, Some(a.format)))
            .collect();
        want.sort_by_key(|(l, _)| *l);
        let got = entry_inputs(module, entry);
        if got != want {
            let show = |v: &[(u32, Option<wgpu::VertexFormat>)]| {
                v.iter()
                    .map(|(l, f)| {
                        format!(
                            "@location({l}) {}",
                            f.map_or("?".into(), |f| format!("{f:?}"))
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            errors.push(locate(
                program,
                &format!("fn {name}"),
                format!(
                    "`{name}` must read the renderer's vertex buffers: {} (it reads {})",
                    show(&want),
                    show(&got)
                ),
            ));
        }
    }
    errors
}

/// The probe's bindings as the renderer makes them: @group(1) @binding(0) the points
/// (read-only storage, array<vec2<f32>>), @binding(1) the values (read-write, array<vec4<f32>>).
fn check_probe_bindings(program: &Composed, module: &naga::Module) -> Vec<Diagnostic> {
    let want = [
        (
            0,
            naga::StorageAccess::LOAD,
            naga::VectorSize::Bi,
            "probe_points",
        ),
        (
            1,
            naga::StorageAccess::LOAD | naga::StorageAccess::STORE,
            naga::VectorSize::Quad,
            "probe_values",
        ),
    ];
    let mut errors = Vec::new();
    for (binding, access, size, name) in want {
        let ok = module.global_variables.iter().any(|(_, gv)| {
            let at = gv.binding.as_ref();
            at.is_some_and(|b| b.group == 1 && b.binding == binding)
                && gv.space == (naga::AddressSpace::Storage { access })
                && matches!(&module.types[gv.ty].inner, naga::TypeInner::Array { base, .. }
                    if matches!(module.types[*base].inner, naga::TypeInner::Vector { size: s, .. } if s == size))
        });
        if !ok {
            let (ty, mode) = match size {
                naga::VectorSize::Bi => ("vec2<f32>", "read"),
                _ => ("vec4<f32>", "read_write"),
            };
            errors.push(locate(
                program,
                &format!("var<storage, {mode}> {name}"),
                format!(
                    "the probe binds `@group(1) @binding({binding}) var<storage, {mode}> {name}: array<{ty}>`"
                ),
            ));
        }
    }
    errors
}

/// The `Frame` uniform at binding 1, member for member as the renderer writes it.
fn check_frame_uniform(program: &Composed, module: &naga::Module) -> Option<Diagnostic> {
    let Some(ty) = uniform_at(module, 1) else {
        return Some(program.at(
            0,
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
        program,
        "struct Frame",
        format!(
            "`Frame` must match the renderer: members {} and size {FRAME_SIZE}",
            expected.join(", ")
        ),
    ))
}

/// An override the renderer sets itself (`name`, of scalar `kind`: what it says is `what`).
fn check_renderer_override(
    program: &Composed,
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
        program.at(
            0,
            format!("missing `override {name}: {ty}` (the renderer sets it: {what})"),
        )
    })
}

/// The `Params` uniform at binding 0, reflected with `effects`.
fn reflect_layout(
    program: &Composed,
    module: &naga::Module,
    effects: Vec<EffectField>,
) -> Result<ParamLayout, Vec<Diagnostic>> {
    let Some(ty) = uniform_at(module, 0) else {
        return Err(vec![program.at(
            0,
            "missing `var<uniform> params: Params` at @group(0) @binding(0)",
        )]);
    };
    reflect::reflect_params(program, module, ty, effects)
}
