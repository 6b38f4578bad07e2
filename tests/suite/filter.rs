//! The band-limiting filter against brute force: the exact height and gradient of the weave
//! (point samples of the f64 twin, no filter formula involved) averaged over turned, sheared
//! and long parallelogram footprints by dense quadrature, compared with the closed form.

use std::f64::consts::TAU;

use punos::weave::{self, Footprint, WeaveParams};

const P: WeaveParams = WeaveParams {
    so: 40.0,
    sa: 1.0,
    se: 1.0,
    r: 1.0,
};

/// One period of the weave in pattern units (the same along x and y for `P`).
fn period() -> f64 {
    TAU * P.sa / P.so
}

/// Mean, over the parallelogram p + s dx + t dy (s, t in [-1/2, 1/2]), of the point
/// height, gradient, squared gradient components and their product.
pub(super) fn brute_force(x: f64, y: f64, f: &Footprint, outer: usize) -> [f64; 6] {
    let [above, below] = brute_force_sides(x, y, f, outer);
    std::array::from_fn(|i| above[i + 1] + below[i + 1])
}

/// The same integrals, over the part of the footprint where sin e > 0 (first) and where
/// sin e < 0, each led by that part's share of the footprint: [share, height, gx, gy, gx^2,
/// gy^2, gx gy, warp indicator], the integrals not yet divided by the share. The inner
/// integral runs along the edge that crosses the jumps (multiples of half a period of e) and
/// is split at them, 8-point Gauss-Legendre on each smooth piece (which lies on one side);
/// the outer one, over a continuous integrand, is a midpoint rule of `outer` steps.
fn brute_force_sides(x: f64, y: f64, f: &Footprint, outer: usize) -> [[f64; 8]; 2] {
    // The inner direction is the one along which y moves most.
    let (inner, across) = if f.dy[1].abs() >= f.dx[1].abs() {
        (f.dy, f.dx)
    } else {
        (f.dx, f.dy)
    };
    const NODES: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const WEIGHTS: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let half_e = 0.5 / (P.so / P.se / TAU);
    let mut sum = [[0.0; 8]; 2];
    for i in 0..outer {
        let s = (i as f64 + 0.5) / outer as f64 - 0.5;
        let (x0, y0) = (x + s * across[0], y + s * across[1]);
        // Breaks: where y0 + t inner[1] crosses a multiple of half a period of e.
        let mut breaks = vec![-0.5, 0.5];
        if inner[1] != 0.0 {
            let (ya, yb) = (y0 - 0.5 * inner[1], y0 + 0.5 * inner[1]);
            let (lo, hi) = (ya.min(yb), ya.max(yb));
            let mut m = (lo / half_e).ceil();
            while m * half_e < hi {
                breaks.push((m * half_e - y0) / inner[1]);
                m += 1.0;
            }
        }
        breaks.sort_by(f64::total_cmp);
        for w in breaks.windows(2) {
            let (mid, rad) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            let y_mid = y0 + mid * inner[1];
            let side = usize::from((y_mid * P.so / P.se).sin() < 0.0);
            for (node, weight) in NODES.iter().zip(WEIGHTS) {
                for t in [mid - rad * node, mid + rad * node] {
                    let (px, py) = (x0 + t * inner[0], y0 + t * inner[1]);
                    let [h, gx, gy] = weave::weave_sample(px, py, &P);
                    let warp = weave::warp_visibility(px, py, &P);
                    let v = [1.0, h, gx, gy, gx * gx, gy * gy, gx * gy, warp];
                    for (acc, v) in sum[side].iter_mut().zip(v) {
                        *acc += weight * rad * v / outer as f64;
                    }
                }
            }
        }
    }
    sum
}

fn turned(degrees: f64, along: f64, across: f64) -> Footprint {
    let (s, c) = degrees.to_radians().sin_cos();
    let l = period();
    Footprint {
        dx: [c * along * l, s * along * l],
        dy: [-s * across * l, c * across * l],
    }
}

/// The footprints of the test, in periods: (name, footprint, height bound, gradient bound as
/// a fraction of the gradient's amplitude), the bounds for `DEFAULT_HARMONICS` (about twice
/// what is measured). The narrow turned footprint is the separable rest's limit: there the
/// harmonics beyond the sum are not attenuated and sin a changes a little across it.
fn footprints() -> Vec<(&'static str, Footprint, f64, f64)> {
    let l = period();
    vec![
        (
            "axis-aligned, 0.7 x 0.45",
            turned(0.0, 0.7, 0.45),
            1e-5,
            1e-5,
        ),
        (
            "turned 20 degrees, 1 period",
            turned(20.0, 1.0, 1.0),
            2e-4,
            4e-4,
        ),
        (
            "turned 45 degrees, 1 period",
            turned(45.0, 1.0, 1.0),
            1e-4,
            3e-4,
        ),
        (
            "turned 45 degrees, 0.3 period",
            turned(45.0, 0.3, 0.3),
            1.2e-3,
            3e-3,
        ),
        (
            "turned 30 degrees, 0.05 period",
            turned(30.0, 0.05, 0.05),
            2e-4,
            1e-2,
        ),
        (
            "sheared",
            Footprint {
                dx: [1.0 * l, 0.3 * l],
                dy: [0.6 * l, 0.8 * l],
            },
            5e-4,
            2e-3,
        ),
        (
            "long and diagonal, 3 periods",
            turned(35.0, 3.0, 0.2),
            2e-4,
            6e-4,
        ),
        (
            "long and diagonal, 3 x 0.02",
            turned(35.0, 3.0, 0.02),
            1.5e-3,
            8e-3,
        ),
    ]
}

