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

/// The binary buffer of a glTF document and the views and accessors into it, built one
/// primitive at a time.
#[derive(Default)]
pub struct GltfBuffer {
    pub bin: Vec<u8>,
    pub views: Vec<serde_json::Value>,
    pub accessors: Vec<serde_json::Value>,
}

const FLOAT: u32 = 5126;
const ARRAY: u32 = 34962;

impl GltfBuffer {
    /// Appends `bytes` as a view (4-byte aligned) with one accessor over it; its index.
    fn push(
        &mut self,
        bytes: &[u8],
        count: usize,
        kind: &str,
        component: u32,
        target: u32,
        bounds: Option<([f32; 3], [f32; 3])>,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len(), "target": target
        }));
        self.bin.extend_from_slice(bytes);
        let mut accessor = json!({
            "bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": kind
        });
        if let Some((lo, hi)) = bounds {
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// The mesh's attributes and indices appended; the glTF primitive that reads them.
    pub fn primitive(&mut self, mesh: &TriangleMesh) -> serde_json::Value {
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
        let mut attributes = serde_json::Map::new();
        let position = self.push(
            bytemuck::cast_slice(&mesh.positions),
            n,
            "VEC3",
            FLOAT,
            ARRAY,
            Some((lo, hi)),
        );
        attributes.insert("POSITION".into(), json!(position));
        let optional: [(&str, Option<&[u8]>, &str); 3] = [
            (
                "NORMAL",
                mesh.normals.as_deref().map(bytemuck::cast_slice),
                "VEC3",
            ),
            (
                "TANGENT",
                mesh.tangents.as_deref().map(bytemuck::cast_slice),
                "VEC4",
            ),
            (
                "TEXCOORD_0",
                mesh.uvs.as_deref().map(bytemuck::cast_slice),
                "VEC2",
            ),
        ];
        for (name, bytes, kind) in optional {
            if let Some(bytes) = bytes {
                let a = self.push(bytes, n, kind, FLOAT, ARRAY, None);
                attributes.insert(name.into(), json!(a));
            }
        }
        let indices = self.push(
            bytemuck::cast_slice(&mesh.indices),
            mesh.indices.len(),
            "SCALAR",
            5125,
            34963,
            None,
        );
        json!({ "attributes": attributes, "indices": indices, "mode": 4 })
    }

    /// The buffer padded to 4 bytes.
    pub fn finish(mut self) -> Self {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self
    }
}

/// The mesh as a `.glb`: one buffer, one view per attribute, one node.
pub fn glb(mesh: &TriangleMesh) -> Vec<u8> {
    let mut buffer = GltfBuffer::default();
    let primitive = buffer.primitive(mesh);
    let buffer = buffer.finish();
    let document = json!({
        "asset": { "version": "2.0", "generator": "punos" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [primitive] }],
        "buffers": [{ "byteLength": buffer.bin.len() }],
        "bufferViews": buffer.views,
        "accessors": buffer.accessors,
    });
    glb_container(
        &serde_json::to_vec(&document).expect("serialises"),
        &buffer.bin,
    )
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
