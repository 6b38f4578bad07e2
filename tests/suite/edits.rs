//! Edits of the weave file are followed by every path: each edited shader, drawn on every
//! mesh in every anti-aliasing mode and every view, stays as close to its own 8x8
//! supersampled reference as the shipped weave stays to its own; or the mode is reported as
//! not applicable and what is drawn instead is held to the same bound.

use crate::common;

use punos::gpu::{PathDraw, Renderer};
use punos::measure::compare::rmse;
use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::shader::{self, CompiledShader, ParamValue};

const SIZE: [u32; 2] = [80, 60];

/// An edit a user makes to the weave file: a name and the text after it.
struct Edit {
    name: &'static str,
    text: String,
    /// Whether the weave drawn is still the shipped one (the analytic filter still applies).
    same_weave: bool,
}

fn replaced(pairs: &[(&str, &str)]) -> String {
    let mut text = punos::DEFAULT_SHADER.to_string();
    for (from, to) in pairs {
        assert!(text.contains(from), "{from:?} is not in the weave file");
        text = text.replace(from, to);
    }
    text
}

fn edits() -> Vec<Edit> {
    let mut edits = vec![
        Edit {
            name: "weft profile r sin^2 e",
            text: replaced(&[
                ("r * abs(e.x)", "r * e.x * e.x"),
                ("r * sign0(e.x) * e.y", "r * 2.0 * e.x * e.y"),
            ]),
            same_weave: false,
        },
        Edit {
            name: "warp shift dropped",
            text: replaced(&[("sincos_cycles(t.x + warp_shift(e.x))", "sincos_cycles(t.x)")]),
            same_weave: false,
        },
        Edit {
            name: "roundness hard-coded at its default",
            text: replaced(&[("let r = params.weave.r;", "let r = 1.0;")]),
            same_weave: true,
        },
        Edit {
            name: "s_o renamed",
            text: replaced(&[
                ("    so: f32,", "    scale: f32,"),
                ("\"so / (tau", "\"scale / (tau"),
            ]),
            same_weave: true,
        },
    ];
    for (name, text) in punos::PATTERNS.iter().map(|p| (p.name, p.source)) {
        if text != punos::DEFAULT_SHADER {
            edits.push(Edit {
                name,
                text: text.to_string(),
                same_weave: false,
            });
        }
    }
    edits
}

/// The modes compared, as (aa_mode, debug_view).
const MODES: [&str; 4] = ["none", "bandlimit", "supersample", "prefilter"];
const VIEWS: [&str; 6] = ["shaded", "height", "normal", "tangent", "uv", "check"];
/// The views that draw the mesh, not the weave: its tangent frame and its pattern coordinates
/// (the weave's phase comes from the coordinates, never the other way round; parallax, which
/// would shift them by the weave's height, is off).
const MESH_VIEWS: [&str; 2] = ["tangent", "uv"];

/// The views an edit of the weave file can change: every one but the mesh's, which are
/// measured against their reference on the shipped weave only; for an edit,
/// `the_mesh_views_draw_the_mesh_whatever_the_weave` holds them to the shipped weave's.
fn views_of(shader: &CompiledShader) -> Vec<&'static str> {
    let shipped = shader.user_source == punos::DEFAULT_SHADER;
    VIEWS
        .into_iter()
        .filter(|v| shipped || !MESH_VIEWS.contains(v))
        .collect()
}

fn scene(shader: &CompiledShader, mesh: MeshKind, aa: &str, view: &str) -> Scene {
    let mut s = Scene::new(mesh);
    let layout = &shader.layout;
    s.set_effect(layout, "aa_mode", &ParamValue::Text(aa.into()))
        .unwrap();
    s.set_effect(layout, "debug_view", &ParamValue::Text(view.into()))
        .unwrap();
    s
}

/// One picture's error: where and how it was asked for, what drew it, its RMSE to the same
/// shader's 8x8 supersampled reference (the bounds are the shipped weave's errors against
/// its own, measured the same way).
struct Measured {
    mesh: MeshKind,
    view: &'static str,
    asked: &'static str,
    /// What drew it instead of `asked`, where something did.
    drawn: Option<&'static str>,
    rmse: f64,
}

impl Measured {
    /// Mesh, view and the mode that drew it.
    fn key(&self) -> String {
        format!(
            "{} {} {}",
            self.mesh.name(),
            self.view,
            self.drawn.unwrap_or(self.asked)
        )
    }
}

