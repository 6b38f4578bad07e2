// Colour and light: the material at a sample, the lobes (Lambert, Blinn-Phong, Kajiya-Kay) and
// the average of a footprint's normals.

// What the light sees at a sample: the yarn colour, the direction the yarn runs in tangent
// space (warp along B, weft along T) and the height (for the grooves' occlusion).
struct Material {
    albedo: vec3<f32>,
    yarn: vec3<f32>,
    height: f32,
}

// The yarn's direction in tangent space where the warp shows by `warp` (0: weft, 1: warp).
fn yarn_direction(warp: f32) -> vec3<f32> {
    return safe_normalize(vec3<f32>(1.0 - warp, warp, 0.0), vec3<f32>(1.0, 0.0, 0.0));
}

// The light at a pixel in its tangent frame (T, B, N): towards the light (l), the half
// vector (h), and the intensity where the geometric surface faces the light, 0 elsewhere, so
// that bumps do not glint from behind (lit). Every normal of the pixel is lit by it, in
// tangent space, with no transform per normal.
struct Light {
    l: vec3<f32>,
    h: vec3<f32>,
    lit: f32,
}

// n: the geometric normal; tbn: the frame (without tangents, only its N is set, and every
// normal is N).
fn pixel_light(n: vec3<f32>, tbn: mat3x3<f32>, view_dir: vec3<f32>) -> Light {
    let l = frame.light.xyz;
    let h = safe_normalize(l + view_dir, n);
    let to_tangent = transpose(tbn);
    return Light(to_tangent * l, to_tangent * h, select(0.0, frame.light.w, dot(n, l) > 0.0));
}

// What the unit tangent-space normal nb receives of the light: the diffuse cosine (x), the
// Blinn-Phong lobe (y, where `highlight` asks for it) and the Kajiya-Kay sheen lobe (z) of a
// fibre along `yarn`. The colour is linear in them (`shade`), so the normals of one material
// average here, before it.
fn light_terms(nb: vec3<f32>, light: Light, yarn: vec3<f32>, highlight: bool) -> vec3<f32> {
    var terms = vec3<f32>(0.0);
    if diffuse {
        terms.x = max(dot(nb, light.l), 0.0);
    }
    if blinn_phong && highlight {
        terms.y = pow(max(dot(nb, light.h), 0.0), params.shininess);
    }
    if yarn_sheen {
        // Kajiya-Kay: a fibre reflects in a cone around its direction, so the highlight runs
        // across the yarn. The direction is kept tangent to the bumped surface.
        let t = safe_normalize(yarn - nb * dot(nb, yarn), vec3<f32>(0.0));
        let t_h = dot(t, light.h);
        let sin_th = sqrt(max(1.0 - t_h * t_h, 0.0));
        let facing = clamp(4.0 * dot(nb, light.l), 0.0, 1.0);
        terms.z = pow(sin_th, params.aniso_shininess) * facing;
    }
    return terms;
}

// How much of the sky and the light reaches a point of this height: the grooves (height 0)
// see less than the crowns.
fn groove_light(height: f32) -> f32 {
    if groove_occlusion {
        return mix(1.0 - params.occlusion_strength, 1.0, height);
    }
    return 1.0;
}

// The colour of material m under (averaged) light terms.
fn shade(terms: vec3<f32>, m: Material, light: Light) -> vec3<f32> {
    return shade_lit(terms, m.albedo, groove_light(m.height), light);
}

// The colour of `albedo` under light terms, the light reduced to `occlusion`.
fn shade_lit(terms: vec3<f32>, albedo: vec3<f32>, occlusion: f32, light: Light) -> vec3<f32> {
    let light_in = (params.ambient + frame.light.w * terms.x) * occlusion;
    var colour = albedo * light_in;
    if blinn_phong {
        colour += vec3<f32>(params.specular * terms.y * light.lit);
    }
    if yarn_sheen {
        colour += albedo * (params.aniso_strength * terms.z * light.lit);
    }
    return colour;
}

// The colour of a surface sample.
fn shade_surface(s: Surface, m: Material, light: Light) -> vec3<f32> {
    return shade(light_terms(s.n_tangent, light, m.yarn, true), m, light);
}

fn material_at(p: vec2<f32>, s: Surface) -> Material {
    return material_of(pattern_cycles(p), s);
}

// The same at phases c.
fn material_of(c: array<Cycles, 2>, s: Surface) -> Material {
    var m = Material(albedo_of(c, s.warp, vec2<f32>(0.0)), vec3<f32>(0.0), s.height);
    if yarn_sheen {
        m.yarn = yarn_direction(s.warp);
    }
    return m;
}

// What a pixel shows: its colour, and for the debug views the mean bumped normal (before
// normalising) and the mean height.
struct Shaded {
    colour: vec3<f32>,
    n_avg: vec3<f32>,
    height: f32,
}

