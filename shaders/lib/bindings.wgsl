// The renderer's side of the program: the uniforms, the effects and the interface a weave
// file implements. Composed with the user's weave file (`shaders/weave.wgsl` or a pattern of
// `shaders/patterns/`) and the other modules of this folder into one program; `punos
// validate` checks the contract the renderer relies on.

// Every uniform value: the weave's own (`Weave`, in the user's file) first, then the look and
// the renderer's settings. The host reads names, types and offsets of both with naga, so a
// field added to either gets its control and its place in the uniform buffer with no Rust
// change.
struct Params {
    weave: Weave,
    // @ui label="Bump strength" range=0..10 default=1 effect=bump_mapping
    bump: f32,
    // @ui label="Specular" range=0..1 default=0.25 effect=blinn_phong
    specular: f32,
    // @ui label="Shininess" range=1..512 default=48 log effect=blinn_phong
    shininess: f32,
    // @ui label="Ambient" range=0..1 default=0.12
    ambient: f32,
    // @ui label="Central-difference step (pattern units)" range=0.000001..1 default=0.001 log effect=normal_mode:central
    fd_step: f32,
    // @ui label="Phase precision" options=reduced|naive default=reduced
    phase_mode: u32,
    // @ui label="Tangent frame" options=uv|reference|duff default=uv
    frame_mode: u32,
    // @ui label="Supersample grid" options=2x2|3x3|4x4|5x5|6x6|7x7|8x8|16x16|32x32 default=4x4 effect=aa_mode:supersample
    ss_grid: u32,
    // @ui label="Per-thread variation" range=0..1 default=0.12 effect=thread_colors
    thread_variation: f32,
    // @ui label="Pattern offset x (pattern units)" range=-100000..100000 default=0
    offset_x: f32,
    // @ui label="Pattern offset y (pattern units)" range=-100000..100000 default=0
    offset_y: f32,
    // @ui label="Sheen strength" range=0..1 default=0.3 effect=yarn_sheen
    aniso_strength: f32,
    // @ui label="Sheen sharpness" range=1..512 default=64 log effect=yarn_sheen
    aniso_shininess: f32,
    // @ui label="Groove occlusion" range=0..1 default=0.6 effect=groove_occlusion
    occlusion_strength: f32,
    // @ui label="Parallax depth (pattern units)" range=0..0.5 default=0.02 effect=parallax
    parallax_depth: f32,
    // @ui label="Parallax steps" range=1..64 default=12 effect=parallax
    parallax_steps: f32,
    // @ui label="Band-limit harmonics" range=0..32 default=4 effect=aa_mode:bandlimit
    bl_harmonics: f32,
    // @ui label="Band-limit sigma points" options=2x2|4x4 default=4x4 effect=aa_mode:bandlimit
    bl_sigma_points: u32,
    // @ui label="Prefilter grid of a nearly resolved footprint" options=2x2|3x3|4x4|5x5|6x6|8x8 default=4x4 effect=aa_mode:prefilter
    pf_grid: u32,
}

// What a weave file's `weave_pattern` returns at a phase t in [0, 1)^2 of one repeat.
struct Yarn {
    // In [0, 1]: 0 the bottom of a groove, 1 a crown.
    height: f32,
    // d height / d t, per repeat: the renderer turns it into the slope per unit of surface
    // length with the repeat's frequency and the mesh's metric.
    slope: vec2<f32>,
    // How much the warp lies on top, in [0, 1] (1: warp, 0: weft): the colour and the sheen's
    // direction follow it.
    warp: f32,
}

// ---------------------------------------------------------------------------------------
// Effects. Each is an `override` constant, fixed when the renderer builds a pipeline for a
// scene's effect set: an effect that is off is a constant-false branch the compiler removes,
// so it costs nothing (`punos bench effects` measures that against the shader with its code
// deleted). The host reflects every annotated override into a control:
//   // @effect label="Text"                         bool: on / off
//   // @effect label="Text" options=a|b|c           u32: index of one option
// plus `tangents` (bool: needs the mesh's tangent frame when on) or `tangents=a|b` (those
// options need it). Defaults are the overrides' own initialisers.
// ---------------------------------------------------------------------------------------

