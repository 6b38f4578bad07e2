//! The shader's own weave function, filters and parallax, run on the GPU through the probes,
//! against the f64 twin, a GPU quadrature and an f64 ray march.

use crate::common;
use std::f64::consts::TAU;

use punos::gpu::{FilteredSample, FootprintFilter, PatternFootprint};
use punos::mesh::MeshKind;
use punos::phase;
use punos::scene::Scene;
use punos::shader::ParamValue;
use punos::weave::{self, WeaveParams};
use rand::{Rng, SeedableRng};

/// The weave file's own parameters at its defaults, for the f64 twin.
fn default_weave() -> WeaveParams {
    let scene = scene_with(&[]);
    WeaveParams::of(&scene.params, &common::shared().shader.layout)
}

fn scene_with(values: &[(&str, f64)]) -> Scene {
    let layout = &common::shared().shader.layout;
    let mut scene = Scene::new(MeshKind::Plane);
    for (name, v) in values {
        scene
            .set_param(layout, name, &ParamValue::Number(*v))
            .unwrap();
    }
    scene
}

struct Errors {
    height: f64,
    gradient: f64,
    worst: String,
}

/// Worst height error and worst gradient error relative to (s_o/s_a)/(2+r), over points
/// away from the floor jump (|sin e| >= 1e-3).
fn compare(scene: &Scene, points: &[[f32; 2]]) -> Errors {
    let p: WeaveParams = WeaveParams::of(&scene.params, &common::shared().shader.layout);
    let got = common::renderer().probe(scene, points).unwrap();
    let scale = p.da_dx() / (2.0 + p.r);
    let mut e = Errors {
        height: 0.0,
        gradient: 0.0,
        worst: String::new(),
    };
    let mut checked = 0;
    for (pt, s) in points.iter().zip(&got) {
        let (x, y) = (pt[0] as f64, pt[1] as f64);
        if (y * p.de_dy()).sin().abs() < 1e-3 {
            continue;
        }
        checked += 1;
        let want = weave::weave_sample(x, y, &p);
        let dh = (s.height as f64 - want[0]).abs();
        let dg = ((s.dhdx as f64 - want[1]).abs()).max((s.dhdy as f64 - want[2]).abs()) / scale;
        if dh > e.height || dg > e.gradient {
            e.worst = format!("at ({x}, {y}): gpu {s:?}, twin {want:?}");
        }
        e.height = e.height.max(dh);
        e.gradient = e.gradient.max(dg);
    }
    assert!(checked > points.len() / 2, "too few points checked");
    e
}

/// Random points whose phase a = x s_o / s_a reaches `max_phase` radians.
fn random_points(max_phase: f64, p: &WeaveParams, n: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let (xmax, ymax) = (max_phase / p.da_dx(), max_phase / p.de_dy());
    (0..n)
        .map(|_| {
            [
                rng.random_range(-xmax..xmax) as f32,
                rng.random_range(-ymax..ymax) as f32,
            ]
        })
        .collect()
}

#[test]
fn probe_matches_the_twin_up_to_1e5_radians() {
    for (so, sa, se, r) in [
        (40.0, 1.0, 1.0, 1.0),
        (3.0, 0.7, 1.9, 0.0),
        (1000.0, 2.0, 0.5, 4.0),
    ] {
        let scene = scene_with(&[("so", so), ("sa", sa), ("se", se), ("r", r)]);
        let p = WeaveParams::of(&scene.params, &common::shared().shader.layout);
        for max_phase in [10.0, 1e3, 1e4, 1e5] {
            let e = compare(
                &scene,
                &random_points(max_phase, &p, 4096, max_phase as u64),
            );
            eprintln!("so={so} sa={sa} se={se} r={r} |phase|<={max_phase:e}: height {:.2e} gradient {:.2e}", e.height, e.gradient);
            assert!(e.height <= 1e-4, "height error {} {}", e.height, e.worst);
            assert!(
                e.gradient <= 1e-3,
                "gradient error {} {}",
                e.gradient,
                e.worst
            );
        }
    }
}

#[test]
fn probe_matches_the_twin_at_hard_points() {
    let scene = scene_with(&[("so", 40.0), ("r", 1.0)]);
    let p = WeaveParams::of(&scene.params, &common::shared().shader.layout);
    let quarter = std::f64::consts::FRAC_PI_2;
    let mut points = Vec::new();
    for k in -50i32..50 {
        // Peaks and troughs of the warp sine, zero crossings, and rows of e next to the jump.
        let xs = [k as f64 * quarter, k as f64 * quarter + 1e-4].map(|a| a / p.da_dx());
        let ys = [
            quarter + k as f64 * std::f64::consts::PI,
            0.002 + k as f64 * std::f64::consts::PI,
        ]
        .map(|e| e / p.de_dy());
        for x in xs {
            for y in ys {
                points.push([x as f32, y as f32]);
            }
        }
    }
    // Big coordinates: exactly representable values far from the origin.
    for x in [1e3f32, 2048.0, 4096.5, -3000.25] {
        points.push([x / 40.0 * 100.0, 0.3]);
    }
    let e = compare(&scene, &points);
    assert!(e.height <= 1e-4, "{}", e.worst);
    assert!(e.gradient <= 1e-3, "{}", e.worst);
}

