//! The bump normal against a reference that shares nothing with the shader's formulation.
//!
//! Convention: bump mapping displaces the surface to P + k h(P) N (k = `bump`, N the normal
//! facing the viewer) and shades with n = normalize(N - k grad_s h), grad_s h the gradient of
//! the height along the surface. The displaced surface's exact normal also has the curvature
//! term k h dN; bump mapping neglects it, and so does this reference.
//!
//! The reference is an f64 ray caster: through each pixel centre a ray from the orbit camera
//! (its view-projection inverted in f64) meets the analytic plane, cylinder, sphere or torus
//! that the mesh approximates (the torus by sphere tracing its distance function, then
//! Newton's method along the ray). The hit's pattern coordinates come from inverting the mesh's
//! mapping (`src/mesh.rs`), the height from the weave formula at the frequency the renderer
//! draws (the warp snapped to whole cycles around a closed surface, recomputed here), and
//! grad_s h from central differences of that height along two orthonormal world-space
//! tangents, stepping on the surface. No chain rule, no metric, no tangent frame of the mesh.
//!
//! The rendered `normal` view (read back as floats: n * 0.5 + 0.5) is compared pixel by pixel,
//! skipping silhouettes (grazing view), the seam, the poles (outside the latitudes a case
//! names) and pixels whose neighbourhood holds the height's jump or crease (sin e changes
//! sign there). Bound: mean <= 1 degree and p90 <= 2 degrees.

use crate::common;

use glam::{DMat4, DVec2, DVec3, DVec4};
use punos::mesh::{
    MeshKind, CYLINDER_HEIGHT, CYLINDER_RADIUS, PLANE_SIZE, SPHERE_RADIUS, TORUS_MAJOR_RADIUS,
    TORUS_MINOR_RADIUS,
};
use punos::scene::Scene;
use std::f64::consts::{PI, TAU};

const W: u32 = 960;
const H: u32 = 720;
const MAX_MEAN_DEG: f64 = 1.0;
const MAX_P90_DEG: f64 = 2.0;
/// Below this |N.V| a pixel is a silhouette: the mesh's polygon and the analytic surface
/// part ways there.
const MIN_FACING: f64 = 0.3;

/// A ray's first hit on the analytic surface: the point and the normal facing the ray.
#[derive(Clone, Copy)]
struct Hit {
    p: DVec3,
    n: DVec3,
    /// Whether the ray meets the outside (the side the mesh's normals point to).
    outside: bool,
}

fn oriented(p: DVec3, outward: DVec3, d: DVec3) -> Hit {
    let outside = outward.dot(d) < 0.0;
    Hit {
        p,
        n: if outside { outward } else { -outward },
        outside,
    }
}

/// The smallest positive root of a t^2 + b t + c that `keep` accepts.
fn first_root(a: f64, b: f64, c: f64, keep: impl Fn(f64) -> bool) -> Option<f64> {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || a == 0.0 {
        return None;
    }
    let s = disc.sqrt();
    [(-b - s) / (2.0 * a), (-b + s) / (2.0 * a)]
        .into_iter()
        .find(|&t| t > 0.0 && keep(t))
}

fn intersect(mesh: MeshKind, o: DVec3, d: DVec3) -> Option<Hit> {
    match mesh {
        MeshKind::Plane => {
            let t = -o.y / d.y;
            let p = o + t * d;
            let half = PLANE_SIZE as f64 / 2.0;
            (t > 0.0 && p.x.abs() <= half && p.z.abs() <= half).then(|| oriented(p, DVec3::Y, d))
        }
        MeshKind::Cylinder => {
            let (r, half) = (CYLINDER_RADIUS as f64, CYLINDER_HEIGHT as f64 / 2.0);
            let a = d.x * d.x + d.z * d.z;
            let b = 2.0 * (o.x * d.x + o.z * d.z);
            let c = o.x * o.x + o.z * o.z - r * r;
            let t = first_root(a, b, c, |t| (o.y + t * d.y).abs() <= half)?;
            let p = o + t * d;
            Some(oriented(p, DVec3::new(p.x, 0.0, p.z) / r, d))
        }
        MeshKind::Sphere => {
            let r = SPHERE_RADIUS as f64;
            let t = first_root(d.dot(d), 2.0 * o.dot(d), o.dot(o) - r * r, |_| true)?;
            let p = o + t * d;
            Some(oriented(p, p / r, d))
        }
        MeshKind::Torus => {
            // Sphere tracing never steps past the first hit: the distance is exact.
            let mut t = 0.0;
            for _ in 0..2000 {
                let dist = torus_distance(o + t * d);
                if dist < 1e-9 {
                    break;
                }
                t += dist;
                if t > 100.0 {
                    return None;
                }
            }
            for _ in 0..4 {
                let p = o + t * d;
                t -= torus_distance(p) / torus_outward(p).dot(d);
            }
            let p = o + t * d;
            (torus_distance(p).abs() < 1e-12).then(|| oriented(p, torus_outward(p), d))
        }
    }
}