/// The gradient covariance the sigma points reproduce, L L^T: (xx, xy, yy).
fn covariance(p: &weave::Pattern) -> [f64; 3] {
    let [l0, l1] = p.spread;
    [
        l0[0] * l0[0] + l1[0] * l1[0],
        l0[0] * l0[1] + l1[0] * l1[1],
        l0[1] * l0[1] + l1[1] * l1[1],
    ]
}

/// The shader's default `bl_harmonics`.
const DEFAULT_HARMONICS: u32 = 4;

/// The largest errors of the filter with `harmonics` harmonics over the test's points:
/// (height, gradient / amplitude, spread / amplitude).
fn worst_errors(f: &Footprint, harmonics: u32) -> (f64, f64, f64) {
    let amp = P.da_dx() / (2.0 + P.r);
    let (mut eh, mut eg, mut es) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..12 {
        let (x, y) = (0.0123 + 0.0371 * i as f64, 0.0457 - 0.0291 * i as f64);
        let got = weave::pattern_filtered(x, y, &P, f, harmonics);
        let [h, gx, gy, gxx, gyy, gxy] = brute_force(x, y, f, 400);
        eh = eh.max((got.height - h).abs());
        eg = eg.max(
            (got.gradient[0] - gx)
                .abs()
                .max((got.gradient[1] - gy).abs())
                / amp,
        );
        let cov = covariance(&got);
        let want = [gxx - gx * gx, gxy - gx * gy, gyy - gy * gy];
        for (c, w) in cov.iter().zip(want) {
            es = es.max((c - w).abs() / (amp * amp));
        }
    }
    (eh, eg, es)
}

#[test]
fn the_default_harmonic_count_is_the_shaders() {
    let shader = include_str!("../../shaders/lib/bindings.wgsl");
    let line = shader
        .lines()
        .take_while(|l| !l.contains("bl_harmonics: f32"))
        .last()
        .unwrap();
    assert!(
        line.contains(&format!("default={DEFAULT_HARMONICS} ")),
        "{line}"
    );
}

/// The f64 twin's thresholds are the shader's own (`shaders/lib/plain_weave.wgsl`): a test of
/// the twin holds the shader's choices only while they agree.
#[test]
fn the_twin_thresholds_are_the_shader_ones() {
    let source = include_str!("../../shaders/lib/plain_weave.wgsl");
    for (name, twin) in [
        ("JUMP_SIDES_APART_FROM", weave::JUMP_SIDES_APART_FROM),
        ("TRAPEZOID_MIN_AREA", weave::TRAPEZOID_MIN_AREA),
    ] {
        let prefix = format!("const {name}: f32 = ");
        let line = source
            .lines()
            .find_map(|l| l.strip_prefix(&prefix))
            .unwrap_or_else(|| panic!("no `{prefix}` in the shader"));
        let shader: f32 = line.trim_end_matches(';').parse().unwrap();
        assert_eq!(shader, twin as f32, "{name}");
    }
}

#[test]
fn band_limiting_is_the_footprint_average() {
    for (name, f, bound_h, bound_g) in footprints() {
        let (eh, eg, es) = worst_errors(&f, DEFAULT_HARMONICS);
        eprintln!("{name}: height {eh:.2e}, gradient {eg:.2e}, covariance {es:.2e}");
        assert!(
            eh <= bound_h,
            "{name}: height off by {eh:.2e} > {bound_h:.0e}"
        );
        assert!(
            eg <= bound_g,
            "{name}: gradient off by {eg:.2e} > {bound_g:.0e}"
        );
        assert!(es <= 4e-3, "{name}: covariance off by {es:.2e}");
    }
}

#[test]
fn more_harmonics_converge_on_turned_footprints() {
    // 16 harmonics: within a fifth of the default's bounds on every footprint but the
    // narrow one, where the separable rest dominates.
    for (name, f, bound_h, bound_g) in footprints().into_iter().skip(1) {
        let (eh, eg, _) = worst_errors(&f, 16);
        let (bound_h, bound_g) = if name.contains("0.05") {
            (bound_h, bound_g)
        } else {
            (0.2 * bound_h, 0.2 * bound_g)
        };
        assert!(eh <= bound_h && eg <= bound_g, "{name}: {eh:.2e} {eg:.2e}");
    }
}

