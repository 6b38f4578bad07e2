//! Numerical hard cases: hostile parameters on every input path, degenerate geometry, huge
//! phases, discontinuities of the pattern. CPU twin and f32 mirror by property tests; the
//! GPU by float read-backs that must hold no NaN, Inf or magenta marker pixel.

use crate::common;

use proptest::prelude::*;
use punos::measure::error::bad_pixels;
use punos::mesh::MeshKind;
use punos::phase;
use punos::robustness;
use punos::scene::Scene;
use punos::shader::{ParamKind, ParamLayout, ParamValue, ParamValues};
use punos::weave::{self, WeaveParams};

fn layout() -> &'static ParamLayout {
    &common::shared().shader.layout
}

/// A scene with values given as text, through the same parser as the CLI and text fields.
fn scene(mesh: MeshKind, values: &[(&str, &str)]) -> Scene {
    let mut s = Scene::new(mesh);
    for (name, text) in values {
        s.set_text(layout(), name, text)
            .unwrap_or_else(|e| panic!("{name}={text}: {e}"));
    }
    s
}

const W: u32 = 40;
const H: u32 = 30;

/// Bad pixels (non-finite or magenta) in the shaded picture, and magenta pixels in the
/// check view (which also flags out-of-range height, normals and negative colours).
fn bad_counts(s: &Scene) -> (usize, usize) {
    let mut r = common::renderer();
    let shaded = r.render_linear(s, W, H).unwrap();
    let mut check = s.clone();
    check.set_text(layout(), "debug_view", "check").unwrap();
    let checked = r.render_linear(&check, W, H).unwrap();
    let magenta = checked.iter().filter(|p| p[..3] == [1.0, 0.0, 1.0]).count();
    (bad_pixels(&shaded), magenta)
}

fn assert_clean(s: &Scene, what: &str) {
    let (bad, magenta) = bad_counts(s);
    assert!(
        bad == 0 && magenta == 0,
        "{what}: {bad} non-finite/magenta shaded pixels, {magenta} flagged by the check view"
    );
}

const NORMALS: [&str; 5] = ["analytic", "paper", "central", "screen", "flat"];
const AA: [&str; 4] = ["none", "bandlimit", "supersample", "prefilter"];

/// Every case's shaded picture is clean, and the shipped shader has every value the grid
/// asks for (`expected` cases: none was skipped). The same cases through the check view are
/// the numerics gate of `punos check`, which `cli::the_workflow_runs_what_ci_runs_and_it_passes`
/// runs and holds to "all clean".
fn assert_all_clean(cases: &[robustness::HardCase], expected: usize) {
    assert_eq!(cases.len(), expected, "hard cases the shader refused");
    let mut r = common::renderer();
    for case in cases {
        case.scene.check(layout()).unwrap();
        let shaded = r.render_linear(&case.scene, W, H).unwrap();
        let bad = bad_pixels(&shaded);
        assert_eq!(
            bad, 0,
            "{}: {bad} non-finite/magenta shaded pixels",
            case.what
        );
    }
}

/// Options of a choice in the shipped shader.
fn options(name: &str) -> usize {
    match &layout().field(name).map(|f| &f.kind) {
        Some(ParamKind::Choice { options, .. }) => options.len(),
        _ => layout().effect(name).map_or(0, |e| match &e.field.kind {
            ParamKind::Choice { options, .. } => options.len(),
            _ => 0,
        }),
    }
}

#[test]
fn every_method_on_every_mesh_renders_clean() {
    let expected =
        MeshKind::ALL.len() * options("normal_mode") * options("frame_mode") * options("aa_mode");
    assert_all_clean(&robustness::method_grid(layout()), expected);
}

#[test]
fn extreme_valid_parameters_render_clean() {
    assert_all_clean(
        &robustness::extreme_parameters(layout()),
        14 * MeshKind::ALL.len() * options("normal_mode"),
    );
}

#[test]
fn degenerate_views_render_clean() {
    assert_all_clean(
        &robustness::degenerate_views(layout()),
        7 * options("frame_mode") * options("normal_mode"),
    );
}

