// The general filter (`aa_mode = prefilter`), for any weave file's pattern. On every load and
// parameter change the renderer bakes one repeat of `weave_pattern` (`bake_surface`, the
// entry point the material maps are baked with) into a mip chain of its LEAN moments (Olano
// and Baker 2010): the height, the slope per repeat, the slope's second moments and the warp's
// share, each texel the average over its own area and each level the exact average of the
// one below (src/gpu/prefilter.rs). A pixel reads them over its footprint: a grid of
// trilinear taps, rows along the footprint's long axis, each tap about square; a footprint
// under a texel or two reads the pattern itself, blended continuously into the taps. The
// moments' covariance is the spread the sigma points shade, so the highlight of a minified
// weave widens instead of aliasing. A pixel whose footprint holds a thread or two samples the
// pattern itself instead (`shade_prefiltered`).

@group(3) @binding(0) var prefilter_sampler: sampler;
// Height, slope per repeat along x and y, the grooves' occlusion (unused here).
@group(3) @binding(1) var prefilter_surface: texture_2d<f32>;
// The slope's second moments per repeat^2 (xx, xy, yy), the warp's share.
@group(3) @binding(2) var prefilter_moments: texture_2d<f32>;

// Footprint length (texels of the base level) up to which a pixel reads the pattern itself,
// and from which it reads the taps alone; between them it blends the two.
const PREFILTER_DIRECT_UP_TO: f32 = 1.0;
const PREFILTER_TAPS_FROM: f32 = 2.0;

// The moments of the pattern over a footprint: what the taps and the pattern itself give, and
// what the blend of the two mixes.
struct FootprintMoments {
    // Height, slope per repeat (x, y), warp's share.
    first: vec4<f32>,
    // Slope second moments per repeat^2: xx, xy, yy.
    second: vec3<f32>,
}

// How the taps of a footprint are laid: a grid of `count.x` taps along its long axis by
// `count.y` across it, from `start` in steps `step_long` and `step_short` (map coordinates),
// each read at mip level `lod`; `taps_weight` how much of the pixel they give (the rest is the
// pattern itself at each tap).
struct Taps {
    start: vec2<f32>,
    step_long: vec2<f32>,
    step_short: vec2<f32>,
    count: vec2<u32>,
    lod: f32,
    taps_weight: f32,
    // Whether the taps are shaded each on its own (the footprint is under a repeat long).
    apart: bool,
}

// Taps along a footprint's long axis at most: beyond this anisotropy the taps widen,
// blurring across the short axis.
const PREFILTER_MAX_TAPS: u32 = 8u;

// The side of the grid a footprint of a thread or two is sampled on (`pf_grid`: 2x2 to 8x8),
// the accuracy knob of the nearly resolved pixel, whose cost grows as its square.
// Option i is (i + 2) x (i + 2) up to 6x6, then 8x8.
fn prefilter_grid_side() -> u32 {
    return select(params.pf_grid + 2u, 8u, params.pf_grid >= 5u);
}

// Taps across a footprint shaded tap by tap: one fewer than the grid's side, at most 4, so
// that 6x6 and 8x8 refine the sampled footprints alone and the taps stay as at 5x5.
fn prefilter_across() -> u32 {
    return min(prefilter_grid_side(), 5u) - 1u;
}

