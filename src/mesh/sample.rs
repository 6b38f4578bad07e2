//! The sample mesh punos ships (`assets/meshes/basket.glb`): a basket made here, so that every
//! kind of surface a user's mesh brings is in one small file. Its wall flares (a saddle:
//! negative Gaussian curvature), its lip rolls outwards (positive), its bottom is flat; the
//! wall's UVs stretch with the radius and meet at a seam, and the bottom is a UV island of
//! its own, so the wall and the bottom meet at a UV seam too.

use super::write::TriangleMesh;
use std::f32::consts::{PI, TAU};

/// The wall's profile: radius and height at t in [0, 1] (bottom to top).
fn wall(t: f32) -> [f32; 2] {
    [0.45 + 0.35 * t * t, 0.9 * t]
}

/// The wall's slope d(r, y)/dt.
fn wall_slope(t: f32) -> [f32; 2] {
    [0.7 * t, 0.9]
}

const LIP_RADIUS: f32 = 0.05;
/// UV units along the wall per world unit: one turn at this radius is one UV unit.
const UV_RADIUS: f32 = 0.6;

/// The basket with `columns` around and `rows` up the wall (the lip and the bottom take
/// rows in proportion). `basket(64, 24)` is the shipped one.
pub fn basket(columns: u32, rows: u32) -> TriangleMesh {
    let lip_rows = (rows / 2).max(2);
    let bottom_rings = (rows / 4).max(2);
    // The profile as (radius, height, normal r, normal y, arc length) points, bottom to top
    // and over the lip. The normal is the basket's outside.
    let mut profile: Vec<[f32; 5]> = Vec::new();
    let mut arc = 0.0;
    let mut last: Option<[f32; 2]> = None;
    let mut add = |p: [f32; 2], n: [f32; 2], profile: &mut Vec<[f32; 5]>| {
        if let Some(q) = last {
            arc += (p[0] - q[0]).hypot(p[1] - q[1]);
        }
        last = Some(p);
        profile.push([p[0], p[1], n[0], n[1], arc]);
    };
    // Fine steps, so the arc length of the chords is the curve's to 1e-5.
    for j in 0..=rows {
        let t = j as f32 / rows as f32;
        let [dr, dy] = wall_slope(t);
        let len = dr.hypot(dy);
        add(wall(t), [dy / len, -dr / len], &mut profile);
    }
    let top = wall(1.0);
    let [dr, dy] = wall_slope(1.0);
    let len = dr.hypot(dy);
    let (d, n) = ([dr / len, dy / len], [dy / len, -dr / len]);
    let centre = [top[0] + LIP_RADIUS * n[0], top[1] + LIP_RADIUS * n[1]];
    for j in 1..=lip_rows {
        let a = PI * j as f32 / lip_rows as f32;
        let (s, c) = a.sin_cos();
        let p = [
            centre[0] + LIP_RADIUS * (-n[0] * c + d[0] * s),
            centre[1] + LIP_RADIUS * (-n[1] * c + d[1] * s),
        ];
        add(p, [n[0] * c - d[0] * s, n[1] * c - d[1] * s], &mut profile);
    }

    let mut mesh = TriangleMesh {
        normals: Some(Vec::new()),
        uvs: Some(Vec::new()),
        ..Default::default()
    };
    let stride = columns + 1;
    for &[r, y, nr, ny, s] in &profile {
        for i in 0..=columns {
            let theta = TAU * (i % columns) as f32 / columns as f32;
            let (sin, cos) = theta.sin_cos();
            mesh.positions.push([r * sin, y, r * cos]);
            mesh.normals
                .as_mut()
                .unwrap()
                .push([nr * sin, ny, nr * cos]);
            let u = i as f32 / columns as f32;
            let v = s / (TAU * UV_RADIUS);
            // glTF's v points down the texture.
            mesh.uvs.as_mut().unwrap().push([u, -v]);
        }
    }
    for j in 0..profile.len() as u32 - 1 {
        for i in 0..columns {
            let a = j * stride + i;
            let (b, c, e) = (a + 1, a + stride, a + stride + 1);
            mesh.indices.extend_from_slice(&[a, b, e, a, e, c]);
        }
    }

    // The bottom: a disc facing down, its UVs a planar island beside the wall's.
    let base = mesh.positions.len() as u32;
    let r0 = wall(0.0)[0];
    let uv_of = |x: f32, z: f32| [1.25 + x / (TAU * UV_RADIUS), -(z / (TAU * UV_RADIUS))];
    mesh.positions.push([0.0, 0.0, 0.0]);
    mesh.normals.as_mut().unwrap().push([0.0, -1.0, 0.0]);
    mesh.uvs.as_mut().unwrap().push(uv_of(0.0, 0.0));
    for k in 1..=bottom_rings {
        let r = r0 * k as f32 / bottom_rings as f32;
        for i in 0..columns {
            let (sin, cos) = (TAU * i as f32 / columns as f32).sin_cos();
            let (x, z) = (r * sin, r * cos);
            mesh.positions.push([x, 0.0, z]);
            mesh.normals.as_mut().unwrap().push([0.0, -1.0, 0.0]);
            mesh.uvs.as_mut().unwrap().push(uv_of(x, z));
        }
    }
    let ring = |k: u32, i: u32| base + 1 + (k - 1) * columns + i % columns;
    for i in 0..columns {
        mesh.indices
            .extend_from_slice(&[base, ring(1, i + 1), ring(1, i)]);
    }
    for k in 1..bottom_rings {
        for i in 0..columns {
            let (a, b, c, e) = (
                ring(k, i),
                ring(k, i + 1),
                ring(k + 1, i),
                ring(k + 1, i + 1),
            );
            mesh.indices.extend_from_slice(&[a, b, e, a, e, c]);
        }
    }
    mesh
}