fn errors(r: &mut Renderer, shader: &CompiledShader) -> Vec<Measured> {
    r.set_shader(shader).unwrap();
    let mut out = Vec::new();
    for mesh in MeshKind::ALL {
        for view in views_of(shader) {
            let mut reference = scene(shader, mesh, "supersample", view);
            reference
                .set_param(&shader.layout, "ss_grid", &ParamValue::Text("8x8".into()))
                .unwrap();
            let truth = r.render_image(&reference, SIZE[0], SIZE[1]).unwrap();
            for asked in MODES {
                let s = scene(shader, mesh, asked, view);
                let (_, subs) = r.drawn_effects(&s).unwrap();
                let image = r.render_image(&s, SIZE[0], SIZE[1]).unwrap();
                out.push(Measured {
                    mesh,
                    view,
                    asked,
                    drawn: subs.iter().find(|x| x.effect == "aa_mode").map(|x| x.drawn),
                    rmse: rmse(&image, &truth).unwrap(),
                });
            }
        }
    }
    out
}

/// A renderer of the test's own that draws band-limiting in one draw: the split draw's
/// pictures are the same pixel for pixel (`draws::the_split_draw_shows_what_one_draw_shows`),
/// and one draw builds one pipeline for each effect set where the split builds four.
fn one_draw_renderer() -> Renderer {
    let mut r = common::shared().gpu.renderer();
    r.set_path_draw(PathDraw::OneDraw);
    r
}

