//! The three surfaces: a plane (flat), a cylinder (curved in one direction) and a sphere
//! (curved in two). World space is y-up. Pattern coordinates are arc length along the
//! surface, so the weave keeps its size where the surface allows it:
//! - plane and cylinder: exact (both are developable);
//! - sphere: v = arc length along meridians (exact), u = arc length along the equator; along
//!   other parallels u is compressed by cos(latitude) (a sphere cannot be woven without
//!   distortion), pinching at the poles, where each column keeps its own vertex and tangent.

use serde::{Deserialize, Serialize};
use std::f32::consts::{PI, TAU};

/// Which surface a scene shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(not(target_arch = "wasm32"), derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum MeshKind {
    Plane,
    Cylinder,
    Sphere,
}

impl MeshKind {
    pub const ALL: [MeshKind; 3] = [MeshKind::Plane, MeshKind::Cylinder, MeshKind::Sphere];

    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Plane => "plane",
            MeshKind::Cylinder => "cylinder",
            MeshKind::Sphere => "sphere",
        }
    }

    /// The mesh at the resolution the renderer uses.
    pub fn build(self) -> Mesh {
        match self {
            MeshKind::Plane => plane(PLANE_SIZE, 1),
            MeshKind::Cylinder => cylinder(CYLINDER_RADIUS, CYLINDER_HEIGHT, 128, 8),
            MeshKind::Sphere => sphere(SPHERE_RADIUS, 128, 64),
        }
    }
}

pub const PLANE_SIZE: f32 = 2.0;
pub const CYLINDER_RADIUS: f32 = 0.6;
pub const CYLINDER_HEIGHT: f32 = 1.8;
pub const SPHERE_RADIUS: f32 = 1.0;

/// One vertex as the shader's `VertexIn` reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    /// Unit direction of increasing pattern x; w = handedness of (T, B = N x T, N).
    pub tangent: [f32; 4],
    /// Pattern coordinates (x, y) of eq. 2.1-2.2, in world units of arc length.
    pub pattern: [f32; 2],
}

/// The part of a vertex every draw reads (`PlainVertexIn`). The tangent lives in a buffer
/// of its own, uploaded only for effect sets that need the tangent frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PlainVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub pattern: [f32; 2],
}

impl PlainVertex {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 3] = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 3 => Float32x2
    ];
}

/// The tangent buffer's one attribute (`VertexIn.tangent`).
pub const TANGENT_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![2 => Float32x4];

impl Vertex {
    pub fn plain(&self) -> PlainVertex {
        PlainVertex {
            position: self.position,
            normal: self.normal,
            pattern: self.pattern,
        }
    }
}

/// An indexed triangle list, counter-clockwise seen from outside.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// Length of pattern x after which the surface closes on itself (the circumference of
    /// the cylinder and of the sphere's equator); None on the plane. The renderer snaps the
    /// warp frequency to a whole number of cycles over it so the seam shows no jump.
    pub wrap_x: Option<f32>,
}

impl Mesh {
    /// Quads of a (columns + 1) x (rows + 1) vertex grid, row-major.
    fn grid_indices(columns: u32, rows: u32) -> Vec<u32> {
        let stride = columns + 1;
        let mut indices = Vec::with_capacity((columns * rows * 6) as usize);
        for j in 0..rows {
            for i in 0..columns {
                let a = j * stride + i;
                let (b, c, d) = (a + 1, a + stride, a + stride + 1);
                indices.extend_from_slice(&[a, b, d, a, d, c]);
            }
        }
        indices
    }
}

/// A size x size square in the x-z plane, normal +y; pattern x along +x, y along -z.
pub fn plane(size: f32, segments: u32) -> Mesh {
    let mut vertices = Vec::new();
    for j in 0..=segments {
        for i in 0..=segments {
            let u = size * (i as f32 / segments as f32 - 0.5);
            let v = size * (j as f32 / segments as f32 - 0.5);
            vertices.push(Vertex {
                position: [u, 0.0, -v],
                normal: [0.0, 1.0, 0.0],
                tangent: [1.0, 0.0, 0.0, 1.0],
                pattern: [u, v],
            });
        }
    }
    Mesh {
        vertices,
        indices: Mesh::grid_indices(segments, segments),
        wrap_x: None,
    }
}

/// An open cylinder around the y axis. The seam column is duplicated (pattern x = 0 and
/// 2 pi r) with bit-identical positions and normals, so there is no crack.
pub fn cylinder(radius: f32, height: f32, columns: u32, rows: u32) -> Mesh {
    let mut vertices = Vec::new();
    for j in 0..=rows {
        let y = height * (j as f32 / rows as f32 - 0.5);
        for i in 0..=columns {
            let (s, c) = ring_angle(i, columns);
            vertices.push(Vertex {
                position: [radius * s, y, radius * c],
                normal: [s, 0.0, c],
                tangent: [c, 0.0, -s, 1.0],
                pattern: [radius * TAU * i as f32 / columns as f32, y],
            });
        }
    }
    Mesh {
        vertices,
        indices: Mesh::grid_indices(columns, rows),
        wrap_x: Some(radius * TAU),
    }
}

