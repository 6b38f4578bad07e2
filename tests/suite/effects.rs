//! Effects on demand: each preset's effect set renders; an effect that is off draws exactly
//! what the shader without its code draws; toggling reuses pipelines; the tangent frame is
//! uploaded only when an effect needs it.

use crate::common;

use punos::bench::effects::bench_scene;
use punos::measure::effects::off_value;
use punos::measure::error::bad_pixels;
use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::scene_file::{from_toml, BUILTIN_PRESETS};
use punos::shader::strip::without_effect;
use punos::shader::{ParamKind, ParamLayout, ParamValue};

const W: u32 = 64;
const H: u32 = 48;

fn layout() -> &'static ParamLayout {
    &common::shared().shader.layout
}

/// Largest difference of any channel between two 8-bit pictures.
fn max_diff(a: &image::RgbaImage, b: &image::RgbaImage) -> u8 {
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

#[test]
fn every_preset_effect_set_renders_clean() {
    let mut r = common::renderer();
    for (name, text) in BUILTIN_PRESETS {
        // Read against the weave it names (a preset refuses parameters its shader lacks),
        // drawn with the seed's: the effect set is what is tested.
        let own = punos::scene_file::pattern_named(text.as_bytes())
            .unwrap()
            .map(|p| {
                let pattern = punos::Pattern::named(&p).unwrap_or_else(|| panic!("{name}: {p}"));
                punos::shader::compile(pattern.path, pattern.source)
                    .unwrap()
                    .layout
            });
        let scene = from_toml(text, own.as_ref().unwrap_or(layout()))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!scene.effects.is_empty(), "{name} declares its effects");
        let linear = r.render_linear(&scene, W, H).unwrap();
        assert_eq!(
            bad_pixels(&linear),
            0,
            "{name}: non-finite or magenta pixels"
        );
        let image = r.render_image(&scene, W, H).unwrap();
        let distinct: std::collections::HashSet<_> = image.pixels().collect();
        assert!(
            distinct.len() > 50,
            "{name}: {} colours, the weave is missing",
            distinct.len()
        );
    }
}

/// The default sphere with every switch on: highlights, sheen and parallax all show on it.
fn sphere_with_everything() -> Scene {
    let mut s = Scene::new(MeshKind::Sphere);
    for e in &layout().effects {
        if matches!(e.field.kind, ParamKind::Toggle { .. }) {
            s.set_effect(layout(), &e.field.name, &ParamValue::Bool(true))
                .unwrap();
        }
    }
    s
}

#[test]
fn an_effect_that_is_off_draws_what_the_shader_without_it_draws() {
    for base in [bench_scene(layout()).unwrap(), sphere_with_everything()] {
        off_matches_absent(&base);
    }
}

fn off_matches_absent(base: &Scene) {
    let shared = common::shared();
    for e in &layout().effects {
        let name = &e.field.name;
        let off = off_value(&e.field.kind).unwrap();
        let mut scene = base.clone();
        scene.set_effect(layout(), name, &off).unwrap();
        let specialised = common::renderer().render_image(&scene, W, H).unwrap();

        let absent = without_effect(&shared.shader, name, &off).unwrap();
        assert!(absent.layout.effect(name).is_none());
        assert!(
            absent.source.len() < shared.shader.source.len(),
            "{name}: code was removed"
        );
        let mut r = shared.gpu.renderer();
        r.set_shader(&absent).unwrap();
        let stripped = r.render_image(&scene, W, H).unwrap();
        let d = max_diff(&specialised, &stripped);
        assert!(
            d <= 1,
            "{name} off: differs from the shader without it by {d}/255"
        );

        // And the effect does something when on (so the comparison could fail).
        let on = match &e.field.kind {
            ParamKind::Toggle { .. } => ParamValue::Bool(true),
            ParamKind::Choice { options, .. } => ParamValue::Text(options.last().unwrap().clone()),
            k => panic!("{k:?}"),
        };
        let mut with = sphere_with_everything();
        with.set_effect(layout(), name, &on).unwrap();
        let mut without = with.clone();
        without.set_effect(layout(), name, &off).unwrap();
        let mut r = common::renderer();
        let (a, b) = (
            r.render_image(&with, W, H).unwrap(),
            r.render_image(&without, W, H).unwrap(),
        );
        assert!(max_diff(&a, &b) > 2, "{name}: on and off look the same");
    }
}