#[test]
fn naive_phase_fails_where_the_reduction_holds() {
    // The floor of the core issue: naive f32 sin(x s_o / s_a) loses the phase from ~1e4 rad.
    let layout = &common::shared().shader.layout;
    let mut scene = scene_with(&[("so", 40.0)]);
    let p = WeaveParams::of(&scene.params, layout);
    let points = random_points(1e5, &p, 4096, 7);
    let reduced = compare(&scene, &points);
    scene
        .set_param(layout, "phase_mode", &ParamValue::Text("naive".into()))
        .unwrap();
    let naive = compare(&scene, &points);
    eprintln!(
        "1e5 rad: reduced height error {:.2e}, naive {:.2e}",
        reduced.height, naive.height
    );
    assert!(naive.height > 1e-3, "naive {}", naive.height);
    assert!(reduced.height < naive.height / 10.0);
}

#[test]
fn gpu_reduction_matches_its_f32_mirror() {
    // The WGSL cycles_split and its Rust mirror run the same f32 algorithm; the heights
    // they imply agree to float rounding of sin.
    let scene = scene_with(&[("so", 40.0), ("r", 0.0)]);
    let p = WeaveParams::of(&scene.params, &common::shared().shader.layout);
    let [kx, ky] = p.cycles_per_unit().map(phase::cycle_pieces);
    let pieces = kx;
    let points = random_points(1e6, &p, 2048, 11);
    let got = common::renderer().probe(&scene, &points).unwrap();
    for (pt, s) in points.iter().zip(&got) {
        let te = phase::cycles_reduced(pt[1], ky) as f64;
        let sin_e = (te * std::f64::consts::TAU).sin();
        if sin_e.abs() < 1e-3 {
            continue;
        }
        let ta = phase::cycles_reduced(pt[0], pieces) as f64 + 0.5 * weave::box_wave(sin_e);
        let want = ((ta * std::f64::consts::TAU).sin() + 1.0) / 2.0;
        assert!(
            (s.height as f64 - want).abs() < 2e-6,
            "{pt:?}: {} vs {want}",
            s.height
        );
    }
}

/// Coordinates out to the largest a probe point may have at frequency k (the reduction's
/// limit, `phase::MAX_PHASE_CYCLES`), both signs, over every magnitude.
fn coordinates_to_the_limit(k: f64, n: usize) -> Vec<f32> {
    let mut max = (phase::MAX_PHASE_CYCLES / k) as f32;
    while phase::check_phase_reach("x", max, k).is_err() {
        max = max.next_down();
    }
    let mut rng = rand::rngs::StdRng::seed_from_u64(k.to_bits());
    let mut xs = vec![max, -max, max.next_down(), 0.5 * max];
    xs.extend((0..n).map(|_| {
        let sign = if rng.random() { 1.0 } else { -1.0 };
        (max as f64 * 1e-9f64.powf(rng.random::<f64>())) as f32 * sign
    }));
    xs
}

