// Material maps: the bake of the weave file's pattern into texels, and the textured path that
// draws the maps back as an ordinary normal-mapped material (what an engine does with them).
//
// The bake covers `repeats` x `repeats` repeats of the pattern with a square map of `side`
// texels, drawn in tiles of rows. Each texel is the average over its own footprint (a
// Fibonacci lattice) of the height, the gradient per pattern unit, the
// gradient's second moments (LEAN mapping: what the texel's detail does to the highlight),
// the unit bumped normal, the warp's share, the grooves' occlusion and the colour; the host turns them into maps and
// mips (src/bake/). Row 0 is the map's top: pattern y runs up the map, x along it.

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

// The phases of point i of the lattice in the texel at `position` of `tile`.
fn bake_phase(tile: BakeTile, i: u32) -> array<Cycles, 2> {
    let n = bake_points(tile);
    // The lattice's step F_(k-1) is F_k over the golden ratio, rounded.
    let step = u32(round(f32(n) / 1.618034));
    let s = vec2<f32>(f32(i) + 0.5, f32((i * step) % n) + 0.5) / f32(n);
    let texel = floor(tile.position.xy) + vec2<f32>(0.0, tile.tile.z);
    let per_texel = tile.tile.y / tile.tile.x;
    let t = vec2<f32>((texel.x + s.x) * per_texel, tile.tile.y - (texel.y + s.y) * per_texel);
    let whole = floor(t);
    return array<Cycles, 2>(
        Cycles(i32(whole.x), t.x - whole.x),
        Cycles(i32(whole.y), t.y - whole.y),
    );
}

fn bake_points(tile: BakeTile) -> u32 {
    return max(u32(tile.tile.w), 1u);
}

struct BakeSurface {
    // Height, gradient per pattern unit (x, y), occlusion of the grooves.
    @location(0) surface: vec4<f32>,
    // The gradient's second moments (xx, xy, yy), the warp's share.
    @location(1) moments: vec4<f32>,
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
    return BakeSurface(surface * w, moments * w);
}

struct BakeColour {
    // Linear colour, 1.
    @location(0) albedo: vec4<f32>,
    // The mean of the texel's unit bumped normals (tangent space), 0: its direction is the
    // texel's normal and its length (1 where they all agree) what their spread does to the
    // diffuse term, which is linear in the normal.
    @location(1) normal: vec4<f32>,
}

// The colour and the normals over the texel: a pass of its own, as four float targets would
// pass the 32 bytes a sample may have.
@fragment
fn bake_colour(tile: BakeTile) -> BakeColour {
    let k = pattern_frequency();
    var albedo = vec3<f32>(0.0);
    var normal = vec3<f32>(0.0);
    for (var i = 0u; i < bake_points(tile); i++) {
        let c = bake_phase(tile, i);
        let y = weave_pattern(vec2<f32>(c[0].part, c[1].part));
        albedo += albedo_of(c, y.warp, vec2<f32>(0.0));
        normal += bump_normal(y.slope * k, params.bump);
    }
    let w = 1.0 / f32(bake_points(tile));
    return BakeColour(vec4<f32>(albedo * w, 1.0), vec4<f32>(normal * w, 0.0));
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

@fragment
fn fs_textured(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let facing = facing_surface(in, front);
    let tbn = tangent_frame(facing.n, facing.tangent);
    let light = pixel_light(facing.n, tbn, facing.view_dir);
    let uv = map_coordinate(in.pattern);
    let albedo = textureSample(map_base, map_sampler, uv).rgb;
    // The map's normal is the mean of unit normals: Lambert, linear in it, takes it as it is;
    // the highlight takes its direction.
    let n_mean = textureSample(map_normal, map_sampler, uv).xyz * 2.0 - 1.0;
    let nt = safe_normalize(n_mean, vec3<f32>(0.0, 0.0, 1.0));
    let orm = textureSample(map_orm, map_sampler, uv);
    let shininess = shininess_of(orm.y);
    var terms = vec3<f32>(max(dot(n_mean, light.l), 0.0), 0.0, 0.0);
    if blinn_phong {
        // An unnormalised lobe widened over the texel's normals keeps its integral: its
        // peak falls with the shininess.
        terms.y = shininess / params.shininess * pow(max(dot(nt, light.h), 0.0), shininess);
    }
    let colour = shade_lit(terms, albedo, orm.x, light);
    if !finite3(colour) {
        return MAGENTA;
    }
    return vec4<f32>(colour, 1.0);
}