#[test]
fn toggling_back_reuses_the_cached_pipeline() {
    let shared = common::shared();
    let mut r = shared.gpu.renderer();
    r.set_shader(&shared.shader).unwrap();
    let a = Scene::new(MeshKind::Sphere);
    let mut b = a.clone();
    b.set_text(layout(), "parallax", "on").unwrap();
    r.render_image(&a, W, H).unwrap();
    let after_a = r.pipelines_built();
    r.render_image(&b, W, H).unwrap();
    assert_eq!(
        r.pipelines_built(),
        after_a + 1,
        "a new effect set builds one pipeline"
    );
    for _ in 0..3 {
        r.render_image(&a, W, H).unwrap();
        r.render_image(&b, W, H).unwrap();
    }
    assert_eq!(
        r.pipelines_built(),
        after_a + 1,
        "sets seen before are reused"
    );
    // A parameter change is a uniform write, never a pipeline.
    let mut c = a.clone();
    c.set_text(layout(), "so", "60").unwrap();
    r.render_image(&c, W, H).unwrap();
    assert_eq!(r.pipelines_built(), after_a + 1);
}

#[test]
fn tangents_go_to_the_gpu_only_when_an_effect_needs_them() {
    let shared = common::shared();
    let mut r = shared.gpu.renderer();
    r.set_shader(&shared.shader).unwrap();
    let mut flat = Scene::new(MeshKind::Cylinder);
    for name in ["bump_mapping", "yarn_sheen", "parallax"] {
        flat.set_text(layout(), name, "off").unwrap();
    }
    assert!(!layout().needs_tangents(&flat.effects));
    let image = r.render_image(&flat, W, H).unwrap();
    assert!(!r.tangents_uploaded(MeshKind::Cylinder));
    assert!(
        image.pixels().any(|p| p.0 != image.get_pixel(0, 0).0),
        "the cylinder is drawn"
    );

    let mut view = flat.clone();
    view.set_text(layout(), "debug_view", "tangent").unwrap();
    r.render_image(&view, W, H).unwrap();
    assert!(r.tangents_uploaded(MeshKind::Cylinder));
}

#[test]
fn the_effects_benchmark_reports_every_effect() {
    let shared = common::shared();
    let options = punos::bench::effects::Options::new(true);
    let report = punos::bench::effects::run(
        &shared.shader,
        &shared.gpu.describe(),
        &options,
        || shared.gpu.renderer(),
        |_| {},
    )
    .unwrap();
    for e in &layout().effects {
        assert!(
            report.rows.iter().any(|r| r.effect == e.field.name),
            "{} measured",
            e.field.name
        );
    }
    assert!(report
        .rows
        .iter()
        .all(|r| r.on_ms > 0.0 && r.off_ms > 0.0 && r.absent_ms > 0.0));
    assert!(report.markdown().contains("| parallax = on |"));
}

#[test]
fn every_effect_at_once_stays_finite_on_hard_views() {
    let mut r = common::renderer();
    for mesh in MeshKind::ALL {
        for (pitch, distance) in [(1.0, 2.5), (89.9, 0.02), (-60.0, 3.0)] {
            for aa in ["none", "bandlimit", "supersample", "prefilter"] {
                let mut s = sphere_with_everything();
                s.mesh = mesh.into();
                s.camera.pitch = pitch;
                s.camera.distance = distance;
                s.set_text(layout(), "aa_mode", aa).unwrap();
                s.set_text(layout(), "ss_grid", "2x2").unwrap();
                s.set_text(layout(), "parallax_depth", "0.5").unwrap();
                s.set_text(layout(), "parallax_steps", "64").unwrap();
                let what = format!("{mesh:?} pitch {pitch} {aa}");
                let shaded = r.render_linear(&s, 40, 30).unwrap();
                assert_eq!(
                    bad_pixels(&shaded),
                    0,
                    "{what}: non-finite or magenta pixels"
                );
                s.set_text(layout(), "debug_view", "check").unwrap();
                let checked = r.render_linear(&s, 40, 30).unwrap();
                let flagged = checked.iter().filter(|p| p[..3] == [1.0, 0.0, 1.0]).count();
                assert_eq!(flagged, 0, "{what}: the check view flags {flagged} pixels");
            }
        }
    }
}