// Below this (normal tilt across a piece)^2 x (sharpness of the lobes) one normal shades a
// piece as well as its sigma points would (the second-order term is under an 8-bit step).
const SPREAD_NEGLIGIBLE: f32 = 1e-3;

// How sharply the shading bends with the normal: the light's intensity times 1 for Lambert
// (an albedo is at most 1), plus the highlights' lobes.
fn shading_sharpness() -> f32 {
    var s = 1.0;
    if blinn_phong {
        s += params.specular * params.shininess;
    }
    if yarn_sheen {
        s += params.aniso_strength * params.aniso_shininess;
    }
    return max(frame.light.w, 1.0) * s;
}

// The Blinn-Phong lobe (n.h)^s at a pixel: h in the tangent frame, and the lobe's Laplace
// approximation in slope space (a normal of slope m is normalize(m, 1)): a Gaussian around
// h's slope with Hessian s h_z^2 (I - h_xy h_xy^T), stored as (xx, xy, yy).
// `variance` is the lobe's width in slope^2 across h, 1 / (s h_z^2).
struct Lobe {
    h: vec3<f32>,
    peak: vec2<f32>,
    hessian: vec3<f32>,
    variance: f32,
}

fn lobe_of(h: vec3<f32>) -> Lobe {
    // A half vector at or below the tangent plane lights nothing the lobe's width could
    // reach; its Gaussian is kept finite.
    let hz = max(h.z, 0.05);
    let k = params.shininess * hz * hz;
    let hessian = k * vec3<f32>(1.0 - h.x * h.x, -h.x * h.y, 1.0 - h.y * h.y);
    return Lobe(h, h.xy / hz, hessian, 1.0 / k);
}

// The part of a spread (slope variance `spread_var` per axis) that each of K x K sigma points
// keeps to widen its own highlight: the nodes are drawn in by sqrt(1 - r), so that theirs and
// the lobes' add up to the spread. A lobe narrower than the gaps between the nodes (variance
// about c x the spread's) falls between them otherwise, and the filtered highlight is lost;
// a lobe as wide as the gaps needs none of it. Against brute force in tests/suite/filter.rs.
fn lobe_residual(count: u32, spread_var: f32, lobe: Lobe) -> f32 {
    let c = select(select(0.0, 0.3, count == 2u), 0.15, count >= 3u);
    let gaps = c * spread_var;
    return c * gaps / max(gaps + lobe.variance, 1e-30);
}

// A lobe's widening by a spread of slopes with covariance r (xx, xy, yy): the Gaussians'
// convolution, its height q = det(I + S R)^-1/2 in (0, 1] and its Hessian (S^-1 + R)^-1 (the
// adjugate of M = S^-1 + R over det M); `bound`, that Hessian less q^4 S, bounds every lobe it
// widens: q exp(-d^T bound d / 2) at a distance d from the peak.
struct Widening {
    q: f32,
    hessian: vec3<f32>,
    bound: vec3<f32>,
}

fn widening_of(lobe: Lobe, r: vec3<f32>) -> Widening {
    let s = lobe.hessian;
    let sr_trace = s.x * r.x + 2.0 * s.y * r.y + s.z * r.z;
    let det_s = max(s.x * s.z - s.y * s.y, 0.0);
    let det_r = max(r.x * r.z - r.y * r.y, 0.0);
    let q = inverseSqrt(1.0 + sr_trace + det_s * det_r);
    let m = vec3<f32>(s.z, -s.y, s.x) / max(det_s, 1e-30) + r;
    let det_m = max(m.x * m.z - m.y * m.y, 1e-30);
    let hessian = vec3<f32>(m.z, -m.y, m.x) / det_m;
    let q2 = q * q;
    return Widening(q, hessian, hessian - q2 * q2 * s);
}

// d^T A d for the symmetric A = (xx, xy, yy).
fn quadratic(a: vec3<f32>, d: vec2<f32>) -> f32 {
    return a.x * d.x * d.x + 2.0 * a.y * d.x * d.y + a.z * d.y * d.y;
}

// The lobe of the normals around slope m, widened by `w`: the lobe's Gaussian convolved with
// the spread's, times the exact lobe's departure from its Gaussian at m. That departure is
// kept whole where the spread is 0 (the lobe is then (n.h)^s exactly) and only where it dims
// as the spread grows: the exact lobe's tails are heavier than its Gaussian's, and a spread
// wide against the lobe would carry them across the whole distribution.
fn lobe_widened(lobe: Lobe, w: Widening, m: vec2<f32>) -> f32 {
    let d = m - lobe.peak;
    let nh = (dot(m, lobe.h.xy) + lobe.h.z) * inverseSqrt(1.0 + dot(m, m));
    let departure = params.shininess * log(max(nh, 1e-30)) + 0.5 * quadratic(lobe.hessian, d);
    let q2 = w.q * w.q;
    let kept = min(departure, q2 * q2 * departure);
    return w.q * exp(min(kept - 0.5 * quadratic(w.hessian, d), 0.0));
}