#[test]
fn probe_phase_keeps_its_bound_at_the_range_ends() {
    // Every corner of s_o, s_a, s_e and the offsets, against the double-double reference
    // (not the f64 twin, whose frequency alone is off by 1e-16 x 1.6e12 cycles here).
    let layout = &common::shared().shader.layout;
    let mut report = Vec::new();
    for so in [1e-3, 1e5] {
        for spacing in [1e-3, 1e3] {
            for offset in [-1e5, 0.0, 1e5] {
                // x: the phase of a, before sin, from the probe's fourth channel.
                let mut scene = scene_with(&[("so", so), ("sa", spacing), ("se", spacing)]);
                scene
                    .set_param(layout, "offset_x", &ParamValue::Number(offset))
                    .unwrap();
                let p = WeaveParams::of(&scene.params, layout);
                let [kx, ky] = p.cycles_per_unit();
                let xs = coordinates_to_the_limit(kx.to_f64(), 2000);
                let points: Vec<[f32; 2]> = xs.iter().map(|&x| [x, 0.3]).collect();
                let got = common::renderer().probe(&scene, &points).unwrap();
                let (mut worst_x, mut ratio) = (0.0f64, 0.0f64);
                for (pt, s) in points.iter().zip(&got) {
                    let want = phase::reference_cycles(pt[0] as f64, offset, kx).1;
                    let e = weave::cycle_distance(s.phase as f64, want);
                    let bound = phase::phase_bound(pt[0] as f64 * kx.to_f64());
                    assert!(
                        e <= bound,
                        "so={so} s_a={spacing} offset {offset} x={}: {e:e} > {bound:e}",
                        pt[0]
                    );
                    worst_x = worst_x.max(e);
                    ratio = ratio.max(e / bound);
                }

                // y: with x = 0 and no x offset, the height is (|sin e| + 1) / 3 and dh/dy
                // is sign(sin e) cos e k_y 2 pi / 3 (r = 1), which give e modulo half a
                // cycle, through the GPU's sin and cos (2e-7 cycles more allowed for them).
                let mut scene = scene_with(&[("so", so), ("sa", spacing), ("se", spacing)]);
                scene
                    .set_param(layout, "offset_y", &ParamValue::Number(offset))
                    .unwrap();
                let ys = coordinates_to_the_limit(ky.to_f64(), 2000);
                let points: Vec<[f32; 2]> = ys.iter().map(|&y| [0.0, y]).collect();
                let got = common::renderer().probe(&scene, &points).unwrap();
                let mut worst_y = 0.0f64;
                for (pt, s) in points.iter().zip(&got) {
                    let abs_sin = 3.0 * s.height as f64 - 1.0;
                    let signed_cos = 3.0 * s.dhdy as f64 / (std::f64::consts::TAU * ky.to_f64());
                    let half = abs_sin.atan2(signed_cos) / std::f64::consts::TAU;
                    let want = phase::reference_cycles(pt[1] as f64, offset, ky).1;
                    let e = 0.5 * weave::cycle_distance(2.0 * half, 2.0 * want);
                    let bound = phase::phase_bound(pt[1] as f64 * ky.to_f64()) + 2e-7;
                    assert!(
                        e <= bound,
                        "so={so} s_e={spacing} offset {offset} y={}: {e:e} > {bound:e} ({s:?})",
                        pt[1]
                    );
                    worst_y = worst_y.max(e);
                }
                report.push(format!(
                    "so={so:e} s_a=s_e={spacing:e} offset={offset:e}: x {worst_x:.2e} ({:.2} of the bound), y (after sin) {worst_y:.2e}",
                    ratio
                ));
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn probe_refuses_points_beyond_the_phase_precision() {
    let scene = scene_with(&[("so", 1e5), ("sa", 1e-3)]);
    let k = WeaveParams::of(&scene.params, &common::shared().shader.layout).cycles_per_unit()[0]
        .to_f64();
    let limit = (phase::MAX_PHASE_CYCLES / k) as f32;
    let e = common::renderer()
        .probe(&scene, &[[0.0, 0.0], [2.0 * limit, 0.0]])
        .unwrap_err();
    assert!(e.to_string().contains("probe point 1: x = "), "{e}");
    let e = common::renderer()
        .probe(&scene, &[[3e38, 0.0]])
        .unwrap_err();
    assert!(e.to_string().contains("2^27"), "{e}");
}

/// A footprint the filters are held to, in repeats of the pattern, with each filter's bounds
/// on its errors against the GPU quadrature (height; gradient as a fraction of the gradient's
/// RMS over a repeat; covariance as a fraction of that squared), about 1.5x the worst
/// measured over the shipped weaves (bandlimit: the plain weave; at least twice the
/// quadrature's own error).
struct FilterFootprint {
    name: &'static str,
    along: f64,
    across: f64,
    degrees: f64,
    prefilter: [f64; 3],
    bandlimit: [f64; 3],
}

/// From nearly resolved to a few repeats, square, long and turned. A square turned 45
/// degrees has the covariance of an upright one: taps laid on the covariance's axes (as the
/// general filter's were) cover the upright square, off by 0.12 in height and 0.35 of the
/// gradient there; laid on the footprint's edges, by 0.014 and 0.064. At 1.3 repeats the
/// general filter's 2 x 2 cells (`PREFILTER_POOLED_CELL`) put the plain weave's worst
/// gradient at 0.22 of its RMS, where one tap had 0.12: one coarse tap returns about none of
/// the box's residual harmonic, the cells most of it, off where the mip level's texels (a
/// quarter repeat) lie against them. Over a picture the cells are nearer the truth (on
/// `dense` of `bench accuracy`, RMSE 0.0053 -> 0.0047 against 16x16 supersampling).
#[rustfmt::skip]
const FILTER_FOOTPRINTS: [FilterFootprint; 8] = [
    FilterFootprint { name: "0.05 square", along: 0.05, across: 0.05, degrees: 0.0, prefilter: [5e-3, 5e-2, 5.5e-2], bandlimit: [1e-4, 2e-4, 1e-4] },
    FilterFootprint { name: "0.15 x 0.05 turned 20", along: 0.15, across: 0.05, degrees: 20.0, prefilter: [3.5e-3, 3.5e-2, 5e-2], bandlimit: [7e-3, 5e-2, 4e-2] },
    FilterFootprint { name: "0.3 square turned 45", along: 0.3, across: 0.3, degrees: 45.0, prefilter: [2.1e-2, 0.1, 5.5e-2], bandlimit: [1.5e-3, 2.5e-3, 3e-3] },
    FilterFootprint { name: "0.6 x 0.15 turned 20", along: 0.6, across: 0.15, degrees: 20.0, prefilter: [6.5e-3, 4.5e-2, 7e-2], bandlimit: [2.5e-3, 1e-2, 1e-2] },
    FilterFootprint { name: "1 x 0.17 turned 20", along: 1.0, across: 0.17, degrees: 20.0, prefilter: [2.3e-2, 0.1, 0.1], bandlimit: [1.5e-3, 2.5e-3, 2e-3] },
    FilterFootprint { name: "1.3 square", along: 1.3, across: 1.3, degrees: 0.0, prefilter: [3e-2, 0.33, 9e-2], bandlimit: [1e-3, 2.5e-3, 1e-3] },
    FilterFootprint { name: "2.5 x 0.6 turned 30", along: 2.5, across: 0.6, degrees: 30.0, prefilter: [1.7e-2, 0.11, 7.5e-2], bandlimit: [1e-3, 2.5e-3, 1e-3] },
    FilterFootprint { name: "3 square turned 10", along: 3.0, across: 3.0, degrees: 10.0, prefilter: [4e-3, 2.7e-2, 1.5e-2], bandlimit: [1e-3, 2.5e-3, 1e-3] },
];

/// `FILTER_FOOTPRINTS` at eight points spread over a repeat (a golden-ratio lattice) in
/// pattern units, for a pattern of `frequency` repeats per unit.
fn filter_footprints(frequency: [f64; 2]) -> Vec<(&'static str, PatternFootprint)> {
    let mut out = Vec::new();
    for f in &FILTER_FOOTPRINTS {
        let (name, along, across) = (f.name, f.along, f.across);
        let (s, c) = f.degrees.to_radians().sin_cos();
        let dx = [c * along / frequency[0], s * along / frequency[1]];
        let dy = [-s * across / frequency[0], c * across / frequency[1]];
        for i in 0..8 {
            let u = [(i as f64 + 0.5) / 8.0, (i as f64 * 0.618_034 + 0.3).fract()];
            out.push((
                name,
                PatternFootprint {
                    point: [(u[0] / frequency[0]) as f32, (u[1] / frequency[1]) as f32],
                    dx: dx.map(|v| v as f32),
                    dy: dy.map(|v| v as f32),
                },
            ));
        }
    }
    out
}

/// Per footprint, the worst errors of `got` against `truth`: height, gradient and covariance,
/// the last two as fractions of `scale` (the gradient's RMS over a repeat) and its square.
fn filter_errors(
    footprints: &[(&'static str, PatternFootprint)],
    got: &[FilteredSample],
    truth: &[FilteredSample],
    scale: f64,
) -> Vec<(&'static str, [f64; 3])> {
    let mut out: Vec<(&'static str, [f64; 3])> = Vec::new();
    for (((name, _), g), t) in footprints.iter().zip(got).zip(truth) {
        let e = [
            (g.height - t.height).abs() as f64,
            (0..2)
                .map(|k| (g.gradient[k] - t.gradient[k]) as f64)
                .map(|d| d * d)
                .sum::<f64>()
                .sqrt()
                / scale,
            (0..3)
                .map(|k| ((g.covariance[k] - t.covariance[k]) as f64).abs())
                .fold(0.0, f64::max)
                / (scale * scale),
        ];
        match out.last_mut() {
            Some((n, worst)) if n == name => {
                for (w, e) in worst.iter_mut().zip(e) {
                    *w = w.max(e);
                }
            }
            _ => out.push((name, e)),
        }
    }
    out
}

/// The gradient's RMS over a repeat of the loaded pattern, by the GPU quadrature.
fn gradient_scale(r: &mut punos::gpu::Renderer, scene: &Scene, frequency: [f64; 2]) -> f64 {
    let whole = PatternFootprint {
        point: [0.0, 0.0],
        dx: [(1.0 / frequency[0]) as f32, 0.0],
        dy: [0.0, (1.0 / frequency[1]) as f32],
    };
    let s = r
        .probe_filtered(scene, FootprintFilter::Quadrature, &[whole])
        .unwrap()[0];
    let mean2 = s.gradient.iter().map(|g| (g * g) as f64).sum::<f64>();
    (mean2 + (s.covariance[0] + s.covariance[2]) as f64).sqrt()
}

/// The GPU quadrature of the weave file's pattern (`probe_quadrature`, a Fibonacci lattice of
/// 10,946 points) is itself held to the f64 brute force of the seed's formula
/// (`filter::brute_force`: Gauss-Legendre split at the jumps, written apart from the shader)
/// on every footprint of `FILTER_FOOTPRINTS`: within 1e-3 in height, 2.5e-3 of the gradient's
/// RMS, 1e-3 of its square in covariance (measured 4.1e-4, 1.2e-3, 2.8e-4; a 96 x 96 grid's
/// rows, lined up with the jumps, gave 1.6e-3, 2.5e-2, 4.1e-3).
#[test]
fn the_gpu_quadrature_is_the_footprint_average() {
    let scene = Scene::new(MeshKind::Plane);
    let shader = common::shared().shader.clone();
    let mut r = common::renderer();
    let frequency = phase::Repeat::of(&shader, &scene.params).frequency_f64();
    let footprints = filter_footprints(frequency);
    let gpu = r
        .probe_filtered(
            &scene,
            FootprintFilter::Quadrature,
            &footprints.iter().map(|f| f.1).collect::<Vec<_>>(),
        )
        .unwrap();
    let exact: Vec<FilteredSample> = footprints
        .iter()
        .map(|(_, f)| {
            let fp = weave::Footprint {
                dx: f.dx.map(f64::from),
                dy: f.dy.map(f64::from),
            };
            let m = super::filter::brute_force(f.point[0] as f64, f.point[1] as f64, &fp, 400);
            FilteredSample {
                height: m[0] as f32,
                gradient: [m[1] as f32, m[2] as f32],
                warp: 0.0,
                covariance: [
                    (m[3] - m[1] * m[1]) as f32,
                    (m[5] - m[1] * m[2]) as f32,
                    (m[4] - m[2] * m[2]) as f32,
                ],
            }
        })
        .collect();
    let scale = gradient_scale(&mut r, &scene, frequency);
    let errors = filter_errors(&footprints, &gpu, &exact, scale);
    for (name, e) in &errors {
        eprintln!(
            "quadrature {name:<24} height {:.1e} gradient {:.1e} covariance {:.1e}",
            e[0], e[1], e[2]
        );
    }
    for (name, e) in errors {
        assert!(
            e[0] <= 1e-3 && e[1] <= 2.5e-3 && e[2] <= 1e-3,
            "{name}: {e:?}"
        );
    }
}

/// Over a footprint of no area the quadrature is the pattern at its point: the point's
/// gradient and no spread, and its height within the quadrature's own 1e-3. Its moments are taken about the centre's gradient, so
/// the covariance is not the difference of two squares of the gradient (at a gradient of
/// about 40 a unit that difference had left variances of -0.03).
#[test]
fn the_gpu_quadrature_of_a_point_is_the_point() {
    let scene = Scene::new(MeshKind::Plane);
    let mut r = common::renderer();
    let points = [
        [0.1f32, 0.1],
        [0.0, 0.0],
        [0.37, -2.9],
        [1234.5, -77.25],
        [-0.021964615, 3.3],
    ];
    let footprints: Vec<PatternFootprint> = points
        .iter()
        .map(|&point| PatternFootprint {
            point,
            dx: [0.0; 2],
            dy: [0.0; 2],
        })
        .collect();
    let got = r
        .probe_filtered(&scene, FootprintFilter::Quadrature, &footprints)
        .unwrap();
    let at = r.probe(&scene, &points).unwrap();
    for ((p, q), s) in points.iter().zip(&got).zip(&at) {
        // The height is the sum of n equal terms over n, rounded at each term.
        assert!(
            (q.height - s.height).abs() <= 1e-3,
            "{p:?}: {} vs {}",
            q.height,
            s.height
        );
        assert_eq!(q.gradient, [s.dhdx, s.dhdy], "{p:?}");
        assert_eq!(q.covariance, [0.0; 3], "{p:?}: {q:?}");
    }
}

/// The GPU filters themselves, not their f64 twins: `probe_bandlimited` (the plain weave's
/// analytic filter) and `probe_prefiltered` (the general filter, for every shipped weave)
/// over `FILTER_FOOTPRINTS`, against the GPU quadrature of the weave file's own pattern.
#[test]
fn the_gpu_filters_hold_to_a_quadrature_of_the_pattern() {
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for pattern in punos::PATTERNS {
        let shader = punos::shader::compile(pattern.path, pattern.source).unwrap();
        let mut r = common::renderer();
        r.set_shader(&shader).unwrap();
        let scene = Scene::new(MeshKind::Plane);
        let frequency = phase::Repeat::of(&shader, &scene.params).frequency_f64();
        let footprints = filter_footprints(frequency);
        let fps: Vec<PatternFootprint> = footprints.iter().map(|f| f.1).collect();
        let truth = r
            .probe_filtered(&scene, FootprintFilter::Quadrature, &fps)
            .unwrap();
        let scale = gradient_scale(&mut r, &scene, frequency);
        let mut filters = vec![FootprintFilter::Prefilter];
        if pattern.name == "plain" {
            filters.push(FootprintFilter::Bandlimit);
        }
        for filter in filters {
            let got = r.probe_filtered(&scene, filter, &fps).unwrap();
            let errors = filter_errors(&footprints, &got, &truth, scale);
            for ((name, e), f) in errors.into_iter().zip(&FILTER_FOOTPRINTS) {
                let bound = match filter {
                    FootprintFilter::Bandlimit => f.bandlimit,
                    _ => f.prefilter,
                };
                let line = format!(
                    "{:<10} {filter:?} {name:<24} height {:.1e} gradient {:.1e} covariance {:.1e}",
                    pattern.name, e[0], e[1], e[2]
                );
                if e.iter().zip(bound).any(|(e, b)| e.is_nan() || *e > b) {
                    failures.push(format!("{line} (bound {bound:?})"));
                }
                lines.push(line);
            }
        }
        r.set_shader(&common::shared().shader).unwrap();
    }
    eprintln!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}

/// A parallax ray: the point it enters the surface at and the view direction (tangent
/// space, towards the eye).
type Ray = ([f32; 2], [f32; 3]);

/// Where each view ray through p first meets a height field sunk `depth` below the surface
/// (f64, apart from the shader): the first s in [0, 1] with 1 - h(p + s d) <= s, d the ray's
/// run over the whole depth, found by a march of `REFERENCE_STEPS` steps (over 300 a period
/// on the longest travel tested, 12 periods: no crown is stepped over) and bisection.
/// `heights` gives the height field at a batch of points: the seed's formula in f64, or the
/// loaded weave file's pattern on the GPU.
fn parallax_reference(
    rays: &[Ray],
    depth: f64,
    heights: &mut dyn FnMut(&[[f64; 2]]) -> Vec<f64>,
) -> Vec<[f64; 2]> {
    const REFERENCE_STEPS: usize = 4_000;
    let runs: Vec<([f64; 2], [f64; 2])> = rays
        .iter()
        .map(|(p, v)| {
            let (p, v) = (p.map(f64::from), v.map(f64::from));
            (p, [-v[0] / v[2] * depth, -v[1] / v[2] * depth])
        })
        .collect();
    let at = |ray: usize, s: f64| {
        let (p, d) = runs[ray];
        [p[0] + s * d[0], p[1] + s * d[1]]
    };
    // Each ray's bracket [lo, hi] of the depth where it meets the field, None where it never
    // does within the travel (it stops at its end). The march goes in chunks of steps, each
    // for the rays not yet bracketed, so a ray stops at its hit.
    const CHUNK: usize = 250;
    let mut brackets: Vec<Option<(f64, f64)>> = vec![None; rays.len()];
    let mut start = 0;
    while start <= REFERENCE_STEPS {
        let end = (start + CHUNK).min(REFERENCE_STEPS + 1);
        let open: Vec<usize> = (0..rays.len()).filter(|&r| brackets[r].is_none()).collect();
        if open.is_empty() {
            break;
        }
        let s = |i: usize| i as f64 / REFERENCE_STEPS as f64;
        let points: Vec<[f64; 2]> = open
            .iter()
            .flat_map(|&ray| (start..end).map(move |i| (ray, i)))
            .map(|(ray, i)| at(ray, s(i)))
            .collect();
        for (&ray, h) in open.iter().zip(heights(&points).chunks_exact(end - start)) {
            let hit = (start..end).find(|&i| 1.0 - h[i - start] - s(i) <= 0.0);
            brackets[ray] = hit.map(|i| ((s(i) - s(1)).max(0.0), s(i)));
        }
        start = end;
    }
    for _ in 0..48 {
        let open: Vec<usize> = (0..rays.len())
            .filter(|&ray| brackets[ray].is_some_and(|(lo, hi)| hi > lo))
            .collect();
        let mids: Vec<[f64; 2]> = open
            .iter()
            .map(|&ray| {
                let (lo, hi) = brackets[ray].unwrap();
                at(ray, 0.5 * (lo + hi))
            })
            .collect();
        for (&ray, h) in open.iter().zip(heights(&mids)) {
            let (lo, hi) = brackets[ray].unwrap();
            let mid = 0.5 * (lo + hi);
            brackets[ray] = Some(if 1.0 - h - mid > 0.0 {
                (mid, hi)
            } else {
                (lo, mid)
            });
        }
    }
    brackets
        .iter()
        .enumerate()
        .map(|(ray, b)| at(ray, b.map_or(1.0, |(_, hi)| hi)))
        .collect()
}

/// 256 rays through random points at `degrees` from the normal, in random azimuths.
fn parallax_rays(rng: &mut rand::rngs::StdRng, degrees: f64) -> Vec<Ray> {
    (0..256)
        .map(|_| {
            let p = [rng.random_range(0.0..1.0f32), rng.random_range(0.0..1.0f32)];
            let azimuth = rng.random_range(0.0..TAU);
            let (s, c) = degrees.to_radians().sin_cos();
            let v = [s * azimuth.cos(), s * azimuth.sin(), c].map(|v| v as f32);
            (p, v)
        })
        .collect()
}

/// Each shifted point's distance from its reference, in periods, sorted.
fn parallax_errors(got: &[[f32; 2]], want: &[[f64; 2]], period: f64) -> Vec<f64> {
    let mut errors: Vec<f64> = got
        .iter()
        .zip(want)
        .map(|(q, w)| (q[0] as f64 - w[0]).hypot(q[1] as f64 - w[1]) / period)
        .collect();
    errors.sort_by(f64::total_cmp);
    errors
}

/// Parallax (`parallax_shift` through `probe_parallax`) against the f64 ray march, on the
/// plain weave, for its depth over the documented range (0.02 by default, to 0.5 pattern
/// units: 3.2 periods) and view angles from the normal to 85 degrees, at 12 (the default)
/// and 64 steps, 256 rays each: the shifted point's error in periods. Straight down it is
/// exact; where a layer's run along the surface is under a tenth of a period the median is
/// under a tenth of a run; 64 steps are never worse than 12. The worst rays are those whose
/// march steps over a crown between two layers and lands behind it, up to the whole travel
/// (27 periods at depth 0.5 and 85 degrees with 12 steps). The shader cuts the travel to 20
/// depths only beyond 87 degrees (cos < 0.05), past the angles tested.
#[test]
fn parallax_lands_where_an_f64_ray_march_meets_the_height_field() {
    let shader = common::shared().shader.clone();
    let mut r = common::renderer();
    let w = default_weave();
    let period = TAU * w.sa / w.so;
    let mut seed_heights = |points: &[[f64; 2]]| -> Vec<f64> {
        points
            .iter()
            .map(|q| weave::weave_height(q[0], q[1], &w))
            .collect()
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    let mut medians = std::collections::HashMap::new();
    for steps in [12.0, 64.0] {
        for depth in [0.02, 0.1, 0.5] {
            for degrees in [0.0f64, 30.0, 60.0, 75.0, 80.0, 85.0] {
                let mut scene = scene_with(&[("parallax_depth", depth), ("parallax_steps", steps)]);
                scene.set_text(&shader.layout, "parallax", "on").unwrap();
                let rays = parallax_rays(&mut rng, degrees);
                let got = r.probe_parallax(&scene, &rays).unwrap();
                let want = parallax_reference(&rays, depth, &mut seed_heights);
                let errors = parallax_errors(&got, &want, period);
                let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
                // A layer's run along the surface, in periods.
                let run = depth * degrees.to_radians().tan() / steps / period;
                let line = format!(
                    "steps {steps:>2} depth {depth:<4} at {degrees:>2} deg: median {median:.1e}, \
                     worst {worst:.1e} periods (a layer's run {run:.1e})"
                );
                let travel = run * steps;
                let fine = run > 0.1 || median <= 1e-5 + 0.1 * run;
                let straight = degrees > 0.0 || worst <= 1e-5;
                if !(fine && straight && worst <= 1e-5 + travel) {
                    failures.push(line.clone());
                }
                let key = (depth.to_bits(), degrees.to_bits());
                if let Some(coarse) = medians.insert(key, median) {
                    if median > coarse {
                        failures.push(format!("{line}: 64 steps worse than 12 ({coarse:.1e})"));
                    }
                }
                lines.push(line);
            }
        }
    }
    eprintln!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Where the view ray through p (pattern coordinates, arc length on the surface) first meets
/// the relief of a cylinder of the given radius sunk `depth` below its surface, its axis
/// along the pattern's y (f64, apart from the shader): the surface point at angle theta and
/// height z lies at radius R - depth (1 - h(R theta, z)). The ray (the view direction in
/// the tangent frame at p: along the circumference, along the axis, outward) is marched in
/// 3-D through 6,000 steps over three times the plane's travel, then bisected; None where
/// it leaves the cylinder again without meeting the relief (it passes under a silhouette).
fn cylinder_parallax_reference(
    p: [f64; 2],
    view: [f64; 3],
    depth: f64,
    radius: f64,
    w: &WeaveParams,
) -> Option<[f64; 2]> {
    // The axis frame: x outward at p, y along the circumference, z along the axis.
    let d = [-view[2], -view[0], -view[1]];
    let at = |t: f64| {
        let x = [radius + t * d[0], t * d[1], t * d[2]];
        let theta = x[1].atan2(x[0]);
        let q = [p[0] + radius * theta, p[1] + x[2]];
        let gap = x[0].hypot(x[1]) - (radius - depth * (1.0 - weave::weave_height(q[0], q[1], w)));
        (q, gap)
    };
    if at(0.0).1 <= 0.0 {
        return Some(p);
    }
    const STEPS: usize = 6_000;
    let travel = 3.0 * depth / view[2];
    let mut below = 0.0;
    for i in 1..=STEPS {
        let t = travel * i as f64 / STEPS as f64;
        let (_, gap) = at(t);
        if gap <= 0.0 {
            let (mut lo, mut hi) = (below, t);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if at(mid).1 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Some(at(hi).0);
        }
        let outside = (radius + t * d[0]).hypot(t * d[1]) > radius;
        if outside {
            return None;
        }
        below = t;
    }
    None
}

/// Parallax on the cylinder (radius 0.6, the shipped mesh's) against a 3-D ray march of its
/// displaced surface: the shader marches the tangent plane, so it is off by what the
/// surface falls away under that plane along the ray's run around the circumference, a sag
/// of L^2 / 2R over a run L, which lengthens the shift by about sag tan(angle). The test
/// holds the median within a tenth of a layer's run plus twice that estimate (at the
/// median's run), from the normal to 75 degrees at the default depth and five times it,
/// 12 layers; rays that pass under a silhouette (no hit on the cylinder) are counted, not
/// compared. Straight down the shift is exact.
#[test]
fn parallax_on_the_cylinder_lands_within_its_curvature_of_a_3d_march() {
    let shader = common::shared().shader.clone();
    let mut r = common::renderer();
    let w = default_weave();
    let radius = f64::from(punos::mesh::CYLINDER_RADIUS);
    let period = TAU * w.sa / w.so;
    let mut rng = rand::rngs::StdRng::seed_from_u64(13);
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for depth in [0.02, 0.1] {
        for degrees in [0.0f64, 30.0, 60.0, 75.0] {
            let mut scene = scene_with(&[("parallax_depth", depth)]);
            scene.set_text(&shader.layout, "parallax", "on").unwrap();
            let rays = parallax_rays(&mut rng, degrees);
            let got = r.probe_parallax(&scene, &rays).unwrap();
            let mut errors = Vec::new();
            let mut missed = 0;
            for ((p, v), q) in rays.iter().zip(&got) {
                let (p, v) = (p.map(f64::from), v.map(f64::from));
                match cylinder_parallax_reference(p, v, depth, radius, &w) {
                    Some(want) => {
                        errors.push((q[0] as f64 - want[0]).hypot(q[1] as f64 - want[1]) / period)
                    }
                    None => missed += 1,
                }
            }
            errors.sort_by(f64::total_cmp);
            let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
            let tan = degrees.to_radians().tan();
            let run = depth * tan / 12.0 / period;
            // The plane's travel to the median depth (half the relief), all of it around
            // the circumference at worst.
            let l = 0.5 * depth * tan;
            let sag = l * l / (2.0 * radius) * tan / period;
            let line = format!(
                "depth {depth:<4} at {degrees:>2} deg: median {median:.1e}, worst {worst:.1e} \
                 periods, {missed} of 256 under a silhouette (a layer's run {run:.1e}, the \
                 sag's share {sag:.1e})"
            );
            let fine = run > 0.1 || median <= 1e-5 + 0.1 * run + 2.0 * sag;
            let straight = degrees > 0.0 || worst <= 1e-5;
            if !(fine && straight) {
                failures.push(line.clone());
            }
            lines.push(line);
        }
    }
    eprintln!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Parallax follows an edited weave: with the warp's half-period shift dropped from the weave
/// file, the shifted point is held to a ray march of the loaded pattern's own height (the
/// probe's, on the GPU; the march and bisection in f64), to the bounds the seed's weave is
/// held to, from the normal to 75 degrees at the default and a five times deeper relief. The
/// seed's own ray march is no answer for it: where a layer's run is under a tenth of a
/// period, the median distance from the seed's march is over ten times that from the edited
/// one's.
#[test]
fn parallax_follows_an_edited_weave() {
    let text =
        punos::DEFAULT_SHADER.replace("sincos_cycles(t.x + warp_shift(e.x))", "sincos_cycles(t.x)");
    assert_ne!(
        text,
        punos::DEFAULT_SHADER,
        "the warp's shift is not in the weave file"
    );
    let edited = punos::shader::compile("weave.wgsl", &text).unwrap();
    let mut r = common::renderer();
    r.set_shader(&edited).unwrap();
    let w = default_weave();
    let period = TAU * w.sa / w.so;
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for depth in [0.02, 0.1] {
        for degrees in [0.0f64, 30.0, 60.0, 75.0] {
            let mut scene = scene_with(&[("parallax_depth", depth)]);
            scene.set_text(&edited.layout, "parallax", "on").unwrap();
            let rays = parallax_rays(&mut rng, degrees);
            let got = r.probe_parallax(&scene, &rays).unwrap();
            let mut loaded_heights = |points: &[[f64; 2]]| -> Vec<f64> {
                let points: Vec<[f32; 2]> = points.iter().map(|q| q.map(|v| v as f32)).collect();
                let samples = r.probe(&scene, &points).unwrap();
                samples.iter().map(|s| f64::from(s.height)).collect()
            };
            let want = parallax_reference(&rays, depth, &mut loaded_heights);
            let seed = parallax_reference(&rays, depth, &mut |points: &[[f64; 2]]| {
                points
                    .iter()
                    .map(|q| weave::weave_height(q[0], q[1], &w))
                    .collect()
            });
            let errors = parallax_errors(&got, &want, period);
            let off_seed = parallax_errors(&got, &seed, period);
            let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
            let median_seed = off_seed[off_seed.len() / 2];
            let run = depth * degrees.to_radians().tan() / 12.0 / period;
            let line = format!(
                "depth {depth:<4} at {degrees:>2} deg: median {median:.1e}, worst {worst:.1e} \
                 periods; from the seed's march {median_seed:.1e} (a layer's run {run:.1e})"
            );
            let fine = run > 0.1 || median <= 1e-5 + 0.1 * run;
            let straight = degrees > 0.0 || worst <= 1e-5;
            let edited_not_seed = degrees == 0.0 || run > 0.1 || median_seed > 10.0 * median;
            if !(fine && straight && edited_not_seed && worst <= 1e-5 + 12.0 * run) {
                failures.push(line.clone());
            }
            lines.push(line);
        }
    }
    r.set_shader(&common::shared().shader).unwrap();
    eprintln!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}
