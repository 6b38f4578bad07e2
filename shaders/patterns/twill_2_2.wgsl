// 2/2 twill: each warp passes over two wefts and under two, one thread further on each row: the
// diagonal of denim and gabardine. A weave file for punos (see `shaders/weave.wgsl` for what a
// weave file holds); the weave is its draft, drawn by the library's `draft_weave`
// (`shaders/lib/draft.wgsl`).
//
// The draft, one repeat of 4 x 4 threads, X where the warp lies on top (rows are weft
// threads, the first at the bottom; columns are warp threads, the first at the left):
//   . X X .
//   . . X X
//   X . . X
//   X X . .

struct Weave {
    // @ui label="Warp threads per unit" range=0.001..100000 default=12 log
    warp_density: f32,
    // @ui label="Weft threads per unit" range=0.001..100000 default=12 log
    weft_density: f32,
    // @ui label="Sink under a crossing" range=0..1 default=0.55
    depth: f32,
    // @ui label="Warp colour" color default=0.20,0.27,0.45
    warp_color: vec3<f32>,
    // @ui label="Weft colour" color default=0.78,0.76,0.70 effect=thread_colors
    weft_color: vec3<f32>,
}

// One repeat is 4 warp and 4 weft threads.
// @pattern frequency_x="warp_density / 4" frequency_y="weft_density / 4" threads=4,4

// Bit (row 4 + column) set where the warp lies on top.
const DRAFT: u32 = 0x6c93u;

fn weave_pattern(t: vec2<f32>) -> Yarn {
    return draft_weave(t, vec2<u32>(4u, 4u), DRAFT, params.weave.depth);
}

fn yarn_colour(warp: bool) -> vec3<f32> {
    return select(params.weave.weft_color, params.weave.warp_color, warp);
}
