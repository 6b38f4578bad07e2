//! Mesh files: the shipped sample is the generator's and loads with the metric and tangent
//! frame its geometry has; every broken file is refused with a message that names it and
//! the place, or repaired with a note; nothing panics.

use glam::Vec3;
use punos::mesh::load::{self, LoadedMesh, MeshError, TangentSource, MAX_TRIANGLES};
use punos::mesh::sample;
use punos::mesh::write::{self, TriangleMesh};
use serde_json::Value;
use std::f32::consts::TAU;
use std::path::Path;

const SAMPLE: &str = "assets/meshes/basket.glb";

fn sample_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(SAMPLE)
}

fn no_files(uri: &str) -> Result<Vec<u8>, String> {
    Err(format!("{uri}: no such file"))
}

fn from_glb(name: &str, mesh: &TriangleMesh) -> Result<LoadedMesh, MeshError> {
    load::load_bytes(name, &write::glb(mesh), &no_files)
}

/// A GLB with its JSON changed by `edit`.
fn edited_glb(glb: &[u8], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_len = u32::from_le_bytes(glb[20 + json_len..24 + json_len].try_into().unwrap());
    let bin = &glb[28 + json_len..28 + json_len + bin_len as usize];
    edit(&mut json);
    write::glb_container(&serde_json::to_vec(&json).unwrap(), bin)
}

/// Two triangles of a unit square in the x-z plane, UVs spanning it.
fn square() -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.0, -1.0],
            [0.0, 0.0, -1.0],
        ],
        normals: Some(vec![[0.0, 1.0, 0.0]; 4]),
        tangents: None,
        uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, -1.0], [0.0, -1.0]]),
        indices: vec![0, 1, 2, 0, 2, 3],
    }
}

fn refused(name: &str, bytes: &[u8]) -> String {
    match load::load_bytes(name, bytes, &no_files) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.starts_with(name),
                "the message does not name the file: {text}"
            );
            text
        }
    }
}

#[test]
fn the_sample_mesh_is_the_generators() {
    let made = write::glb(&sample::basket(64, 24));
    if std::env::var_os("PUNOS_BLESS").is_some() {
        std::fs::write(sample_path(), &made).unwrap();
    }
    let shipped = std::fs::read(sample_path()).unwrap();
    assert!(
        shipped == made,
        "{SAMPLE} is not what mesh::sample::basket(64, 24) makes; PUNOS_BLESS=1 rewrites it"
    );
}

/// The basket's UVs are u = angle / 2 pi and v = arc length / (2 pi 0.6) up the profile, and
/// the bottom is planar at the same scale: so |dP/du| = 2 pi r, and the part of dP/dv across
/// the tangent is 2 pi 0.6, at every vertex (to the chords' 2 %). The tangent follows +u
/// (around, counter-clockwise seen from above), and B = N x T w follows +v (up the wall).
#[test]
fn the_sample_loads_with_the_metric_and_frame_of_its_geometry() {
    let mesh = load::load_file(&sample_path()).unwrap();
    assert_eq!(mesh.triangle_count(), 5312);
    assert_eq!(mesh.tangents, TangentSource::MikkTSpace);
    assert!(mesh.notes.is_empty(), "{:?}", mesh.notes);
    let (vertices, _) = mesh.triangles();
    let across = TAU * 0.6;
    let mut wall = 0;
    for (k, v) in vertices.iter().enumerate() {
        let p = Vec3::from_array(v.position);
        let r = p.x.hypot(p.z);
        let bottom = v.normal == [0.0, -1.0, 0.0];
        let along = if bottom { across } else { TAU * r };
        let [mx, my] = v.metric;
        assert!(
            (mx / along - 1.0).abs() < 0.02,
            "vertex {k}: |dP/du| {mx}, want {along}"
        );
        assert!(
            (my / across - 1.0).abs() < 0.02,
            "vertex {k}: across {my}, want {across}"
        );
        // The wall's 25 rows of 65 (the lip that follows turns over and down).
        if k < 25 * 65 {
            wall += 1;
            let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
            let around = Vec3::new(p.z, 0.0, -p.x) / r;
            assert!(t.dot(around) > 0.99, "vertex {k}: T {t} around {around}");
            let b = Vec3::from_array(v.normal).cross(t) * v.tangent[3];
            assert!(b.y > 0.5, "vertex {k}: B {b} does not point up the wall");
        }
    }
    assert!(wall > 1000);
    // Every triangle is counter-clockwise about its vertices' normals (glTF's front faces).
    let (vertices, indices) = mesh.triangles();
    for (t, tri) in indices.chunks(3).enumerate() {
        let p = |k: u32| Vec3::from_array(vertices[k as usize].position);
        let n: Vec3 = tri
            .iter()
            .map(|&k| Vec3::from_array(vertices[k as usize].normal))
            .sum();
        let face = (p(tri[1]) - p(tri[0])).cross(p(tri[2]) - p(tri[0]));
        assert!(face.dot(n) > 0.0, "triangle {t} is wound clockwise");
    }
    // One pattern unit is one world unit on average.
    let area_ratio = mesh.uv_unit;
    assert!((0.5..8.0).contains(&area_ratio), "{area_ratio}");
}