#[test]
fn the_separable_filter_fails_on_turned_footprints() {
    // Without exact harmonics the filter is separable: right when aligned, wrong when turned
    // (as the filter was before: 0.035 in height and 11 % of the gradient at 20 degrees).
    let (eh, _, _) = worst_errors(&turned(0.0, 0.7, 0.45), 0);
    assert!(eh < 1e-5, "aligned: {eh}");
    for (name, f) in [
        ("20 degrees", turned(20.0, 1.0, 1.0)),
        ("45 degrees", turned(45.0, 1.0, 1.0)),
        ("3 periods", turned(35.0, 3.0, 0.2)),
    ] {
        let (eh, eg, _) = worst_errors(&f, 0);
        assert!(eh > 3e-2 && eg > 0.1, "{name}: {eh} {eg}");
    }
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A light and a viewer, each `theta` off the normal; the viewer turned `phi` about it.
fn light_and_half(light: f64, view: f64, phi: f64) -> ([f64; 3], [f64; 3]) {
    let l = [light.sin(), 0.0, light.cos()];
    let v = [-view.sin() * phi.cos(), -view.sin() * phi.sin(), view.cos()];
    let h = weave::safe_normalize([l[0] + v[0], l[1] + v[1], l[2] + v[2]], [0.0, 0.0, 1.0]);
    (l, h)
}

/// Lambert and the Blinn-Phong lobe (n.h)^s of the normal of slope m (n = normalize(m, 1)).
fn shade(m: [f64; 2], l: [f64; 3], h: [f64; 3], s: f64) -> (f64, f64) {
    let n = weave::safe_normalize([m[0], m[1], 1.0], [0.0, 0.0, 1.0]);
    (dot3(n, l).max(0.0), dot3(n, h).max(0.0).powf(s))
}

/// The shader's widened lobe (`lobe_widened`, shaders/lib/shading.wgsl) in f64: the lobe of
/// the normals around slope m whose slopes spread with covariance r. Checks on the way that
/// the bound the shader skips it by (`Widening::bound`: q exp(-d^T (W - q^4 S) d / 2)) holds;
/// without the q^4 S term it does not.
fn lobe_widened(h: [f64; 3], s: f64, m: [f64; 2], r: [f64; 3]) -> f64 {
    let hz = h[2].max(0.05);
    let k = s * hz * hz;
    let sh = [
        k * (1.0 - h[0] * h[0]),
        -k * h[0] * h[1],
        k * (1.0 - h[1] * h[1]),
    ];
    let d = [m[0] - h[0] / hz, m[1] - h[1] / hz];
    let det_s = sh[0] * sh[2] - sh[1] * sh[1];
    let det_r = (r[0] * r[2] - r[1] * r[1]).max(0.0);
    let q = 1.0 / (1.0 + sh[0] * r[0] + 2.0 * sh[1] * r[1] + sh[2] * r[2] + det_s * det_r).sqrt();
    let mm = [
        sh[2] / det_s + r[0],
        -sh[1] / det_s + r[1],
        sh[0] / det_s + r[2],
    ];
    let det_m = mm[0] * mm[2] - mm[1] * mm[1];
    let dwd = (mm[2] * d[0] * d[0] - 2.0 * mm[1] * d[0] * d[1] + mm[0] * d[1] * d[1]) / det_m;
    let dsd = sh[0] * d[0] * d[0] + 2.0 * sh[1] * d[0] * d[1] + sh[2] * d[1] * d[1];
    let nh = (m[0] * h[0] + m[1] * h[1] + h[2]) / (1.0 + m[0] * m[0] + m[1] * m[1]).sqrt();
    let departure = s * nh.max(1e-30).ln() + 0.5 * dsd;
    let kept = departure.min(q.powi(4) * departure);
    let lobe = q * (kept - 0.5 * dwd).min(0.0).exp();
    let bound = q * (-0.5 * (dwd - q.powi(4) * dsd).max(0.0)).exp();
    assert!(
        lobe <= bound * (1.0 + 1e-9),
        "lobe {lobe} over its bound {bound}"
    );
    lobe
}

/// Lambert over the phases of a fully averaged weave: slope (a cos u, a cos v), u and v in
/// [0, pi] by symmetry, on a midpoint grid (the integrand is smooth but for the clamp's kink).
fn lambert_truth(a: f64, l: [f64; 3]) -> f64 {
    let n = 120;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (
                (i as f64 + 0.5) * std::f64::consts::PI / n as f64,
                (j as f64 + 0.5) * std::f64::consts::PI / n as f64,
            );
            sum += shade([a * u.cos(), a * v.cos()], l, l, 1.0).0;
        }
    }
    sum / (n * n) as f64
}

/// The highlight over the same phases, integrated where it is not negligible: along each
/// axis the phases whose slope lies within `reach` of the half vector's, on a grid of 128
/// points over that window (the lobe, at least 0.044 wide in slope at shininess 512, spans
/// many of them); elsewhere (n.h)^s is under 1e-12 of its peak.
fn highlight_truth(a: f64, h: [f64; 3], s: f64) -> f64 {
    let hz = h[2];
    // (n.h)^s <= exp(-s x^2 / 2 ...) beyond: cos^s of the angle, the angle at least the slope
    // distance times hz^2.
    let reach = (2.0 * 28.0 / s).sqrt() / (hz * hz) + 0.05;
    let window = |c: f64| {
        let lo = ((c + reach) / a).clamp(-1.0, 1.0).acos();
        let hi = ((c - reach) / a).clamp(-1.0, 1.0).acos();
        (lo, hi)
    };
    let (wx, wy) = (window(h[0] / hz), window(h[1] / hz));
    let n = 128;
    let mut sum = 0.0;
    for i in 0..n {
        let u = wx.0 + (i as f64 + 0.5) * (wx.1 - wx.0) / n as f64;
        for j in 0..n {
            let v = wy.0 + (j as f64 + 0.5) * (wy.1 - wy.0) / n as f64;
            sum += shade([a * u.cos(), a * v.cos()], h, h, s).1;
        }
    }
    sum * (wx.1 - wx.0) * (wy.1 - wy.0) / (std::f64::consts::PI.powi(2) * (n * n) as f64)
}

