//! The accuracy benchmark at a small size (`--quick`): sanity that holds on any adapter.

use crate::common;

use punos::bench::accuracy::{self, Options};

#[test]
fn quick_benchmark_is_sane() {
    let adapter = common::shared().gpu.describe();
    let mut r = common::renderer();
    let report = accuracy::run(&mut r, &adapter, &Options::new(true), |_| {}).unwrap();
    drop(r);
    eprintln!("{}", report.markdown());
    let problems = report.problems();
    assert!(problems.is_empty(), "{problems:#?}");
    let names: Vec<&str> = report.scenes.iter().map(|s| s.name).collect();
    assert!(
        names.contains(&"dense") && names.contains(&"grazing"),
        "{names:?}"
    );
    for bench in &report.scenes {
        let rows: Vec<_> = report
            .rows
            .iter()
            .filter(|r| r.scene == bench.name)
            .collect();
        // Reference against itself: exactly zero; every other setting measured.
        assert_eq!(rows[0].setting, "reference");
        assert_eq!((rows[0].error.dssim, rows[0].error.rmse), (0.0, 0.0));
        assert_eq!(rows.len(), accuracy::settings(true).len() + 1);
        assert!(rows
            .iter()
            .all(|r| r.timing.best_ms() > 0.0 && r.bad_pixels == 0));
    }
    // Aliasing is real on the dense scene: no anti-aliasing is far from the reference, and
    // either remedy is closer.
    let err = |setting: &str| {
        report
            .rows
            .iter()
            .find(|r| r.scene == "dense" && r.setting == setting)
            .unwrap()
            .error
            .rmse
    };
    assert!(err("analytic/none") > 2.0 * err("analytic/bandlimit"));
    assert!(err("analytic/none") > 2.0 * err("ss4x4"));
    let csv = report.csv().unwrap();
    assert_eq!(csv.lines().count(), report.rows.len() + 1);
    let png = std::env::temp_dir().join("punos-accuracy-test.png");
    punos::bench::plot::pareto_png(&report, &png).unwrap();
    let plot = image::open(&png).unwrap();
    assert!(plot.width() > 500 && plot.height() > 300);
}

#[test]
fn error_against_reference_is_zero_for_the_reference_only() {
    let shader = &common::shared().shader;
    let mut r = common::renderer();
    let scenes = accuracy::scenes(&shader.layout).unwrap();
    let dense = &scenes.iter().find(|s| s.name == "dense").unwrap().scene;
    let reference = accuracy::reference_setting()
        .apply(dense, &shader.layout)
        .unwrap();
    let same = accuracy::error_against_reference(&mut r, &reference, 64, 48).unwrap();
    assert_eq!((same.error.dssim, same.error.rmse), (0.0, 0.0));
    let plain = accuracy::error_against_reference(&mut r, dense, 64, 48).unwrap();
    assert!(plain.error.rmse > 0.01, "{:?}", plain.error);
    assert_eq!(plain.image.dimensions(), (64, 48));
    let heat = punos::measure::compare::heatmap(&plain.image, &plain.reference);
    assert!(heat.pixels().any(|p| p[0] > 0));
}

