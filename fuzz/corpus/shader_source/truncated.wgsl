// punos weave shader: a procedural plain weave (warp and weft) drawn by normal mapping.
//
// Model (see README "The weave model"): pattern coordinates (x, y) on the surface,
//   a = x s_o / s_a,  e = y s_o / s_e
//   f_w = sin(a + pi floor(sin e)) + r |sin e|,   f_wn = (f_w + 1) / (2 + r)  in [0, 1]
// The normal of the bumped surface comes from the chain-rule gradient of f_wn; the paper's
// eq. 2.7-2.8 vector is kept as `normal_mode = paper` for comparison.
//
// Entry points: `vs_main` (builds the tangent frame), `fs_main` (shades), `probe` (compute:
// evaluates `weave_sample` at given points so tests can compare it with the f64 twin in
// src/weave.rs, which uses the same function names).
//
// ---------------------------------------------------------------------------------------
// Parameter annotations. Each field of `Params` may be preceded by one `// @ui` line:
//   // @ui label="Text" range=LO..HI default=V [log] [step=S]        f32 slider
//   // @ui label="Text" options=first|second|third default=first    u32 combo box
//   // @ui label="Text" toggle default=true                         u32 checkbox (0 / 1)
//   // @ui label="Text" color default=R,G,B                         vec3<f32> colour picker
// `range` is the documented valid range: values outside it are refused with a message.
// `effect=NAME` (or `effect=NAME:option`) shows the control only while that effect is on.
// The host reads names, types and offsets from this struct with naga, so a field added
// here gets its control and its place in the uniform buffer with no Rust change.
// ---------------------------------------------------------------------------------------

struct Params {
    // @ui label="Overall scale s_o" range=0.001..100000 default=40 log
    so: f32,
    // @ui label="Warp spacing s_a" range=0.001..1000 default=1 log
    sa: f32,
    // @ui label="Weft width s_e" range=0.001..1000 default=1 log
    se: f32,
    // @ui label="Weft roundness r" range=0..100 default=1
    r: f32,
    // @ui label="Bump strength" range=0..10 default=1 effect=bump_mapping
    bump: f32,
    // @ui label="Specular" range=0..1 default=0.25 effect=blinn_phong
    specular: f32,
    // @ui label="Shininess" range=1..512 default=48 log effect=blinn_phong
    shininess: f32,
    // @ui label="Ambient" range=0..1 default=0.12
    ambient: f32,
    // @ui label="Warp colour" color default=0.78,0.66,0.36
    warp_color: vec3<f32>,
    // @ui label="Normal method" options=analytic|paper|central|screen|flat default=analytic effect=bump_mapping
    normal_mode: u32,
    // @ui label="Weft colour" color default=0.62,0.52,0.26 effect=thread_colors
    weft_color: vec3<f32>,
    // @ui label="Central-difference step (pattern units)" range=0.000001..1 default=0.001 log effect=bump_mapping
    fd_step: f32,
    // @ui label="Phase precision" options=reduced|naive default=reduced
    phase_mode: u32,
    // @ui label="Tangent frame" options=uv|reference|duff default=uv
    frame_mode: u32,
