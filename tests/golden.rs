//! One golden image per mesh, compared by SSIM (not bytes: drivers round differently).
//! Regenerate with `PUNOS_BLESS=1 cargo test --test golden`.

mod common;

use punos::mesh::MeshKind;
use punos::scene::Scene;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;
/// SSIM below this fails; lavapipe against itself gives 1.0, other drivers about 0.99.
const MIN_SSIM: f64 = 0.97;

#[test]
fn every_mesh_matches_its_golden_image() {
    let bless = std::env::var_os("PUNOS_BLESS").is_some();
    let mut failures = Vec::new();
    for mesh in MeshKind::ALL {
        let image = common::renderer()
            .render_image(&Scene::new(mesh), WIDTH, HEIGHT)
            .unwrap();
        let path = format!(
            "{}/tests/golden/{}.png",
            env!("CARGO_MANIFEST_DIR"),
            mesh.name()
        );
        if bless {
            image.save(&path).unwrap();
            continue;
        }
        let golden = image::open(&path)
            .unwrap_or_else(|e| panic!("{path}: {e} (run PUNOS_BLESS=1 cargo test --test golden)"))
            .to_rgba8();
        let score = punos::measure::compare::ssim(&image, &golden).unwrap();
        eprintln!("{}: SSIM {score:.5}", mesh.name());
        if score < MIN_SSIM {
            let actual = format!(
                "{}/{}-actual.png",
                std::env::temp_dir().display(),
                mesh.name()
            );
            image.save(&actual).unwrap();
            failures.push(format!(
                "{}: SSIM {score:.4} < {MIN_SSIM} (actual in {actual})",
                mesh.name()
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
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
    let a = common::renderer()
        .render_image(&base, WIDTH, HEIGHT)
        .unwrap();
    let b = common::renderer()
        .render_image(&denser, WIDTH, HEIGHT)
        .unwrap();
    let score = punos::measure::compare::ssim(&a, &b).unwrap();
    assert!(score < MIN_SSIM, "SSIM {score}");
}