// The taps of the box footprint p + s dx_t + t dy_t (s, t in [-1/2, 1/2]) whose edges, in
// texels of the base level, are a and b, centred on map coordinate uv. The box's covariance
// (a a^T + b b^T) / 12 has variances l1 >= l2 along its axes. A trilinear tap at level lod
// averages over a spread of variance 4^lod / 4 texels^2 (a texel's box of side 2^lod and
// the linear interpolation between texels). Under a repeat long, the taps split the short
// axis into `prefilter_across()` where it spans PREFILTER_SPLIT_FROM texels or more (fewer
// where the footprint is long), and longer ones into cells of PREFILTER_POOLED_CELL repeats
// (a few taps in all); the long axis takes as many as keep each tap about square;
// their spread and each tap's own add up to the box's along each axis.
fn prefilter_taps(uv: vec2<f32>, a: vec2<f32>, b: vec2<f32>, side: f32) -> Taps {
    let cxx = (a.x * a.x + b.x * b.x) / 12.0;
    let cxy = (a.x * a.y + b.x * b.y) / 12.0;
    let cyy = (a.y * a.y + b.y * b.y) / 12.0;
    let mid = 0.5 * (cxx + cyy);
    let half_gap = sqrt(max(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy, 0.0));
    // A non-finite footprint (a degenerate derivative) is as wide as the whole repeat.
    let finite = mid < 1e12;
    let l1 = select(side * side, mid + half_gap, finite);
    let l2 = select(side * side, max(mid - half_gap, 0.0), finite);
    // The long axis: the eigenvector of l1, from the better conditioned of its two forms.
    // Where the spread is about as wide both ways it says nothing of the box's turn (a
    // square turned 45 degrees has the covariance of an upright one), and the grid turns to
    // the box's longer edge instead, so that its taps cover the box itself.
    var axis = select(vec2<f32>(cxy, l1 - cxx), vec2<f32>(l1 - cyy, cxy), cxx >= cyy);
    axis = select(vec2<f32>(1.0, 0.0), normalize(axis), finite && dot(axis, axis) > 1e-30);
    let edge = select(b, a, dot(a, a) >= dot(b, b));
    if finite && dot(edge, edge) > 1e-30 {
        let along = normalize(edge) * sign(dot(edge, axis) + 1e-30);
        let eigen = clamp((sqrt(l1 / max(l2, 1e-30)) - 1.0) / (PREFILTER_EIGEN_FROM - 1.0), 0.0, 1.0);
        let turned = mix(along, axis, eigen);
        axis = select(axis, normalize(turned), dot(turned, turned) > 1e-30);
    }
    // Shaded tap by tap (see `shade_prefiltered`) under a repeat long, where a split of the
    // short axis pays.
    let length_texels = sqrt(12.0 * l1);
    let apart = length_texels < side;
    let split = apart && 12.0 * l2 >= PREFILTER_SPLIT_FROM * PREFILTER_SPLIT_FROM;
    let ratio = sqrt(l1 / max(l2, 1e-12));
    // At most three times the taps of a square footprint's grid (n2^2 ratio taps in all,
    // each about square): a long footprint takes fewer across it. At a grazing view its
    // taps along it keep 4x4 supersampling's error, where 4 x 8 of them cost 3x its time.
    let most = 3.0 * f32(prefilter_across() * prefilter_across());
    let budget = u32(clamp(floor(sqrt(most / ratio)), 1.0, 4.0));
    // A pooled footprint under PREFILTER_POOLED_UP_TO repeats wide splits its short axis into
    // cells of at most PREFILTER_POOLED_CELL repeats, so that its taps sum to the box's own
    // average of the repeat's harmonics; a wider one's box leaves little of them.
    let short_repeats = sqrt(12.0 * l2) / side;
    let cells = u32(max(ceil(short_repeats / PREFILTER_POOLED_CELL), 1.0));
    let pooled_budget = u32(clamp(floor(sqrt(PREFILTER_POOLED_MOST / ratio)), 1.0, 4.0));
    let pooled_across = select(1u, min(cells, pooled_budget), finite && short_repeats < PREFILTER_POOLED_UP_TO);
    let across = select(pooled_across, min(prefilter_across(), budget), split);
    let n2 = f32(across);
    let n1 = clamp(ceil(n2 * ratio), 1.0, f32(PREFILTER_MAX_TAPS));
    let tap_var = max(l2 / (n2 * n2), l1 / (n1 * n1));
    let lod = 0.5 * log2(max(4.0 * tap_var, 1e-6));
    // n equal steps of length d: their spread is d^2 (n^2 - 1) / 12.
    let d1 = sqrt(max(12.0 * (l1 - tap_var) / max(n1 * n1 - 1.0, 1.0), 0.0));
    let d2 = sqrt(max(12.0 * (l2 - tap_var) / max(n2 * n2 - 1.0, 1.0), 0.0));
    let step_long = axis * d1 / side;
    let step_short = vec2<f32>(-axis.y, axis.x) * d2 / side;
    let start = uv - 0.5 * (n1 - 1.0) * step_long - 0.5 * (n2 - 1.0) * step_short;
    var w = clamp(
        (length_texels - PREFILTER_DIRECT_UP_TO) / (PREFILTER_TAPS_FROM - PREFILTER_DIRECT_UP_TO),
        0.0,
        1.0,
    );
    // The split draw's long path takes footprints of two threads and more: with at most 64
    // threads a repeat (`MAX_THREADS`: the `@pattern` line allows no more) on 256 texels, at
    // least 8 texels, so the taps alone, and the pattern itself at each tap is compiled out
    // there (`gpu::prefilter` asserts the bound).
    if filter_path == FILTER_PATH_LONG {
        w = 1.0;
    }
    return Taps(start, step_long, step_short, vec2<u32>(u32(n1), across), lod, w, apart);
}