#[test]
fn an_obj_of_the_sample_loads_as_its_glb_does() {
    let basket = sample::basket(64, 24);
    let mut obj = String::from("# the sample basket\no basket\n");
    for p in &basket.positions {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for n in basket.normals.as_ref().unwrap() {
        obj += &format!("vn {} {} {}\n", n[0], n[1], n[2]);
    }
    // OBJ's v points up the texture: glTF's negated.
    for t in basket.uvs.as_ref().unwrap() {
        obj += &format!("vt {} {}\n", t[0], -t[1]);
    }
    for t in basket.indices.chunks(3) {
        let c = |k: u32| format!("{0}/{0}/{0}", k + 1);
        obj += &format!("f {} {} {}\n", c(t[0]), c(t[1]), c(t[2]));
    }
    let from_obj = load::load_bytes("basket.obj", obj.as_bytes(), &no_files).unwrap();
    let from_glb = from_glb("basket.glb", &basket).unwrap();
    assert_eq!(from_obj.triangle_count(), from_glb.triangle_count());
    assert!((from_obj.uv_unit / from_glb.uv_unit - 1.0).abs() < 1e-5);
    let sorted = |m: &LoadedMesh| {
        let mut v: Vec<[i64; 4]> = m
            .triangles()
            .0
            .iter()
            .map(|v| {
                let q = |x: f32| (x * 1e4).round() as i64;
                [
                    q(v.pattern[0]),
                    q(v.pattern[1]),
                    q(v.metric[0]),
                    q(v.metric[1]),
                ]
            })
            .collect();
        v.sort();
        v.dedup();
        v
    };
    assert_eq!(sorted(&from_obj), sorted(&from_glb));
}

#[test]
fn files_that_are_not_meshes_are_refused() {
    let text = refused("notes.txt", b"hello");
    assert!(text.contains("expected a .gltf, .glb or .obj"), "{text}");
    let text = refused("broken.glb", b"glTF\x02\x00\x00\x00garbage");
    assert!(text.contains("not a valid glTF"), "{text}");
    let text = refused("empty.gltf", b"{}");
    assert!(text.contains("not a valid glTF"), "{text}");
    let text = refused("broken.obj", b"v 1 2\nf 1 2 3 4 5\n");
    assert!(!text.is_empty());
    let sample = std::fs::read(sample_path()).unwrap();
    for cut in [12, 100, sample.len() / 2, sample.len() - 4] {
        let text = refused("truncated.glb", &sample[..cut]);
        eprintln!("cut at {cut}: {text}");
    }
}

#[test]
fn hostile_counts_and_indices_are_refused_before_they_are_read() {
    let glb = write::glb(&square());
    // Indices: accessor 2 (positions, normals, uvs, indices = 0, 1, 2, 3).
    let huge = edited_glb(&glb, |j| {
        j["accessors"][3]["count"] = Value::from(30_000_000u64)
    });
    let text = refused("huge.glb", &huge);
    assert!(
        text.contains("10000000 triangles") && text.contains(&MAX_TRIANGLES.to_string()),
        "{text}"
    );
    let overrun = edited_glb(&glb, |j| {
        j["accessors"][0]["count"] = Value::from(1u64 << 40)
    });
    let text = refused("overrun.glb", &overrun);
    assert!(text.contains("do not fit its buffer view"), "{text}");
    let view_past = edited_glb(&glb, |j| {
        j["bufferViews"][0]["byteLength"] = Value::from(1u64 << 31)
    });
    let text = refused("view.glb", &view_past);
    assert!(
        text.contains("ends past its buffer") || text.contains("not a valid glTF"),
        "{text}"
    );
    let offset = edited_glb(&glb, |j| {
        j["accessors"][1]["byteOffset"] = Value::from(u64::MAX / 2)
    });
    refused("offset.glb", &offset);

    let mut bad_index = square();
    bad_index.indices[4] = 999;
    let text = refused("index.glb", &write::glb(&bad_index));
    assert!(
        text.contains("index 4 (triangle 1) is 999, past its 4 vertices"),
        "{text}"
    );
}

#[test]
fn bad_geometry_is_refused_with_its_place() {
    let mut nan = square();
    nan.positions[2][1] = f32::NAN;
    let text = refused("nan.glb", &write::glb(&nan));
    assert!(
        text.contains("vertex 2") && text.contains("not a finite point"),
        "{text}"
    );

    let mut no_uv = square();
    no_uv.uvs = None;
    let text = refused("no-uv.glb", &write::glb(&no_uv));
    assert!(text.contains("no texture coordinates"), "{text}");

    let mut flat = square();
    flat.uvs = Some(vec![[0.5, 0.5]; 4]);
    let text = refused("flat-uv.glb", &write::glb(&flat));
    assert!(text.contains("cover no area"), "{text}");

    let mut inf_uv = square();
    inf_uv.uvs.as_mut().unwrap()[1] = [f32::INFINITY, 0.0];
    let text = refused("inf-uv.glb", &write::glb(&inf_uv));
    assert!(text.contains("texture coordinate of vertex 1"), "{text}");

    let mut zero = square();
    zero.positions = vec![[0.0; 3]; 4];
    let text = refused("zero.glb", &write::glb(&zero));
    assert!(text.contains("zero area"), "{text}");

    let points = edited_glb(&write::glb(&square()), |j| {
        j["meshes"][0]["primitives"][0]["mode"] = Value::from(0)
    });
    let text = refused("points.glb", &points);
    assert!(text.contains("no triangles"), "{text}");
}

#[test]
fn what_can_be_repaired_is_repaired_with_a_note() {
    // One more triangle, flat in UV (its three corners at one UV point).
    let mut degenerate = square();
    degenerate
        .positions
        .extend([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.5, 0.0, 2.0]]);
    degenerate
        .normals
        .as_mut()
        .unwrap()
        .extend([[0.0, 1.0, 0.0]; 3]);
    degenerate.uvs.as_mut().unwrap().extend([[2.0, 2.0]; 3]);
    degenerate.indices.extend([4, 5, 6]);
    let mesh = from_glb("degenerate.glb", &degenerate).unwrap();
    let notes = mesh.notes.join("; ");
    assert!(notes.contains("1 triangle(s) with no UV area"), "{notes}");
    assert!(
        notes.contains("3 vertex(es) touch only triangles with no UV area"),
        "{notes}"
    );
    let m = mesh.mesh(None);
    assert!(m
        .vertices
        .iter()
        .all(|v| v.metric.iter().all(|x| x.is_finite() && *x > 0.0)));

    let mut no_normals = square();
    no_normals.normals = None;
    let mesh = from_glb("no-normals.glb", &no_normals).unwrap();
    assert!(mesh
        .notes
        .join(";")
        .contains("no normals: smooth ones computed"));
    let (vertices, _) = mesh.triangles();
    // Counter-clockwise from +y: the computed normals face +y.
    assert!(
        vertices.iter().all(|v| v.normal == [0.0, 1.0, 0.0]),
        "{vertices:?}"
    );

    let mut zero_normal = square();
    zero_normal.normals.as_mut().unwrap()[1] = [0.0; 3];
    let mesh = from_glb("zero-normal.glb", &zero_normal).unwrap();
    assert!(mesh
        .notes
        .join(";")
        .contains("1 vertex normal(s) zero or not finite"));

    // Tangents from the file are used where they are usable.
    let mut tangents = square();
    tangents.tangents = Some(vec![[1.0, 0.0, 0.0, 1.0]; 4]);
    assert_eq!(
        from_glb("t.glb", &tangents).unwrap().tangents,
        TangentSource::File
    );
    tangents.tangents.as_mut().unwrap()[0] = [0.0, 0.0, 0.0, 1.0];
    assert_eq!(
        from_glb("t0.glb", &tangents).unwrap().tangents,
        TangentSource::MikkTSpace
    );
}