#[test]
fn a_reload_that_changes_the_effects_draws_its_own_pipeline() {
    // The GPU side of a reload starts before naga has read the new text, specialised for the
    // drawing shader's effects; a text that changes them must still draw as itself.
    let shared = common::shared();
    let scene = Scene::new(MeshKind::Plane);
    // The weave file gains an effect of its own, on by default: halving the yarn colour.
    let colour = "return select(params.weave.weft_color, params.weave.warp_color, warp);";
    assert!(
        shared.shader.user_source.contains(colour),
        "the yarn colour moved"
    );
    let text = format!(
        "{}\n// @effect label=\"Dim\"\noverride dim: bool = true;\n",
        shared.shader.user_source.replacen(
            colour,
            "return select(params.weave.weft_color, params.weave.warp_color, warp) * select(1.0, 0.5, dim);",
            1,
        )
    );
    let changed = punos::shader::compile("weave.wgsl", &text).unwrap();

    let mut reloaded = shared.gpu.renderer();
    reloaded.set_shader(&shared.shader).unwrap();
    let before = reloaded.render_image(&scene, W, H).unwrap();
    let built = reloaded.pipelines_built();
    let build = reloaded.start_build(&punos::shader::program_text(&text));
    reloaded.finish_build(&changed, build).unwrap();
    assert_eq!(
        reloaded.pipelines_built(),
        built + 1,
        "one pipeline, for the new effect set"
    );
    let after = reloaded.render_image(&scene, W, H).unwrap();
    assert_eq!(reloaded.pipelines_built(), built + 1, "the frame reuses it");

    let mut fresh = shared.gpu.renderer();
    fresh.set_shader(&changed).unwrap();
    let direct = fresh.render_image(&scene, W, H).unwrap();
    assert!(
        max_diff(&after, &direct) <= 1,
        "the reload draws the new text"
    );
    assert!(
        max_diff(&before, &after) > 8,
        "the new effect changed the picture"
    );

    // A build made for another text is not used for this one.
    let stale = reloaded.start_build(&shared.shader.source);
    reloaded.finish_build(&changed, stale).unwrap();
    let again = reloaded.render_image(&scene, W, H).unwrap();
    assert!(max_diff(&again, &direct) <= 1);
}

/// Each weave pipeline's program is its effect set's code alone (`specialise::specialised`: the
/// `if`s on effects decided in naga's IR, `&&`'s temporaries followed), for every value of
/// every effect of every shipped weave, and draws what the whole program with the effects
/// as override constants draws.
#[test]
fn a_pipeline_program_holds_its_effect_set_alone_and_draws_as_the_whole_one() {
    use punos::shader::specialise::specialised;
    let functions = |m: &naga::Module| -> Vec<String> {
        m.functions
            .iter()
            .filter_map(|(_, f)| f.name.clone())
            .collect()
    };
    for pattern in punos::PATTERNS {
        let shader = punos::shader::compile(pattern.path, pattern.source).unwrap();
        let module = naga::front::wgsl::parse_str(&shader.source).unwrap();
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .unwrap();
        let whole = functions(&module).len();
        let layout = &shader.layout;
        for e in &layout.effects {
            let values = match &e.field.kind {
                ParamKind::Toggle { .. } => vec![ParamValue::Bool(false), ParamValue::Bool(true)],
                ParamKind::Choice { options, .. } => options
                    .iter()
                    .map(|o| ParamValue::Text(o.clone()))
                    .collect(),
                k => panic!("{k:?}"),
            };
            for value in values {
                let mut scene = Scene::new(MeshKind::Plane);
                scene.set_effect(layout, &e.field.name, &value).unwrap();
                let mut constants = layout.constants(&scene.effects);
                constants.push((punos::shader::PATH_OVERRIDE.to_string(), 0.0));
                let what = format!("{} {}={value:?}", pattern.name, e.field.name);
                let program = specialised(&module, &info, &constants, &["vs_plain", "fs_main"])
                    .unwrap_or_else(|err| panic!("{what}: {err}"));
                let kept = functions(&program);
                assert!(
                    kept.len() < whole,
                    "{what}: {} of {whole} functions",
                    kept.len()
                );
                // The filters' code is there only where the scene asks for it (their
                // branches test the mode with `&&`).
                for (mode, function) in [
                    ("bandlimit", "shade_bandlimited"),
                    ("prefilter", "shade_prefiltered"),
                ] {
                    let asked = e.field.name == "aa_mode" && value == ParamValue::Text(mode.into());
                    assert_eq!(
                        kept.iter().any(|f| f == function),
                        asked,
                        "{what}: {function}"
                    );
                }
            }
        }
    }
    // On the GPU: each mode drawn both ways, on the plane and the sphere (its split draw).
    let shared = common::shared();
    let mut whole = shared.gpu.renderer();
    whole.set_specialised(false);
    whole.set_shader(&shared.shader).unwrap();
    let mut own = common::renderer();
    for mesh in [MeshKind::Plane, MeshKind::Sphere] {
        for mode in ["none", "bandlimit", "supersample", "prefilter"] {
            let mut scene = Scene::new(mesh);
            scene
                .set_effect(layout(), "aa_mode", &ParamValue::Text(mode.into()))
                .unwrap();
            let (a, b) = (
                own.render_image(&scene, W, H).unwrap(),
                whole.render_image(&scene, W, H).unwrap(),
            );
            let d = max_diff(&a, &b);
            assert!(
                d <= 1,
                "{} {mode}: specialised differs by {d}/255",
                mesh.name()
            );
        }
    }
}