// The ratio of the footprint's spreads along its axes (the square root of l1 / l2) from
// which its taps lie on the covariance's axes alone; below it they turn toward the box's
// longer edge, all the way for a square.
const PREFILTER_EIGEN_FROM: f32 = 2.0;

// The cells across a pooled footprint (a repeat long or more): at most this wide (repeats),
// at most PREFILTER_POOLED_MOST taps in all (three across a square one), up to
// PREFILTER_POOLED_UP_TO repeats across. The box average of a harmonic is a sinc of the
// box's width, negative past one cycle (down to -0.22): one row of taps, each a blur as wide
// as the short axis, loses that lobe, and with it the pattern the box leaves in the picture.
// On `dense` of `bench accuracy` 1 - SSIM 0.110 -> 0.056 and RMSE 0.0053 -> 0.0047, on
// `dense-45` 0.154 -> 0.025 and 0.0093 -> 0.0046; past two repeats (|sinc| <= 0.13) the
// cells' taps at the coarse levels, a texel or two a repeat, are further off than one tap.
const PREFILTER_POOLED_CELL: f32 = 0.7;
const PREFILTER_POOLED_MOST: f32 = 9.0;
const PREFILTER_POOLED_UP_TO: f32 = 2.0;

// Short axis length (texels) from which the taps split it.
const PREFILTER_SPLIT_FROM: f32 = 4.0;

// Tap i of the grid: its moments from the maps, and from the pattern itself at the tap where
// the pixel is nearly resolved. `t` is the pixel centre's phase, `uv` its map coordinate.
fn prefilter_tap(t: vec2<f32>, uv: vec2<f32>, taps: Taps, i: u32) -> FootprintMoments {
    let at = taps.start + f32(i % taps.count.x) * taps.step_long
        + f32(i / taps.count.x) * taps.step_short;
    var first = vec4<f32>(0.0);
    var second = vec3<f32>(0.0);
    if taps.taps_weight > 0.0 {
        let s = textureSampleLevel(prefilter_surface, prefilter_sampler, at, taps.lod);
        let m = textureSampleLevel(prefilter_moments, prefilter_sampler, at, taps.lod);
        first = taps.taps_weight * vec4<f32>(s.xyz, m.w);
        second = taps.taps_weight * m.xyz;
    }
    if taps.taps_weight < 1.0 {
        let o = at - uv;
        let y = weave_pattern(fract(t + vec2<f32>(o.x, -o.y)));
        let pw = 1.0 - taps.taps_weight;
        first += pw * vec4<f32>(y.height, y.slope, y.warp);
        second += pw * vec3<f32>(y.slope.x * y.slope.x, y.slope.x * y.slope.y, y.slope.y * y.slope.y);
    }
    return FootprintMoments(first, second);
}

