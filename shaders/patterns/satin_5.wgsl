// 5-end satin: each warp floats over four wefts and under one, the sinks spread by a move of 2
// so no diagonal shows: the smooth face of satin. A weave file for punos (see
// `shaders/weave.wgsl` for what a weave file holds); the weave is its draft, drawn by the
// library's `draft_weave` (`shaders/lib/draft.wgsl`).
//
// The draft, one repeat of 5 x 5 threads, X where the warp lies on top (rows are weft
// threads, the first at the bottom; columns are warp threads, the first at the left):
//   X X X . X
//   X . X X X
//   X X X X .
//   X X . X X
//   . X X X X

struct Weave {
    // @ui label="Warp threads per unit" range=0.001..100000 default=12 log
    warp_density: f32,
    // @ui label="Weft threads per unit" range=0.001..100000 default=12 log
    weft_density: f32,
    // @ui label="Sink under a crossing" range=0..1 default=0.45
    depth: f32,
    // @ui label="Warp colour" color default=0.62,0.12,0.16
    warp_color: vec3<f32>,
    // @ui label="Weft colour" color default=0.40,0.08,0.10 effect=thread_colors
    weft_color: vec3<f32>,
}

// One repeat is 5 warp and 5 weft threads.
// @pattern frequency_x="warp_density / 5" frequency_y="weft_density / 5" threads=5,5

// Bit (row 5 + column) set where the warp lies on top.
const DRAFT: u32 = 0x17ebf7eu;

fn weave_pattern(t: vec2<f32>) -> Yarn {
    return draft_weave(t, vec2<u32>(5u, 5u), DRAFT, params.weave.depth);
}

fn yarn_colour(warp: bool) -> vec3<f32> {
    return select(params.weave.weft_color, params.weave.warp_color, warp);
}