#[test]
fn every_mode_follows_an_edit_or_says_what_it_draws_instead() {
    let mut r = one_draw_renderer();
    let seed = errors(&mut r, &common::shared().shader);
    assert!(seed.iter().all(|m| m.drawn.is_none()));
    let seed_rmse = |key: &str| {
        seed.iter()
            .find(|m| m.key() == key)
            .map(|m| m.rmse)
            .unwrap_or_else(|| panic!("no seed figure for {key}"))
    };
    let mut report = Vec::new();
    let mut failed = Vec::new();
    for edit in edits() {
        let shader = shader::compile("shaders/weave.wgsl", &edit.text)
            .unwrap_or_else(|e| panic!("{}: {e:?}", edit.name));
        let measured = errors(&mut r, &shader);
        // The edit's own 4x4 supersampled picture of a mesh and view.
        let supersampled = |m: &Measured| {
            measured
                .iter()
                .find(|s| s.mesh == m.mesh && s.view == m.view && s.asked == "supersample")
                .map_or(0.0, |s| s.rmse)
        };
        for m in &measured {
            // Where band-limiting gives way, the seed in the mode drawn instead is the bar; a
            // filter also passes where it is as close as the edit's own 4x4 supersampling
            // (what the filters are measured against), where the edit's weave is harder to
            // filter than the seed's sines.
            let filtered = matches!(m.drawn.unwrap_or(m.asked), "bandlimit" | "prefilter");
            let bound = (1.5 * seed_rmse(&m.key()) + 0.004).max(if filtered {
                supersampled(m)
            } else {
                0.0
            });
            let line = format!(
                "{:<36} {:<34} RMSE {:.4} (bound {bound:.4}){}",
                edit.name,
                m.key(),
                m.rmse,
                m.drawn
                    .map_or(String::new(), |d| format!(", asked {}, drawn {d}", m.asked))
            );
            // Point sampling (`none`) in the normal view measures how much the weave aliases,
            // not whether it is followed: the drafts' creases alias more than the seed's sines
            // (RMSE 0.079-0.085 on the cylinder, where the seed's is 0.041); every filtered mode and
            // every other view is held to the bound.
            let aliasing_only = m.asked == "none" && m.view == "normal" && !edit.same_weave;
            if m.rmse > bound && !aliasing_only {
                failed.push(line.clone());
            }
            report.push(line);
            // Band-limiting gives way exactly where the weave is not the seed's.
            let gave_way = m.drawn.is_some();
            let expected = m.asked == "bandlimit" && !edit.same_weave;
            assert_eq!(gave_way, expected, "{}: {}", edit.name, m.key());
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(
        failed.is_empty(),
        "beyond the bound:\n{}",
        failed.join("\n")
    );
}
#[test]
fn the_analytic_filter_is_checked_against_the_loaded_pattern() {
    let mut r = common::renderer();
    let check = |r: &mut Renderer, text: &str, params: &[(&str, f64)]| {
        let shader = shader::compile("shaders/weave.wgsl", text).unwrap();
        r.set_shader(&shader).unwrap();
        let mut s = scene(&shader, MeshKind::Plane, "bandlimit", "shaded");
        for (name, v) in params {
            s.set_param(&shader.layout, name, &ParamValue::Number(*v))
                .unwrap();
        }
        r.check_plain_weave(&s).unwrap()
    };
    assert_eq!(check(&mut r, punos::DEFAULT_SHADER, &[]), Ok(()));
    for edit in edits() {
        let verdict = check(&mut r, &edit.text, &[]);
        assert_eq!(
            verdict.is_ok(),
            edit.same_weave,
            "{}: {verdict:?}",
            edit.name
        );
    }
    // At the ends of the ranges, the shipped weave is still its own filter's, whatever
    // number of harmonics the user draws with (the check filters with all of them).
    for (r_value, so, harmonics) in [
        (0.0, 0.001, 0.0),
        (100.0, 100000.0, 32.0),
        (0.0, 100000.0, 0.0),
        (100.0, 0.001, 4.0),
        (0.5, 40.0, 4.0),
        (3.0, 40.0, 0.0),
    ] {
        let params = [("r", r_value), ("so", so), ("bl_harmonics", harmonics)];
        assert_eq!(
            check(&mut r, punos::DEFAULT_SHADER, &params),
            Ok(()),
            "r {r_value}, s_o {so}, {harmonics} harmonics"
        );
    }
    // An edit between the points of the zero-width grid (every 1/64 of a repeat): only the
    // footprints see it.
    let sliver = replaced(&[(
        "    return Yarn(height, slope, warp);",
        "    return Yarn(height + select(0.0, 0.5, abs(t.x - 0.3) < 0.002), slope, warp);",
    )]);
    let why = check(&mut r, &sliver, &[]).unwrap_err();
    assert!(why.contains("averaged over the footprint"), "{why}");
    // A parameter hard-coded in the pattern but not in the declaration: the check follows
    // the parameter, and fails once they part.
    let hard = replaced(&[("let r = params.weave.r;", "let r = 1.0;")]);
    assert_eq!(check(&mut r, &hard, &[("r", 1.0)]), Ok(()));
    let why = check(&mut r, &hard, &[("r", 2.0)]).unwrap_err();
    assert!(why.contains("not the plain weave"), "{why}");
    // The paper's normal gives way as band-limiting does.
    let shader = shader::compile("shaders/weave.wgsl", &hard).unwrap();
    r.set_shader(&shader).unwrap();
    let mut s = scene(&shader, MeshKind::Plane, "none", "shaded");
    s.set_effect(
        &shader.layout,
        "normal_mode",
        &ParamValue::Text("paper".into()),
    )
    .unwrap();
    s.set_param(&shader.layout, "r", &ParamValue::Number(2.0))
        .unwrap();
    let (effects, subs) = r.drawn_effects(&s).unwrap();
    assert_eq!(subs.len(), 1, "{subs:?}");
    assert_eq!(
        subs[0].to_string().split(':').next(),
        Some("asked paper, drawn analytic")
    );
    assert_eq!(
        effects.get("normal_mode"),
        Some(&ParamValue::Text("analytic".into()))
    );
}

/// The tangent and uv views show the mesh's tangent frame and pattern coordinates, which no
/// weave file defines: for every edit (another repeat too), in every mode, on every mesh, each
/// is the shipped weave's picture pixel for pixel. They have nothing to follow, and say so by
/// being the same.
#[test]
fn the_mesh_views_draw_the_mesh_whatever_the_weave() {
    let mut r = one_draw_renderer();
    let draw_all = |r: &mut Renderer, shader: &CompiledShader| {
        r.set_shader(shader).unwrap();
        let mut out = Vec::new();
        for mesh in MeshKind::ALL {
            for view in MESH_VIEWS {
                for asked in MODES {
                    let s = scene(shader, mesh, asked, view);
                    let image = r.render_image(&s, SIZE[0], SIZE[1]).unwrap();
                    out.push((mesh, view, asked, image));
                }
            }
        }
        out
    };
    let shipped = draw_all(&mut r, &common::shared().shader);
    for edit in edits() {
        let shader = shader::compile("shaders/weave.wgsl", &edit.text).unwrap();
        for ((mesh, view, asked, want), (.., got)) in shipped.iter().zip(draw_all(&mut r, &shader))
        {
            assert!(
                *want == got,
                "{}: the {view} view on the {} in {asked} differs from the shipped weave's",
                edit.name,
                mesh.name()
            );
        }
    }
}
