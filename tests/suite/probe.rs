//! The shader's own weave function, run on the GPU through the probe, against the f64 twin.

use crate::common;

use punos::mesh::MeshKind;
use punos::phase;
use punos::scene::Scene;
use punos::shader::ParamValue;
use punos::weave::{self, WeaveParams};
use rand::{Rng, SeedableRng};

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
