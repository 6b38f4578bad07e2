// The entry points: the vertex stages, the fragment stages of a frame (and of a filtered
// frame drawn split, see `filter_path`), parallax, supersampling, the debug views and the
// probes.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) pattern: vec2<f32>,
    // (|dP/dx|, |dP/dy|): surface length per pattern unit along T and B (see src/mesh.rs).
    @location(4) metric: vec2<f32>,
}

// A vertex without its tangent and metric: what `vs_plain` reads when no effect needs the
// frame.
struct PlainVertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(3) pattern: vec2<f32>,
}

struct VertexOut {
    @invariant @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) pattern: vec2<f32>,
    @location(4) metric: vec2<f32>,
}

fn vertex_out(position: vec3<f32>, normal: vec3<f32>, pattern: vec2<f32>) -> VertexOut {
    // The mesh lives in world space (identity model matrix).
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = safe_normalize(normal, vec3<f32>(0.0, 0.0, 1.0));
    out.tangent = vec4<f32>(0.0);
    out.pattern = pattern;
    out.metric = vec2<f32>(1.0);
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    // The frame is made orthonormal here; the fragment stage re-orthonormalises after
    // interpolation.
    var out = vertex_out(v.position, v.normal, v.pattern);
    let frame_vs = tangent_frame(out.normal, v.tangent);
    out.tangent = vec4<f32>(frame_vs[0], select(1.0, -1.0, v.tangent.w < 0.0));
    out.metric = v.metric;
    return out;
}

@vertex
fn vs_plain(v: PlainVertexIn) -> VertexOut {
    return vertex_out(v.position, v.normal, v.pattern);
}

fn finite3(v: vec3<f32>) -> bool {
    // NaN fails every comparison; the bound catches Inf.
    return all(abs(v) < vec3<f32>(1e30));
}

// The view's cosine below which the travel is cut (87 degrees from the normal: 20 depths).
const PARALLAX_MIN_COS: f32 = 0.05;

// Parallax occlusion mapping: where the view ray through p first meets the height field
// sunk `parallax_depth` below the surface, found in `parallax_steps` layers and refined
// linearly between the last two. The march stops at the first layer under the surface: a
// group of pixels all of whose rays have met it takes no more layers (control flow
// reconverges after a loop, as WGSL's uniformity analysis has it, so the screen normal's
// derivatives after it stay uniform). Rays beyond 87 degrees from the normal are limited to
// 20 depths of travel, so the shift stays bounded and finite at the horizon. The ray's run
// along the surface becomes pattern units through the metric. Where the pixel is filtered
// the ray meets the filtered height over the footprint (dx, dy), so the shift does not alias
// where the shading does not. Each layer's phases are p's moved along the ray
// (`cycles_moved`), not reduced again from its position.
fn parallax_shift(
    p: vec2<f32>,
    g: Geometry,
    view_dir: vec3<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
) -> vec2<f32> {
    let tbn = g.tbn;
    let v = vec3<f32>(dot(view_dir, tbn[0]), dot(view_dir, tbn[1]), dot(view_dir, tbn[2]));
    let steps = u32(clamp(round(params.parallax_steps), 1.0, 64.0));
    let layer = 1.0 / f32(steps);
    let delta = -v.xy / g.metric / max(v.z, PARALLAX_MIN_COS) * params.parallax_depth * layer;
    let start = pattern_cycles(p);
    var q = p;
    var gap = 1.0 - parallax_height(start, dx, dy);
    var prev_q = p;
    var prev_gap = gap;
    for (var i = 1u; i <= steps; i++) {
        if gap <= 0.0 {
            break;
        }
        prev_q = q;
        prev_gap = gap;
        let run = f32(i) * delta;
        q = p + run;
        gap = (1.0 - parallax_height(cycles_moved(start, run), dx, dy)) - f32(i) * layer;
    }
    if gap <= 0.0 && prev_gap > 0.0 {
        return mix(prev_q, q, prev_gap / (prev_gap - gap));
    }
    return q;
}

// The height the parallax ray meets at phases c: filtered over the footprint where the pixel
// is filtered (band-limited or prefiltered), else the pattern's at the point.
fn parallax_height(c: array<Cycles, 2>, dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let t = vec2<f32>(c[0].part, c[1].part);
    if aa_mode == AA_MODE_BANDLIMIT {
        return pattern_filtered(t, dx, dy, bandlimit_harmonics()).height;
    }
    if aa_mode == AA_MODE_PREFILTER {
        return height_prefiltered(c, dx, dy);
    }
    return weave_pattern(t).height;
}