// @effect label="Bump mapping" tangents
override bump_mapping: bool = true;
// @effect label="Normal method" options=analytic|paper|central|screen|flat
override normal_mode: u32 = 0u;
// @effect label="Diffuse"
override diffuse: bool = true;
// @effect label="Specular highlight (Blinn-Phong)"
override blinn_phong: bool = true;
// @effect label="Yarn sheen (Kajiya-Kay, anisotropic)" tangents
override yarn_sheen: bool = false;
// @effect label="Groove occlusion"
override groove_occlusion: bool = false;
// @effect label="Parallax occlusion mapping" tangents
override parallax: bool = false;
// @effect label="Warp / weft colours, per-thread variation"
override thread_colors: bool = true;
// @effect label="Pattern anti-aliasing" options=none|bandlimit|supersample|prefilter
override aa_mode: u32 = 0u;
// @effect label="View" options=shaded|height|normal|tangent|uv|check tangents=tangent
override debug_view: u32 = 0u;
// Set by the renderer, not a scene: true when an effect that is on needs the tangent frame.
// Without it the mesh's tangents are neither uploaded nor read (`vs_plain`).
override with_tangents: bool = true;
// Set by the renderer, not a scene: which of a filter's two paths a draw takes. 0: each pixel
// its own (one draw); FILTER_PATH_LONG: the long footprints' only (band-limiting's wide
// filter, the general filter's taps); FILTER_PATH_SHORT: the short ones' only (the cut, the
// pattern sampled on the grid). A rasteriser that runs both sides of a branch for a group of
// pixels (llvmpipe) pays for both paths at every pixel in one draw; there the renderer marks
// the long footprints in the stencil (`fs_classify`) and draws each path on its own pixels.
override filter_path: u32 = 0u;
const FILTER_PATH_LONG: u32 = 1u;
const FILTER_PATH_SHORT: u32 = 2u;

// Written by the renderer each frame; not user-tunable. Must match `gpu::FrameUniform`.
struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // xyz: direction towards the light (unit), w: intensity.
    light: vec4<f32>,
    // Repeats per pattern unit along x and y, as the weave file's `@pattern` declares them
    // (snapped to whole repeats around a closed mesh), each split on the CPU into four 12-bit
    // pieces so that x * piece is exact in f32 (see `cycles_split`).
    cycles_x: vec4<f32>,
    cycles_y: vec4<f32>,
    // The pattern offset times those frequencies, reduced on the CPU in double-double:
    // (whole repeats mod 2^24, part in [0, 1)) for x, then for y. At an offset of 1e5 that is
    // up to 1.6e12 repeats, more than an f32 reduction of the offset could keep.
    offset_cycles: vec4<f32>,
    // x, y: the weave's threads per repeat along x and y (`@pattern threads=`); z: the plain
    // weave's roundness (`@pattern roundness=`), which its analytic filter reads; w: the
    // repeats one side of a material map spans, for the textured path (0 elsewhere).
    pattern: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> frame: Frame;

// Names for the option indices of the mode parameters and effects: `FIELD_OPTION` is the
// index of OPTION in FIELD's `options=` list (the host checks that they agree).
const NORMAL_MODE_ANALYTIC: u32 = 0u;
const NORMAL_MODE_PAPER: u32 = 1u;
const NORMAL_MODE_CENTRAL: u32 = 2u;
const NORMAL_MODE_SCREEN: u32 = 3u;
const NORMAL_MODE_FLAT: u32 = 4u;
const PHASE_MODE_REDUCED: u32 = 0u;
const PHASE_MODE_NAIVE: u32 = 1u;
const FRAME_MODE_UV: u32 = 0u;
const FRAME_MODE_REFERENCE: u32 = 1u;
const FRAME_MODE_DUFF: u32 = 2u;
const AA_MODE_NONE: u32 = 0u;
const AA_MODE_BANDLIMIT: u32 = 1u;
const AA_MODE_SUPERSAMPLE: u32 = 2u;
const AA_MODE_PREFILTER: u32 = 3u;
const DEBUG_VIEW_SHADED: u32 = 0u;
const DEBUG_VIEW_HEIGHT: u32 = 1u;
const DEBUG_VIEW_NORMAL: u32 = 2u;
const DEBUG_VIEW_TANGENT: u32 = 3u;
const DEBUG_VIEW_UV: u32 = 4u;
const DEBUG_VIEW_CHECK: u32 = 5u;
const BL_SIGMA_POINTS_2X2: u32 = 0u;
const BL_SIGMA_POINTS_4X4: u32 = 1u;

const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;

// Values the host reads back (the bakes' moments, the plain weave's check) leave as the bits of
// their f32s in 32-bit unsigned targets: every adapter renders those (WebGL2 and desktop GL
// without EXT_color_buffer_float too), and the host reads the same bytes a float target holds.
fn float_bits(v: vec4<f32>) -> vec4<u32> {
    return bitcast<vec4<u32>>(v);
}