// A tap's pattern: height, gradient per pattern unit, its covariance's Cholesky factor, the
// warp's share.
fn tap_pattern(m: FootprintMoments, k: vec2<f32>) -> Pattern {
    let slope = m.first.yz;
    // The slope's covariance over the tap, per repeat^2, then per pattern unit^2.
    let cov = m.second - vec3<f32>(slope.x * slope.x, slope.x * slope.y, slope.y * slope.y);
    let spread = cholesky2(cov.x * k.x * k.x, cov.y * k.x * k.y, cov.z * k.y * k.y);
    return Pattern(clamp(m.first.x, 0.0, 1.0), slope * k, spread, clamp(m.first.w, 0.0, 1.0));
}

// The taps of the footprint spanned by dx = dpdx(p), dy = dpdy(p) at phases c.
fn footprint_taps(c: array<Cycles, 2>, dx: vec2<f32>, dy: vec2<f32>) -> Taps {
    let k = pattern_frequency();
    let side = f32(textureDimensions(prefilter_surface).x);
    let a = vec2<f32>(dx.x * k.x, -dx.y * k.y) * side;
    let b = vec2<f32>(dy.x * k.x, -dy.y * k.y) * side;
    return prefilter_taps(map_phase(c), a, b, side);
}

// Map coordinates run down the map as pattern y runs up (row 0 is the repeat's top).
fn map_phase(c: array<Cycles, 2>) -> vec2<f32> {
    return vec2<f32>(c[0].part, -c[1].part);
}

// The pattern at phases c averaged over the whole footprint: every tap's moments pooled.
fn pattern_prefiltered(c: array<Cycles, 2>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    let taps = footprint_taps(c, dx, dy);
    let t = vec2<f32>(c[0].part, c[1].part);
    let uv = map_phase(c);
    let n = taps.count.x * taps.count.y;
    var sum = FootprintMoments(vec4<f32>(0.0), vec3<f32>(0.0));
    for (var i = 0u; i < n; i++) {
        let m = prefilter_tap(t, uv, taps, i);
        sum = FootprintMoments(sum.first + m.first, sum.second + m.second);
    }
    let w = 1.0 / f32(n);
    return tap_pattern(FootprintMoments(sum.first * w, sum.second * w), pattern_frequency());
}

// The height over a footprint for the parallax march, which reads it at every layer: one
// trilinear tap at the level of the grid's taps (as wide as the footprint's short axis),
// where the whole grid would cost its count at every layer, blended into the pattern itself
// where the footprint is under a texel or two, as the taps are. On the parallax scene of
// `bench accuracy` it is nearer the reference than the whole grid's height (1 - SSIM 0.049
// against 0.053) or a tap as wide as the long axis (0.058), at a third of the grid's time.
fn height_prefiltered(c: array<Cycles, 2>, dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let taps = footprint_taps(c, dx, dy);
    var h = 0.0;
    if taps.taps_weight > 0.0 {
        let s = textureSampleLevel(prefilter_surface, prefilter_sampler, map_phase(c), taps.lod);
        h = taps.taps_weight * s.x;
    }
    if taps.taps_weight < 1.0 {
        h += (1.0 - taps.taps_weight) * weave_pattern(vec2<f32>(c[0].part, c[1].part)).height;
    }
    return h;
}

