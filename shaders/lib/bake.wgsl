// Material maps: the bake of the weave file's pattern into texels, and the textured path that
// draws the maps back as an ordinary normal-mapped material (what an engine does with them).
//
// The bake covers `repeats` x `repeats` repeats of the pattern with a square map of `side`
// texels, drawn in tiles of rows. Each texel is the average over its own footprint (a
// Fibonacci lattice) of the height, the gradient per pattern unit, the gradient's second
// moments (LEAN mapping: what the texel's detail does to the highlight), the unit bumped
// normal, the warp's share, the grooves' occlusion and the colour. `bake_maps` turns them into
// the maps' values itself; `bake_surface` and `bake_colour` hand the moments to the host (the
// prefilter's mip chain, the textured path's mip levels: src/gpu/prefilter.rs, src/bake/).
// Row 0 is the map's top: pattern y runs up the map, x along it.

// A tile of the map: its side in texels, the repeats it spans, its first row, and the points
// of the lattice in a texel (a Fibonacci number: fewer where a texel is a smaller part of a
// repeat, see `gpu::bake::lattice_points`).
struct BakeTile {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) tile: vec4<f32>,
}

@vertex
fn bake_vertex(@builtin(vertex_index) corner: u32, @location(0) tile: vec4<f32>) -> BakeTile {
    let quad = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0),
        vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    );
    return BakeTile(vec4<f32>(quad[corner], 0.0, 1.0), tile);
}

// The phases of point s ([0, 1)^2 across the texel) of the texel at `position` of `tile`.
fn texel_phase(tile: BakeTile, s: vec2<f32>) -> array<Cycles, 2> {
    let texel = floor(tile.position.xy) + vec2<f32>(0.0, tile.tile.z);
    let per_texel = tile.tile.y / tile.tile.x;
    let t = vec2<f32>((texel.x + s.x) * per_texel, tile.tile.y - (texel.y + s.y) * per_texel);
    let whole = floor(t);
    return array<Cycles, 2>(
        Cycles(i32(whole.x), t.x - whole.x),
        Cycles(i32(whole.y), t.y - whole.y),
    );
}

// The phases of point i of the lattice in the texel at `position` of `tile`.
fn bake_phase(tile: BakeTile, i: u32) -> array<Cycles, 2> {
    let n = bake_points(tile);
    // The lattice's step F_(k-1) is F_k over the golden ratio, rounded.
    let step = u32(round(f32(n) / 1.618034));
    return texel_phase(tile, vec2<f32>(f32(i) + 0.5, f32((i * step) % n) + 0.5) / f32(n));
}

// The texel's colour: its threads' tints averaged over it (boxes a texel wide, as the
// renderer averages them over a pixel) mixed by the warp's mean share. Exact but in a texel
// a thread's edge crosses, where the share and the tint vary together.
fn texel_albedo(tile: BakeTile, warp: f32) -> vec3<f32> {
    let per_texel = tile.tile.y / tile.tile.x;
    return albedo_of(texel_phase(tile, vec2<f32>(0.5)), warp, vec2<f32>(per_texel));
}

fn bake_points(tile: BakeTile) -> u32 {
    return max(u32(tile.tile.w), 1u);
}

struct BakeSurface {
    // Height, gradient per pattern unit (x, y), occlusion of the grooves.
    @location(0) surface: vec4<u32>,
    // The gradient's second moments (xx, xy, yy), the warp's share.
    @location(1) moments: vec4<u32>,
}

@fragment
fn bake_surface(tile: BakeTile) -> BakeSurface {
    let k = pattern_frequency();
    var surface = vec4<f32>(0.0);
    var moments = vec4<f32>(0.0);
    for (var i = 0u; i < bake_points(tile); i++) {
        let c = bake_phase(tile, i);
        let y = weave_pattern(vec2<f32>(c[0].part, c[1].part));
        let g = y.slope * k;
        surface += vec4<f32>(y.height, g, groove_light(y.height));
        moments += vec4<f32>(g.x * g.x, g.x * g.y, g.y * g.y, y.warp);
    }
    let w = 1.0 / f32(bake_points(tile));
    return BakeSurface(float_bits(surface * w), float_bits(moments * w));
}

