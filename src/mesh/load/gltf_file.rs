//! The glTF 2.0 reader (`.gltf`, `.glb`): the default scene's triangle primitives with their
//! node transforms, every accessor checked against its buffer before it is read.

use super::{check_indices, Soup, MAX_TRIANGLES};
use glam::{Mat3, Mat4, Vec2, Vec3};
use sha2::{Digest, Sha256};

/// The file parsed and validated. gltf-json's validation reads each primitive's POSITION
/// accessor before it checks that the index exists (and panics on a file where it does not):
/// every attribute's index is checked here first.
fn validated(bytes: &[u8]) -> Result<gltf::Gltf, String> {
    let invalid = |e: gltf::Error| format!("not a valid glTF: {e}");
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
    let json = document.into_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive
                .attributes
                .values()
                .find(|i| i.value() >= json.accessors.len())
            {
                return Err(format!(
                    "not a valid glTF: mesh {m}, primitive {p} names accessor {}, and the file has {}",
                    index.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    let document = gltf::Document::from_json(json).map_err(invalid)?;
    Ok(gltf::Gltf { document, blob })
}

pub(super) fn read_gltf(
    bytes: &[u8],
    external: &dyn Fn(&str) -> Result<Vec<u8>, String>,
    hasher: &mut Sha256,
) -> Result<Soup, String> {
    use base64::Engine as _;
    let gltf = validated(bytes)?;
    let mut blob = gltf.blob.clone();
    let mut buffers = Vec::new();
    let mut external_buffers = 0;
    for buffer in gltf.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                format!(
                    "buffer {} is the GLB's BIN chunk, which is missing",
                    buffer.index()
                )
            })?,
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (_, data) = rest.split_once(";base64,").ok_or_else(|| {
                        format!("buffer {}: a data URI that is not base64", buffer.index())
                    })?;
                    base64::engine::general_purpose::STANDARD
                        .decode(data)
                        .map_err(|e| format!("buffer {}: bad base64: {e}", buffer.index()))?
                } else {
                    // `%20` and the like, as the file system names it.
                    let uri = percent_encoding::percent_decode_str(uri)
                        .decode_utf8_lossy()
                        .into_owned();
                    let data = external(&uri).map_err(|e| {
                        format!("buffer {} ({uri}) is missing: {e}", buffer.index())
                    })?;
                    hasher.update(&data);
                    external_buffers += 1;
                    data
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {} holds {} bytes, the file says {}",
                buffer.index(),
                data.len(),
                buffer.length()
            ));
        }
        buffers.push(data);
    }

    let mut soup = Soup {
        external_buffers,
        ..Soup::default()
    };
    let mut skipped_modes = 0;
    let scene = gltf.default_scene().or_else(|| gltf.scenes().next());
    let mut stack: Vec<(gltf::Node, Mat4)> = match &scene {
        Some(scene) => scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect(),
        None => Vec::new(),
    };
    let mut visited = 0usize;
    let mut parts: Vec<(gltf::Mesh, Mat4)> = Vec::new();
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > gltf.nodes().len() {
            return Err("its node hierarchy has a cycle".into());
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            parts.push((mesh, world));
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    if scene.is_none() {
        parts = gltf.meshes().map(|m| (m, Mat4::IDENTITY)).collect();
    }
    let declared: usize = parts
        .iter()
        .flat_map(|(m, _)| m.primitives())
        .map(|p| {
            p.indices().map_or_else(
                || p.get(&gltf::Semantic::Positions).map_or(0, |a| a.count()),
                |a| a.count(),
            )
        })
        .fold(0usize, |a, b| a.saturating_add(b));
    if declared / 3 > MAX_TRIANGLES {
        return Err(format!(
            "{} triangles, more than the {MAX_TRIANGLES} punos draws",
            declared / 3
        ));
    }
    for (mesh, world) in parts {
        for primitive in mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                skipped_modes += 1;
                continue;
            }
            let place = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            soup.append(read_primitive(&primitive, &buffers, world, &place)?)?;
        }
    }
    if skipped_modes > 0 {
        soup.notes.push(format!(
            "{skipped_modes} primitive(s) of points or lines left out"
        ));
    }
    Ok(soup)
}

