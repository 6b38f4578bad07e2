//! Phase precision on the GPU: the phase of `a` that the shader's sin actually sees, naive
//! f32 against reduced, compared with f64.
//!
//! With r = 0 and y = 0 the probe returns h = (sin a' + 1) / 2 and dh/dx = cos a' s_o / 2
//! (s_a = 1), so a' = atan2(2h - 1, 2 (dh/dx) / s_o) is the phase the GPU evaluated, sin's own
//! argument reduction included. The probe's fourth channel gives the phase in cycles before
//! sin; the f32 mirror `phase::cycles_reduced` runs the same reduction on the CPU. The
//! truth is `phase::reference_cycles`, in double-double.
//!
//! [`measure_range_ends`] takes the reduced phase to every corner of the documented ranges
//! (s_o, s_a, the offset) out to the largest accepted x, against `phase::phase_bound`.

use crate::gpu::{RenderError, Renderer};
use crate::mesh::MeshKind;
use crate::phase::{self, Repeat};
use crate::scene::Scene;
use crate::shader::{ParamError, ParamValue};
use crate::weave::{self, WeaveParams};
use rand::{Rng, SeedableRng};

/// Overall scale used for the measurement (radians per pattern unit).
pub const SO: f64 = 40.0;

/// Phase errors in cycles at one magnitude of |a|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseRow {
    /// |a| is drawn from [magnitude / 2, magnitude] radians.
    pub magnitude: f64,
    pub samples: usize,
    /// Effective phase (from the sin and cos the GPU returned), naive mode: max, RMS.
    pub naive_max: f64,
    pub naive_rms: f64,
    /// The same for the reduced mode.
    pub reduced_max: f64,
    pub reduced_rms: f64,
    /// The reduced phase in cycles as the GPU computed it (before sin): max error.
    pub reduced_cycles_max: f64,
    /// The f32 mirror of the reduction on the CPU: max error.
    pub mirror_max: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum PhaseError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Param(#[from] ParamError),
}

struct Stats {
    max: f64,
    sum2: f64,
}

impl Stats {
    fn new() -> Self {
        Stats {
            max: 0.0,
            sum2: 0.0,
        }
    }
    fn add(&mut self, e: f64) {
        self.max = self.max.max(e);
        self.sum2 += e * e;
    }
    fn rms(&self, n: usize) -> f64 {
        (self.sum2 / n as f64).sqrt()
    }
}

/// Measures `samples` random points per magnitude, for each of `magnitudes` (radians).
pub fn measure(
    renderer: &mut Renderer,
    magnitudes: &[f64],
    samples: usize,
) -> Result<Vec<PhaseRow>, PhaseError> {
    let layout = renderer.layout()?;
    let mut reduced = Scene::new(MeshKind::Plane);
    for (name, v) in [("so", SO), ("sa", 1.0), ("r", 0.0)] {
        reduced.set_param(&layout, name, &ParamValue::Number(v))?;
    }
    reduced.set_param(&layout, "phase_mode", &ParamValue::Text("reduced".into()))?;
    let mut naive = reduced.clone();
    naive.set_param(&layout, "phase_mode", &ParamValue::Text("naive".into()))?;
    let shader = renderer
        .shader()
        .ok_or(crate::gpu::RenderError::NoShader)?
        .clone();
    let k_exact = Repeat::of(&shader, &reduced.params).frequency[0];
    let p = WeaveParams::of(&reduced.params, &layout);
    let pieces = phase::cycle_pieces(k_exact);

    let mut rows = Vec::new();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x9e37);
    for &m in magnitudes {
        let points: Vec<[f32; 2]> = (0..samples)
            .map(|_| {
                let a = rng.random_range(0.5 * m..=m) * if rng.random() { 1.0 } else { -1.0 };
                [(a / p.da_dx()) as f32, 0.0]
            })
            .collect();
        let got_naive = renderer.probe(&naive, &points)?;
        let got_reduced = renderer.probe(&reduced, &points)?;
        let (mut n, mut r, mut rc, mut mirror) =
            (Stats::new(), Stats::new(), Stats::new(), Stats::new());
        for (i, pt) in points.iter().enumerate() {
            // The truth for the exact f32 input the GPU received.
            let exact = phase::reference_cycles(pt[0] as f64, 0.0, k_exact).1;
            let effective = |s: &crate::gpu::ProbeSample| {
                let sin = 2.0 * s.height as f64 - 1.0;
                let cos = 2.0 * s.dhdx as f64 / p.da_dx();
                sin.atan2(cos) / std::f64::consts::TAU
            };
            n.add(weave::cycle_distance(effective(&got_naive[i]), exact));
            r.add(weave::cycle_distance(effective(&got_reduced[i]), exact));
            rc.add(weave::cycle_distance(got_reduced[i].phase as f64, exact));
            mirror.add(weave::cycle_distance(
                phase::cycles_reduced(pt[0], pieces) as f64,
                exact,
            ));
        }
        rows.push(PhaseRow {
            magnitude: m,
            samples,
            naive_max: n.max,
            naive_rms: n.rms(samples),
            reduced_max: r.max,
            reduced_rms: r.rms(samples),
            reduced_cycles_max: rc.max,
            mirror_max: mirror.max,
        });
    }
    Ok(rows)
}

