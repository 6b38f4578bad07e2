//! Triangle meshes out to glTF 2.0 binary (`.glb`): the shipped sample mesh, and the large
//! and broken meshes the tests and the load bench read back.

use serde_json::json;

/// A triangle list with the attributes a glTF primitive carries. `uvs` are glTF's (v down).
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub tangents: Option<Vec<[f32; 4]>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    pub indices: Vec<u32>,
}

/// The mesh as a `.glb`: one buffer, one view per attribute, one node.
pub fn glb(mesh: &TriangleMesh) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = serde_json::Map::new();
    let mut push = |bin: &mut Vec<u8>,
                    bytes: &[u8],
                    count: usize,
                    kind: &str,
                    component: u32,
                    target: u32,
                    bounds: Option<([f32; 3], [f32; 3])>| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({
            "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target
        }));
        bin.extend_from_slice(bytes);
        let mut accessor = json!({
            "bufferView": views.len() - 1, "componentType": component, "count": count, "type": kind
        });
        if let Some((lo, hi)) = bounds {
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        accessors.push(accessor);
        accessors.len() - 1
    };
    const FLOAT: u32 = 5126;
    const ARRAY: u32 = 34962;
    let (lo, hi) = mesh.positions.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        },
    );
    let n = mesh.positions.len();
    let a = push(
        &mut bin,
        bytemuck::cast_slice(&mesh.positions),
        n,
        "VEC3",
        FLOAT,
        ARRAY,
        Some((lo, hi)),
    );
    attributes.insert("POSITION".into(), json!(a));
    if let Some(normals) = &mesh.normals {
        let a = push(
            &mut bin,
            bytemuck::cast_slice(normals),
            n,
            "VEC3",
            FLOAT,
            ARRAY,
            None,
        );
        attributes.insert("NORMAL".into(), json!(a));
    }
    if let Some(tangents) = &mesh.tangents {
        let a = push(
            &mut bin,
            bytemuck::cast_slice(tangents),
            n,
            "VEC4",
            FLOAT,
            ARRAY,
            None,
        );
        attributes.insert("TANGENT".into(), json!(a));
    }
    if let Some(uvs) = &mesh.uvs {
        let a = push(
            &mut bin,
            bytemuck::cast_slice(uvs),
            n,
            "VEC2",
            FLOAT,
            ARRAY,
            None,
        );
        attributes.insert("TEXCOORD_0".into(), json!(a));
    }
    let indices = push(
        &mut bin,
        bytemuck::cast_slice(&mesh.indices),
        mesh.indices.len(),
        "SCALAR",
        5125,
        34963,
        None,
    );
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let document = json!({
        "asset": { "version": "2.0", "generator": "punos" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": attributes, "indices": indices, "mode": 4 }] }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    glb_container(&serde_json::to_vec(&document).expect("serialises"), &bin)
}

/// A GLB container of a JSON chunk and a BIN chunk, each padded to 4 bytes.
pub fn glb_container(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |len: usize| len.div_ceil(4) * 4;
    let (json_len, bin_len) = (pad(json.len()), pad(bin.len()));
    let total = 12 + 8 + json_len + 8 + bin_len;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(20 + json_len, b' ');
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.resize(total, 0);
    out
}