/// `lobe_residual` in shaders/lib/shading.wgsl: the part of a spread of variance `var` (per
/// axis) left to each lobe.
fn lobe_residual(k: usize, var: f64, h: [f64; 3], s: f64) -> f64 {
    let c = if k == 2 { 0.3 } else { 0.15 };
    let gaps = c * var;
    let lobe = 1.0 / (s * h[2].max(0.05).powi(2));
    c * gaps / (gaps + lobe)
}

/// The K-point Gauss-Chebyshev nodes of the shader's sigma points (`chebyshev_node`).
fn nodes(k: usize) -> Vec<f64> {
    (0..k)
        .map(|j| 2f64.sqrt() * ((2 * j + 1) as f64 * std::f64::consts::PI / (2 * k) as f64).cos())
        .collect()
}

/// The K x K sigma-point rule for a fully averaged weave (slope components independent, each
/// an arcsine distribution of amplitude `slope`): (Lambert, the highlight with the shader's
/// widened lobes, the highlight with the lobe at each sigma point as it is).
fn sigma_rule(slope: f64, (l, h): ([f64; 3], [f64; 3]), s: f64, k: usize) -> [f64; 3] {
    let z = nodes(k);
    let sd = slope / 2f64.sqrt();
    let residual = lobe_residual(k, sd * sd, h, s);
    let drawn_in = (1.0 - residual).sqrt();
    let r = [residual * sd * sd, 0.0, residual * sd * sd];
    let mut rule = [0.0; 3];
    let w = 1.0 / (k * k) as f64;
    for zi in &z {
        for zj in &z {
            let (d, sp) = shade([sd * zi, sd * zj], l, h, s);
            rule[0] += d * w;
            rule[1] += lobe_widened(h, s, [sd * drawn_in * zi, sd * drawn_in * zj], r) * w;
            rule[2] += sp * w;
        }
    }
    rule
}

/// The errors of the K x K rule at one (slope, shininess), over lights 0-70 degrees off the
/// normal and viewers 0-60 degrees (two azimuths).
#[derive(Debug, Default)]
struct RuleErrors {
    /// The worst relative Lambert error.
    lambert: f64,
    /// The worst highlight error, relative to the largest true highlight of those views;
    /// with widened lobes, and with the lobes as they are.
    highlight: f64,
    unwidened: f64,
    /// The rule's highlight summed over the views, against the truth's.
    energy: f64,
}

fn rule_errors(slope: f64, s: f64) -> [RuleErrors; 2] {
    let mut rows = Vec::new();
    for light in [0.0, 23.0, 45.0, 70.0] {
        for view in [0.0, 30.0, 60.0] {
            for phi in [0.0, 0.6] {
                let lh = light_and_half(f64::to_radians(light), f64::to_radians(view), phi);
                let truth = [lambert_truth(slope, lh.0), highlight_truth(slope, lh.1, s)];
                rows.push((truth, [2, 4].map(|k| sigma_rule(slope, lh, s, k))));
            }
        }
    }
    let peak = rows.iter().map(|r| r.0[1]).fold(0.0, f64::max);
    let truth_sum: f64 = rows.iter().map(|r| r.0[1]).sum();
    [0, 1].map(|i| {
        let mut e = RuleErrors::default();
        for (truth, rules) in &rows {
            let rule = rules[i];
            e.lambert = e
                .lambert
                .max(((rule[0] - truth[0]) / truth[0].max(1e-3)).abs());
            e.highlight = e.highlight.max((rule[1] - truth[1]).abs() / peak);
            e.unwidened = e.unwidened.max((rule[2] - truth[1]).abs() / peak);
            e.energy += rule[1] / truth_sum;
        }
        e
    })
}

