//! `punos probe`: the shader's weave function on the GPU at points from a CSV file, or its
//! filters (and a quadrature of it) over footprints.

use super::{gpu_with, load_shader, ParamArgs, ShaderArg};
use anyhow::{Context, Result};
use punos::gpu::{FootprintFilter, PatternFootprint};
use punos::mesh::MeshKind;
use punos::scene::Scene;
use std::path::Path;

/// What `--filter` names: how the pattern is taken over each footprint.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FilterArg {
    /// The plain weave's analytic filter (`aa_mode = bandlimit`).
    Bandlimit,
    /// The general filter (`aa_mode = prefilter`), over the scene's bake of the pattern.
    Prefilter,
    /// A quadrature of the pattern itself over the footprint: the truth.
    Quadrature,
}

pub fn run(
    points_path: &Path,
    out: &Path,
    filter: Option<FilterArg>,
    shader_arg: &ShaderArg,
    params: &ParamArgs,
) -> Result<()> {
    let shader = load_shader(shader_arg)?;
    let mut scene = Scene::new(MeshKind::Plane);
    params.apply(&shader, &mut scene)?;
    let file = std::fs::File::open(points_path)
        .with_context(|| format!("reading {}", points_path.display()))?;
    let name = points_path.display().to_string();
    let k = punos::phase::Repeat::of(&shader, &scene.params).frequency_f64();
    // Probed first, written after: a refusal leaves no file behind.
    let (header, records): (Vec<&str>, Vec<Vec<f32>>) = match filter {
        None => {
            let points = punos::points::read_points(file, &name, k)?;
            let (_gpu, mut renderer) = gpu_with(&shader)?;
            let samples = renderer.probe(&scene, &points)?;
            let records = points
                .iter()
                .zip(&samples)
                .map(|(p, s)| vec![p[0], p[1], s.height, s.dhdx, s.dhdy])
                .collect();
            (vec!["x", "y", "height", "dhdx", "dhdy"], records)
        }
        Some(filter) => {
            let rows = punos::points::read_footprints(file, &name, k)?;
            let footprints: Vec<PatternFootprint> = rows
                .iter()
                .map(|r| PatternFootprint {
                    point: [r[0], r[1]],
                    dx: [r[2], r[3]],
                    dy: [r[4], r[5]],
                })
                .collect();
            let filter = match filter {
                FilterArg::Bandlimit => FootprintFilter::Bandlimit,
                FilterArg::Prefilter => FootprintFilter::Prefilter,
                FilterArg::Quadrature => FootprintFilter::Quadrature,
            };
            let (_gpu, mut renderer) = gpu_with(&shader)?;
            let samples = renderer.probe_filtered(&scene, filter, &footprints)?;
            let header = punos::points::FOOTPRINT_COLUMNS
                .into_iter()
                .chain([
                    "height", "dhdx", "dhdy", "warp", "cov_xx", "cov_xy", "cov_yy",
                ])
                .collect();
            let records = rows
                .iter()
                .zip(&samples)
                .map(|(r, s)| {
                    let [xx, xy, yy] = s.covariance;
                    let values = [s.height, s.gradient[0], s.gradient[1], s.warp, xx, xy, yy];
                    r.iter().chain(&values).copied().collect()
                })
                .collect();
            (header, records)
        }
    };
    // Refused rows aside, every value is finite; one that is not is a fault of punos, said
    // here rather than written as NaN.
    if let Some(row) = records
        .iter()
        .position(|r| r.iter().any(|v| !v.is_finite()))
    {
        anyhow::bail!(
            "{name}: row {} of the input: the probe gave a non-finite value ({:?}); nothing written",
            row + 1,
            records[row]
        );
    }
    let mut writer =
        csv::Writer::from_path(out).with_context(|| format!("writing {}", out.display()))?;
    writer.write_record(&header)?;
    for record in &records {
        writer.write_record(record.iter().map(|v| v.to_string()))?;
    }
    writer.flush()?;
    println!("probed {} points into {}", records.len(), out.display());
    Ok(())
}
