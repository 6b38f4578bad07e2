// The weave: a plain weave (warp and weft, as in straw mats or cloth), after the paper's
// eq. 2.1-2.6. This file is yours to edit: punos hot-reloads it and every path (normals,
// filters, colour, the probe, the checks) follows what it says. The renderer's machinery
// (phase reduction, normals, filters, shading, entry points) lives in `shaders/lib/`, composed
// after this file into one program; nothing here needs to know it.
//
// What this file gives the renderer:
//   struct Weave         the weave's parameters; each field gets a control from its `// @ui` line
//                        and is read as `params.weave.NAME`.
//   // @pattern ...      the repeat's frequency per axis (repeats per pattern unit, an
//                        expression of Weave's fields with + - * / ( ) pi tau, evaluated on the
//                        CPU in double-double), the threads per repeat per axis, and optionally
//                        `analytic=plain_weave roundness=EXPR`: this weave claims to be the
//                        seed's own plain weave, so band-limiting by its harmonics may filter
//                        it. The renderer checks that claim on the GPU against `weave_pattern`
//                        at every load and parameter change, and filters otherwise.
//   fn weave_pattern     the weave over one repeat: t in [0, 1)^2 is the phase within the repeat
//                        (reduced by the renderer, exact at any distance from the origin); it
//                        returns the height in [0, 1], its slope per repeat (d height / d t)
//                        and how much the warp lies on top (1: warp, 0: weft).
//   fn yarn_colour       the colour of a warp (true) or weft thread before its per-thread tint.
//
// Pattern coordinates (x, y) are arc length on the surface; t = fract((x, y) * frequency). With
// overall scale s_o, warp spacing s_a, weft width s_e and weft roundness r:
//   a = 2 pi t.x, e = 2 pi t.y,  f_w = sin(a + pi floor(sin e)) + r |sin e|,
//   height = (f_w + 1) / (2 + r) in [0, 1]
// `floor(sin e)` shifts the warp by half a period on every other weft row: the over/under.
//
// Parameter annotations (each field of `Weave`, and of the renderer's `Params`, may have one):
//   // @ui label="Text" range=LO..HI default=V [log] [step=S]        f32 slider
//   // @ui label="Text" options=first|second|third default=first    u32 combo box
//   // @ui label="Text" toggle default=true                         u32 checkbox (0 / 1)
//   // @ui label="Text" color default=R,G,B                         vec3<f32> colour picker
// `range` is the documented valid range: outside it a value is refused (command line, scene files)
// or clamped (a control of the window), with a message.
// `effect=NAME` (or `effect=NAME:option`) shows the control only while that effect is on.

struct Weave {
    // @ui label="Overall scale s_o" range=0.001..100000 default=40 log
    so: f32,
    // @ui label="Warp spacing s_a" range=0.001..1000 default=1 log
    sa: f32,
    // @ui label="Weft width s_e" range=0.001..1000 default=1 log
    se: f32,
    // @ui label="Weft roundness r" range=0..100 default=1
    r: f32,
    // @ui label="Warp colour" color default=0.78,0.66,0.36
    warp_color: vec3<f32>,
    // @ui label="Weft colour" color default=0.62,0.52,0.26 effect=thread_colors
    weft_color: vec3<f32>,
}

// One repeat is one cycle of a (two warp threads) and one of e (two weft threads).
// @pattern frequency_x="so / (tau * sa)" frequency_y="so / (tau * se)" threads=2,2 analytic=plain_weave roundness="r"

// Minus half a cycle where floor(sin e) = -1 (sin e < 0), else 0. The paper's floor is 1 at
// sin e = 1; those rows have measure zero, and 0 keeps the height continuous there.
fn warp_shift(sin_e: f32) -> f32 {
    return select(0.0, -0.5, sin_e < 0.0);
}

fn weave_pattern(t: vec2<f32>) -> Yarn {
    let e = sincos_cycles(t.y);
    let a = sincos_cycles(t.x + warp_shift(e.x));
    let r = params.weave.r;
    let norm = 1.0 / (2.0 + r);
    let height = (a.x + r * abs(e.x) + 1.0) * norm;
    // d/dt of sin(2 pi t) is 2 pi cos(2 pi t); the shift's and |.|'s kinks have slope 0 / sign.
    let slope = TAU * norm * vec2<f32>(a.y, r * sign0(e.x) * e.y);
    // The warp is on top where sin(a + shift) > 0, its edge softened over WARP_EDGE cycles.
    let warp = 0.5 + 0.5 * square_filtered(t.x, WARP_EDGE) * square_filtered(t.y, 0.0);
    return Yarn(height, slope, warp);
}

fn yarn_colour(warp: bool) -> vec3<f32> {
    return select(params.weave.weft_color, params.weave.warp_color, warp);
}