/// Checks that an accessor's elements lie inside its buffer view and the view inside its
/// buffer, so the reader never indexes past them (a hostile file can claim any count).
fn check_accessor(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    what: &str,
    place: &str,
) -> Result<(), String> {
    let fail = |why: String| format!("{place}: {what} (accessor {}): {why}", accessor.index());
    if accessor.count() == 0 {
        return Err(fail("has no elements".into()));
    }
    if accessor.sparse().is_some() {
        return Err(fail("is sparse, which punos does not read".into()));
    }
    let view = accessor
        .view()
        .ok_or_else(|| fail("has no buffer view".into()))?;
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, |b| b.len());
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(fail(format!(
            "its buffer view {} ends past its buffer ({buffer_len} bytes)",
            view.index()
        )));
    }
    let size = accessor.size();
    let stride = view.stride().unwrap_or(size);
    let end = (accessor.count() - 1)
        .checked_mul(stride)
        .and_then(|b| b.checked_add(accessor.offset()))
        .and_then(|b| b.checked_add(size));
    match end {
        Some(end) if end <= view.length() => Ok(()),
        _ => Err(fail(format!(
            "{} elements of {size} bytes do not fit its buffer view {} ({} bytes)",
            accessor.count(),
            view.index(),
            view.length()
        ))),
    }
}

fn read_primitive(
    primitive: &gltf::Primitive,
    buffers: &[Vec<u8>],
    world: Mat4,
    place: &str,
) -> Result<Soup, String> {
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
    let attribute = |semantic: gltf::Semantic, what: &str| -> Result<bool, String> {
        match primitive.get(&semantic) {
            Some(a) => check_accessor(&a, buffers, what, place).map(|_| true),
            None => Ok(false),
        }
    };
    let unreadable = |what: &str| format!("{place}: its {what} cannot be read");
    if !attribute(gltf::Semantic::Positions, "POSITION")? {
        return Err(format!("{place} has no POSITION"));
    }
    let local: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| unreadable("positions"))?
        .map(Vec3::from_array)
        .collect();
    let count = local.len();
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
    let mut soup = Soup {
        positions: local.iter().map(|&p| world.transform_point3(p)).collect(),
        ..Soup::default()
    };
    let same_count = |n: usize, what: &str| {
        if n == count {
            Ok(())
        } else {
            Err(format!("{place}: {n} {what} for {count} positions"))
        }
    };
    if attribute(gltf::Semantic::Normals, "NORMAL")? {
        let n: Vec<Vec3> = reader
            .read_normals()
            .ok_or_else(|| unreadable("normals"))?
            .map(|n| normal_matrix * Vec3::from_array(n))
            .collect();
        same_count(n.len(), "normals")?;
        soup.normals = Some(n);
    }
    if attribute(gltf::Semantic::Tangents, "TANGENT")? {
        let t: Vec<[f32; 4]> = reader
            .read_tangents()
            .ok_or_else(|| unreadable("tangents"))?
            .map(|t| {
                let xyz = world.transform_vector3(Vec3::new(t[0], t[1], t[2]));
                let w = if mirrored { -t[3] } else { t[3] };
                [xyz.x, xyz.y, xyz.z, w]
            })
            .collect();
        same_count(t.len(), "tangents")?;
        soup.tangents = Some(t);
    }
    if attribute(gltf::Semantic::TexCoords(0), "TEXCOORD_0")? {
        let uv: Vec<Vec2> = reader
            .read_tex_coords(0)
            .ok_or_else(|| unreadable("texture coordinates"))?
            .into_f32()
            // glTF's v points down the texture; the pattern's y points up.
            .map(|[u, v]| Vec2::new(u, -v))
            .collect();
        same_count(uv.len(), "texture coordinates")?;
        soup.uvs = Some(uv);
    }
    soup.indices = match primitive.indices() {
        Some(accessor) => {
            check_accessor(&accessor, buffers, "indices", place)?;
            reader
                .read_indices()
                .ok_or_else(|| unreadable("indices"))?
                .into_u32()
                .collect()
        }
        None => (0..count as u32).collect(),
    };
    if !soup.indices.len().is_multiple_of(3) {
        return Err(format!(
            "{place}: {} indices, not a whole number of triangles",
            soup.indices.len()
        ));
    }
    check_indices(&soup.indices, count, place)?;
    if mirrored {
        for tri in soup.indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
    Ok(soup)
}