// The slope of sigma point i's highlight: the node g + L z drawn in by `drawn_in`, as the
// bumped normal's slope (n = normalize(slope, 1)).
fn lobe_slope(g: vec2<f32>, spread: mat2x2<f32>, k: u32, i: u32, drawn_in: f32) -> vec2<f32> {
    let z = vec2<f32>(chebyshev_node(i % k, k), chebyshev_node(i / k, k));
    return -params.bump * (g + drawn_in * (spread * z));
}

// A highlight under this (linear colour) is dropped: half an 8-bit step of sRGB where sRGB is
// steepest (1 / (2 x 255 x 12.92), at black), so what is dropped moves no pixel by as much.
const HIGHLIGHT_UNSEEN: f32 = 1.5e-4;

// The normals of a gradient g with spread L (both per unit of surface length), lit with
// material m and averaged: `count` x `count` sigma points g + L (z_i, z_j) (see
// `sigma_normal`), or g alone where the spread is negligible. The highlight is lit at the
// same points drawn in, each with its lobe widened by what is left of the spread
// (`lobe_residual`), or as it is at a single point.
fn shade_spread(
    tbn: mat3x3<f32>,
    g: vec2<f32>,
    spread: mat2x2<f32>,
    count: u32,
    m: Material,
    light: Light,
) -> Shaded {
    if !bump_mapping || normal_mode == NORMAL_MODE_FLAT {
        let up = vec3<f32>(0.0, 0.0, 1.0);
        return Shaded(shade(light_terms(up, light, m.yarn, true), m, light), tbn[2], m.height);
    }
    let tilt = params.bump * (length(spread[0]) + length(spread[1]));
    // The count is a loop bound, not an `if`: a SIMD rasteriser that runs both sides of a
    // branch (llvmpipe does) still ends a loop when no pixel of the group needs another
    // pass, so the sigma points cost only where some pixel needs them.
    let per_axis = select(count, 1u, tilt * tilt * shading_sharpness() < SPREAD_NEGLIGIBLE);
    let total = per_axis * per_axis;
    var terms = vec3<f32>(0.0);
    var normals = vec3<f32>(0.0);
    // The slopes' covariance k^2 L L^T, and the part of it left to each lobe.
    let kl = params.bump * spread;
    let cov = vec3<f32>(
        dot(vec2<f32>(kl[0].x, kl[1].x), vec2<f32>(kl[0].x, kl[1].x)),
        dot(vec2<f32>(kl[0].x, kl[1].x), vec2<f32>(kl[0].y, kl[1].y)),
        dot(vec2<f32>(kl[0].y, kl[1].y), vec2<f32>(kl[0].y, kl[1].y)),
    );
    let lobe = lobe_of(light.h);
    let residual = lobe_residual(per_axis, 0.5 * (cov.x + cov.z), lobe);
    let widened = residual > 0.0;
    let drawn_in = sqrt(1.0 - residual);
    let wide = widening_of(lobe, residual * cov);
    var nh_max = 0.0;
    var reach = 3.4e38;
    for (var i = 0u; i < total; i++) {
        let nb = sigma_normal(g, spread, per_axis, i);
        terms += light_terms(nb, light, m.yarn, false);
        normals += nb;
        if blinn_phong {
            nh_max = max(nh_max, dot(nb, light.h));
            let d = lobe_slope(g, spread, per_axis, i, drawn_in) - lobe.peak;
            reach = min(reach, quadratic(wide.bound, d));
        }
    }
    // The highlight's lobes, where one of them can reach HIGHLIGHT_UNSEEN: where none does,
    // each lobe, and so their mean, adds less to the colour. A loop bound, so a group of
    // pixels none of which sees the highlight takes one masked pass, not `total`.
    let largest = select(
        pow(max(nh_max, 0.0), params.shininess),
        wide.q * exp(-0.5 * max(reach, 0.0)),
        widened,
    );
    let seen = params.specular * largest * light.lit > HIGHLIGHT_UNSEEN;
    let lobes = select(0u, total, blinn_phong && seen);
    for (var i = 0u; i < lobes; i++) {
        if widened {
            terms.y += lobe_widened(lobe, wide, lobe_slope(g, spread, per_axis, i, drawn_in));
        } else {
            let nb = sigma_normal(g, spread, per_axis, i);
            terms.y += pow(max(dot(nb, light.h), 0.0), params.shininess);
        }
    }
    let w = 1.0 / f32(total);
    return Shaded(shade(terms * w, m, light), tbn * (normals * w), m.height);
}