#[test]
fn normals_stay_unit_across_the_jump_and_the_crease() {
    // A dense weave puts many pixels across floor(sin e)'s jump and |sin e|'s crease.
    for normal in NORMALS {
        for aa in AA {
            let s = scene(
                MeshKind::Plane,
                &[
                    ("so", "300"),
                    ("normal_mode", normal),
                    ("aa_mode", aa),
                    ("ss_grid", "2x2"),
                    ("debug_view", "normal"),
                ],
            );
            let px = common::renderer().render_linear(&s, W, H).unwrap();
            for p in &px {
                assert!(
                    p.iter()
                        .all(|c| c.is_finite() && (-1e-6..=1.0 + 1e-6).contains(c)),
                    "{normal} {aa}: {p:?}"
                );
            }
        }
    }
}

#[test]
fn zero_length_interpolated_normal_falls_back() {
    // The shader's safe_normalize twin: zero, tiny, huge and non-finite vectors.
    let fallback = [0.0, 0.0, 1.0];
    for v in [
        [0.0; 3],
        [1e-12, 0.0, 0.0],
        [1e20, 0.0, 0.0],
        [f64::NAN, 0.0, 1.0],
        [f64::INFINITY, 1.0, 0.0],
    ] {
        assert_eq!(weave::safe_normalize(v, fallback), fallback, "{v:?}");
    }
}

// ----------------------------------------------------------------------------------------
// Parameters on every input path.
// ----------------------------------------------------------------------------------------

const HOSTILE: [f64; 9] = [
    0.0,
    -1.0,
    1e-6,
    1e6,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e39,
    -1e-300,
];

#[test]
fn hostile_numbers_are_refused_or_in_range() {
    for field in &layout().fields {
        let ParamKind::Float { range, .. } = &field.kind else {
            continue;
        };
        let (lo, hi) = range.expect("every float parameter documents its range");
        for v in HOSTILE {
            match field.check(&ParamValue::Number(v)) {
                Err(e) => assert_eq!(e.name, field.name, "{v}"),
                Ok(ParamValue::Number(got)) => {
                    assert!(got.is_finite() && got >= lo as f64 && got <= hi as f64);
                }
                Ok(other) => panic!("{}: {other:?}", field.name),
            }
        }
    }
}

#[test]
fn typed_text_is_refused_naming_the_parameter() {
    for name in ["so", "sa", "se", "r", "bump", "fd_step", "offset_x"] {
        let field = layout().field(name).unwrap();
        for text in [
            "nan", "NaN", "inf", "-inf", "1e999", "", "1,5", "0x10", "-0",
        ] {
            if let Ok(v) = field.parse_text(text) {
                // "-0" is a number; it must then be in range.
                let ParamValue::Number(v) = v else { panic!() };
                assert!(v.is_finite(), "{name}={text}");
                continue;
            }
            let e = field.parse_text(text).unwrap_err();
            assert_eq!(e.name, name, "{text}");
            assert!(e.to_string().contains(name));
        }
    }
}