/// The prefilter's maps follow an effect the weave file's pattern reads (the bake's programs
/// are asked which they read), and only those: a pattern halving its height where
/// `yarn_sheen` is on draws the halved height once the effect is turned on, as a fresh
/// renderer draws it.
#[test]
fn the_prefilter_rebakes_for_an_effect_its_pattern_reads() {
    let edited = punos::DEFAULT_SHADER.replace(
        "    return Yarn(height, slope, warp);",
        "    return Yarn(select(height, 0.5 * height, yarn_sheen), slope, warp);",
    );
    assert_ne!(edited, punos::DEFAULT_SHADER);
    let shader = punos::shader::compile("shaders/weave.wgsl", &edited).unwrap();
    let module = naga::front::wgsl::parse_str(&shader.source).unwrap();
    let reads = |source: &naga::Module| {
        punos::shader::specialise::reads(source, &punos::shader::BAKE_ENTRY_POINTS).overrides
    };
    assert!(reads(&module).contains(&"yarn_sheen".to_string()));
    let shipped = naga::front::wgsl::parse_str(&common::shared().shader.source).unwrap();
    assert!(!reads(&shipped).contains(&"yarn_sheen".to_string()));

    let mut r = common::renderer();
    r.set_shader(&shader).unwrap();
    let mut scene = Scene::new(MeshKind::Plane);
    scene
        .set_text(&shader.layout, "aa_mode", "prefilter")
        .unwrap();
    scene
        .set_text(&shader.layout, "debug_view", "height")
        .unwrap();
    let off = r.render_image(&scene, 64, 48).unwrap();
    scene
        .set_text(&shader.layout, "yarn_sheen", "true")
        .unwrap();
    let on = r.render_image(&scene, 64, 48).unwrap();
    r.set_shader(&common::shared().shader).unwrap();
    r.set_shader(&shader).unwrap();
    let fresh = r.render_image(&scene, 64, 48).unwrap();
    assert_ne!(off, on);
    assert_eq!(on, fresh);
}

/// The parameters a program of `entry_points` reads, by the names of the layout's fields.
fn params_read(entry_points: &[&str]) -> Vec<String> {
    let shader = &common::shared().shader;
    let module = naga::front::wgsl::parse_str(&shader.source).unwrap();
    let reads = punos::shader::specialise::reads(&module, entry_points);
    shader
        .layout
        .fields
        .iter()
        .filter(|f| reads.params.iter().any(|r| r.contains(&f.offset)))
        .map(|f| f.name.clone())
        .collect()
}

