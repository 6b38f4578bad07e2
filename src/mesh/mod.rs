//! The built-in surfaces: a plane (flat), a cylinder (curved in one direction), a sphere
//! (curved in two, positive Gaussian curvature) and a torus (positive outside, negative on
//! the inner ring: the saddle). World space is y-up. Pattern coordinates are arc length along
//! the surface, so the weave keeps its size where the surface allows it:
//! - plane and cylinder: exact (both are developable);
//! - sphere: v = arc length along meridians (exact), u = arc length along the equator; along
//!   other parallels u is compressed by cos(latitude) (a sphere cannot be woven without
//!   distortion), pinching at the poles, where each column keeps its own vertex and tangent;
//! - torus: v = arc length around the tube (exact), u = arc length along the tube's centre
//!   line, stretched by 1 + (r / R) cos(phi) towards the outer ring and compressed on the
//!   inner one.
//!
//! All four parametrisations are orthogonal (dP/dx . dP/dy = 0), so the lengths of dP/dx and
//! dP/dy (the metric, [`Vertex::metric`]) are all the bump needs to turn a slope per pattern
//! unit into a slope per unit of surface length. A user's mesh ([`load`]) takes its metric
//! from its UV layout instead.

pub mod load;
pub mod sample;
pub mod write;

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
    Torus,
}

impl MeshKind {
    pub const ALL: [MeshKind; 4] = [
        MeshKind::Plane,
        MeshKind::Cylinder,
        MeshKind::Sphere,
        MeshKind::Torus,
    ];

    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Plane => "plane",
            MeshKind::Cylinder => "cylinder",
            MeshKind::Sphere => "sphere",
            MeshKind::Torus => "torus",
        }
    }

    /// Whether every pixel sees at most one surface of the mesh from any camera: a plane
    /// never hides part of itself (the renderer's split draw then needs no depth of its own).
    pub fn one_surface_per_pixel(self) -> bool {
        self == MeshKind::Plane
    }

    /// The mesh at the resolution the renderer uses.
    pub fn build(self) -> Mesh {
        match self {
            MeshKind::Plane => plane(PLANE_SIZE, 1),
            MeshKind::Cylinder => cylinder(CYLINDER_RADIUS, CYLINDER_HEIGHT, 128, 8),
            MeshKind::Sphere => sphere(SPHERE_RADIUS, 128, 64),
            MeshKind::Torus => torus(TORUS_MAJOR_RADIUS, TORUS_MINOR_RADIUS, 192, 96),
        }
    }
}

/// What a scene is drawn on: a built-in surface, or a mesh file (glTF or OBJ, [`load`]).
/// Written as text: a built-in's name, else a path, which is anything with an extension or
/// a slash (`basket.glb`, `./plane`); a built-in's name wins.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum MeshSource {
    Builtin(MeshKind),
    File(std::path::PathBuf),
}

impl MeshSource {
    pub fn parse(text: &str) -> Result<MeshSource, String> {
        if let Some(kind) = MeshKind::ALL.into_iter().find(|k| k.name() == text) {
            return Ok(MeshSource::Builtin(kind));
        }
        let path = std::path::Path::new(text);
        if text.contains(['/', '\\']) || path.extension().is_some() {
            return Ok(MeshSource::File(path.to_path_buf()));
        }
        let names: Vec<_> = MeshKind::ALL.iter().map(|k| k.name()).collect();
        Err(format!(
            "{text:?} is neither a built-in mesh ({}) nor a mesh file (a path with an \
             extension or a slash)",
            names.join(", ")
        ))
    }

    pub fn builtin(&self) -> Option<MeshKind> {
        match self {
            MeshSource::Builtin(kind) => Some(*kind),
            MeshSource::File(_) => None,
        }
    }

    /// The path as written (for a file), else the built-in's name.
    pub fn text(&self) -> String {
        match self {
            MeshSource::Builtin(kind) => kind.name().to_string(),
            MeshSource::File(path) => path.display().to_string(),
        }
    }
}

impl From<MeshKind> for MeshSource {
    fn from(kind: MeshKind) -> Self {
        MeshSource::Builtin(kind)
    }
}

impl PartialEq<MeshKind> for MeshSource {
    fn eq(&self, other: &MeshKind) -> bool {
        self.builtin() == Some(*other)
    }
}

impl std::fmt::Display for MeshSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text())
    }
}

impl Serialize for MeshSource {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.text())
    }
}

impl<'de> Deserialize<'de> for MeshSource {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        MeshSource::parse(&text).map_err(serde::de::Error::custom)
    }
}

