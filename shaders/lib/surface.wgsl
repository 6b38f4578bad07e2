// The bumped surface at a pattern sample: the tangent frame, the normal methods (analytic,
// central differences, screen derivatives) and the sigma points of a filtered footprint.

// normalize() with a fallback: WGSL leaves normalize(0) undefined.
fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if !(len2 > 1e-20) || !(len2 < 1e30) {
        return fallback;
    }
    return v * inverseSqrt(len2);
}

// Tangent-space normal of the height field h bumped by k: normalize(-k dh/dx, -k dh/dy, 1).
fn bump_normal(gradient: vec2<f32>, k: f32) -> vec3<f32> {
    return safe_normalize(vec3<f32>(-k * gradient, 1.0), vec3<f32>(0.0, 0.0, 1.0));
}

// Fraction of a period the central-difference step never exceeds: a step of period / 16
// loses 2.6 % of a sinusoid's slope (sin(kh) / kh); a step of a period or more measures
// nothing of the wave.
const FD_MAX_STEP_PERIODS: f32 = 0.0625;

// Gradient by central differences of the height, per unit of surface length (`metric` turns
// the pattern step into one). Across the floor() jump it sees the groove as a spike: that is
// the method's honest behaviour. Per axis the step is the user's, raised to ~8 ulps of |p|
// (below that p + h rounds to p), and capped at FD_MAX_STEP_PERIODS of that axis's period
// (fd_step's smallest value, 1e-6, is a whole period at 6.3e6 rad per unit). The
// difference is divided by the step p + h - (p - h) actually taken, as rounded.
fn central_gradient(
    p: vec2<f32>,
    h_user: f32,
    dx: vec2<f32>,
    dy: vec2<f32>,
    metric: vec2<f32>,
) -> vec2<f32> {
    let period = 1.0 / pattern_frequency();
    let h = min(vec2<f32>(max(h_user, 1e-6 * max(abs(p.x), abs(p.y)))), FD_MAX_STEP_PERIODS * period);
    let x_hi = p.x + h.x;
    let x_lo = p.x - h.x;
    let y_hi = p.y + h.y;
    let y_lo = p.y - h.y;
    let dh = vec2<f32>(
        pattern_at(vec2<f32>(x_hi, p.y), dx, dy).height - pattern_at(vec2<f32>(x_lo, p.y), dx, dy).height,
        pattern_at(vec2<f32>(p.x, y_hi), dx, dy).height - pattern_at(vec2<f32>(p.x, y_lo), dx, dy).height,
    );
    // A step that rounded away entirely has dh = 0: no slope, not 0 / 0.
    let taken = vec2<f32>(x_hi - x_lo, y_hi - y_lo) * metric;
    return dh / max(taken, vec2<f32>(1e-30));
}

// The surface gradient from screen derivatives (Mikkelsen 2010, "Bump Mapping Unparametrized
// Surfaces on the GPU"): sigma_s, sigma_t are the world position's derivatives across the
// pixel, dh the height's; the result is expressed along T and B of `tbn`. Independent of the
// pattern coordinates' derivatives and of the metric, so any frame gets the right slope.
fn screen_gradient(dh: vec2<f32>, g: Geometry) -> vec2<f32> {
    let n = g.tbn[2];
    let r1 = cross(g.sigma_t, n);
    let r2 = cross(n, g.sigma_s);
    let det = dot(g.sigma_s, r1);
    if !(abs(det) > 1e-30) {
        return vec2<f32>(0.0);
    }
    let grad = (dh.x * r1 + dh.y * r2) / det;
    return vec2<f32>(dot(grad, g.tbn[0]), dot(grad, g.tbn[1]));
}

// Orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis,
// Revisited"): continuous everywhere except the sign flip at n.z = -0, never degenerate.
fn duff_basis(n: vec3<f32>) -> mat3x3<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3<f32>(b, s + n.y * n.y * a, -n.y);
    return mat3x3<f32>(t, bt, n);
}

// The paper's frame: tangent from a cross product with a fixed reference vector, swapped
// for another when it is (nearly) parallel to the normal.
fn reference_basis(n: vec3<f32>) -> mat3x3<f32> {
    let reference = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(n.y) > 0.99);
    let t = normalize(cross(reference, n));
    return mat3x3<f32>(t, cross(n, t), n);
}

// Tangent frame (T, B, N) from a unit normal and the mesh's UV tangent (w = handedness).
// Gram-Schmidt keeps T orthogonal to N; a tangent parallel to N or zero falls back to Duff.
fn tangent_frame(n: vec3<f32>, tangent: vec4<f32>) -> mat3x3<f32> {
    if params.frame_mode == FRAME_MODE_REFERENCE {
        return reference_basis(n);
    }
    if params.frame_mode == FRAME_MODE_DUFF {
        return duff_basis(n);
    }
    let t_raw = tangent.xyz - n * dot(n, tangent.xyz);
    if dot(t_raw, t_raw) < 1e-12 {
        return duff_basis(n);
    }
    let t = normalize(t_raw);
    let handedness = select(1.0, -1.0, tangent.w < 0.0);
    return mat3x3<f32>(t, cross(n, t) * handedness, n);
}