// The prefiltered pixel. A footprint up to PREFILTER_SAMPLED_UP_TO threads long (longer for
// grids finer than 4x4) holds few threads, their normals in clusters either side of the creases
// and jumps: there the pattern itself is sampled on a grid over the footprint (`pf_grid`
// points, laid longer along the longer of dx and dy), as supersampling samples it. On llvmpipe that costs less
// than shading the footprint's taps one by one and errs less: on `fill` of `bench accuracy`
// 4x4 supersampling's error at its time, where the taps took 1.9x its time at 1.5x its
// 1 - SSIM; `specular` 1 - SSIM 0.021 -> 0.011. From PREFILTER_TAPS_FROM_THREADS threads the
// taps alone shade the pixel; between the two it blends them, so the picture is continuous.
// A rasteriser that runs both sides of a branch for a group of pixels paid for the taps at
// every sampled pixel in one draw; the split draw (`filter_path`) shades the footprints
// sampled whole on their own (on llvmpipe, timed in turn: `specular` 16.4 -> 13.7 ms, `fill`
// 25.4 -> 22.0). Each point's phases are the centre's moved by its offset
// (`footprint_point_cycles`), not reduced again from its position: the same pictures, in
// 8-23 % less time (timed in turn on llvmpipe: `fill` 19.9 -> 15.4 ms, the sphere 33.0 -> 26.0,
// `specular` 12.4 -> 9.8, `dense` 3.9 -> 3.6).
fn shade_prefiltered(
    p: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    geo: Geometry,
    light: Light,
) -> Shaded {
    let k = pattern_frequency();
    let edges = footprint_threads(dx, dy);
    let g = f32(prefilter_grid_side());
    var sampled = prefilter_sampled_share(edges);
    // The split draw's short path takes only the footprints sampled whole.
    if filter_path == FILTER_PATH_SHORT {
        sampled = 1.0;
    }
    // g x g points, or as many laid longer along the longer edge (at most 2g along it).
    let along_x = clamp(round(g * sqrt(edges.x / max(edges.y, 1e-30))), 1.0, 2.0 * g);
    let along_y = clamp(round(g * g / along_x), 1.0, 2.0 * g);
    let grid = vec2<u32>(u32(along_x), u32(along_y));
    // A loop bound, not an `if`: a group of pixels none of which samples takes no pass.
    let points = select(0u, grid.x * grid.y, sampled > 0.0);
    let centre = pattern_cycles(p);
    var sum = Shaded(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    for (var i = 0u; i < points; i++) {
        let o = (vec2<f32>(f32(i % grid.x), f32(i / grid.x)) + 0.5) / vec2<f32>(grid) - 0.5;
        let c = footprint_point_cycles(centre, o, dx, dy);
        let s = surface_sampled(c, k, geo);
        sum = Shaded(
            sum.colour + shade_surface(s, material_of(c, s), light),
            sum.n_avg + geo.tbn * s.n_tangent,
            sum.height + s.height,
        );
    }
    let w = 1.0 / f32(max(points, 1u));
    var out = Shaded(sum.colour * w, sum.n_avg * w, sum.height * w);
    if sampled < 1.0 {
        let t = shade_taps(centre, dx, dy, geo, light);
        out = Shaded(
            mix(t.colour, out.colour, sampled),
            mix(t.n_avg, out.n_avg, sampled),
            mix(t.height, out.height, sampled),
        );
    }
    return out;
}

// The footprint's edges dx, dy in threads.
fn footprint_threads(dx: vec2<f32>, dy: vec2<f32>) -> vec2<f32> {
    let threads = pattern_frequency() * threads_per_repeat();
    return vec2<f32>(length(dx * threads), length(dy * threads));
}

// How much of a prefiltered pixel whose footprint's edges are `edges` threads long the
// pattern sampled on the grid gives (the taps the rest): all of it up to the grid's reach,
// none from the taps', linearly between, so that the picture is continuous.
fn prefilter_sampled_share(edges: vec2<f32>) -> f32 {
    let length_threads = max(edges.x, edges.y);
    // A grid finer than 4x4 samples longer footprints, as many threads as keep two of its
    // points a thread, as 4x4's do on PREFILTER_SAMPLED_UP_TO.
    let reach = max(f32(prefilter_grid_side()) / 4.0, 1.0);
    let sampled_up_to = PREFILTER_SAMPLED_UP_TO * reach;
    let taps_from = PREFILTER_TAPS_FROM_THREADS * reach;
    // A comparison, not a clamp alone: a non-finite footprint (a degenerate derivative) goes
    // to the taps, which take it as wide as the whole repeat.
    return select(
        0.0,
        min((taps_from - length_threads) / (taps_from - sampled_up_to), 1.0),
        length_threads < taps_from,
    );
}

// Footprint length (threads along its longer edge) up to which a prefiltered pixel samples
// the pattern itself on a grid of up to 4x4, and from which its taps alone shade it: a repeat
// of the plain weave and 1.3 of it; a finer grid scales both by its side / 4. Sampled up to 0.75 repeats, `grazing` and `dense` err
// more (1 - SSIM 0.0067 and 0.056 against 0.0059 and 0.050); up to 1.25, `dense` and
// `dense-45` (0.055 and 0.027 against 0.050 and 0.022).
const PREFILTER_SAMPLED_UP_TO: f32 = 2.0;
const PREFILTER_TAPS_FROM_THREADS: f32 = 2.6;

// The taps of the footprint centred on phases c shaded (analytic or flat normals): each tap's
// moments shaded at their sigma points (2 x 2 where the footprint has several taps: together
// they lay more normals than the 4 x 4 of one), the threads' tints averaged over the
// footprint's spread along x, y.
// Shading each tap apart keeps the two sides of a crease or a jump in a nearly resolved pixel
// apart, where one pooled spread would shade a cloud of normals between them.
fn shade_taps(
    c: array<Cycles, 2>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    geo: Geometry,
    light: Light,
) -> Shaded {
    let taps = footprint_taps(c, dx, dy);
    let k = pattern_frequency();
    let t = vec2<f32>(c[0].part, c[1].part);
    let uv = map_phase(c);
    let widths = vec2<f32>(length(k.x * vec2<f32>(dx.x, dy.x)), length(k.y * vec2<f32>(dx.y, dy.y)));
    // The warp's and the weft's colours over the footprint; each tap mixes them by its share.
    let warp_c = albedo_of(c, 1.0, widths);
    let weft_c = albedo_of(c, 0.0, widths);
    // A footprint under a repeat long holds few threads, their normals in clusters: each tap
    // is shaded on its own. A longer one holds so many that their moments pooled over every
    // tap shade as well, for the cost of one.
    let n = taps.count.x * taps.count.y;
    let shaded = select(1u, n, taps.apart);
    // 4 x 4 sigma points for one pooled spread, 2 x 2 a tap shaded apart; `bl_sigma_points`
    // is band-limiting's knob (its control shows under `bandlimit` alone), `pf_grid` this
    // filter's.
    let per_axis = select(4u, 2u, shaded > 1u);
    var pooled = FootprintMoments(vec4<f32>(0.0), vec3<f32>(0.0));
    if !taps.apart {
        for (var i = 0u; i < n; i++) {
            let tap = prefilter_tap(t, uv, taps, i);
            pooled = FootprintMoments(pooled.first + tap.first, pooled.second + tap.second);
        }
        let w = 1.0 / f32(n);
        pooled = FootprintMoments(pooled.first * w, pooled.second * w);
    }
    var sum = Shaded(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    for (var i = 0u; i < shaded; i++) {
        var moments = pooled;
        if taps.apart {
            moments = prefilter_tap(t, uv, taps, i);
        }
        let pat = tap_pattern(moments, k);
        var m = Material(mix(weft_c, warp_c, pat.warp), vec3<f32>(0.0), pat.height);
        if yarn_sheen {
            m.yarn = yarn_direction(pat.warp);
        }
        let spread = mat2x2<f32>(pat.spread[0] / geo.metric, pat.spread[1] / geo.metric);
        let s = shade_spread(geo.tbn, pat.gradient / geo.metric, spread, per_axis, m, light);
        sum = Shaded(sum.colour + s.colour, sum.n_avg + s.n_avg, sum.height + s.height);
    }
    let w = 1.0 / f32(shaded);
    return Shaded(sum.colour * w, sum.n_avg * w, sum.height * w);
}
