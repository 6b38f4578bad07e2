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
    var m = Material(albedo_at(p, s.warp, vec2<f32>(0.0)), vec3<f32>(0.0), s.height);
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

// A highlight under this (linear colour) is dropped: half an 8-bit step of sRGB where sRGB is
// steepest (1 / (2 x 255 x 12.92), at black), so what is dropped moves no pixel by as much.
const HIGHLIGHT_UNSEEN: f32 = 1.5e-4;

// Below this (normal tilt across a piece)^2 x (sharpness of the lobes) one normal shades a
// piece as well as its sigma points would (the second-order term is under an 8-bit step).
const SPREAD_NEGLIGIBLE: f32 = 1e-3;

// How sharply the shading bends with the normal: 1 for Lambert, plus the highlights' lobes.
fn shading_sharpness() -> f32 {
    var s = 1.0;
    if blinn_phong {
        s += params.specular * params.shininess;
    }
    if yarn_sheen {
        s += params.aniso_strength * params.aniso_shininess;
    }
    return s;
}

// The normals of a gradient g with spread L (both per unit of surface length), lit with
// material m and averaged: `count` x `count` sigma points g + L (z_i, z_j) (see
// `sigma_normal`), or g alone where the spread is negligible.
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
    var nh_max = 0.0;
    for (var i = 0u; i < total; i++) {
        let nb = sigma_normal(g, spread, per_axis, i);
        terms += light_terms(nb, light, m.yarn, false);
        normals += nb;
        nh_max = max(nh_max, dot(nb, light.h));
    }
    // The highlight's lobes, where one of the normals sees it: where none does, each lobe,
    // and so their mean, adds less than HIGHLIGHT_UNSEEN to the colour. A loop bound, so a
    // group of pixels none of which sees the highlight takes one masked pass, not `total`.
    let seen = params.specular * pow(nh_max, params.shininess) * light.lit > HIGHLIGHT_UNSEEN;
    let lobes = select(0u, total, blinn_phong && seen);
    for (var i = 0u; i < lobes; i++) {
        let nb = sigma_normal(g, spread, per_axis, i);
        terms.y += pow(max(dot(nb, light.h), 0.0), params.shininess);
    }
    let w = 1.0 / f32(total);
    return Shaded(shade(terms * w, m, light), tbn * (normals * w), m.height);
}
