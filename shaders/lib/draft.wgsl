// A weave from its draft: which warp thread lies over which weft thread in one repeat of
// nx x ny threads, as weavers write it (a grid of lifted and sunk cells). A weave file calls
// `draft_weave` from its `weave_pattern`; the twills, the basket and the satin of
// `shaders/patterns/` are each a draft and a few parameters.
//
// Each thread is a round yarn: across it the height follows sin(pi w) (w in [0, 1] across the
// thread). Along it the yarn is high (1) where it lies on top and sunk (`depth` below) where it
// passes under, easing from one to the other over each cell boundary with a C1 blend; the
// surface is the higher of the warp and the weft, so where one crosses under the other the
// groove between them is sharp, as in cloth.

// Whether warp thread i lies over weft thread j: bit (j nx + i) of the draft.
fn draft_lifted(draft: u32, n: vec2<u32>, i: i32, j: i32) -> bool {
    let ii = wrap_thread(i, n.x);
    let jj = wrap_thread(j, n.y);
    return ((draft >> (jj * n.x + ii)) & 1u) == 1u;
}

// i modulo n in [0, n), by unsigned arithmetic alone: GLSL leaves `%` of a negative int
// undefined, and on Mesa's desktop GL it misplaced the 5-end satin's threads at every repeat's
// edge (repeats of 2 and 4 came out right, as an unsigned remainder by a power of two does).
fn wrap_thread(i: i32, n: u32) -> u32 {
    let r = u32(abs(i)) % n;
    return select(r, (n - r) % n, i < 0);
}

// The height of a yarn along itself at offset d in [-1/2, 1/2) from the centre of its cell,
// `here` its level in this cell and `there` in the neighbouring one towards d (x), and the
// derivative by d (y).
fn yarn_level(here: f32, there: f32, d: f32) -> vec2<f32> {
    let s = sin(PI * d);
    let w = 0.5 * s * s;
    return vec2<f32>(mix(here, there, w), (there - here) * 0.5 * PI * sin(TAU * d));
}

// The weave of `draft` (nx x ny threads a repeat) at phase t of the repeat; `depth` in [0, 1]
// is how far a yarn sinks where it passes under.
fn draft_weave(t: vec2<f32>, n: vec2<u32>, draft: u32, depth: f32) -> Yarn {
    let s = t * vec2<f32>(n);
    let cell = floor(s);
    let i = i32(cell.x);
    let j = i32(cell.y);
    let d = s - cell - 0.5;
    let toward = vec2<i32>(select(-1, 1, d.x >= 0.0), select(-1, 1, d.y >= 0.0));
    let low = 1.0 - depth;
    // The warp runs along y: its level changes from weft row to weft row.
    let warp_here = select(low, 1.0, draft_lifted(draft, n, i, j));
    let warp_there = select(low, 1.0, draft_lifted(draft, n, i, j + toward.y));
    let warp_level = yarn_level(warp_here, warp_there, d.y);
    // The weft runs along x, on top where the warp is not.
    let weft_here = select(1.0, low, draft_lifted(draft, n, i, j));
    let weft_there = select(1.0, low, draft_lifted(draft, n, i + toward.x, j));
    let weft_level = yarn_level(weft_here, weft_there, d.x);
    // Across each thread: sin(pi w), w = d + 1/2.
    let across = vec2<f32>(cos(PI * d.x), cos(PI * d.y));
    let across_slope = -PI * vec2<f32>(sin(PI * d.x), sin(PI * d.y));
    let warp_h = warp_level.x * across.x;
    let weft_h = weft_level.x * across.y;
    let per_thread = vec2<f32>(n);
    let warp_slope = vec2<f32>(warp_level.x * across_slope.x, warp_level.y * across.x) * per_thread;
    let weft_slope = vec2<f32>(weft_level.y * across.y, weft_level.x * across_slope.y) * per_thread;
    let warp_on_top = warp_h >= weft_h;
    // The warp's share, its edge softened over 5 % of the height as the plain weave's is.
    let warp = clamp(0.5 + 10.0 * (warp_h - weft_h), 0.0, 1.0);
    return Yarn(
        max(warp_h, weft_h),
        select(weft_slope, warp_slope, warp_on_top),
        warp,
    );
}