#[test]
fn external_buffers_are_read_beside_the_file_or_named_when_missing() {
    let glb = write::glb(&square());
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = glb[28 + json_len..].to_vec();
    json["buffers"][0]["uri"] = Value::from("square%20data.bin");
    let gltf = serde_json::to_vec(&json).unwrap();

    let text = refused("square.gltf", &gltf);
    assert!(
        text.contains("buffer 0 (square data.bin) is missing"),
        "{text}"
    );

    let dir = std::env::temp_dir().join(format!("punos-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("square.gltf"), &gltf).unwrap();
    std::fs::write(dir.join("square data.bin"), &bin).unwrap();
    let mesh = load::load_file(&dir.join("square.gltf")).unwrap();
    assert_eq!(mesh.triangle_count(), 2);
    // The buffer is part of the hash: a changed buffer is a changed mesh.
    let mut changed = bin.clone();
    changed[0] ^= 1;
    std::fs::write(dir.join("square data.bin"), &changed).unwrap();
    let again = load::load_file(&dir.join("square.gltf")).unwrap();
    assert_ne!(mesh.hash, again.hash);
    let text = load::load_file(&dir.join("absent.glb"))
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("absent.glb") && text.contains("cannot read it"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();

    // A data URI is read in place.
    use base64::Engine as _;
    json["buffers"][0]["uri"] = Value::from(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    let embedded = serde_json::to_vec(&json).unwrap();
    let mesh = load::load_bytes("embedded.gltf", &embedded, &no_files).unwrap();
    assert_eq!(mesh.triangle_count(), 2);
}

/// Random damage to a valid file (bytes flipped, cut short, JSON numbers changed) is refused
/// or loads as a drawable mesh: never a panic (`robustness::mesh_file` says what must hold).
#[test]
fn damaged_files_never_panic() {
    use proptest::prelude::*;
    let glb = write::glb(&square());
    // Found by the search below: the JSON's first key (`accessors`) misspelt, so the primitive's
    // POSITION names an accessor that is not there (gltf-json's validation indexed it).
    let mut misspelt = glb.clone();
    misspelt[22] = b' ';
    let none = |uri: &str| Err(format!("{uri}: none"));
    match punos::mesh::load::load_bytes("misspelt.glb", &misspelt, &none) {
        Err(e) => assert!(
            e.to_string()
                .contains("names accessor 0, and the file has 0"),
            "{e}"
        ),
        Ok(_) => panic!("a file without its accessors loaded"),
    }
    let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
        cases: 3000,
        failure_persistence: None,
        ..Default::default()
    });
    let strategy = (
        proptest::collection::vec((0..glb.len(), any::<u8>()), 1..6),
        0..=glb.len(),
    );
    runner
        .run(&strategy, |(flips, cut)| {
            let mut bytes = glb.clone();
            for (at, value) in flips {
                bytes[at] = value;
            }
            bytes.truncate(cut.max(1));
            punos::robustness::mesh_file(&bytes);
            Ok(())
        })
        .unwrap();
    let numbers = proptest::collection::vec(
        prop_oneof![
            Just(-1i64),
            Just(0),
            Just(1),
            Just(3),
            Just(u32::MAX as i64),
            any::<i32>().prop_map(i64::from)
        ],
        1..4,
    );
    runner
        .run(
            &(numbers, proptest::collection::vec(0usize..64, 1..4)),
            |(values, places)| {
                // A JSON number of the GLB replaced: counts, offsets, lengths, indices of views.
                let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
                let text = String::from_utf8(glb[20..20 + json_len].to_vec()).unwrap();
                let spots: Vec<(usize, usize)> = text
                    .char_indices()
                    .filter(|(i, c)| {
                        c.is_ascii_digit()
                            && !text[..*i].ends_with(|p: char| p.is_ascii_digit() || p == '.')
                    })
                    .map(|(i, _)| {
                        (
                            i,
                            text[i..]
                                .find(|c: char| !c.is_ascii_digit())
                                .map_or(text.len(), |n| i + n),
                        )
                    })
                    .collect();
                let mut edited = text.clone();
                for (value, place) in values.iter().zip(&places) {
                    let (a, b) = spots[place % spots.len()];
                    if b <= edited.len() {
                        edited.replace_range(a..b, &value.to_string());
                    }
                }
                let bin_start = 20 + json_len;
                let bin_len =
                    u32::from_le_bytes(glb[bin_start..bin_start + 4].try_into().unwrap()) as usize;
                let bytes = write::glb_container(
                    edited.as_bytes(),
                    &glb[bin_start + 8..bin_start + 8 + bin_len],
                );
                punos::robustness::mesh_file(&bytes);
                Ok(())
            },
        )
        .unwrap();
}

/// A large mesh first draws with UV-gradient tangents, MikkTSpace's swapped in later: on the
/// sample both frames agree (angle between the tangents, same handedness), so the swap does
/// not change the picture beyond that.
#[test]
fn uv_gradient_tangents_agree_with_mikktspace() {
    let bytes = std::fs::read(sample_path()).unwrap();
    let early =
        load::load_bytes_with("basket.glb", &bytes, &no_files, load::Tangents::Deferred).unwrap();
    assert_eq!(early.tangents, TangentSource::UvGradients);
    let last = early.with_mikktspace().unwrap();
    assert_eq!(last.tangents, TangentSource::MikkTSpace);
    assert!(last.with_mikktspace().is_none());
    let now = load::load_bytes("basket.glb", &bytes, &no_files).unwrap();
    assert_eq!(
        last.triangles().0,
        now.triangles().0,
        "deferred or not, the same tangents"
    );
    let mut angles: Vec<f32> = early
        .triangles()
        .0
        .iter()
        .zip(last.triangles().0)
        .enumerate()
        .map(|(k, (a, b))| {
            assert_eq!(
                a.tangent[3], b.tangent[3],
                "handedness of vertex {k}: {a:?} {b:?}"
            );
            let (a, b) = (
                Vec3::from_slice(&a.tangent[..3]),
                Vec3::from_slice(&b.tangent[..3]),
            );
            a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .collect();
    angles.sort_by(f32::total_cmp);
    let (p50, max) = (angles[angles.len() / 2], angles[angles.len() - 1]);
    eprintln!("UV-gradient against MikkTSpace tangents: median {p50:.4} deg, max {max:.4} deg");
    assert!(max < 1.0, "max {max} deg");
}