// Where the pattern lies on the surface at a fragment: the frame (T, B along increasing
// pattern x and y, N), the metric (surface length per pattern unit along T and B) and the
// world position's screen derivatives (for the screen-space normal).
struct Geometry {
    tbn: mat3x3<f32>,
    metric: vec2<f32>,
    sigma_s: vec3<f32>,
    sigma_t: vec3<f32>,
}

// The surface at one pattern sample: tangent-space normal, height and warp indicator. The
// screen method's derivatives need uniform control flow: every caller is reached through
// branches on uniforms and constants only.
struct Surface {
    n_tangent: vec3<f32>,
    height: f32,
    warp: f32,
}

// Lower-triangular L with L L^T = [[xx, xy], [xy, yy]], the matrix first made positive
// semi-definite (rounding may leave it slightly outside).
fn cholesky2(xx_in: f32, xy: f32, yy_in: f32) -> mat2x2<f32> {
    let xx = max(xx_in, 0.0);
    let yy = max(yy_in, 0.0);
    let sx = sqrt(xx);
    if sx <= 1e-6 * sqrt(xx + yy) || sx == 0.0 {
        return mat2x2<f32>(0.0, 0.0, 0.0, sqrt(yy));
    }
    let l10 = clamp(xy / sx, -sqrt(yy), sqrt(yy));
    return mat2x2<f32>(sx, l10, 0.0, sqrt(max(yy - l10 * l10, 0.0)));
}

// Sigma points per axis (`bl_sigma_points`): K x K normals are shaded and averaged. 3 x 3
// is not offered: its centre node (the flat normal, weight 1/9) over-brightens steep weaves.
fn sigma_count() -> u32 {
    return select(2u, 4u, params.bl_sigma_points == BL_SIGMA_POINTS_4X4);
}

// The tangent-space normal at sigma point i (0..K^2-1) of a gradient with mean g and spread
// L: g + L (z_i, z_j), z the K-point Gauss-Chebyshev nodes sqrt 2 cos((2j + 1) pi / 2K)
// (mean 0, variance 1; exact for a fully averaged sinusoid's arcsine distribution up to
// degree 2K - 1; K = 2 gives +-1).
fn sigma_normal(g: vec2<f32>, s: mat2x2<f32>, k: u32, i: u32) -> vec3<f32> {
    let z = vec2<f32>(chebyshev_node(i % k, k), chebyshev_node(i / k, k));
    return bump_normal(g + s * z, params.bump);
}

// Node j of the K-point rule above, for K = 1, 2 or 4.
fn chebyshev_node(j: u32, k: u32) -> f32 {
    let side = select(-1.0, 1.0, 2u * j + 1u < k);
    let outer = j == 0u || j == k - 1u;
    // sqrt 2 cos(pi / 8) and sqrt 2 cos(3 pi / 8).
    let four = select(0.5411961, 1.3065630, outer);
    return side * select(select(0.0, 1.0, k == 2u), four, k == 4u);
}

// The surface at phases c, the pattern itself there, with the analytic or the flat normal:
// a sample of supersampling or of the general filter's grid (`surface_at` would filter the
// pattern again under a filter, and reduces its point's phases again).
fn surface_sampled(c: array<Cycles, 2>, k: vec2<f32>, geo: Geometry) -> Surface {
    let y = weave_pattern(vec2<f32>(c[0].part, c[1].part));
    var n_t = vec3<f32>(0.0, 0.0, 1.0);
    if bump_mapping && normal_mode != NORMAL_MODE_FLAT {
        n_t = bump_normal(y.slope * k / geo.metric, params.bump);
    }
    return Surface(n_t, y.height, y.warp);
}

// The surface at p: the pattern point-sampled or filtered over the footprint (dx, dy), with
// the normal `normal_mode` takes.
fn surface_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, g: Geometry) -> Surface {
    let pat = pattern_at(p, dx, dy);
    // The slopes per unit of surface length: pattern units are surface length only where
    // the metric is 1 (`shade_bandlimited` and `piece_surface` divide by it likewise).
    let gradient = pat.gradient / g.metric;
    var n_t = vec3<f32>(0.0, 0.0, 1.0);
    if !bump_mapping {
        return Surface(n_t, pat.height, pat.warp);
    }
    switch normal_mode {
        case NORMAL_MODE_PAPER: {
            if aa_mode == AA_MODE_BANDLIMIT {
                n_t = paper_normal_filtered(pat);
            } else {
                n_t = paper_normal(p);
            }
        }
        case NORMAL_MODE_CENTRAL: {
            n_t = bump_normal(central_gradient(p, params.fd_step, dx, dy, g.metric), params.bump);
        }
        case NORMAL_MODE_FLAT: {
            // Flat: the pattern's colour on the geometric normal, the baseline that tells
            // what a normal method costs.
            n_t = vec3<f32>(0.0, 0.0, 1.0);
        }
        case NORMAL_MODE_SCREEN: {
            // Screen-space: the height's change across the pixel against the world
            // position's (`screen_gradient`).
            let dh = vec2<f32>(dpdx(pat.height), dpdy(pat.height));
            n_t = bump_normal(screen_gradient(dh, g), params.bump);
        }
        default: {
            n_t = bump_normal(gradient, params.bump);
        }
    }
    return Surface(n_t, pat.height, pat.warp);
}
