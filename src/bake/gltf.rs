//! The glTF 2.0 material of a bake: `material.gltf` (a plane and a sphere with tangents,
//! side by side, one material) and its `geometry.bin`, referencing the PNG maps by name.
//!
//! Texture coordinates are the meshes' pattern coordinates (arc length, world units), with v
//! down as glTF has it; `KHR_texture_transform` scales them by the repeats per world unit over
//! the repeats a map spans, so one map covers its repeats whatever the warp and weft periods.
//! Around the sphere's equator the repeats are snapped to a whole number of maps (as punos
//! snaps its repeat), so its seam shows no jump.

use super::BakeOptions;
use crate::mesh::write::{GltfBuffer, TriangleMesh};
use crate::mesh::{Mesh, MeshKind};
use crate::phase::Repeat;
use crate::scene::Scene;
use crate::shader::CompiledShader;
use serde_json::json;

/// The material file and its buffer: (name, bytes) each.
pub fn material(
    shader: &CompiledShader,
    scene: &Scene,
    options: &BakeOptions,
) -> Vec<(String, Vec<u8>)> {
    let k = Repeat::of(shader, &scene.params).frequency_f64();
    let repeats = options.repeats as f64;
    // World units one map spans along x and y.
    let span = [repeats / k[0], repeats / k[1]];
    let look = super::look(shader, scene);
    let mut buffer = GltfBuffer::default();
    let plane = buffer.primitive(&triangles(&MeshKind::Plane.build(), 1.0));
    let sphere_mesh = MeshKind::Sphere.build();
    let snap = match sphere_mesh.wrap[0] {
        Some(around) => {
            let maps = (around as f64 / span[0]).round().max(1.0);
            maps * span[0] / around as f64
        }
        None => 1.0,
    };
    let sphere = buffer.primitive(&triangles(&sphere_mesh, snap as f32));
    let buffer = buffer.finish();
    let transform = json!({ "KHR_texture_transform": { "scale": [1.0 / span[0], 1.0 / span[1]] } });
    let texture = |index: usize| json!({ "index": index, "extensions": transform });
    let mut material = json!({
        "name": "punos weave",
        "pbrMetallicRoughness": {
            "baseColorTexture": texture(0),
            "metallicRoughnessTexture": texture(2),
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0
        },
        "normalTexture": texture(1),
        "occlusionTexture": texture(2),
    });
    material["normalTexture"]["scale"] = json!(1.0);
    material["occlusionTexture"]["strength"] = json!(1.0);
    let document = json!({
        "asset": { "version": "2.0", "generator": format!("punos {}", env!("CARGO_PKG_VERSION")) },
        "extensionsUsed": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": [
            { "name": "plane", "mesh": 0, "translation": [-1.2, 0.0, 0.0] },
            { "name": "sphere", "mesh": 1, "translation": [1.2, 0.0, 0.0] }
        ],
        "meshes": [
            { "name": "plane", "primitives": [with_material(plane)] },
            { "name": "sphere", "primitives": [with_material(sphere)] }
        ],
        "materials": [material],
        "textures": [
            { "sampler": 0, "source": 0 },
            { "sampler": 0, "source": 1 },
            { "sampler": 0, "source": 2 }
        ],
        "images": [
            { "uri": "basecolor.png", "mimeType": "image/png" },
            { "uri": "normal_gl.png", "mimeType": "image/png" },
            { "uri": "orm.png", "mimeType": "image/png" }
        ],
        // Linear filtering with trilinear mips, repeating both ways: the maps tile.
        "samplers": [{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }],
        "buffers": [{ "uri": "geometry.bin", "byteLength": buffer.bin.len() }],
        "bufferViews": buffer.views,
        "accessors": buffer.accessors,
        "extras": { "punos": {
            "scene": crate::scene_file::to_toml(&scene.known_to(&shader.layout)),
            "shader_hash": shader.hash,
            "repeats_per_map": options.repeats,
            "map_world_size": span,
            // The height map's 1 is this far above its 0, in world units (the bump strength:
            // the normal map is the gradient of bump x height).
            "height_scale": look.bump,
            "blinn_phong_shininess": look.shininess,
            "roughness": "(2 / (shininess + 2) + bump^2 (var dh/dx + var dh/dy))^(1/4) per texel",
        } },
    });
    vec![
        (
            "material.gltf".to_string(),
            serde_json::to_vec_pretty(&document).expect("serialises"),
        ),
        ("geometry.bin".to_string(), buffer.bin),
    ]
}

fn with_material(mut primitive: serde_json::Value) -> serde_json::Value {
    primitive["material"] = json!(0);
    primitive
}

/// A built-in mesh as glTF triangles: unit normals and tangents (w the handedness), texture
/// coordinates (x times `snap_x`, -y) in world units.
fn triangles(mesh: &Mesh, snap_x: f32) -> TriangleMesh {
    let v = &mesh.vertices;
    TriangleMesh {
        positions: v.iter().map(|v| v.position).collect(),
        normals: Some(v.iter().map(|v| unit(v.normal)).collect()),
        tangents: Some(
            v.iter()
                .map(|v| {
                    let t = unit([v.tangent[0], v.tangent[1], v.tangent[2]]);
                    [t[0], t[1], t[2], v.tangent[3].signum()]
                })
                .collect(),
        ),
        uvs: Some(
            v.iter()
                .map(|v| [v.pattern[0] * snap_x, -v.pattern[1]])
                .collect(),
        ),
        indices: mesh.indices.clone(),
    }
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if l > 0.0 {
        v.map(|c| c / l)
    } else {
        [0.0, 0.0, 1.0]
    }
}