// Samples per axis of the supersampling option (`ss_grid` indexes 2x2 .. 8x8, 16x16, 32x32).
fn ss_grid_size() -> u32 {
    return select(min(params.ss_grid, 6u) + 2u, select(16u, 32u, params.ss_grid >= 8u), params.ss_grid >= 7u);
}

// The k-th of the g x g supersampling offsets, row by row, across the pixel ([-0.5, 0.5)^2
// of its footprint).
fn ss_offset(k: u32, g: u32) -> vec2<f32> {
    return (vec2<f32>(f32(k % g), f32(k / g)) + 0.5) * (1.0 / f32(g)) - 0.5;
}

const MAGENTA: vec4<f32> = vec4<f32>(1.0, 0.0, 1.0, 1.0);

// The split draw (see `filter_path`): the depth alone first (colour writes off), then the
// stencil marked where the footprint takes the filter's long path, as `shade_bandlimited`
// and `shade_prefiltered` decide.
@fragment
fn fs_depth() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}

@fragment
fn fs_classify(in: VertexOut) -> @location(0) vec4<f32> {
    keep_if_long(in);
    return vec4<f32>(0.0);
}

// Keeps the fragments whose footprint takes the filter's long path: the stencil marks those.
fn keep_if_long(in: VertexOut) {
    let dx = dpdx(in.pattern);
    let dy = dpdy(in.pattern);
    var long = is_wide(reach_in_e(dx, dy));
    if aa_mode == AA_MODE_PREFILTER {
        long = prefilter_sampled_share(footprint_threads(dx, dy)) < 1.0;
    }
    if !long {
        discard;
    }
}

// The `_bits` entry points draw the same pixels into a 32-bit unsigned target, as the bits of
// their f32s (see `float_bits`): the host reads the unclamped linear colour so on every adapter.
@fragment
fn fs_depth_bits() -> @location(0) vec4<u32> {
    return vec4<u32>(0u);
}

@fragment
fn fs_classify_bits(in: VertexOut) -> @location(0) vec4<u32> {
    keep_if_long(in);
    return vec4<u32>(0u);
}

// The view direction, the normal and the tangent a fragment is shaded with. Interpolated
// normals can shrink to zero between opposite vertices; back faces see the flipped normal so
// the bump still faces the viewer, and the flipped handedness, so that B = N x T w still
// points along increasing pattern y.
struct Facing {
    view_dir: vec3<f32>,
    n: vec3<f32>,
    tangent: vec4<f32>,
}

fn facing_surface(in: VertexOut, front: bool) -> Facing {
    let view_dir = safe_normalize(frame.eye.xyz - in.world, vec3<f32>(0.0, 0.0, 1.0));
    var n = safe_normalize(in.normal, view_dir);
    var tangent = in.tangent;
    if !front {
        n = -n;
        tangent.w = -tangent.w;
    }
    return Facing(view_dir, n, tangent);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    return shade_pixel(in, front);
}