#[test]
fn sigma_point_rule_against_supersampled_shading() {
    // Slopes k |grad h| from gentle to the default weave's (40/3), shininess 8 to 512, the
    // rule at 2 x 2 and 4 x 4 points.
    let mut worst_lambert = [0.0f64; 2];
    let (mut sharp, mut broad) = (0.0f64, 0.0f64);
    let (mut energy_low, mut energy_high) = (f64::MAX, 0.0f64);
    let mut unwidened = f64::MAX;
    for slope in [0.3, 1.0, 3.0, 40.0 / 3.0] {
        for s in [8.0, 48.0, 128.0, 512.0] {
            for (i, e) in rule_errors(slope, s).iter().enumerate() {
                eprintln!(
                    "slope {slope:5.2}, shininess {s:3}, {k}x{k}: Lambert {:.3}, highlight \
                     {:.3} of the peak, energy {:.3} (lobes as they are: {:.3})",
                    e.lambert,
                    e.highlight,
                    e.energy,
                    e.unwidened,
                    k = 2 * (i + 1),
                );
                worst_lambert[i] = worst_lambert[i].max(e.lambert);
                if s >= 48.0 {
                    sharp = sharp.max(e.highlight);
                    energy_low = energy_low.min(e.energy);
                    energy_high = energy_high.max(e.energy);
                } else {
                    broad = broad.max(e.highlight);
                }
                if slope >= 3.0 && s >= 48.0 {
                    unwidened = unwidened.min(e.unwidened);
                }
            }
        }
    }
    eprintln!(
        "worst: Lambert {worst_lambert:.3?} (2x2, 4x4); highlight {sharp:.3} of the peak at \
         shininess 48-512 (energy {energy_low:.3}..{energy_high:.3}), {broad:.3} at 8; lobes as \
         they are at slopes 3 and more: at least {unwidened:.3}"
    );
    // Measured: Lambert 2x2 0.19, 4x4 0.073; the highlight within 0.45 of the peak (energy
    // 0.62-1.24) at shininess 48 and more, 0.73 at 8 (Blinn-Phong's lobe is no Gaussian
    // there); each lobe as it is loses the highlight whole at slopes of 3 and more.
    assert!(
        worst_lambert[1] < 0.1 && worst_lambert[0] < 0.25,
        "{worst_lambert:?}"
    );
    assert!(sharp < 0.5 && broad < 0.8, "{sharp} {broad}");
    assert!((0.6..1.3).contains(&energy_low) && energy_high < 1.3);
    assert!(unwidened > 0.99, "{unwidened}");
}

/// The moments of the pixel square clipped by a half-plane against the region integrated
/// column by column: at each of `N` midpoints in s the clipped interval of t is exact, so
/// its integrals of 1, t, t^2 are too, and the midpoint rule in s errs by O(1 / N^2).
#[test]
fn the_clipped_square_has_the_regions_moments() {
    const N: usize = 4000;
    let cases = [
        ([0.3, 0.8], 0.1),
        ([-1.0, 0.2], -0.3),
        ([0.0, 1.0], 0.25),
        ([1.0, 0.0], -0.5),
        ([1.0, 1.0], 0.999),
        ([0.7, -0.7], 0.0),
        ([2.0, 3.0], 4.0),
        ([0.0, 0.0], -1.0),
        ([1e-9, 1.0], 0.2),
    ];
    for (w, d) in cases {
        let m = weave::clipped_square(w, d);
        let mut want = [0.0f64; 6];
        for i in 0..N {
            let s = (i as f64 + 0.5) / N as f64 - 0.5;
            // w0 s + w1 t > d on t in [-1/2, 1/2].
            let (lo, hi) = if w[1] > 0.0 {
                (((d - w[0] * s) / w[1]).max(-0.5), 0.5)
            } else if w[1] < 0.0 {
                (-0.5, ((d - w[0] * s) / w[1]).min(0.5))
            } else if w[0] * s > d {
                (-0.5, 0.5)
            } else {
                (0.0, 0.0)
            };
            if hi <= lo {
                continue;
            }
            let (l1, l2, l3) = (
                hi - lo,
                (hi * hi - lo * lo) / 2.0,
                (hi.powi(3) - lo.powi(3)) / 3.0,
            );
            let ds = 1.0 / N as f64;
            for (acc, v) in want
                .iter_mut()
                .zip([l1, s * l1, l2, s * s * l1, s * l2, l3])
            {
                *acc += v * ds;
            }
        }
        let got = [
            m.area,
            m.first[0],
            m.first[1],
            m.second[0],
            m.second[1],
            m.second[2],
        ];
        for (g, w_) in got.iter().zip(want) {
            assert!((g - w_).abs() < 1e-6, "w {w:?} d {d}: {got:?} vs {want:?}");
        }
    }
}

/// Footprints narrow in e, in periods, and the bounds of their pieces against brute force
/// (about twice what is measured): height of the whole, each piece's gradient and covariance
/// as fractions of the gradient's amplitude (squared), its warp indicator.
fn narrow_footprints() -> Vec<(&'static str, Footprint, [f64; 4])> {
    let l = period();
    vec![
        (
            "turned 30 degrees, 0.05 period",
            turned(30.0, 0.05, 0.05),
            [2e-5, 5e-5, 1.5e-4, 5e-3],
        ),
        (
            "turned 45 degrees, 0.2 period",
            turned(45.0, 0.2, 0.2),
            [1e-3, 2e-3, 8e-3, 4.5e-2],
        ),
        (
            "sheared, 0.3 x 0.15",
            Footprint {
                dx: [0.3 * l, 0.05 * l],
                dy: [0.1 * l, 0.12 * l],
            },
            [3e-3, 1e-2, 3.5e-2, 8e-2],
        ),
        // The approximation's limit: pieces a few cycles long in a are triangles and trapezoids,
        // whose waves the box of the same variance attenuates only roughly.
        (
            "long in a, 3 x 0.02 periods",
            turned(5.0, 3.0, 0.02),
            [6e-3, 4e-2, 0.7, 0.2],
        ),
    ]
}