#[test]
fn scene_files_with_non_finite_values_are_refused() {
    // Presets are TOML, which can spell nan and inf; a scene from any file is checked
    // before it is used.
    for (text, name) in [
        ("mesh = \"plane\"\n[params]\nso = nan\n", "so"),
        ("mesh = \"plane\"\n[params]\nr = -inf\n", "r"),
        ("mesh = \"plane\"\n[params]\nbump = 1e6\n", "bump"),
        ("mesh = \"plane\"\n[params]\nsa = 0\n", "sa"),
        (
            "mesh = \"plane\"\n[params]\nwarp_color = [0.5, nan, 0.1]\n",
            "warp_color",
        ),
        ("mesh = \"plane\"\n[params]\nss_grid = \"9x9\"\n", "ss_grid"),
        (
            "mesh = \"plane\"\n[camera]\ndistance = nan\n",
            "camera.distance",
        ),
        ("mesh = \"plane\"\n[camera]\npitch = 90\n", "camera.pitch"),
        (
            "mesh = \"plane\"\n[light]\nintensity = inf\n",
            "light.intensity",
        ),
    ] {
        let s: Scene = toml::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        let e = s.check(layout()).unwrap_err();
        assert_eq!(e.name, name, "{text}");
    }
    // JSON (as embedded in PNG metadata) cannot spell NaN: such text does not parse.
    assert!(serde_json::from_str::<Scene>(r#"{"mesh":"plane","params":{"so":NaN}}"#).is_err());
    let huge: Scene = serde_json::from_str(r#"{"mesh":"plane","params":{"so":1e400}}"#)
        .unwrap_or_else(|_| {
            // serde_json refuses out-of-range literals on some versions: also fine.
            Scene::new(MeshKind::Plane)
        });
    if huge.params.contains_key("so") {
        assert_eq!(huge.check(layout()).unwrap_err().name, "so");
    }
}

/// Reads every field back from the uniform bytes and checks it is usable.
fn assert_buffer_is_safe(layout: &ParamLayout, bytes: &[u8]) {
    assert_eq!(bytes.len(), layout.size as usize);
    let word =
        |at: u32| u32::from_le_bytes(bytes[at as usize..at as usize + 4].try_into().unwrap());
    for f in &layout.fields {
        match &f.kind {
            ParamKind::Float { range, .. } => {
                let v = f32::from_bits(word(f.offset));
                let (lo, hi) = range.unwrap();
                assert!(v.is_finite() && v >= lo && v <= hi, "{}: {v}", f.name);
            }
            ParamKind::Choice { options, .. } => {
                assert!((word(f.offset) as usize) < options.len(), "{}", f.name);
            }
            ParamKind::Toggle { .. } => assert!(word(f.offset) <= 1, "{}", f.name),
            ParamKind::Color { .. } => {
                for i in 0..3 {
                    let v = f32::from_bits(word(f.offset + 4 * i));
                    assert!((0.0..=1.0).contains(&v), "{}: {v}", f.name);
                }
            }
            ParamKind::Vector { default } => {
                for i in 0..default.len() as u32 {
                    assert!(
                        f32::from_bits(word(f.offset + 4 * i)).is_finite(),
                        "{}",
                        f.name
                    );
                }
            }
            ParamKind::Integer { .. } => {}
        }
    }
}

fn hostile_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        prop::sample::select(HOSTILE.to_vec()),
        -1e6f64..1e6,
    ]
}

fn hostile_value() -> impl Strategy<Value = ParamValue> {
    prop_oneof![
        hostile_number().prop_map(ParamValue::Number),
        any::<bool>().prop_map(ParamValue::Bool),
        "[a-z0-9x|]{0,8}".prop_map(ParamValue::Text),
        prop::collection::vec(hostile_number(), 0..5).prop_map(ParamValue::Vector),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn encode_never_writes_an_unusable_value(
        values in prop::collection::vec(
            (prop::sample::select(layout().fields.iter().map(|f| f.name.clone()).collect::<Vec<_>>()),
             hostile_value()),
            0..24,
        )
    ) {
        let map: ParamValues = values.into_iter().collect();
        assert_buffer_is_safe(layout(), &layout().encode(&map));
        // A scene holding them is refused or renders from checked values only.
        let mut s = Scene::new(MeshKind::Plane);
        s.params = map;
        if s.check(layout()).is_ok() {
            for (name, v) in &s.params {
                if let Some(f) = layout().field(name) {
                    prop_assert!(f.check(v).is_ok());
                }
            }
        }
        let p = WeaveParams::of(&s.params, layout());
        prop_assert!(p.so > 0.0 && p.sa > 0.0 && p.se > 0.0 && p.r >= 0.0);
        prop_assert!(p.so.is_finite() && p.sa.is_finite() && p.se.is_finite() && p.r.is_finite());
    }

    #[test]
    fn check_accepts_exactly_the_documented_range(v in hostile_number()) {
        for f in &layout().fields {
            if let ParamKind::Float { range: Some((lo, hi)), .. } = f.kind {
                let as32 = v as f32;
                let inside = as32.is_finite() && as32 >= lo && as32 <= hi;
                prop_assert_eq!(f.check(&ParamValue::Number(v)).is_ok(), inside, "{} {}", f.name, v);
            }
        }
    }

    #[test]
    fn the_twin_stays_in_range(
        x in -1e4f64..1e4, y in -1e4f64..1e4,
        so in 1e-3f64..1e5, sa in 1e-3f64..1e3, se in 1e-3f64..1e3, r in 0.0f64..100.0,
        k in 0.0f64..10.0,
    ) {
        let p = WeaveParams { so, sa, se, r };
        let [h, gx, gy] = weave::weave_sample(x, y, &p);
        prop_assert!((0.0..=1.0 + 1e-12).contains(&h), "{}", h);
        prop_assert!(gx.is_finite() && gy.is_finite());
        for n in [weave::bump_normal([gx, gy], k), weave::paper_normal(x, y, &p)] {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            prop_assert!((len - 1.0).abs() < 1e-9, "{:?}", n);
            prop_assert!(n[2] >= 0.0);
        }
        prop_assert!((0.0..=1.0).contains(&weave::warp_visibility(x, y, &p)));
    }

    #[test]
    fn the_band_limited_twin_stays_in_range(
        x in -1e3f64..1e3, y in -1e3f64..1e3,
        so in 1e-3f64..1e5, r in 0.0f64..100.0,
        dx in prop::array::uniform2(-10.0f64..10.0), dy in prop::array::uniform2(-10.0f64..10.0),
        harmonics in 0u32..=32,
    ) {
        let p = WeaveParams { so, sa: 1.0, se: 1.0, r };
        let f = weave::pattern_filtered(x, y, &p, &weave::Footprint { dx, dy }, harmonics);
        prop_assert!((-1e-9..=1.0 + 1e-9).contains(&f.height), "{:?}", f);
        prop_assert!((-1e-9..=1.0 + 1e-9).contains(&f.warp), "{:?}", f);
        prop_assert!(f.gradient.iter().chain(f.spread.iter().flatten()).all(|v| v.is_finite()));
        // The Cholesky factor's diagonal is never negative.
        prop_assert!(f.spread[0][0] >= 0.0 && f.spread[1][1] >= 0.0);
        // The filter never amplifies: |mean gradient| is at most the point amplitude.
        let amp = so / (2.0 + r) * (1.0 + 1e-9);
        prop_assert!(f.gradient[0].abs() <= amp && f.gradient[1].abs() <= r * amp + 1e-9);
    }

    #[test]
    fn f32_reduction_holds_to_1e6_radians(
        radians in -1e6f64..1e6,
        radians_per_unit in 1e-3f64..1e8,
    ) {
        let k = weave::cycles_per_unit(radians_per_unit);
        let x = (radians / radians_per_unit) as f32;
        let got = phase::cycles_reduced(x, phase::cycle_pieces(k));
        prop_assert!((0.0..1.0).contains(&got), "{}", got);
        let exact = weave::phase_cycles(x as f64, k);
        prop_assert!(weave::cycle_distance(got as f64, exact) <= 1e-6,
            "x={} k={} got {} exact {}", x, k, got, exact);
    }

    #[test]
    fn f32_reduction_is_finite_for_any_finite_input(
        x in -1e5f32..1e5,
        radians_per_unit in 1e-8f64..1e8,
    ) {
        let got = phase::cycles_reduced(x, phase::cycle_pieces(weave::cycles_per_unit(radians_per_unit)));
        prop_assert!((0.0..1.0).contains(&got), "{}", got);
    }
}

// ----------------------------------------------------------------------------------------
// Phase precision and huge coordinates on the GPU.
// ----------------------------------------------------------------------------------------

#[test]
fn gpu_phase_error_is_bounded_up_to_1e6_radians() {
    let mut r = common::renderer();
    let rows = punos::bench::phase::measure(&mut r, &[1e2, 1e3, 1e4, 1e5, 1e6], 2048).unwrap();
    drop(r);
    for row in &rows {
        eprintln!("{row:?}");
        assert!(row.reduced_max <= 1e-6, "{row:?}");
        assert!(row.reduced_cycles_max <= 1e-6, "{row:?}");
    }
    // The naive evaluation is measurably worse from 1e4 rad (its failure is the reason
    // for the reduction; if a driver ever made it exact, this documents the change).
    let at_1e5 = rows.iter().find(|r| r.magnitude == 1e5).unwrap();
    assert!(at_1e5.naive_max > 10.0 * at_1e5.reduced_max, "{at_1e5:?}");
}

#[test]
fn a_1000_m_floor_keeps_its_weave() {
    // A fine weave (period 1.6 mm) on a tile 1 km (and 100 km) from the origin: the offset
    // is reduced in cycles on its own, so the picture equals that of the equivalent small
    // offset; the naive evaluation (p + offset, then sin of 4e6 rad or more in f32) does not.
    // No per-thread colour: it follows the thread's index, which differs between the far
    // tile and the near one with the same phase.
    let reduced = scene(
        MeshKind::Plane,
        &[("so", "4000"), ("thread_variation", "0")],
    );
    let p = WeaveParams::of(&reduced.params, layout());
    let (kx, ky) = (
        weave::cycles_per_unit(p.da_dx()),
        weave::cycles_per_unit(p.de_dy()),
    );
    let with_offset = |(x, y): (f64, f64), phase: &str| {
        let mut s = reduced.clone();
        s.set_param(layout(), "offset_x", &ParamValue::Number(x))
            .unwrap();
        s.set_param(layout(), "offset_y", &ParamValue::Number(y))
            .unwrap();
        s.set_param(layout(), "phase_mode", &ParamValue::Text(phase.into()))
            .unwrap();
        // Close enough that the weave is resolved (about 5 pixels a period).
        s.camera.distance = 0.05;
        s.camera.pitch = 89.0;
        s
    };
    // (offset, least SSIM reduced, most SSIM naive), from lavapipe: naive 0.988 at 1 km.
    for (far, naive_most) in [(1000.0, 0.995), (1e5, 0.5)] {
        let far = (far, -far);
        // The small offsets with the same phase.
        let near = (
            (far.0 * kx).rem_euclid(1.0) / kx,
            (far.1 * ky).rem_euclid(1.0) / ky,
        );
        let mut r = common::renderer();
        let mut image = |offset: (f64, f64), phase: &str| {
            r.render_image(&with_offset(offset, phase), 160, 120)
                .unwrap()
        };
        let (reduced_far, reduced_near) = (image(far, "reduced"), image(near, "reduced"));
        let (naive_far, naive_near) = (image(far, "naive"), image(near, "naive"));
        drop(r);
        let ok = punos::measure::compare::ssim(&reduced_far, &reduced_near).unwrap();
        let naive = punos::measure::compare::ssim(&naive_far, &naive_near).unwrap();
        eprintln!(
            "offset {:e}: reduced SSIM {ok:.4}, naive SSIM {naive:.4}",
            far.0
        );
        assert!(ok > 0.999, "{far:?}: reduced {ok}");
        assert!(naive < naive_most, "{far:?}: naive {naive}");
        assert_clean(&with_offset(far, "reduced"), "far floor");
    }
}

#[test]
fn probe_with_offset_matches_the_twin_far_away() {
    let s = scene(MeshKind::Plane, &[("so", "4000"), ("offset_x", "1000")]);
    let p = WeaveParams::of(&s.params, layout());
    let k = weave::cycles_per_unit(p.da_dx());
    let points: Vec<[f32; 2]> = (0..512).map(|i| [i as f32 * 1.7e-4, 0.0]).collect();
    let got = common::renderer().probe(&s, &points).unwrap();
    for (pt, g) in points.iter().zip(&got) {
        let exact = weave::phase_cycles(pt[0] as f64 + 1000.0, k);
        let d = weave::cycle_distance(g.phase as f64, exact);
        assert!(d <= 2e-6, "x={}: phase {} vs {exact}: {d}", pt[0], g.phase);
    }
}

#[test]
fn probe_is_finite_on_the_jump_and_the_crease() {
    // Rows exactly at e = k pi (as f32, and one ulp either side), where floor(sin e) jumps
    // and |sin e| has its crease, for r = 0, 1 and 100.
    for r in ["0", "1", "100"] {
        let s = scene(MeshKind::Plane, &[("so", "40"), ("r", r)]);
        let p = WeaveParams::of(&s.params, layout());
        let mut points = Vec::new();
        for k in -20i32..20 {
            let y = (k as f64 * std::f64::consts::PI / p.de_dy()) as f32;
            for y in [y, y.next_up(), y.next_down()] {
                for x in [0.0f32, 0.01, -std::f32::consts::FRAC_PI_2 / 40.0] {
                    points.push([x, y]);
                }
            }
        }
        let got = common::renderer().probe(&s, &points).unwrap();
        for (pt, g) in points.iter().zip(&got) {
            assert!(
                (0.0..=1.0).contains(&g.height) && g.dhdx.is_finite() && g.dhdy.is_finite(),
                "r={r} {pt:?}: {g:?}"
            );
        }
    }
}