/// The rows as a markdown table.
pub fn markdown(adapter: &str, rows: &[PhaseRow]) -> String {
    let mut md = format!(
        "Adapter: {adapter}\n\nPhase error of `a` in cycles against double-double, s_o = {SO}, s_a = 1; \
         effective = the phase implied by the sin and cos the GPU returned.\n\n\
         | abs(a) (rad) | samples | naive max | naive RMS | reduced max | reduced RMS | reduced before sin, max | CPU f32 mirror, max |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        md += &format!(
            "| {:.0e} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
            r.magnitude,
            r.samples,
            r.naive_max,
            r.naive_rms,
            r.reduced_max,
            r.reduced_rms,
            r.reduced_cycles_max,
            r.mirror_max
        );
    }
    md
}

/// The reduced phase at one corner of the documented ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeEndRow {
    pub so: f64,
    pub sa: f64,
    pub offset: f64,
    pub samples: usize,
    /// The largest |x k| among the points (cycles): the accepted limit.
    pub max_cycles: f64,
    /// The GPU's phase before sin, max error in cycles.
    pub gpu_max: f64,
    /// The f32 mirror, max error in cycles.
    pub mirror_max: f64,
    /// The largest error / `phase::phase_bound(|x k|)` over the GPU's points.
    pub gpu_bound_ratio: f64,
    /// The bound at the limit.
    pub bound_at_limit: f64,
}

/// `samples` points per corner (s_o 1e-3 and 1e5, s_a 1e-3 and 1e3, offset -1e5, 0 and 1e5),
/// |x| log-uniform over nine decades up to the largest accepted value, which is included.
pub fn measure_range_ends(
    renderer: &mut Renderer,
    samples: usize,
) -> Result<Vec<RangeEndRow>, PhaseError> {
    let layout = renderer.layout()?;
    let shader = renderer
        .shader()
        .ok_or(crate::gpu::RenderError::NoShader)?
        .clone();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x5eed);
    let mut rows = Vec::new();
    for so in [1e-3, 1e5] {
        for sa in [1e-3, 1e3] {
            for offset in [-1e5, 0.0, 1e5] {
                let mut scene = Scene::new(MeshKind::Plane);
                for (name, v) in [("so", so), ("sa", sa), ("offset_x", offset)] {
                    scene.set_param(&layout, name, &ParamValue::Number(v))?;
                }
                let offset = layout.float(&scene.params, "offset_x").unwrap_or(0.0) as f64;
                let k = Repeat::of(&shader, &scene.params).frequency[0];
                let mut limit = (phase::MAX_PHASE_CYCLES / k.to_f64()) as f32;
                while phase::check_phase_reach("x", limit, k.to_f64()).is_err() {
                    limit = limit.next_down();
                }
                let mut points = vec![[limit, 0.0], [-limit, 0.0]];
                points.extend((2..samples.max(2)).map(|_| {
                    let sign = if rng.random() { 1.0 } else { -1.0 };
                    let x = limit as f64 * 1e-9f64.powf(rng.random::<f64>());
                    [x as f32 * sign, 0.0]
                }));
                let got = renderer.probe(&scene, &points)?;
                let (pieces, reduced) = (phase::cycle_pieces(k), phase::reduce_offset(offset, k));
                let (mut gpu, mut mirror, mut ratio) = (0.0f64, 0.0f64, 0.0f64);
                for (pt, s) in points.iter().zip(&got) {
                    let want = phase::reference_cycles(pt[0] as f64, offset, k).1;
                    let e = weave::cycle_distance(s.phase as f64, want);
                    gpu = gpu.max(e);
                    ratio = ratio.max(e / phase::phase_bound(pt[0] as f64 * k.to_f64()));
                    let m = phase::pattern_cycles(pt[0], pieces, reduced).1;
                    mirror = mirror.max(weave::cycle_distance(m as f64, want));
                }
                let max_cycles = limit as f64 * k.to_f64();
                rows.push(RangeEndRow {
                    so,
                    sa,
                    offset,
                    samples: points.len(),
                    max_cycles,
                    gpu_max: gpu,
                    mirror_max: mirror,
                    gpu_bound_ratio: ratio,
                    bound_at_limit: phase::phase_bound(max_cycles),
                });
            }
        }
    }
    Ok(rows)
}

/// The range-end rows as a markdown table.
pub fn range_ends_markdown(rows: &[RangeEndRow]) -> String {
    let mut md = String::from(
        "Reduced phase of `a` at the ends of the ranges, x up to the largest accepted \
         (|x k| <= 2^27 cycles), in cycles against double-double; bound = \
         (9 + 2^-10) 2^-24 + (1 + 2^-9) 2^-48 |x k|, 7.5 + 2^-10 for 9 + 2^-10 from \
         |x k| = 2^24 on.\n\n\
         | s_o | s_a | offset | samples | GPU max | CPU f32 mirror, max | GPU max / bound | bound at the limit |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        md += &format!(
            "| {:.0e} | {:.0e} | {:.0e} | {} | {:.2e} | {:.2e} | {:.2} | {:.2e} |\n",
            r.so,
            r.sa,
            r.offset,
            r.samples,
            r.gpu_max,
            r.mirror_max,
            r.gpu_bound_ratio,
            r.bound_at_limit
        );
    }
    md
}