/// Where the nearest jump line (sin e = 0 at y = 0) crosses each narrow footprint, and where
/// it misses it: the pieces' shares are the regions', and each piece's mean height,
/// gradient, gradient covariance and warp indicator those of the exact point surface over its
/// side of the line, within the stated bounds.
#[test]
fn a_narrow_footprint_is_cut_at_the_jump_into_its_pieces() {
    let amp = P.da_dx() / (2.0 + P.r);
    for (name, f, [bound_h, bound_g, bound_c, bound_w]) in narrow_footprints() {
        assert!(!weave::is_wide(&P, &f), "{name}");
        let (mut eh, mut eg, mut ec, mut ew, mut split) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0);
        for i in 0..25 {
            // Centres from 0.15 period below the line to 0.15 above it, and along x.
            let (x, y) = (
                0.0137 + 0.0291 * i as f64,
                (i as f64 - 12.0) / 80.0 * period(),
            );
            let pieces = weave::footprint_pieces(x, y, &P, &f);
            let sides = brute_force_sides(x, y, &f, 300);
            split += usize::from(pieces.len() == 2);
            let mut height = 0.0;
            for piece in &pieces {
                let side = &sides[usize::from(piece.sign_e < 0.0)];
                // Within the outer midpoint rule's O(1 / 300^2).
                assert!(
                    (piece.weight - side[0]).abs() < 1e-5,
                    "{name}: {piece:?} vs {side:?}"
                );
                let got = weave::piece_pattern(x, y, &P, piece);
                height += piece.weight * got.height;
                if side[0] < 1e-3 {
                    continue;
                }
                let mean = |k: usize| side[k] / side[0];
                ew = ew.max((got.warp - mean(7)).abs());
                eg = eg.max(
                    (got.gradient[0] - mean(2))
                        .abs()
                        .max((got.gradient[1] - mean(3)).abs())
                        / amp,
                );
                let cov = covariance(&got);
                let want = [
                    mean(4) - mean(2) * mean(2),
                    mean(6) - mean(2) * mean(3),
                    mean(5) - mean(3) * mean(3),
                ];
                for (c, w) in cov.iter().zip(want) {
                    ec = ec.max((c - w).abs() / (amp * amp));
                }
            }
            eh = eh.max((height - sides[0][1] - sides[1][1]).abs());
        }
        eprintln!(
            "{name}: {split} of 25 cut; height {eh:.2e}, gradient {eg:.2e}, covariance {ec:.2e}, warp {ew:.2e}"
        );
        assert!(split > 0 && split < 25, "{name}: {split} of 25 cut");
        assert!(
            eh <= bound_h && eg <= bound_g && ec <= bound_c && ew <= bound_w,
            "{name}"
        );
    }
}

/// The footprint's cut (`footprint_pieces`, each piece filtered on its own) pooled into the
/// whole footprint's height and gradient.
fn cut_whole(x: f64, y: f64, f: &Footprint) -> [f64; 3] {
    let mut out = [0.0; 3];
    for piece in weave::footprint_pieces(x, y, &P, f) {
        let got = weave::piece_pattern(x, y, &P, &piece);
        out[0] += piece.weight * got.height;
        out[1] += piece.weight * got.gradient[0];
        out[2] += piece.weight * got.gradient[1];
    }
    out
}

/// Where the renderer switches from the cut to the wide filter (a reach of a quarter cycle in
/// e): both filters against brute force over one family of footprints (1 x 0.17 periods turned
/// 20 degrees, the family's reach 0.25 at scale 1) scaled through the switch from a reach of
/// 0.1 to 0.4, and the step between them at it. Measured (the bounds below are about 1.3x):
/// the cut's error grows with the reach (height 2.2e-3 and 0.5 % of the gradient's amplitude
/// at 0.1, 0.020 and 6.1 % at 0.25); the wide filter's is 4.5e-3 at 0.1 and under 1.4e-3 from
/// 0.15 on. So the filtered pattern steps at the switch by the cut's error there: 0.020 in
/// height, 6.2 % of the gradient's amplitude. The switch stays at 0.25 for the pictures' sake:
/// the cut lights the two sides of the jump apart, and at 0.125, where the two filters' errors
/// cross, the sphere's RMSE against 16x16 grew from 0.0039 to 0.0048 and `grazing`'s from
/// 0.0071 to 0.0114 (bench accuracy, 320x240).
#[test]
fn the_cut_and_the_wide_filter_at_the_switch() {
    let amp = P.da_dx() / (2.0 + P.r);
    let mut step = (0.0f64, 0.0f64);
    for reach in [0.1, 0.15, 0.2, 0.25, 0.3, 0.4] {
        let f = turned(20.0, reach / 0.25, 0.17 * reach / 0.25);
        let (mut cut_err, mut wide_err) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        for i in 0..12 {
            let (x, y) = (0.0123 + 0.0371 * i as f64, 0.0457 - 0.0291 * i as f64);
            let [h, gx, gy, ..] = brute_force(x, y, &f, 300);
            let cut = cut_whole(x, y, &f);
            let wide = weave::pattern_filtered(x, y, &P, &f, DEFAULT_HARMONICS);
            let err = |got: [f64; 3]| {
                let g = (got[1] - gx).abs().max((got[2] - gy).abs()) / amp;
                ((got[0] - h).abs(), g)
            };
            let (ch, cg) = err(cut);
            let (wh, wg) = err([wide.height, wide.gradient[0], wide.gradient[1]]);
            cut_err = (cut_err.0.max(ch), cut_err.1.max(cg));
            wide_err = (wide_err.0.max(wh), wide_err.1.max(wg));
            if reach == 0.25 {
                let dh = (cut[0] - wide.height).abs();
                let dg = (cut[1] - wide.gradient[0])
                    .abs()
                    .max((cut[2] - wide.gradient[1]).abs())
                    / amp;
                step = (step.0.max(dh), step.1.max(dg));
            }
        }
        eprintln!(
            "reach {reach}: cut height {:.2e}, gradient {:.2e}; wide height {:.2e}, gradient {:.2e}",
            cut_err.0, cut_err.1, wide_err.0, wide_err.1
        );
    }
    eprintln!(
        "step at the switch: height {:.2e}, gradient {:.2e}",
        step.0, step.1
    );
    assert!(step.0 <= 0.027 && step.1 <= 0.08, "{step:?}");
}