/// Band-limiting and the general filter against 4x4 supersampling at the benchmark's size on
/// every benchmark scene, each against its own reference: band-limiting's RMSE is no larger,
/// nor its 1 - SSIM but on the sphere, where it stays within 2x, and on the glinting plane,
/// where it misses (docs/ACCURACY.md: the figures of a full run). A model
/// that lost the jump's cut, the exact harmonics or the warp's first harmonic fails here; so
/// does a prefilter whose bake, mip chain or taps went wrong.
#[test]
fn the_filters_reach_four_by_four_supersampling() {
    let layout = &common::shared().shader.layout;
    let mut r = common::renderer();
    let settings = accuracy::settings(false);
    let setting = |name: &str| settings.iter().find(|s| s.name == name).unwrap();
    let (w, h) = (320, 240);
    // The parallax scene's error is its march's (`parallax_layers_converge_on_the_finest_march`).
    for bench in accuracy::scenes(layout)
        .unwrap()
        .into_iter()
        .filter(|b| b.name != "parallax")
    {
        let render = |s: &accuracy::Setting, r: &mut punos::gpu::Renderer| {
            let scene = s.apply(&bench.scene, layout).unwrap();
            r.render_image(&scene, w, h).unwrap()
        };
        let reference = render(&bench.reference, &mut r);
        let compare = |image| punos::measure::error::compare_images(&image, &reference).unwrap();
        let band = compare(render(setting("analytic/bandlimit"), &mut r));
        let four = compare(render(setting("ss4x4"), &mut r));
        let pre = compare(render(setting("analytic/prefilter"), &mut r));
        let point = compare(render(setting("analytic/none"), &mut r));
        eprintln!(
            "{}: band-limited {band:?}, prefiltered {pre:?}, 4x4 {four:?}, point {point:?}",
            bench.name
        );
        // On the glinting plane band-limiting misses, measured: RMSE 0.0148 vs 0.0073, 1 - SSIM
        // 0.070 vs 0.018 (before the wide filter lit the two sides of a jump line apart:
        // 0.0187 and 0.118). Where its footprints are half a period to one, just past the
        // switch to the wide filter, the highlight still comes out up to 1.5x too bright
        // (`filter::the_band_limited_highlight_over_partial_and_whole_footprints`).
        let (rmse_bound, ssim_bound) = match bench.name {
            "sphere" => (1.0, 2.0),
            "specular" => (2.2, 4.2),
            _ => (1.0, 1.0),
        };
        assert!(
            band.rmse <= rmse_bound * four.rmse && band.dssim <= ssim_bound * four.dssim,
            "{}: band-limited {band:?}, 4x4 {four:?}",
            bench.name
        );
        // The general filter, measured (docs/ACCURACY.md): 4x4's error on every scene, half
        // its 1 - SSIM on the dense and grazing planes and 0.6x on `specular`; on `fill`,
        // where every footprint holds a thread or two, it samples the pattern as 4x4 does
        // (the same picture), and on the sphere its 1 - SSIM ties 4x4's (6.78e-4 both; RMSE
        // 0.0044 vs 0.0046). Before its footprints of a thread or two sampled the pattern
        // itself, `fill` was 1.5x 4x4's 1 - SSIM, `specular` 1.1x, and before the cells
        // across a footprint one to two repeats wide, `dense` 1.3x, `dense-45` 3.1x. Point
        // sampling's error is 8 to 16 times larger in RMSE.
        let (rmse_bound, ssim_bound) = match bench.name {
            "sphere" => (1.0, 1.01),
            _ => (1.0, 1.0),
        };
        assert!(
            pre.rmse <= rmse_bound * four.rmse
                && pre.dssim <= ssim_bound * four.dssim
                && pre.rmse <= 0.2 * point.rmse,
            "{}: prefiltered {pre:?}, 4x4 {four:?}, point {point:?}",
            bench.name
        );
    }
}

/// Parallax's layers on the benchmark's parallax scene (depth 0.1, 60 degrees from the
/// normal), band-limited: the picture nears the reference (16x16 supersampling marching 64
/// layers) as the layers grow, 4 -> 12 -> 24 -> 64, and the 64-layer picture is nearer it
/// than 12 layers are by more than the anti-aliasing left between them. Measured: 1 - SSIM
/// 0.171, 0.052, 0.033, 0.026 (docs/accuracy). A march that ignored its step count fails
/// here.
#[test]
fn parallax_layers_converge_on_the_finest_march() {
    let layout = &common::shared().shader.layout;
    let mut r = common::renderer();
    let bench = accuracy::scenes(layout)
        .unwrap()
        .into_iter()
        .find(|b| b.name == "parallax")
        .unwrap();
    let (w, h) = (320, 240);
    let mut render = |s: &accuracy::Setting| {
        let scene = s.apply(&bench.scene, layout).unwrap();
        r.render_image(&scene, w, h).unwrap()
    };
    let reference = render(&bench.reference);
    let settings = accuracy::settings(false);
    let twelve = settings
        .iter()
        .find(|s| s.name == "analytic/bandlimit")
        .unwrap();
    let layers = |name: &str| bench.extra.iter().find(|s| s.name.ends_with(name)).unwrap();
    let errors: Vec<_> = [
        layers("parallax4"),
        twelve,
        layers("parallax24"),
        layers("parallax64"),
    ]
    .into_iter()
    .map(|s| punos::measure::error::compare_images(&render(s), &reference).unwrap())
    .collect();
    eprintln!("{errors:?}");
    for pair in errors.windows(2) {
        assert!(
            pair[1].dssim < pair[0].dssim && pair[1].rmse < pair[0].rmse,
            "{errors:?}"
        );
    }
    assert!(errors[3].dssim < 0.7 * errors[1].dssim, "{errors:?}");
}