/// The prefilter's bake and the plain weave's check are keyed on what their programs read:
/// the weave's own parameters, not the look's (bump, shininess) or the other filters'. A
/// change of those keeps the maps and the check's answer, and changes no picture but as a
/// fresh renderer draws it.
#[test]
fn the_bake_and_the_check_rerun_only_for_what_they_read() {
    let baked = params_read(&punos::shader::PREFILTER_ENTRY_POINTS);
    let checked = params_read(&punos::shader::PLAIN_WEAVE_CHECK_ENTRY_POINTS);
    eprintln!("the prefilter's bake reads {baked:?}; the check reads {checked:?}");
    for read in [&baked, &checked] {
        for weave in ["so", "sa", "se", "r"] {
            assert!(read.contains(&weave.to_string()), "{weave}: {read:?}");
        }
        for look in ["bump", "shininess", "specular", "ss_grid", "pf_grid"] {
            assert!(!read.contains(&look.to_string()), "{look}: {read:?}");
        }
    }
    let layout = &common::shared().shader.layout;
    let mut r = common::renderer();
    let mut scene = Scene::new(MeshKind::Plane);
    scene.set_text(layout, "aa_mode", "prefilter").unwrap();
    r.render_image(&scene, 48, 36).unwrap();
    let bake = r.prefilter_bake_time();
    // A renderer that draws only the scenes changed, each with its own bake: built apart
    // from the pool, whose every renderer may be held by another test.
    let mut fresh = common::shared().gpu.renderer();
    fresh.set_shader(&common::shared().shader).unwrap();
    scene.set_text(layout, "shininess", "200").unwrap();
    let kept = r.render_image(&scene, 48, 36).unwrap();
    assert_eq!(
        r.prefilter_bake_time(),
        bake,
        "a change of shininess baked again"
    );
    assert_eq!(kept, fresh.render_image(&scene, 48, 36).unwrap());
    scene.set_text(layout, "so", "55").unwrap();
    let rebaked = r.render_image(&scene, 48, 36).unwrap();
    assert_eq!(rebaked, fresh.render_image(&scene, 48, 36).unwrap());
}

/// Another valid value of `field` than its default: what a user could have left it at.
fn other_value(kind: &ParamKind) -> Option<ParamValue> {
    Some(match kind {
        ParamKind::Float {
            range: Some((lo, hi)),
            default,
            ..
        } => {
            let v = lo + 0.37 * (hi - lo);
            ParamValue::Number(if (v - default).abs() > 1e-6 { v } else { *hi } as f64)
        }
        ParamKind::Toggle { default } => ParamValue::Bool(!default),
        ParamKind::Choice { options, default } => {
            ParamValue::Text(options[(default + 1) % options.len()].clone())
        }
        ParamKind::Color { .. } => ParamValue::Vector(vec![0.1, 0.9, 0.3]),
        _ => return None,
    })
}

/// A control the effects hide (`effect=NAME[:option]`) changes nothing in the picture: in
/// every anti-aliasing mode, on a minified plane (so that band-limiting's and the general
/// filter's taps are drawn), each hidden parameter set away from its default draws the
/// default's picture. A mode that read a knob it does not show would fail this.
#[test]
fn a_control_the_effects_hide_changes_nothing() {
    let mut r = common::renderer();
    let layout = layout();
    let mut checked = 0;
    for mode in ["none", "bandlimit", "supersample", "prefilter"] {
        let mut scene = Scene::new(MeshKind::Plane);
        scene.set_text(layout, "aa_mode", mode).unwrap();
        scene.set_text(layout, "so", "400").unwrap();
        let base = r.render_image(&scene, W, H).unwrap();
        for field in &layout.fields {
            if layout.field_active(field, &scene.effects) {
                continue;
            }
            let Some(value) = other_value(&field.kind) else {
                continue;
            };
            let mut changed = scene.clone();
            changed.set_param(layout, &field.name, &value).unwrap();
            let image = r.render_image(&changed, W, H).unwrap();
            assert_eq!(
                max_diff(&base, &image),
                0,
                "{mode}: `{}` = {value:?}, hidden, changed the picture",
                field.name
            );
            checked += 1;
        }
    }
    // Hidden in every mode: the central-difference step, the sheen's, the grooves' and the
    // parallax's knobs; and three of the four filters' knobs in each mode.
    assert!(
        checked >= 4 * 6 + 3 * 4,
        "{checked} hidden controls checked"
    );
}