/// The K x K rule (the shader's `shade_spread`: widened lobes) for the highlight of a filtered
/// pattern, its slopes scaled by k.
fn filtered_highlight(pat: &weave::Pattern, k: f64, h: [f64; 3], s: f64, count: usize) -> f64 {
    let m0 = [-k * pat.gradient[0], -k * pat.gradient[1]];
    let l = pat.spread.map(|c| c.map(|v| k * v));
    let cov = [
        l[0][0] * l[0][0] + l[1][0] * l[1][0],
        l[0][0] * l[0][1] + l[1][0] * l[1][1],
        l[0][1] * l[0][1] + l[1][1] * l[1][1],
    ];
    let residual = lobe_residual(count, 0.5 * (cov[0] + cov[2]), h, s);
    let drawn_in = (1.0 - residual).sqrt();
    let r = cov.map(|c| residual * c);
    let z = nodes(count);
    let mut sum = 0.0;
    for zi in &z {
        for zj in &z {
            let d = [l[0][0] * zi + l[1][0] * zj, l[0][1] * zi + l[1][1] * zj];
            let m = [m0[0] - drawn_in * d[0], m0[1] - drawn_in * d[1]];
            sum += lobe_widened(h, s, m, r);
        }
    }
    sum / (count * count) as f64
}

/// The band-limited highlight as the renderer lights it: a wide footprint filtered whole at
/// 4 x 4 sigma points, or where the two sides of its jump lines lie apart each side lit on
/// its own (the smaller at 2 x 2); a narrow one cut at the jump, each piece lit apart (the
/// smaller at 2 x 2); each weighed by its share.
fn band_limited_highlight(x: f64, y: f64, f: &Footprint, k: f64, h: [f64; 3], s: f64) -> f64 {
    if weave::is_wide(&P, f) {
        let whole = weave::pattern_filtered(x, y, &P, f, DEFAULT_HARMONICS);
        let sides = weave::jump_sides(x, y, &P, f, DEFAULT_HARMONICS);
        if sides.apart <= weave::JUMP_SIDES_APART_FROM {
            return filtered_highlight(&whole, k, h, s, 4);
        }
        let side = |gradient, share: f64| {
            let pat = weave::Pattern {
                gradient,
                spread: sides.within,
                ..whole
            };
            let count = if share >= 0.5 { 4 } else { 2 };
            share * filtered_highlight(&pat, k, h, s, count)
        };
        return side(sides.gradient_plus, sides.plus)
            + side(sides.gradient_minus, 1.0 - sides.plus);
    }
    let pieces = weave::footprint_pieces(x, y, &P, f);
    let largest = pieces.iter().map(|p| p.weight).fold(0.0, f64::max);
    pieces
        .iter()
        .map(|piece| {
            let count = if piece.weight < largest { 2 } else { 4 };
            piece.weight
                * filtered_highlight(&weave::piece_pattern(x, y, &P, piece), k, h, s, count)
        })
        .sum()
}

/// Each side of the jump lines (sign(sin e) = +1, -1) holds the share, the mean gradient and
/// the within-side covariance the wide filter gives it (`weave::jump_sides`, the twin of the
/// shader's), against the per-side brute force, over footprints turned 20 degrees from 0.3 to
/// 3 periods. Measured: the share within 8.7e-7, the means within 3.1e-4 of the gradient's
/// amplitude (the harmonics the expansion stops at), the covariance within 7.4e-6 of its
/// square (the whole's less the sides' apart: the weave's two sides are mirror images, their
/// spreads the same). Held to about three times that.
#[test]
fn the_sides_of_the_jump_are_the_footprint_sides_averages() {
    let amp = P.da_dx() / (2.0 + P.r);
    let mut worst = [0.0f64; 3];
    for size in [0.3, 0.5, 0.75, 1.0, 3.0] {
        let f = turned(20.0, size, 0.8 * size);
        for i in 0..8 {
            let (x, y) = (0.0123 + 0.0371 * i as f64, 0.0457 - 0.0291 * i as f64);
            let got = weave::jump_sides(x, y, &P, &f, 32);
            let sides = brute_force_sides(x, y, &f, 300);
            let share = sides[0][0];
            let mut within = [0.0; 3];
            for (side, want) in [(0, got.gradient_plus), (1, got.gradient_minus)] {
                let [w, _, gx, gy, gxx, gyy, gxy, _] = sides[side];
                if w < 1e-3 {
                    continue;
                }
                let mean = [gx / w, gy / w];
                worst[1] =
                    worst[1].max((want[0] - mean[0]).abs().max((want[1] - mean[1]).abs()) / amp);
                within[0] += gxx - w * mean[0] * mean[0];
                within[1] += gxy - w * mean[0] * mean[1];
                within[2] += gyy - w * mean[1] * mean[1];
            }
            let l = got.within;
            let got_within = [
                l[0][0] * l[0][0] + l[1][0] * l[1][0],
                l[0][0] * l[0][1] + l[1][0] * l[1][1],
                l[0][1] * l[0][1] + l[1][1] * l[1][1],
            ];
            worst[0] = worst[0].max((got.plus - share).abs());
            for k in 0..3 {
                worst[2] = worst[2].max((got_within[k] - within[k]).abs() / (amp * amp));
            }
        }
    }
    eprintln!(
        "share {:.1e}, means {:.1e}, within {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(
        worst[0] <= 1e-3 && worst[1] <= 1e-3 && worst[2] <= 1e-2,
        "{worst:?}"
    );
}