/// The nearest point of the torus's centre line (a point off the y axis).
fn torus_centre(q: DVec3) -> DVec3 {
    DVec3::new(q.x, 0.0, q.z) * (TORUS_MAJOR_RADIUS as f64 / q.x.hypot(q.z))
}

fn torus_distance(q: DVec3) -> f64 {
    (q - torus_centre(q)).length() - TORUS_MINOR_RADIUS as f64
}

fn torus_outward(q: DVec3) -> DVec3 {
    (q - torus_centre(q)).normalize()
}

/// The nearest point of the analytic surface (for points near it).
fn project(mesh: MeshKind, q: DVec3) -> DVec3 {
    match mesh {
        MeshKind::Plane => DVec3::new(q.x, 0.0, q.z),
        MeshKind::Cylinder => {
            let s = CYLINDER_RADIUS as f64 / q.x.hypot(q.z);
            DVec3::new(q.x * s, q.y, q.z * s)
        }
        MeshKind::Sphere => q * (SPHERE_RADIUS as f64 / q.length()),
        MeshKind::Torus => torus_centre(q) + TORUS_MINOR_RADIUS as f64 * torus_outward(q),
    }
}

/// The torus's angle around its tube in (-pi, pi]: 0 on the outer ring, pi on the inner.
fn around_tube(q: DVec3) -> f64 {
    q.y.atan2(q.x.hypot(q.z) - TORUS_MAJOR_RADIUS as f64)
}

/// Angle around the y axis in [0, 2 pi): the mesh's column angle (position r (sin, ., cos)).
fn around_y(q: DVec3) -> f64 {
    q.x.atan2(q.z).rem_euclid(TAU)
}

/// The mesh's pattern coordinates of a surface point, by inverting its mapping: plane
/// (u, 0, -v) -> (u, v); cylinder x = r angle, y = height; sphere x = R longitude, y = R
/// latitude; torus x = R angle around y, y = r angle around the tube.
fn pattern(mesh: MeshKind, q: DVec3) -> DVec2 {
    match mesh {
        MeshKind::Plane => DVec2::new(q.x, -q.z),
        MeshKind::Cylinder => DVec2::new(CYLINDER_RADIUS as f64 * around_y(q), q.y),
        MeshKind::Sphere => {
            let r = SPHERE_RADIUS as f64;
            DVec2::new(
                r * around_y(q),
                r * (q.y / q.length()).clamp(-1.0, 1.0).asin(),
            )
        }
        MeshKind::Torus => DVec2::new(
            TORUS_MAJOR_RADIUS as f64 * around_y(q),
            TORUS_MINOR_RADIUS as f64 * around_tube(q),
        ),
    }
}

/// The weave's height as the renderer draws it: radians per pattern unit of a and e.
struct Weave {
    ka: f64,
    ke: f64,
    r: f64,
}

impl Weave {
    /// The paper's eq. 2.1-2.6 with each frequency snapped to a whole number of cycles (at
    /// least one) around a closed surface, as the renderer does so the seams close.
    fn new(mesh: MeshKind, so: f64, r: f64) -> Weave {
        let (sa, se) = (1.0, 1.0);
        // The radii of the circles the pattern's x and y close around.
        let closing_radii = match mesh {
            MeshKind::Plane => [None, None],
            MeshKind::Cylinder => [Some(CYLINDER_RADIUS as f64), None],
            MeshKind::Sphere => [Some(SPHERE_RADIUS as f64), None],
            MeshKind::Torus => [
                Some(TORUS_MAJOR_RADIUS as f64),
                Some(TORUS_MINOR_RADIUS as f64),
            ],
        };
        // Cycles around: (so / s) (2 pi radius) / (2 pi).
        let snap = |k: f64, radius: Option<f64>| {
            radius.map_or(k, |radius| (k * radius).round().max(1.0) / radius)
        };
        Weave {
            ka: snap(so / sa, closing_radii[0]),
            ke: snap(so / se, closing_radii[1]),
            r,
        }
    }