struct BakeColour {
    // Linear colour, 1.
    @location(0) albedo: vec4<u32>,
    // The mean of the texel's unit bumped normals (tangent space), 0: its direction is the
    // texel's normal and its length (1 where they all agree) what their spread does to the
    // diffuse term, which is linear in the normal.
    @location(1) normal: vec4<u32>,
}

// The colour and the normals over the texel: a pass of its own, as four 16-byte targets would
// pass the 32 bytes a sample may have.
@fragment
fn bake_colour(tile: BakeTile) -> BakeColour {
    let k = pattern_frequency();
    var warp = 0.0;
    var normal = vec3<f32>(0.0);
    for (var i = 0u; i < bake_points(tile); i++) {
        let c = bake_phase(tile, i);
        let y = weave_pattern(vec2<f32>(c[0].part, c[1].part));
        warp += y.warp;
        normal += bump_normal(y.slope * k, params.bump);
    }
    let w = 1.0 / f32(bake_points(tile));
    return BakeColour(
        float_bits(vec4<f32>(texel_albedo(tile, warp * w), 1.0)),
        float_bits(vec4<f32>(normal * w, 0.0)),
    );
}

// The material maps themselves, one pass: each lattice point's pattern evaluated once and
// the texel's maps written as the files hold them, so that neither float moments nor their
// conversion cross to the host. src/bake/maps.rs is the host's twin of what follows the
// loop (the textured path's mip levels use it), held to it within one step of each channel.
struct BakeMaps {
    // The normal's x and y (OpenGL's y, up the map) in steps of 1/65535, each as two bytes,
    // the high one first (as a 16-bit PNG holds them).
    @location(0) normal_xy: vec4<f32>,
    // The normal's z and the height, the same way.
    @location(1) normal_z_height: vec4<f32>,
    // The base colour (sRGB) and the grooves' occlusion, in steps of 1/255.
    @location(2) colour_occlusion: vec4<f32>,
    // glTF's roughness, in steps of 1/255.
    @location(3) roughness: vec4<f32>,
}

// Two values in [0, 1] in steps of 1/65535, as four bytes of an 8-bit target (every target
// an RGBA8 one: WebGL2 reads back no other integer layout for certain).
fn sixteen_bits(v: vec2<f32>) -> vec4<f32> {
    let q = vec2<u32>(round(clamp(v, vec2<f32>(0.0), vec2<f32>(1.0)) * 65535.0));
    return vec4<f32>(vec4<u32>(q.x >> 8u, q.x & 255u, q.y >> 8u, q.y & 255u)) / 255.0;
}

fn eight_bits(v: vec4<f32>) -> vec4<f32> {
    return round(clamp(v, vec4<f32>(0.0), vec4<f32>(1.0)) * 255.0) / 255.0;
}

fn srgb_encoded(c: vec3<f32>) -> vec3<f32> {
    let v = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let high = 1.055 * pow(v, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, v * 12.92, v <= vec3<f32>(0.0031308));
}

@fragment
fn bake_maps(tile: BakeTile) -> BakeMaps {
    let k = pattern_frequency();
    var height = 0.0;
    var occlusion = 0.0;
    var gradient = vec2<f32>(0.0);
    var second = vec2<f32>(0.0);
    var warp = 0.0;
    var normal = vec3<f32>(0.0);
    for (var i = 0u; i < bake_points(tile); i++) {
        let c = bake_phase(tile, i);
        let y = weave_pattern(vec2<f32>(c[0].part, c[1].part));
        let g = y.slope * k;
        height += y.height;
        occlusion += groove_light(y.height);
        gradient += g;
        second += g * g;
        warp += y.warp;
        normal += bump_normal(g, params.bump);
    }
    let w = 1.0 / f32(bake_points(tile));
    // Beckmann's m^2 of the shininess, widened by the bumped slopes' variance in the texel
    // (LEAN mapping); glTF's roughness is its fourth root.
    let variance = max(second * w - gradient * w * gradient * w, vec2<f32>(0.0));
    let m2 = 2.0 / (params.shininess + 2.0) + params.bump * params.bump * (variance.x + variance.y);
    let roughness = sqrt(sqrt(m2));
    let n = normal * w * 0.5 + 0.5;
    return BakeMaps(
        sixteen_bits(n.xy),
        sixteen_bits(vec2<f32>(n.z, height * w)),
        eight_bits(vec4<f32>(srgb_encoded(texel_albedo(tile, warp * w)), occlusion * w)),
        eight_bits(vec4<f32>(roughness, 0.0, 0.0, 1.0)),
    );
}