/// The highlight over the footprint by brute force: the exact gradient at 160 x 160 points.
fn highlight_over(x: f64, y: f64, f: &Footprint, k: f64, h: [f64; 3], s: f64) -> f64 {
    let n = 160;
    let mut sum = 0.0;
    for u in 0..n {
        for v in 0..n {
            let (su, sv) = (
                (u as f64 + 0.5) / n as f64 - 0.5,
                (v as f64 + 0.5) / n as f64 - 0.5,
            );
            let (px, py) = (
                x + su * f.dx[0] + sv * f.dy[0],
                y + su * f.dx[1] + sv * f.dy[1],
            );
            let g = weave::weave_gradient(px, py, &P);
            sum += shade([-k * g[0], -k * g[1]], h, h, s).1;
        }
    }
    sum / (n * n) as f64
}

#[test]
fn the_band_limited_highlight_over_partial_and_whole_footprints() {
    let amp = P.da_dx() / (2.0 + P.r);
    let s = 256.0;
    let (_, tilted) = light_and_half(f64::to_radians(30.0), 0.0, 0.0);
    let mut report = Vec::new();
    for a in [0.3, 1.0] {
        for (hn, h) in [("mirror", [0.0, 0.0, 1.0]), ("15 degrees", tilted)] {
            for size in [0.05, 0.15, 0.3, 0.5, 0.75, 1.0, 2.0] {
                let f = turned(20.0, size, 0.8 * size);
                let (mut truth, mut rule, mut worst) = (0.0, 0.0, 0.0f64);
                let points: Vec<(f64, f64)> = (0..8)
                    .map(|i| (0.0123 + 0.0371 * i as f64, 0.0457 - 0.0291 * i as f64))
                    .collect();
                let rows: Vec<(f64, f64)> = points
                    .iter()
                    .map(|&(x, y)| {
                        (
                            highlight_over(x, y, &f, a / amp, h, s),
                            band_limited_highlight(x, y, &f, a / amp, h, s),
                        )
                    })
                    .collect();
                for (t, r) in &rows {
                    truth += t / rows.len() as f64;
                    rule += r / rows.len() as f64;
                }
                for (t, r) in &rows {
                    worst = worst.max((r - t).abs() / truth);
                }
                let line = format!(
                    "slope {a}, h {hn}, {size} periods ({}): mean {:.4} vs {:.4} ({:.2}x), worst {:.2} of the mean",
                    if weave::is_wide(&P, &f) { "wide" } else { "cut" },
                    rule,
                    truth,
                    rule / truth,
                    worst
                );
                eprintln!("{line}");
                report.push((size, rule / truth, worst, line));
            }
        }
    }
    // Measured (slopes 0.3 and 1, shininess 256, h on the normal and 15 degrees off it):
    // - whole footprints of 0.75 periods and more: the mean 0.78-1.23x the truth, a point
    //   within 0.6 of the mean;
    // - cut footprints (0.05-0.3 periods): 0.56-1.28x, a point within 2.3 of the mean: each
    //   piece's Gaussian is lit at few sigma points;
    // - half a period, the wide filter next to the switch: 0.74-1.53x. The footprint holds
    //   both sides of a jump line, whose slopes form two clusters; one Gaussian over both
    //   filled the gap between them, where the half vector may lie (up to 2.21x), so where
    //   the sides' means lie apart (JUMP_SIDES_APART_FROM) each side is lit on its own. Lit
    //   apart from a lower share on (0.05), these footprints came to 1.4-1.6x but those of
    //   0.75 periods went from 1.07x to 2.07x, and with each side's moments exact (a brute
    //   force) still 1.75x: a side's slopes over part of a cycle are not a Gaussian's.
    for (size, ratio, worst, line) in &report {
        let (low, high, spread) = match *size {
            s if s >= 0.75 => (0.75, 1.3, 0.6),
            s if s >= 0.5 => (0.7, 1.65, 2.5),
            _ => (0.5, 1.35, 2.5),
        };
        assert!(
            *ratio >= low && *ratio <= high && *worst <= spread,
            "{line}"
        );
    }
}