    fn height(&self, x: DVec2) -> f64 {
        let sin_e = (self.ke * x.y).sin();
        let f_w = (self.ka * x.x + PI * sin_e.floor()).sin() + self.r * sin_e.abs();
        (f_w + 1.0) / (2.0 + self.r)
    }

    fn sin_e(&self, x: DVec2) -> f64 {
        (self.ke * x.y).sin()
    }
}

/// Two orthonormal directions perpendicular to the unit vector `n`.
fn tangent_basis(n: DVec3) -> [DVec3; 2] {
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t1 = (helper - n * n.dot(helper)).normalize();
    [t1, n.cross(t1)]
}

/// n = normalize(N - k grad_s h), grad_s h by central differences on the surface.
fn reference_normal(mesh: MeshKind, weave: &Weave, k: f64, hit: &Hit) -> DVec3 {
    let n = hit.n;
    let [t1, t2] = tangent_basis(n);
    // World units; the finest period here is ~0.6, so truncation is ~1e-10 and rounding
    // ~1e-11.
    let step = 1e-5;
    let mut grad = DVec3::ZERO;
    for t in [t1, t2] {
        let (plus, minus) = (
            project(mesh, hit.p + step * t),
            project(mesh, hit.p - step * t),
        );
        let dh = weave.height(pattern(mesh, plus)) - weave.height(pattern(mesh, minus));
        grad += dh / (plus - minus).dot(t) * t;
    }
    (n - k * grad).normalize()
}

/// The direction from the eye through the centre of pixel `k` (row-major, W x H), by the
/// inverted view-projection.
fn pixel_ray(inv: DMat4, eye: DVec3, k: u32) -> DVec3 {
    let (i, j) = (k % W, k / W);
    let ndc = DVec4::new(
        (i as f64 + 0.5) / W as f64 * 2.0 - 1.0,
        1.0 - (j as f64 + 0.5) / H as f64 * 2.0,
        0.5,
        1.0,
    );
    let q = inv * ndc;
    (q.truncate() / q.w - eye).normalize()
}

/// One scene to compare.
#[derive(Clone, Debug)]
struct Case {
    name: &'static str,
    mesh: MeshKind,
    so: f64,
    r: f64,
    bump: f64,
    pitch: f32,
    /// Latitudes (degrees, absolute) compared on the sphere.
    latitudes: (f64, f64),
    /// Which side is compared: the outside (front faces) or the inside (back faces).
    outside: bool,
}

fn cases() -> Vec<Case> {
    let base = |name, mesh, so, pitch| Case {
        name,
        mesh,
        so,
        r: 1.0,
        bump: 0.3,
        pitch,
        latitudes: (0.0, 90.0),
        outside: true,
    };
    vec![
        base("plane", MeshKind::Plane, 6.0, 35.0),
        // 10 * 0.6 = 6 cycles around: the snap changes nothing.
        base("cylinder, whole cycles", MeshKind::Cylinder, 10.0, 15.0),
        // Pitch 35 looks into the open top: the inside, drawn as back faces.
        Case {
            outside: false,
            ..base(
                "cylinder inside, whole cycles",
                MeshKind::Cylinder,
                10.0,
                35.0,
            )
        },
        // 2.2 * 0.6 = 1.32 cycles, drawn as 1 (1.5 would be a rounding tie).
        base("cylinder, snapped 1.32 -> 1", MeshKind::Cylinder, 2.2, 15.0),
        // 0.3 cycles, raised to 1; r = 0: only the warp's slope.
        Case {
            r: 0.0,
            ..base("cylinder, snapped 0.3 -> 1", MeshKind::Cylinder, 0.5, 15.0)
        },
        Case {
            bump: 0.15,
            latitudes: (35.0, 80.0),
            ..base("sphere, latitudes 35-80", MeshKind::Sphere, 6.0, 55.0)
        },
        // 6 * 0.8 = 4.8 cycles along the centre line, drawn as 5; 6 * 0.35 = 2.1 around the
        // tube, drawn as 2. Pitch 40 sees the outer ring and the saddle of the inner one.
        base(
            "torus, snapped 4.8 -> 5, 2.1 -> 2",
            MeshKind::Torus,
            6.0,
            40.0,
        ),
    ]
}

