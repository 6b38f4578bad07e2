//! The scenes `bench accuracy` measures, each with the reference its errors are taken
//! against and the settings measured on it alone.

use crate::measure::error::{reference_setting, Setting};
use crate::mesh::MeshKind;
use crate::scene::{Light, OrbitCamera, Scene};
use crate::shader::{ParamError, ParamLayout, ParamValue};

/// Supersampling with one of the `ss_grid` options ("4x4").
pub(super) fn supersample(grid: &'static str) -> Setting {
    Setting::new(
        &format!("ss{grid}"),
        &[
            ("aa_mode", "supersample"),
            ("ss_grid", grid),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
}

/// A scene the benchmark measures.
#[derive(Clone, Debug)]
pub struct BenchScene {
    pub name: &'static str,
    pub description: &'static str,
    pub scene: Scene,
    /// What the scene's errors are measured against.
    pub reference: Setting,
    /// Settings measured on this scene only, after the common ones (not in the quick run).
    pub extra: Vec<Setting>,
}

/// The benchmark scenes: a dense weave at a distance, a weave at a grazing angle (where
/// aliasing is worst), each seen turned 20 degrees (the default camera yaw) and 45 degrees
/// against the weave's axes, a plane covering every pixel (where shading cost dominates the
/// frame), the default sphere (curved, mostly resolved), a glinting plane (a sharp highlight
/// on a minified weave, where 16x16 supersampling itself aliases: its reference is 32x32) and
/// a plane with parallax (the march's layers).
pub fn scenes(layout: &ParamLayout) -> Result<Vec<BenchScene>, ParamError> {
    // A plane seen from (yaw, pitch, distance), with overall scale s_o.
    let plane = |yaw: f32, pitch: f32, distance: f32, so: f64| -> Result<Scene, ParamError> {
        let mut scene = Scene::new(MeshKind::Plane);
        scene.camera = OrbitCamera {
            yaw,
            pitch,
            distance,
            ..Default::default()
        };
        scene.set_param(layout, "so", &ParamValue::Number(so))?;
        Ok(scene)
    };
    let bench = |name, description, scene| BenchScene {
        name,
        description,
        scene,
        reference: reference_setting(),
        extra: Vec::new(),
    };
    let default_yaw = OrbitCamera::default().yaw;
    Ok(vec![
        bench(
            "dense",
            "plane, s_o = 400 (127 weave periods across), seen from 4.5 units, yaw 20",
            plane(20.0, 40.0, 4.5, 400.0)?,
        ),
        bench(
            "dense-45",
            "the dense scene turned 45 degrees against the weave (yaw 45)",
            plane(45.0, 40.0, 4.5, 400.0)?,
        ),
        bench(
            "grazing",
            "plane, s_o = 80, camera 6 degrees above the surface, yaw 20",
            plane(20.0, 6.0, 2.2, 80.0)?,
        ),
        bench(
            "grazing-45",
            "the grazing scene turned 45 degrees against the weave (yaw 45)",
            plane(45.0, 6.0, 2.2, 80.0)?,
        ),
        bench(
            "fill",
            "plane filling the picture from above, s_o = 120: every pixel shaded",
            plane(default_yaw, 89.0, 0.9, 120.0)?,
        ),
        bench(
            "sphere",
            "sphere, default weave (s_o = 40)",
            Scene::new(MeshKind::Sphere),
        ),
        specular(layout)?,
        parallax(layout)?,
    ])
}

/// Parallax on the default weave seen 60 degrees from the normal, its relief five times the
/// default depth, where the march's layers show: the common settings march 12 layers, the
/// extra ones 4, 24 and 64 (band-limited). The reference is 16x16 supersampling marching 64
/// layers, so these errors are of the picture against the finest march; where the shift
/// itself lands against an f64 ray march is `tests/suite/probe.rs`'s (docs/NUMERICS.md).
fn parallax(layout: &ParamLayout) -> Result<BenchScene, ParamError> {
    let mut scene = Scene::new(MeshKind::Plane);
    scene.camera = OrbitCamera {
        yaw: 20.0,
        pitch: 30.0,
        distance: 2.2,
        ..Default::default()
    };
    scene.set_param(layout, "parallax_depth", &ParamValue::Number(0.1))?;
    scene.set_effect(layout, "parallax", &ParamValue::Bool(true))?;
    let steps = |count: &'static str| {
        Setting::new(
            &format!("analytic/bandlimit/parallax{count}"),
            &[
                ("aa_mode", "bandlimit"),
                ("normal_mode", "analytic"),
                ("phase_mode", "reduced"),
                ("parallax_steps", count),
            ],
        )
    };
    let mut reference = reference_setting();
    reference.values.push(("parallax_steps", "64"));
    Ok(BenchScene {
        name: "parallax",
        description: "plane, default weave, parallax depth 0.1 (5x the default), seen 60 degrees \
                      from the normal from 2.2 units; the reference is 16x16 supersampling \
                      marching 64 layers",
        scene,
        reference,
        extra: vec![steps("4"), steps("24"), steps("64")],
    })
}

/// The glinting plane: a fine, nearly flat weave (s_o = 300, bump 0.002: slopes up to about
/// 0.2, where the lobe is 0.06 wide) seen from 2.2 units and lit from the mirror direction,
/// shininess 256 and specular 1, so that the highlight a pixel holds comes from the few
/// normals of its threads that face the half vector.
fn specular(layout: &ParamLayout) -> Result<BenchScene, ParamError> {
    let mut scene = Scene::new(MeshKind::Plane);
    scene.camera = OrbitCamera {
        yaw: 20.0,
        pitch: 40.0,
        distance: 2.2,
        ..Default::default()
    };
    scene.light = Light {
        azimuth: 200.0,
        elevation: 40.0,
        intensity: 1.0,
    };
    for (name, value) in [
        ("so", 300.0),
        ("bump", 0.002),
        ("shininess", 256.0),
        ("specular", 1.0),
    ] {
        scene.set_param(layout, name, &ParamValue::Number(value))?;
    }
    let mut reference = supersample("32x32");
    reference.name = "reference".into();
    Ok(BenchScene {
        name: "specular",
        description: "plane, s_o = 300, bump 0.002, seen from 2.2 units, lit from the mirror \
                      direction, shininess 256, specular 1; the reference is 32x32 supersampling",
        scene,
        reference,
        extra: vec![supersample("16x16")],
    })
}
