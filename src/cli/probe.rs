//! `punos probe`: the shader's weave function on the GPU at points from a CSV file.

use super::{gpu_with, load_shader, ParamArgs, ShaderArg};
use anyhow::{Context, Result};
use punos::mesh::MeshKind;
use punos::scene::Scene;
use std::path::Path;

pub fn run(
    points_path: &Path,
    out: &Path,
    shader_arg: &ShaderArg,
    params: &ParamArgs,
) -> Result<()> {
    let shader = load_shader(shader_arg)?;
    let mut scene = Scene::new(MeshKind::Plane);
    params.apply(&shader, &mut scene)?;
    let file = std::fs::File::open(points_path)
        .with_context(|| format!("reading {}", points_path.display()))?;
    let k = punos::phase::Repeat::of(&shader, &scene.params).frequency_f64();
    let points = punos::points::read_points(file, &points_path.display().to_string(), k)?;
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    let samples = renderer.probe(&scene, &points)?;
    let mut writer =
        csv::Writer::from_path(out).with_context(|| format!("writing {}", out.display()))?;
    writer.write_record(["x", "y", "height", "dhdx", "dhdy"])?;
    for (p, s) in points.iter().zip(&samples) {
        writer.write_record([p[0], p[1], s.height, s.dhdx, s.dhdy].map(|v| v.to_string()))?;
    }
    writer.flush()?;
    println!("probed {} points into {}", points.len(), out.display());
    Ok(())
}