@fragment
fn fs_main_bits(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<u32> {
    return float_bits(shade_pixel(in, front));
}

// Whether the normal is the pattern's at the point alone (analytic, flat, or no bump), which
// the filters and the samples of a grid evaluate themselves; central differences, the
// screen's and the paper's take their own points.
fn pointwise_normal() -> bool {
    return !bump_mapping || normal_mode == NORMAL_MODE_ANALYTIC || normal_mode == NORMAL_MODE_FLAT;
}

fn shade_pixel(in: VertexOut, front: bool) -> vec4<f32> {
    // The pixel footprint in pattern space and in the world, taken first, in uniform
    // control flow.
    let dx = dpdx(in.pattern);
    let dy = dpdy(in.pattern);
    let sigma_s = dpdx(in.world);
    let sigma_t = dpdy(in.world);
    let facing = facing_surface(in, front);
    let view_dir = facing.view_dir;
    let n = facing.n;
    let tangent = facing.tangent;
    // Without the tangent frame, tbn * (0, 0, 1) is still the normal.
    var tbn = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), n);
    if with_tangents {
        tbn = tangent_frame(n, tangent);
    }
    // Surface length per pattern unit along T and B. Set to 1 it is the unit-tangent bump,
    // which tests/normal_reference.rs shows failing on the sphere.
    let metric = in.metric;
    let geo = Geometry(tbn, metric, sigma_s, sigma_t);
    var p = in.pattern;
    if parallax {
        p = parallax_shift(p, geo, view_dir, dx, dy);
    }
    let light = pixel_light(n, tbn, view_dir);

    var colour = vec3<f32>(0.0);
    var n_avg = vec3<f32>(0.0);
    var height = 0.0;
    if aa_mode == AA_MODE_SUPERSAMPLE {
        // n x n samples of the pattern on a grid over the footprint, shaded and averaged.
        // Where the normal is the pattern's at the point alone, a sample is the general
        // filter's, at phases moved from the centre's; the other normals take the point.
        let g = ss_grid_size();
        let centre = pattern_cycles(p);
        let k_repeats = pattern_frequency();
        for (var k = 0u; k < g * g; k++) {
            let o = ss_offset(k, g);
            var s: Surface;
            var m: Material;
            if pointwise_normal() {
                let c = footprint_point_cycles(centre, o, dx, dy);
                s = surface_sampled(c, k_repeats, geo);
                m = material_of(c, s);
            } else {
                let q = p + o.x * dx + o.y * dy;
                s = surface_at(q, dx, dy, geo);
                m = material_at(q, s);
            }
            colour += shade_surface(s, m, light);
            n_avg += tbn * s.n_tangent;
            height += s.height;
        }
        let w = 1.0 / f32(g * g);
        colour *= w;
        n_avg *= w;
        height *= w;
    } else if aa_mode == AA_MODE_BANDLIMIT && pointwise_normal() {
        let s = shade_bandlimited(p, dx, dy, geo, light);
        colour = s.colour;
        n_avg = s.n_avg;
        height = s.height;
    } else if aa_mode == AA_MODE_PREFILTER && pointwise_normal() {
        let s = shade_prefiltered(p, dx, dy, geo, light);
        colour = s.colour;
        n_avg = s.n_avg;
        height = s.height;
    } else {
        let s = surface_at(p, dx, dy, geo);
        n_avg = tbn * s.n_tangent;
        colour = shade_surface(s, material_at(p, s), light);
        height = s.height;
    }
    return view_colour(colour, n_avg, safe_normalize(n_avg, n), height, tbn, p);
}

// What the `debug_view` effect shows of a shaded pixel: the colour, or one of its inputs.
// `n_avg` is the (mean) bumped normal before normalising, `n_world` after.
fn view_colour(
    colour: vec3<f32>,
    n_avg: vec3<f32>,
    n_world: vec3<f32>,
    height: f32,
    tbn: mat3x3<f32>,
    p: vec2<f32>,
) -> vec4<f32> {
    // An if chain on the override, not a switch: the code-absent builds of `bench effects`
    // drop the branches of an `if` on a constant.
    if debug_view == DEBUG_VIEW_HEIGHT {
        return vec4<f32>(vec3<f32>(height), 1.0);
    }
    if debug_view == DEBUG_VIEW_NORMAL {
        return vec4<f32>(n_world * 0.5 + 0.5, 1.0);
    }
    if debug_view == DEBUG_VIEW_TANGENT {
        // The tangent frame: T in red-green-blue as a direction.
        return vec4<f32>(tbn[0] * 0.5 + 0.5, 1.0);
    }
    if debug_view == DEBUG_VIEW_UV {
        return vec4<f32>(fract(p), 0.0, 1.0);
    }
    if debug_view == DEBUG_VIEW_CHECK {
        // Check: magenta where anything is non-finite or outside its range (height outside
        // [0, 1], a (mean) normal longer than 1, a negative colour); cyan where the colour
        // clips above 1 on an 8-bit display; elsewhere the picture in grey.
        let bad = !finite3(colour) || !finite3(n_avg) || !(abs(height - 0.5) <= 0.5001)
            || !(dot(n_avg, n_avg) <= 1.001) || any(colour < vec3<f32>(0.0));
        if bad {
            return MAGENTA;
        }
        if any(colour > vec3<f32>(1.0)) {
            return vec4<f32>(0.0, 1.0, 1.0, 1.0);
        }
        return vec4<f32>(vec3<f32>(0.8 * dot(colour, vec3<f32>(0.2126, 0.7152, 0.0722))), 1.0);
    }
    if !finite3(colour) {
        // Never put NaN on screen: a non-finite result shows as magenta.
        return MAGENTA;
    }
    return vec4<f32>(colour, 1.0);
}


// ---------------------------------------------------------------------------------------
// Probe: weave_sample at each input point, for tests against the f64 twin; the fourth
// channel is the phase of a in cycles as the shader feeds it to sin (see `pattern_phase`).
// ---------------------------------------------------------------------------------------

@group(1) @binding(0) var<storage, read> probe_points: array<vec2<f32>>;
@group(1) @binding(1) var<storage, read_write> probe_values: array<vec4<f32>>;

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&probe_points) {
        return;
    }
    let s = weave_sample(probe_points[i]);
    probe_values[i] = vec4<f32>(s, pattern_phase(probe_points[i]).x);
}