// ---------------------------------------------------------------------------------------
// The textured path: the maps on a mesh as an engine draws them, with unit tangents from the
// mesh (no metric) and the same light as the procedural path (Lambert, Blinn-Phong,
// ambient), its lobe widened by the map's roughness.
// ---------------------------------------------------------------------------------------

@group(2) @binding(0) var map_sampler: sampler;
// Base colour (an sRGB view: read linear), tangent-space normal (OpenGL convention), and
// occlusion, roughness, metallic.
@group(2) @binding(1) var map_base: texture_2d<f32>;
@group(2) @binding(2) var map_normal: texture_2d<f32>;
@group(2) @binding(3) var map_orm: texture_2d<f32>;

// The map coordinate of pattern point p: `frame.pattern.w` repeats per map side, the map's
// top at the top of a repeat.
fn map_coordinate(p: vec2<f32>) -> vec2<f32> {
    let t = p * pattern_frequency() / frame.pattern.w;
    return vec2<f32>(t.x, -t.y);
}

// Blinn-Phong shininess of a glTF roughness (see src/bake/maps.rs: roughness^4 is the
// Beckmann slope variance m^2, shininess 2 / m^2 - 2).
fn shininess_of(roughness: f32) -> f32 {
    let m2 = max(roughness * roughness * roughness * roughness, 1e-6);
    return max(2.0 / m2 - 2.0, 1.0);
}

// What the light does to the maps at one point: Lambert on the texel's mean normal as it is
// (linear in it), the highlight on its direction with the lobe the roughness widens.
fn shade_maps(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, light: Light) -> vec3<f32> {
    let albedo = textureSampleGrad(map_base, map_sampler, uv, duv_dx, duv_dy).rgb;
    let n_mean = textureSampleGrad(map_normal, map_sampler, uv, duv_dx, duv_dy).xyz * 2.0 - 1.0;
    let nt = safe_normalize(n_mean, vec3<f32>(0.0, 0.0, 1.0));
    let orm = textureSampleGrad(map_orm, map_sampler, uv, duv_dx, duv_dy);
    let shininess = shininess_of(orm.y);
    var terms = vec3<f32>(max(dot(n_mean, light.l), 0.0), 0.0, 0.0);
    if blinn_phong {
        // An unnormalised lobe widened over the texel's normals keeps its integral: its
        // peak falls with the shininess.
        terms.y = shininess / params.shininess * pow(max(dot(nt, light.h), 0.0), shininess);
    }
    return shade_lit(terms, albedo, orm.x, light);
}

@fragment
fn fs_textured(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    return shade_textured(in, front);
}

@fragment
fn fs_textured_bits(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<u32> {
    return float_bits(shade_textured(in, front));
}

fn shade_textured(in: VertexOut, front: bool) -> vec4<f32> {
    let uv = map_coordinate(in.pattern);
    let duv_dx = dpdx(uv);
    let duv_dy = dpdy(uv);
    let facing = facing_surface(in, front);
    let tbn = tangent_frame(facing.n, facing.tangent);
    let light = pixel_light(facing.n, tbn, facing.view_dir);
    var colour = vec3<f32>(0.0);
    if aa_mode == AA_MODE_SUPERSAMPLE {
        // As an engine's supersampling does, and as the procedural path does at this
        // setting: n x n shaded taps over the pixel, each filtered over its own part of it.
        let g = ss_grid_size();
        let inv = 1.0 / f32(g);
        for (var k = 0u; k < g * g; k++) {
            let o = ss_offset(k, g);
            colour += shade_maps(uv + o.x * duv_dx + o.y * duv_dy, duv_dx * inv, duv_dy * inv, light);
        }
        colour *= inv * inv;
    } else {
        colour = shade_maps(uv, duv_dx, duv_dy, light);
    }
    if !finite3(colour) {
        return MAGENTA;
    }
    return vec4<f32>(colour, 1.0);
}