/// A latitude-longitude sphere. Pole rows keep one vertex per column (each with the
/// column's tangent) at exactly (0, +-r, 0); the degenerate half of each pole quad is
/// dropped, so no zero-area triangle reaches the rasteriser.
pub fn sphere(radius: f32, columns: u32, rows: u32) -> Mesh {
    let mut vertices = Vec::new();
    for j in 0..=rows {
        let lat = PI * (j as f32 / rows as f32 - 0.5);
        let (sin_lat, cos_lat) = if j == 0 {
            (-1.0, 0.0)
        } else if j == rows {
            (1.0, 0.0)
        } else {
            lat.sin_cos()
        };
        for i in 0..=columns {
            let (s, c) = ring_angle(i, columns);
            let normal = [cos_lat * s, sin_lat, cos_lat * c];
            vertices.push(Vertex {
                position: normal.map(|n| n * radius),
                normal,
                tangent: [c, 0.0, -s, 1.0],
                pattern: [radius * TAU * i as f32 / columns as f32, radius * lat],
            });
        }
    }
    let stride = columns + 1;
    let mut indices = Vec::new();
    for j in 0..rows {
        for i in 0..columns {
            let a = j * stride + i;
            let (b, c, d) = (a + 1, a + stride, a + stride + 1);
            if j != 0 {
                indices.extend_from_slice(&[a, b, d]);
            }
            if j != rows - 1 {
                indices.extend_from_slice(&[a, d, c]);
            }
        }
    }
    Mesh {
        vertices,
        indices,
        wrap_x: Some(radius * TAU),
    }
}

/// (sin, cos) of column i of n around a ring, with the last column bit-identical to the
/// first so the seam closes exactly.
fn ring_angle(i: u32, n: u32) -> (f32, f32) {
    let i = if i == n { 0 } else { i };
    (TAU * i as f32 / n as f32).sin_cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn v3(a: [f32; 3]) -> Vec3 {
        Vec3::from_array(a)
    }

    #[test]
    fn frames_are_unit_orthonormal_and_finite() {
        for kind in MeshKind::ALL {
            let mesh = kind.build();
            for v in &mesh.vertices {
                let n = v3(v.normal);
                let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
                assert!(v.position.iter().chain(&v.pattern).all(|x| x.is_finite()));
                assert!((n.length() - 1.0).abs() < 1e-5, "{kind:?} normal {n}");
                assert!((t.length() - 1.0).abs() < 1e-5, "{kind:?} tangent {t}");
                assert!(n.dot(t).abs() < 1e-5, "{kind:?} n.t");
            }
        }
    }

    #[test]
    fn triangles_face_outwards_and_have_area() {
        for kind in MeshKind::ALL {
            let mesh = kind.build();
            for tri in mesh.indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| mesh.vertices[tri[k] as usize]);
                let cross =
                    (v3(b.position) - v3(a.position)).cross(v3(c.position) - v3(a.position));
                assert!(
                    cross.length() > 1e-7,
                    "{kind:?} degenerate triangle {tri:?}"
                );
                let outward = v3(a.normal) + v3(b.normal) + v3(c.normal);
                assert!(cross.dot(outward) > 0.0, "{kind:?} winding {tri:?}");
            }
        }
    }

    #[test]
    fn seams_close_without_cracks() {
        for kind in [MeshKind::Cylinder, MeshKind::Sphere] {
            let mesh = kind.build();
            let wrap = mesh.wrap_x.unwrap();
            let first: Vec<_> = mesh
                .vertices
                .iter()
                .filter(|v| v.pattern[0] == 0.0)
                .collect();
            let last: Vec<_> = mesh
                .vertices
                .iter()
                .filter(|v| (v.pattern[0] - wrap).abs() < 1e-5)
                .collect();
            assert_eq!(first.len(), last.len());
            for (a, b) in first.iter().zip(&last) {
                assert_eq!(a.position, b.position, "{kind:?}");
                assert_eq!(a.normal, b.normal, "{kind:?}");
                assert_eq!(a.pattern[1], b.pattern[1], "{kind:?}");
            }
        }
    }

    #[test]
    fn pattern_coordinates_are_arc_length() {
        // Neighbouring vertices: pattern distance equals surface distance where the
        // parametrisation is isometric (plane, cylinder, sphere meridians and equator).
        let cyl = cylinder(0.6, 1.8, 256, 4);
        let (a, b) = (cyl.vertices[0], cyl.vertices[1]);
        let chord = (v3(a.position) - v3(b.position)).length();
        assert!((chord - (b.pattern[0] - a.pattern[0])).abs() < 1e-4);
        let sph = sphere(1.0, 64, 256);
        let stride = 65;
        let (a, b) = (sph.vertices[128 * stride], sph.vertices[129 * stride]);
        let chord = (v3(a.position) - v3(b.position)).length();
        assert!((chord - (b.pattern[1] - a.pattern[1])).abs() < 1e-4);
    }

    #[test]
    fn poles_are_exact() {
        let mesh = sphere(1.0, 16, 8);
        assert!(mesh.vertices[..17]
            .iter()
            .all(|v| v.position == [0.0, -1.0, 0.0]));
        assert!(mesh.vertices[mesh.vertices.len() - 17..]
            .iter()
            .all(|v| v.position == [0.0, 1.0, 0.0]));
    }
}