pub const PLANE_SIZE: f32 = 2.0;
pub const CYLINDER_RADIUS: f32 = 0.6;
pub const CYLINDER_HEIGHT: f32 = 1.8;
pub const SPHERE_RADIUS: f32 = 1.0;
/// The torus: the radius of the tube's centre line and of the tube.
pub const TORUS_MAJOR_RADIUS: f32 = 0.8;
pub const TORUS_MINOR_RADIUS: f32 = 0.35;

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
    /// (|dP/dx|, |dP/dy|): surface length per pattern unit along T and B. 1 where pattern
    /// coordinates are arc length; cos(latitude) along the sphere's parallels, held at the
    /// first ring's value on the pole rows ([`sphere`]).
    pub metric: [f32; 2],
}

/// The part of a vertex every draw reads (`PlainVertexIn`). The tangent and the metric live
/// in a buffer of their own ([`FrameVertex`]), uploaded only for effect sets that need the
/// tangent frame.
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

/// The part of a vertex only the tangent frame needs (`VertexIn.tangent`, `.metric`): its
/// own buffer, uploaded only for effect sets that need the frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameVertex {
    pub tangent: [f32; 4],
    pub metric: [f32; 2],
}

/// The tangent buffer's attributes (`VertexIn.tangent`, `VertexIn.metric`).
pub const TANGENT_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![2 => Float32x4, 4 => Float32x2];

impl Vertex {
    pub fn plain(&self) -> PlainVertex {
        PlainVertex {
            position: self.position,
            normal: self.normal,
            pattern: self.pattern,
        }
    }

    pub fn frame(&self) -> FrameVertex {
        FrameVertex {
            tangent: self.tangent,
            metric: self.metric,
        }
    }
}

/// An indexed triangle list, counter-clockwise seen from outside.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// Lengths of pattern x and y after which the surface closes on itself (the
    /// circumference of the cylinder, of the sphere's equator, of the torus's centre line and
    /// of its tube); None where it is open that way. The renderer snaps the pattern's repeat
    /// to a whole number over each, so the seams show no jump.
    pub wrap: [Option<f32>; 2],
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
                metric: [1.0, 1.0],
            });
        }
    }
    Mesh {
        vertices,
        indices: Mesh::grid_indices(segments, segments),
        wrap: [None, None],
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
                metric: [1.0, 1.0],
            });
        }
    }
    Mesh {
        vertices,
        indices: Mesh::grid_indices(columns, rows),
        wrap: [Some(radius * TAU), None],
    }
}

/// A latitude-longitude sphere. Pole rows keep one vertex per column (each with the
/// column's tangent) at exactly (0, +-r, 0); the degenerate half of each pole quad is
/// dropped, so no zero-area triangle reaches the rasteriser.
///
/// The metric along x is cos(latitude), which is 0 at the poles: there a slope per pattern
/// unit would become an infinite slope per surface length. The pole rows take the first
/// ring's value instead, so the bump stays finite (at most 1 / sin(pi / rows) = 20.4 times
/// the pattern slope with the renderer's 64 rows) and, inside the pole cap, is that of the
/// first ring.
pub fn sphere(radius: f32, columns: u32, rows: u32) -> Mesh {
    let first_ring_cos = (PI / rows as f32).sin();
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
                metric: [cos_lat.max(first_ring_cos), 1.0],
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
        wrap: [Some(radius * TAU), None],
    }
}

/// A torus around the y axis: the tube's centre line of radius `major` in the x-z plane, the
/// tube of radius `minor`. Column i goes around the centre line (pattern x = major theta),
/// row j around the tube (pattern y = minor phi, phi from -pi on the inner ring through 0 on
/// the outer one, so the tube's seam hides on the inner ring). Both seams repeat their first
/// row or column bit for bit.
pub fn torus(major: f32, minor: f32, columns: u32, rows: u32) -> Mesh {
    let mut vertices = Vec::new();
    for j in 0..=rows {
        // Rows 0 and `rows` are the same ring (phi = -pi and pi).
        let (sin_phi, cos_phi) = ring_angle_from(j % rows, rows, -PI);
        let phi = -PI + TAU * j as f32 / rows as f32;
        for i in 0..=columns {
            let (s, c) = ring_angle(i, columns);
            let ring = major + minor * cos_phi;
            vertices.push(Vertex {
                position: [ring * s, minor * sin_phi, ring * c],
                normal: [cos_phi * s, sin_phi, cos_phi * c],
                tangent: [c, 0.0, -s, 1.0],
                pattern: [major * TAU * i as f32 / columns as f32, minor * phi],
                metric: [ring / major, 1.0],
            });
        }
    }
    Mesh {
        vertices,
        indices: Mesh::grid_indices(columns, rows),
        wrap: [Some(major * TAU), Some(minor * TAU)],
    }
}

