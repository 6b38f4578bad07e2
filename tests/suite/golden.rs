//! One golden image per mesh (`tests/golden/*.png`) and per mesh of every other shipped weave
//! (`tests/golden/<weave>/*.png`), through the same gate as `punos check`: each golden carries
//! its scene, is drawn again from it and compared by SSIM (not bytes: drivers round
//! differently). Regenerate with `PUNOS_BLESS=1 cargo test --test suite golden`.

use crate::common;

use punos::check::{self, Floors, Golden, MIN_SSIM};
use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::shader::{self, CompiledShader};
use std::path::{Path, PathBuf};

const SIZE: [u32; 2] = [320, 240];

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("punos-golden-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every golden in `dir` checked with `shader`.
fn check_all(
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    dir: &Path,
    out: &Path,
) -> Vec<check::Outcome> {
    check::golden_paths(dir)
        .unwrap()
        .iter()
        .map(|path| {
            let golden = Golden::read(path, &shader.layout).unwrap_or_else(|e| {
                panic!("{e} (run PUNOS_BLESS=1 cargo test --test suite golden)")
            });
            check::check_golden(renderer, shader, &golden, Floors::default(), out).unwrap()
        })
        .collect()
}

#[test]
fn every_shipped_weave_matches_its_golden_images() {
    // A renderer of its own: the shared one keeps drawing the seed for the other tests.
    let mut renderer = common::shared().gpu.renderer();
    let mut failures = Vec::new();
    for pattern in punos::PATTERNS
        .iter()
        .filter(|p| p.source != punos::DEFAULT_SHADER)
    {
        let shader = shader::compile(pattern.path, pattern.source).unwrap();
        renderer.set_shader(&shader).unwrap();
        let dir = golden_dir().join(pattern.name);
        if std::env::var_os("PUNOS_BLESS").is_some() {
            std::fs::create_dir_all(&dir).unwrap();
            for mesh in MeshKind::ALL {
                let path = dir.join(format!("{}.png", mesh.name()));
                check::write_golden(&mut renderer, &shader, &Scene::new(mesh), SIZE, &path)
                    .unwrap();
            }
        }
        let out = scratch(pattern.name);
        let outcomes = check_all(&mut renderer, &shader, &dir, &out);
        assert_eq!(outcomes.len(), MeshKind::ALL.len(), "{}", pattern.name);
        for o in outcomes {
            eprintln!("{}: {}", pattern.name, o.summary(Floors::default()));
            if !o.passed {
                failures.push(format!(
                    "{}: {}",
                    pattern.name,
                    o.summary(Floors::default())
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn every_mesh_matches_its_golden_image() {
    let shader = &common::shared().shader;
    let mut renderer = common::renderer();
    let dir = golden_dir();
    if std::env::var_os("PUNOS_BLESS").is_some() {
        for mesh in MeshKind::ALL {
            let path = dir.join(format!("{}.png", mesh.name()));
            check::write_golden(&mut renderer, shader, &Scene::new(mesh), SIZE, &path).unwrap();
        }
    }
    let mut meshes = Vec::new();
    for path in check::golden_paths(&dir).unwrap() {
        let golden = Golden::read(&path, &shader.layout).unwrap();
        let mesh = golden
            .meta
            .scene
            .mesh
            .builtin()
            .expect("goldens are of built-in meshes");
        assert_eq!(golden.meta.scene, Scene::new(mesh), "{path:?}");
        meshes.push(mesh);
    }
    assert_eq!(meshes.len(), MeshKind::ALL.len());
    assert!(MeshKind::ALL.iter().all(|m| meshes.contains(m)));
    let out = scratch("failures");
    let outcomes = check_all(&mut renderer, shader, &dir, &out);
    for o in &outcomes {
        eprintln!("{}", o.summary(Floors::default()));
    }
    let failures: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.passed)
        .map(|o| o.summary(Floors::default()))
        .collect();
    assert!(failures.is_empty(), "{failures:#?} (pictures in {out:?})");
}

#[test]
fn a_changed_parameter_fails_the_comparison() {
    // The metric must be able to fail: a visibly different weave scores below the bar.
    let shader = &common::shared().shader;
    let base = Scene::new(MeshKind::Plane);
    let mut denser = base.clone();
    denser
        .set_param(
            &shader.layout,
            "so",
            &punos::shader::ParamValue::Number(90.0),
        )
        .unwrap();
    let [w, h] = SIZE;
    let a = common::renderer().render_image(&base, w, h).unwrap();
    let b = common::renderer().render_image(&denser, w, h).unwrap();
    let score = punos::measure::compare::ssim(&a, &b).unwrap();
    assert!(score < MIN_SSIM, "SSIM {score}");
}

/// The shipped shader with one annotation's default changed.
fn with_default(old: &str, new: &str) -> CompiledShader {
    assert!(punos::DEFAULT_SHADER.contains(old), "{old}");
    let source = punos::DEFAULT_SHADER.replacen(old, new, 1);
    shader::compile("changed.wgsl", &source).unwrap()
}

#[test]
fn the_gate_fails_a_visible_shader_change_passes_a_small_one_and_bless_resets_it() {
    let dir = scratch("gate");
    let out = dir.join("out");
    let shipped = &common::shared().shader;
    for mesh in MeshKind::ALL {
        let path = dir.join(format!("{}.png", mesh.name()));
        check::write_golden(
            &mut common::renderer(),
            shipped,
            &Scene::new(mesh),
            SIZE,
            &path,
        )
        .unwrap();
    }
    let warp = "color default=0.78,0.66,0.36";
    let changes = [
        // Colour defaults (the warp's red halved; its red and green swapped, which SSIM alone
        // passes) and a scale: all visible.
        (
            with_default(warp, "color default=0.39,0.66,0.36"),
            false,
            "parameter warp_color [0.78, 0.66, 0.36] -> [0.39, 0.66, 0.36]",
        ),
        (
            with_default(warp, "color default=0.66,0.78,0.36"),
            false,
            "parameter warp_color [0.78, 0.66, 0.36] -> [0.66, 0.78, 0.36]",
        ),
        (
            with_default(
                "range=0.001..100000 default=40 log",
                "range=0.001..100000 default=52 log",
            ),
            false,
            "parameter so 40 -> 52",
        ),
        // A colour default one 8-bit step away: within tolerance.
        (
            with_default(warp, "color default=0.785,0.66,0.36"),
            true,
            "parameter warp_color [0.78, 0.66, 0.36] -> [0.785, 0.66, 0.36]",
        ),
    ];
    for (changed, passes, named) in &changes {
        let mut renderer = common::shared().gpu.renderer();
        renderer.set_shader(changed).unwrap();
        let _ = std::fs::remove_dir_all(&out);
        for o in check_all(&mut renderer, changed, &dir, &out) {
            let summary = o.summary(Floors::default());
            eprintln!("{summary}");
            assert_eq!(o.passed, *passes, "{summary}");
            assert!(
                summary.starts_with(&o.golden.display().to_string()),
                "{summary}"
            );
            assert!(summary.contains(named), "{summary}");
            let hash = &changed.hash[..12];
            assert!(
                summary.contains(&format!("shader {} -> {hash}", &shipped.hash[..12])),
                "{summary}"
            );
            if *passes {
                assert!(o.heatmap.is_none() && !out.exists());
                continue;
            }
            // The heat map and golden | now | diff are there, at the golden's size.
            let heat = image::open(o.heatmap.as_ref().unwrap()).unwrap();
            assert_eq!((heat.width(), heat.height()), (SIZE[0], SIZE[1]));
            let side = image::open(o.side_by_side.as_ref().unwrap()).unwrap();
            assert_eq!((side.width(), side.height()), (3 * SIZE[0], SIZE[1]));
        }
    }
    // Blessing with the visibly changed shader makes it the new reference.
    let (changed, _, _) = &changes[0];
    let mut renderer = common::shared().gpu.renderer();
    renderer.set_shader(changed).unwrap();
    for path in check::golden_paths(&dir).unwrap() {
        let golden = Golden::read(&path, &changed.layout).unwrap();
        check::bless(&mut renderer, changed, &golden).unwrap();
    }
    for o in check_all(&mut renderer, changed, &dir, &out) {
        assert!(
            o.passed && o.changes.is_empty(),
            "{}",
            o.summary(Floors::default())
        );
    }
}

#[test]
fn a_plain_screenshot_is_a_golden_with_its_shader_hash_as_the_record() {
    let dir = scratch("plain");
    let shipped = &common::shared().shader;
    let scene = Scene::new(MeshKind::Sphere);
    let image = common::renderer().render_image(&scene, 64, 48).unwrap();
    let meta = punos::scene_file::ShotMetadata {
        scene,
        shader_hash: shipped.hash.clone(),
        width: 64,
        height: 48,
        drawn: Vec::new(),
    };
    let png = punos::scene_file::encode_png(&image, &meta).unwrap();
    std::fs::write(dir.join("shot.png"), png).unwrap();
    let same = check_all(&mut common::renderer(), shipped, &dir, &dir.join("out"));
    assert!(
        same[0].passed && same[0].changes.is_empty(),
        "{:?}",
        same[0]
    );
    let changed = with_default(
        "range=0.001..100000 default=40 log",
        "range=0.001..100000 default=52 log",
    );
    let mut renderer = common::shared().gpu.renderer();
    renderer.set_shader(&changed).unwrap();
    let o = &check_all(&mut renderer, &changed, &dir, &dir.join("out"))[0];
    assert!(!o.passed, "{o:?}");
    assert_eq!(o.changes.len(), 1, "{o:?}");
    assert!(o.changes[0].contains("records no other input"), "{o:?}");
}