// ---------------------------------------------------------------------------------------
// Probe of the filters: the pattern over a footprint as each filter gives it, and as a
// quadrature of the weave file's own pattern gives it, for tests of the filters on the GPU.
// Sample i is probe_points[3i] (the point), [3i + 1] and [3i + 2] (the footprint's edges
// dx, dy: the parallelogram p + s dx + t dy, s and t in [-1/2, 1/2]); out [3i] the height,
// the gradient per pattern unit and the warp's share, [3i + 1] the gradient's covariance
// (xx, xy, yy) inside the footprint.
// ---------------------------------------------------------------------------------------

// The quadrature's points: a Fibonacci lattice of F_21 points, step F_20. Its rows run
// askew to both axes, so unlike a square grid's they never line up with a jump of the weave
// (a thread's edge, along x or y), where a grid's midpoint rule errs by a whole row.
const PROBE_QUADRATURE_POINTS: u32 = 10946u;
const PROBE_QUADRATURE_STEP: u32 = 6765u;

fn probe_footprint(i: u32) -> array<vec2<f32>, 3> {
    return array<vec2<f32>, 3>(probe_points[3u * i], probe_points[3u * i + 1u], probe_points[3u * i + 2u]);
}

fn probe_count() -> u32 {
    return arrayLength(&probe_points) / 3u;
}

fn probe_write(i: u32, f: Pattern) {
    let cov = f.spread * transpose(f.spread);
    probe_values[3u * i] = vec4<f32>(f.height, f.gradient, f.warp);
    probe_values[3u * i + 1u] = vec4<f32>(cov[0][0], cov[0][1], cov[1][1], 0.0);
}

@compute @workgroup_size(64)
fn probe_bandlimited(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= probe_count() {
        return;
    }
    let f = probe_footprint(id.x);
    probe_write(id.x, pattern_filtered(pattern_phase(f[0]), f[1], f[2], bandlimit_harmonics()));
}

@compute @workgroup_size(64)
fn probe_prefiltered(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= probe_count() {
        return;
    }
    let f = probe_footprint(id.x);
    probe_write(id.x, pattern_prefiltered(pattern_cycles(f[0]), f[1], f[2]));
}

@compute @workgroup_size(64)
fn probe_quadrature(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= probe_count() {
        return;
    }
    let f = probe_footprint(id.x);
    let k = pattern_frequency();
    let n = PROBE_QUADRATURE_POINTS;
    // The gradients' moments are taken about the centre's gradient: the covariance is then a
    // difference of moments of the spread alone, not of the gradient's own size, so it does
    // not cancel to a negative variance where the spread is small (a footprint of no area:
    // exactly 0).
    let shift = yarn_at(f[0]).slope * k;
    var first = vec4<f32>(0.0);
    var second = vec3<f32>(0.0);
    for (var i = 0u; i < n; i++) {
        let lattice = vec2<f32>(f32(i), f32((i * PROBE_QUADRATURE_STEP) % n)) + 0.5;
        let st = lattice / f32(n) - 0.5;
        let y = yarn_at(f[0] + st.x * f[1] + st.y * f[2]);
        let d = y.slope * k - shift;
        first += vec4<f32>(y.height, d, y.warp);
        second += vec3<f32>(d.x * d.x, d.x * d.y, d.y * d.y);
    }
    let w = 1.0 / f32(n);
    let mean = first * w;
    let cov = second * w - vec3<f32>(mean.y * mean.y, mean.y * mean.z, mean.z * mean.z);
    probe_values[3u * id.x] = vec4<f32>(mean.x, mean.yz + shift, mean.w);
    probe_values[3u * id.x + 1u] = vec4<f32>(cov, 0.0);
}

// Probe of parallax: sample i is probe_points[3i] (the point), [3i + 1] and [3i + 2].x (the
// direction to the eye in the tangent frame); out [3i] the shifted point, on a flat frame of
// unit tangents (the plane's), the height point-sampled.
@compute @workgroup_size(64)
fn probe_parallax(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= probe_count() {
        return;
    }
    let f = probe_footprint(id.x);
    let flat_frame = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    let geo = Geometry(flat_frame, vec2<f32>(1.0), vec3<f32>(0.0), vec3<f32>(0.0));
    let view = vec3<f32>(f[1], f[2].x);
    probe_values[3u * id.x] = vec4<f32>(parallax_shift(f[0], geo, view, vec2<f32>(0.0), vec2<f32>(0.0)), 0.0, 0.0);
}