/// (sin, cos) of `start` + 2 pi i / n.
fn ring_angle_from(i: u32, n: u32, start: f32) -> (f32, f32) {
    (start + TAU * i as f32 / n as f32).sin_cos()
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
        for kind in [MeshKind::Cylinder, MeshKind::Sphere, MeshKind::Torus] {
            let mesh = kind.build();
            for axis in 0..2 {
                let Some(wrap) = mesh.wrap[axis] else {
                    continue;
                };
                let start = mesh
                    .vertices
                    .iter()
                    .map(|v| v.pattern[axis])
                    .fold(f32::INFINITY, f32::min);
                let on = |at: f32| -> Vec<&Vertex> {
                    let mut v: Vec<_> = mesh
                        .vertices
                        .iter()
                        .filter(|v| (v.pattern[axis] - at).abs() < 1e-5)
                        .collect();
                    v.sort_by(|a, b| a.pattern[1 - axis].total_cmp(&b.pattern[1 - axis]));
                    v
                };
                let (first, last) = (on(start), on(start + wrap));
                assert!(!first.is_empty(), "{kind:?} axis {axis}");
                assert_eq!(first.len(), last.len(), "{kind:?} axis {axis}");
                for (a, b) in first.iter().zip(&last) {
                    assert_eq!(a.position, b.position, "{kind:?} axis {axis}");
                    assert_eq!(a.normal, b.normal, "{kind:?} axis {axis}");
                    assert_eq!(a.pattern[1 - axis], b.pattern[1 - axis], "{kind:?}");
                }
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

    /// dP/dx and dP/dy of a (columns + 1) x (rows + 1) grid by differences of neighbouring
    /// vertices (central inside, one-sided at the edges).
    fn grid_derivatives(mesh: &Mesh, columns: usize, i: usize, j: usize, rows: usize) -> [Vec3; 2] {
        let at = |i: usize, j: usize| mesh.vertices[j * (columns + 1) + i];
        let diff = |a: Vertex, b: Vertex, axis: usize| {
            (v3(b.position) - v3(a.position)) / (b.pattern[axis] - a.pattern[axis])
        };
        let (i0, i1) = (i.saturating_sub(1), (i + 1).min(columns));
        let (j0, j1) = (j.saturating_sub(1), (j + 1).min(rows));
        [diff(at(i0, j), at(i1, j), 0), diff(at(i, j0), at(i, j1), 1)]
    }

    #[test]
    fn parametrisations_are_orthogonal_and_the_metric_is_their_length() {
        // Grid differences are chords: their length is short of the arc by ~(spacing)^2 / 24.
        for (name, mesh, columns, rows) in [
            ("plane", plane(2.0, 4), 4, 4),
            ("cylinder", cylinder(0.6, 1.8, 128, 8), 128, 8),
            ("sphere", sphere(1.0, 128, 64), 128, 64),
            ("torus", torus(0.8, 0.35, 192, 96), 192, 96),
        ] {
            // The sphere's pole rows are the metric's stated exception (tested below); on the
            // closed meshes the seam columns repeat the first (`seams_close_without_cracks`),
            // where one-sided chords would turn by half a column.
            let inner_rows = if matches!(name, "sphere" | "torus") {
                1..rows
            } else {
                0..rows + 1
            };
            let inner_columns = if name == "plane" {
                0..columns + 1
            } else {
                1..columns
            };
            for j in inner_rows {
                for i in inner_columns.clone() {
                    let v = mesh.vertices[j * (columns + 1) + i];
                    let [px, py] = grid_derivatives(&mesh, columns, i, j, rows);
                    let cos = px.dot(py) / (px.length() * py.length());
                    assert!(cos.abs() < 1e-3, "{name} ({i}, {j}): dP/dx . dP/dy {cos}");
                    for (axis, d) in [px, py].into_iter().enumerate() {
                        let m = v.metric[axis];
                        assert!(
                            (d.length() - m).abs() < 1e-3 * m.max(0.1),
                            "{name} ({i}, {j}): |dP/d{axis}| {} metric {m}",
                            d.length()
                        );
                    }
                    // T and B = N x T w are the directions of dP/dx and dP/dy.
                    let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
                    let b = v3(v.normal).cross(t) * v.tangent[3];
                    assert!(px.normalize().dot(t) > 0.999, "{name} ({i}, {j}) T");
                    assert!(py.normalize().dot(b) > 0.999, "{name} ({i}, {j}) B");
                }
            }
        }
    }

    #[test]
    fn the_pole_metric_is_the_first_rings() {
        let (columns, rows) = (128usize, 64usize);
        let mesh = sphere(1.0, columns as u32, rows as u32);
        let ring = |j: usize| &mesh.vertices[j * (columns + 1)..(j + 1) * (columns + 1)];
        let first = ring(1)[0].metric[0];
        assert!((first - (PI / rows as f32).sin()).abs() < 1e-6, "{first}");
        for j in [0, rows] {
            for v in ring(j) {
                assert_eq!(v.metric, [first, 1.0], "pole row {j}");
            }
        }
        // Every metric is finite and at least the first ring's: 1 / metric is bounded.
        assert!(mesh
            .vertices
            .iter()
            .all(|v| v.metric.iter().all(|m| m.is_finite() && *m >= first)));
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