#[test]
fn bench_commands_print_their_figures_and_refuse_bad_input() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_punos"))
            .args(args)
            .env("XDG_RUNTIME_DIR", "/tmp/xdg")
            .output()
            .unwrap()
    };
    let out = run(&["bench", "phase", "--samples", "64"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("Adapter:") && text.contains("| 1e5 | 64 |"),
        "{text}"
    );
    let out = run(&["bench", "accuracy", "--quick", "--scene", "nowhere"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("no scene `nowhere`") && err.contains("dense"),
        "{err}"
    );
}

/// Through the general filter's switch from sampling the pattern to its maps (a footprint of
/// two to 2.6 threads, `PREFILTER_SAMPLED_UP_TO` and `PREFILTER_TAPS_FROM_THREADS` in
/// shaders/lib/prefilter.wgsl; 4 to 5.2 threads with `pf_grid = 8x8`), a plane seen from
/// above with every pixel's footprint the same length: at each length from 1.2 to 6 threads
/// the filter keeps 4x4 supersampling's error against 16x16, and at 8x8 8x8's. Measured
/// (RMSE): 4x4's own up to 1.9 threads (the same samples), then 0.0142 / 0.0112 / 0.0093 at
/// 2.1 / 2.3 / 2.5 threads against 4x4's 0.0176 / 0.0232 / 0.0336, 0.0067-0.0084 from 2.7 on
/// against 0.017-0.034; at 8x8 8x8's own up to 4 threads, then 0.0047 / 0.0084 / 0.0071 /
/// 0.0067 at 4.5 / 5 / 5.5 / 6 threads against 8x8's 0.0061 / 0.0277 / 0.0129 / 0.0097. A
/// blend that dropped or doubled a side, or taps off at the lengths where they take over,
/// fails here.
#[test]
fn the_general_filter_keeps_its_error_through_its_switch() {
    let layout = &common::shared().shader.layout;
    let mut r = common::renderer();
    let (w, h) = (96, 72);
    let settings = accuracy::settings(false);
    let setting = |name: &str| settings.iter().find(|s| s.name == name).unwrap();
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for threads in [
        1.2, 1.6, 1.9, 2.1, 2.3, 2.5, 2.7, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0,
    ] {
        let mut scene = punos::scene::Scene::new(punos::mesh::MeshKind::Plane);
        scene.camera = punos::scene::OrbitCamera {
            yaw: 20.0,
            pitch: 89.0,
            distance: 0.9,
            ..Default::default()
        };
        // A pixel spans 2 d tan(fov / 2) / h of the plane, s_o / pi threads a unit.
        let pixel = 2.0 * 0.9 * (scene.camera.fov.to_radians() / 2.0).tan() / h as f32;
        let so = threads * std::f32::consts::PI / pixel;
        scene
            .set_param(layout, "so", &punos::shader::ParamValue::Number(so as f64))
            .unwrap();
        let render = |s: &accuracy::Setting, r: &mut punos::gpu::Renderer| {
            r.render_image(&s.apply(&scene, layout).unwrap(), w, h)
                .unwrap()
        };
        let reference = render(&accuracy::reference_setting(), &mut r);
        let rmse = |image| {
            punos::measure::error::compare_images(&image, &reference)
                .unwrap()
                .rmse
        };
        let pre = rmse(render(setting("analytic/prefilter"), &mut r));
        let four = rmse(render(setting("ss4x4"), &mut r));
        let pre_eight = rmse(render(setting("analytic/prefilter/8x8"), &mut r));
        let eight = rmse(render(setting("ss8x8"), &mut r));
        let point = rmse(render(setting("analytic/none"), &mut r));
        let line = format!(
            "{threads} threads: prefiltered {pre:.4}, 4x4 {four:.4}; prefiltered 8x8 \
             {pre_eight:.4}, 8x8 {eight:.4}; point {point:.4}"
        );
        if pre > four || pre_eight > eight {
            failures.push(line.clone());
        }
        lines.push(line);
    }
    eprintln!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}