const METHODS: [&str; 3] = ["analytic", "central", "screen"];

fn scene(case: &Case, method: &str) -> Scene {
    let layout = &common::shared().shader.layout;
    let mut s = Scene::new(case.mesh);
    s.camera.pitch = case.pitch;
    for (name, value) in [
        ("so", case.so.to_string()),
        ("r", case.r.to_string()),
        ("bump", case.bump.to_string()),
        ("normal_mode", method.to_string()),
        ("aa_mode", "none".to_string()),
        ("debug_view", "normal".to_string()),
    ] {
        s.set_text(layout, name, &value)
            .unwrap_or_else(|e| panic!("{name}={value}: {e}"));
    }
    s
}

/// The reference normal of every pixel that is compared (None: skipped).
fn reference(case: &Case) -> Vec<Option<DVec3>> {
    let camera = Scene::new(case.mesh).camera;
    let camera = punos::scene::OrbitCamera {
        pitch: case.pitch,
        ..camera
    };
    let m = camera.view_proj(W as f32 / H as f32).to_cols_array();
    let inv = DMat4::from_cols_array(&m.map(f64::from)).inverse();
    let eye = camera.eye().as_dvec3();
    let weave = Weave::new(case.mesh, case.so, case.r);
    let hits: Vec<Option<Hit>> = (0..W * H)
        .map(|k| {
            let d = pixel_ray(inv, eye, k);
            intersect(case.mesh, eye, d).filter(|h| h.n.dot(-d) >= MIN_FACING)
        })
        .collect();
    let closed = case.mesh != MeshKind::Plane;
    (0..W * H)
        .map(|k| {
            let (i, j) = ((k % W) as i64, (k / W) as i64);
            let hit = hits[k as usize].filter(|h| h.outside == case.outside)?;
            let x = pattern(case.mesh, hit.p);
            let lat = (hit.p.y / hit.p.length()).asin().to_degrees().abs();
            if case.mesh == MeshKind::Sphere
                && !(case.latitudes.0..=case.latitudes.1).contains(&lat)
            {
                return None;
            }
            let side = weave.sin_e(x) > 0.0;
            for (di, dj) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= W as i64 || nj >= H as i64 {
                    return None;
                }
                let other = hits[(nj * W as i64 + ni) as usize]?;
                let y = pattern(case.mesh, other.p);
                let seam = closed && (around_y(other.p) - around_y(hit.p)).abs() > PI
                    || case.mesh == MeshKind::Torus
                        && (around_tube(other.p) - around_tube(hit.p)).abs() > PI;
                if other.outside != hit.outside || (weave.sin_e(y) > 0.0) != side || seam {
                    return None;
                }
            }
            Some(reference_normal(case.mesh, &weave, case.bump, &hit))
        })
        .collect()
}

/// Angles in degrees between the rendered normal view and `want`, where compared.
fn angles(rendered: &[[f32; 4]], want: &[Option<DVec3>]) -> (Vec<f64>, usize) {
    let mut out = Vec::new();
    let mut background = 0;
    for (px, want) in rendered.iter().zip(want) {
        let Some(want) = want else { continue };
        let n = DVec3::new(px[0] as f64, px[1] as f64, px[2] as f64) * 2.0 - DVec3::ONE;
        if (n.length() - 1.0).abs() > 1e-2 {
            background += 1;
            continue;
        }
        out.push(
            n.normalize()
                .dot(*want)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees(),
        );
    }
    (out, background)
}

/// (mean, p90) in degrees.
fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let p90 = v.get((0.9 * v.len().saturating_sub(1) as f64) as usize);
    (mean, p90.copied().unwrap_or(f64::NAN))
}

fn within_bounds((mean, p90): (f64, f64)) -> bool {
    mean <= MAX_MEAN_DEG && p90 <= MAX_P90_DEG
}

/// Enough pixels compared that the figures mean something.
const MIN_PIXELS: usize = 3000;

