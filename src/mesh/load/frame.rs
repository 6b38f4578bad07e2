//! The tangent frame of a loaded mesh: computed normals, MikkTSpace tangents, and each
//! tangent made orthogonal to its normal as the shader expects.

use glam::{Vec2, Vec3};

/// A tangent made unit and orthogonal to the normal, as the shader's frame expects, with
/// its handedness +-1.
pub(super) fn frame_tangent(n: Vec3, t: [f32; 4]) -> [f32; 4] {
    let v = Vec3::new(t[0], t[1], t[2]);
    let v = (v - n * n.dot(v))
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector());
    [v.x, v.y, v.z, if t[3] < 0.0 { -1.0 } else { 1.0 }]
}

/// Area-weighted face normals summed at each position (vertices at the same point share
/// them, so a UV seam is not a crease).
pub(super) fn smooth_normals(positions: &[Vec3], triangles: &[[usize; 3]]) -> Vec<Vec3> {
    use std::collections::HashMap;
    let mut welded: HashMap<[u32; 3], usize> = HashMap::new();
    let slot: Vec<usize> = positions
        .iter()
        .map(|p| {
            let n = welded.len();
            *welded.entry(p.to_array().map(f32::to_bits)).or_insert(n)
        })
        .collect();
    let mut sum = vec![Vec3::ZERO; welded.len()];
    for t in triangles {
        let n = (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
        for &k in t {
            sum[slot[k]] += n;
        }
    }
    slot.iter().map(|&s| sum[s].normalize_or_zero()).collect()
}

struct MikkInput<'a> {
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    uvs: &'a [Vec2],
    triangles: &'a [[usize; 3]],
    out: Vec<[f32; 4]>,
}

impl bevy_mikktspace::Geometry for MikkInput<'_> {
    fn num_faces(&self) -> usize {
        self.triangles.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.triangles[face][vert]].to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.normals[self.triangles[face][vert]].to_array()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.triangles[face][vert]].to_array()
    }
    fn set_tangent(
        &mut self,
        tangent_space: Option<bevy_mikktspace::TangentSpace>,
        face: usize,
        vert: usize,
    ) {
        if let Some(t) = tangent_space {
            self.out[self.triangles[face][vert]] = t.tangent_encoded();
        }
    }
}

/// MikkTSpace tangents per vertex. MikkTSpace works per face corner; corners of one vertex
/// agree except where it splits a vertex at a hard edge, which an indexed mesh cannot draw:
/// the last corner's is kept there.
pub(super) fn mikktspace_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    triangles: &[[usize; 3]],
) -> Vec<[f32; 4]> {
    let mut input = MikkInput {
        positions,
        normals,
        uvs,
        triangles,
        out: vec![[0.0; 4]; positions.len()],
    };
    // The error type has no values: generation cannot fail.
    let _ = bevy_mikktspace::generate_tangents(&mut input);
    input.out
}