#[test]
fn bump_normals_match_the_ray_traced_reference() {
    let mut failures = Vec::new();
    for case in cases() {
        let want = reference(&case);
        let mut rendered = Vec::new();
        for method in METHODS {
            let px = common::renderer()
                .render_linear(&scene(&case, method), W, H)
                .unwrap();
            let (a, background) = angles(&px, &want);
            let n = a.len();
            let s = stats(a);
            eprintln!(
                "{:<30} {method:<8} mean {:6.3} deg  p90 {:6.3} deg  ({n} pixels, {background} \
                 background)",
                case.name, s.0, s.1
            );
            if !within_bounds(s) || n < MIN_PIXELS || background > n / 100 {
                failures.push(format!("{} {method}: {s:.3?} over {n} pixels", case.name));
            }
            rendered.push(px);
        }
        // Two independent computations of the same normal: the chain rule and the screen
        // derivatives of world position and height.
        let analytic: Vec<Option<DVec3>> = rendered[0]
            .iter()
            .zip(&want)
            .map(|(px, w)| {
                w.map(|_| {
                    (DVec3::new(px[0] as f64, px[1] as f64, px[2] as f64) * 2.0 - 1.0).normalize()
                })
            })
            .collect();
        let (a, _) = angles(&rendered[2], &analytic);
        let s = stats(a);
        eprintln!(
            "{:<30} screen vs analytic: mean {:6.3} deg  p90 {:6.3} deg",
            case.name, s.0, s.1
        );
        if !within_bounds(s) {
            failures.push(format!("{} screen vs analytic: {s:.3?}", case.name));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The shader line that carries the metric into the shading, and the old model without it:
/// slopes per pattern unit taken as slopes per surface length (the unit-tangent bump).
const METRIC_LINE: &str = "    let metric = in.metric;\n";
const UNIT_TANGENT_LINE: &str = "    let metric = vec2<f32>(1.0);\n";

#[test]
fn the_unit_tangent_bump_fails_the_reference() {
    let old = common::with_library_edit("entry.wgsl", METRIC_LINE, UNIT_TANGENT_LINE);
    let case = cases()
        .into_iter()
        .find(|c| c.mesh == MeshKind::Sphere)
        .unwrap();
    let want = reference(&case);
    let mut r = common::renderer();
    r.set_shader(&old).unwrap();
    let rendered = ["analytic", "central"]
        .map(|method| (method, r.render_linear(&scene(&case, method), W, H)));
    // The mesh file's metric comes from its UV layout: without it the reference fails there
    // too.
    let (mut file_scene, loaded, file_want) = mesh_file_case();
    r.add_mesh(std::sync::Arc::new(loaded));
    let layout = &common::shared().shader.layout;
    file_scene
        .set_text(layout, "normal_mode", "analytic")
        .unwrap();
    let file_rendered = r.render_linear(&file_scene, W, H);
    r.set_shader(&common::shared().shader).unwrap();
    drop(r);
    for (name, method, px, want) in rendered
        .into_iter()
        .map(|(m, px)| (case.name, m, px, &want))
        .chain([("basket.glb", "analytic", file_rendered, &file_want)])
    {
        let s = stats(angles(&px.unwrap(), want).0);
        eprintln!(
            "{name} {method}, unit-tangent bump: mean {:.3} deg  p90 {:.3} deg",
            s.0, s.1
        );
        assert!(
            !within_bounds(s),
            "{name} {method}: the old model passes: {s:?}"
        );
    }
}

/// At s_o / s_a = 1e8 a period is 6e-8 units, below the smallest `fd_step` (1e-6): the step
/// must still stay a fraction of a period, or central differences measure nothing of the
/// wave. Seen from 0.002 units above the origin, where f32 resolves such steps, the central
/// normal must follow the analytic one (median, since steps straddling the floor() jump see
/// it as a spike).
#[test]
fn central_differences_resolve_the_finest_weave() {
    let layout = &common::shared().shader.layout;
    let mut s = Scene::new(MeshKind::Plane);
    s.camera = punos::scene::OrbitCamera {
        target: [2e-5, 0.0, -2e-5],
        pitch: 60.0,
        distance: 0.002,
        fov: 1.0,
        ..s.camera
    };
    // Slope amplitude s_o / s_a / (2 + r) = 3.3e7: bump 3e-8 tilts the normal up to 45 deg.
    for (name, value) in [
        ("so", "100000"),
        ("sa", "0.001"),
        ("se", "0.001"),
        ("bump", "3e-8"),
        ("fd_step", "0.000001"),
        ("debug_view", "normal"),
    ] {
        s.set_text(layout, name, value).unwrap();
    }
    let (w, h) = (64, 48);
    let mut r = common::renderer();
    let mut normals = Vec::new();
    for method in ["analytic", "central"] {
        s.set_text(layout, "normal_mode", method).unwrap();
        normals.push(r.render_linear(&s, w, h).unwrap());
    }
    drop(r);
    let want: Vec<Option<DVec3>> = normals[0]
        .iter()
        .map(|p| Some((DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * 2.0 - 1.0).normalize()))
        .collect();
    let (mut a, background) = angles(&normals[1], &want);
    assert_eq!(background, 0);
    a.sort_by(f64::total_cmp);
    let median = a[a.len() / 2];
    eprintln!("s_o / s_a = 1e8: central vs analytic median {median:.3} deg");
    assert!(median < 1.0, "median {median} deg");
}

/// A ray's first hit on a triangle mesh (f64): the triangle and the point.
struct TriangleHit {
    triangle: usize,
    p: DVec3,
}

/// Möller-Trumbore: the distance along `d` to the triangle, where the ray meets it.
fn ray_triangle(o: DVec3, d: DVec3, [a, b, c]: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let q = d.cross(e2);
    let det = e1.dot(q);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - a;
    let u = s.dot(q) / det;
    let r = s.cross(e1);
    let v = d.dot(r) / det;
    let t = e2.dot(r) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// The bump normal on the shipped sample mesh (a file, through the loader) against a
/// reference that casts rays at its triangles in f64: the hit's pattern coordinates are the
/// triangle's UVs interpolated (times the mesh's UV size), the shading normal its vertex
/// normals interpolated, and grad_s h central differences of the weave's height along two
/// directions in the triangle's plane (so the gradient is exact for the flat triangle, with
/// no metric, tangent or chain rule), made tangent to the shading normal. Compared as on
/// the built-in meshes, skipping silhouettes, the height's jump and UV seams (a neighbour
/// whose pattern coordinates are far off).
/// The sample mesh's scene (normal view, analytic normals), its loaded mesh, and the reference
/// normal of every pixel compared.
fn mesh_file_case() -> (Scene, punos::mesh::load::LoadedMesh, Vec<Option<DVec3>>) {
    use punos::mesh::MeshSource;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes/basket.glb");
    let loaded = punos::mesh::load::load_file(&path).unwrap();
    let mesh = loaded.mesh(None);
    let layout = &common::shared().shader.layout;
    let mut s = Scene::new(MeshKind::Plane);
    s.mesh = MeshSource::File(path.clone());
    s.mesh_hash = Some(loaded.hash.clone());
    s.camera = punos::scene::OrbitCamera {
        pitch: 30.0,
        ..punos::scene::OrbitCamera::framing(loaded.centre, loaded.radius)
    };
    let (so, bump) = (8.0, 0.2);
    for (name, value) in [
        ("so", so.to_string()),
        ("r", "1".to_string()),
        ("bump", bump.to_string()),
        ("aa_mode", "none".to_string()),
        ("debug_view", "normal".to_string()),
    ] {
        s.set_text(layout, name, &value).unwrap();
    }
    let weave = Weave {
        ka: so,
        ke: so,
        r: 1.0,
    };

    let m = s.camera.view_proj(W as f32 / H as f32).to_cols_array();
    let view_proj = DMat4::from_cols_array(&m.map(f64::from));
    let inv = view_proj.inverse();
    let eye = s.camera.eye().as_dvec3();
    let vertex = |k: u32| &mesh.vertices[k as usize];
    let pos = |k: u32| DVec3::from_array(vertex(k).position.map(f64::from));
    // Triangles binned by the pixels their screen bounding box covers.
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); (W * H) as usize];
    for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for &k in tri {
            let c = view_proj * pos(k).extend(1.0);
            let px = DVec2::new(
                (c.x / c.w * 0.5 + 0.5) * W as f64,
                (0.5 - c.y / c.w * 0.5) * H as f64,
            );
            lo = lo.min(px);
            hi = hi.max(px);
        }
        let (i0, j0) = (
            (lo.x.floor().max(0.0)) as u32,
            (lo.y.floor().max(0.0)) as u32,
        );
        let (i1, j1) = (
            (hi.x.ceil() as u32).min(W - 1),
            (hi.y.ceil() as u32).min(H - 1),
        );
        for j in j0..=j1 {
            for i in i0..=i1 {
                bins[(j * W + i) as usize].push(t);
            }
        }
    }
    let hits: Vec<Option<TriangleHit>> = (0..W * H)
        .map(|k| {
            let d = pixel_ray(inv, eye, k);
            let mut best: Option<(f64, TriangleHit)> = None;
            for &t in &bins[k as usize] {
                let tri = &mesh.indices[3 * t..3 * t + 3];
                if let Some(dist) = ray_triangle(eye, d, [pos(tri[0]), pos(tri[1]), pos(tri[2])]) {
                    if best.as_ref().is_none_or(|(b, _)| dist < *b) {
                        let hit = TriangleHit {
                            triangle: t,
                            p: eye + dist * d,
                        };
                        best = Some((dist, hit));
                    }
                }
            }
            best.map(|(_, h)| h)
        })
        .collect();
    let interpolate = |hit: &TriangleHit, at: DVec3| -> (DVec2, DVec3) {
        let tri = &mesh.indices[3 * hit.triangle..3 * hit.triangle + 3];
        let [a, b, c] = [pos(tri[0]), pos(tri[1]), pos(tri[2])];
        // Barycentrics of `at` in the triangle's plane (extended past its edges).
        let (e1, e2, w) = (b - a, c - a, at - a);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (w1, w2) = (w.dot(e1), w.dot(e2));
        let det = d11 * d22 - d12 * d12;
        let (u, v) = ((d22 * w1 - d12 * w2) / det, (d11 * w2 - d12 * w1) / det);
        let bary = [1.0 - u - v, u, v];
        let mut x = DVec2::ZERO;
        let mut n = DVec3::ZERO;
        for (k, &idx) in tri.iter().enumerate() {
            x += bary[k] * DVec2::from_array(vertex(idx).pattern.map(f64::from));
            n += bary[k] * DVec3::from_array(vertex(idx).normal.map(f64::from));
        }
        (x, n.normalize())
    };
    let face_normal = |hit: &TriangleHit| {
        let tri = &mesh.indices[3 * hit.triangle..3 * hit.triangle + 3];
        (pos(tri[1]) - pos(tri[0]))
            .cross(pos(tri[2]) - pos(tri[0]))
            .normalize()
    };
    let mut want: Vec<Option<DVec3>> = Vec::with_capacity(hits.len());
    for k in 0..(W * H) as i64 {
        let (i, j) = (k % W as i64, k / W as i64);
        let reference = (|| {
            let hit = hits[k as usize].as_ref()?;
            let (x, n) = interpolate(hit, hit.p);
            let view = (eye - hit.p).normalize();
            let n = if n.dot(view) < 0.0 { -n } else { n };
            if n.dot(view) < MIN_FACING {
                return None;
            }
            let side = weave.sin_e(x) > 0.0;
            for (di, dj) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= W as i64 || nj >= H as i64 {
                    return None;
                }
                let other = hits[(nj * W as i64 + ni) as usize].as_ref()?;
                let (y, _) = interpolate(other, other.p);
                // A UV seam: the neighbour's pattern coordinates jump.
                if (y - x).length() > 0.05 || (weave.sin_e(y) > 0.0) != side {
                    return None;
                }
            }
            let f = face_normal(hit);
            let [t1, t2] = tangent_basis(f);
            let step = 1e-5;
            let mut grad = DVec3::ZERO;
            for t in [t1, t2] {
                let (plus, _) = interpolate(hit, hit.p + step * t);
                let (minus, _) = interpolate(hit, hit.p - step * t);
                grad += (weave.height(plus) - weave.height(minus)) / (2.0 * step) * t;
            }
            let grad = grad - n * n.dot(grad);
            Some((n - bump * grad).normalize())
        })();
        want.push(reference);
    }
    (s, loaded, want)
}

#[test]
fn bump_normals_on_a_mesh_file_match_the_reference() {
    let (mut s, loaded, want) = mesh_file_case();
    let layout = &common::shared().shader.layout;
    let mut r = common::renderer();
    r.add_mesh(std::sync::Arc::new(loaded));
    let mut failures = Vec::new();
    for method in METHODS {
        s.set_text(layout, "normal_mode", method).unwrap();
        let px = r.render_linear(&s, W, H).unwrap();
        let (a, background) = angles(&px, &want);
        let n = a.len();
        let st = stats(a);
        eprintln!(
            "{:<30} {method:<8} mean {:6.3} deg  p90 {:6.3} deg  ({n} pixels, {background} \
             background)",
            "basket.glb (mesh file)", st.0, st.1
        );
        if !within_bounds(st) || n < MIN_PIXELS || background > n / 100 {
            failures.push(format!("basket.glb {method}: {st:.3?} over {n} pixels"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
