//! GPU faults and limits: a lost device, pictures larger than one texture or one read-back
//! buffer, absurd sizes, a target the adapter refuses. A clear error or a correct picture, never
//! a panic.

use crate::common;

use punos::gpu::{Gpu, RenderError, MAX_PICTURE_SIDE};
use punos::mesh::MeshKind;
use punos::scene::Scene;

#[test]
fn tiles_draw_the_same_picture_as_one_piece() {
    let mut r = common::renderer();
    let scene = Scene::new(MeshKind::Sphere);
    let whole = r.render_image(&scene, 300, 200).unwrap();
    // Tiles of 128: a 3 x 2 grid with ragged right and bottom tiles.
    let tiled = r.render_image_tiled(&scene, 300, 200, 128).unwrap();
    let ssim = punos::measure::compare::ssim(&tiled, &whole).unwrap();
    let differing = whole
        .pixels()
        .zip(tiled.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 2))
        .count();
    // Rasterisation at a tile edge may round a silhouette pixel the other way; nothing else.
    assert!(
        ssim > 0.995 && differing < 40,
        "SSIM {ssim}, {differing} pixels differ"
    );
}

#[test]
fn a_read_back_beyond_the_buffer_limit_is_refused_clearly() {
    let mut r = common::renderer();
    let scene = Scene::new(MeshKind::Plane);
    // 8192 x 8192 RGBA f32 is 1 GiB: over the 256 MiB read-back limit.
    let side = r.tile_side().min(8192);
    match r.render_linear(&scene, side, side) {
        Err(RenderError::Size(m)) => assert!(m.contains("read-back buffer"), "{m}"),
        other => panic!("expected a size error, got {:?}", other.map(|v| v.len())),
    }
    match r.render_image(&scene, MAX_PICTURE_SIDE + 1, 10) {
        Err(RenderError::Size(m)) => assert!(m.contains("pixels a side"), "{m}"),
        other => panic!(
            "expected a size error, got {:?}",
            other.map(|i| i.dimensions())
        ),
    }
    // The renderer still draws afterwards.
    assert!(r.render_image(&scene, 32, 24).is_ok());
}

#[test]
fn a_lost_device_is_an_error_not_a_crash() {
    let gpu = Gpu::headless().unwrap();
    let shader = &common::shared().shader;
    let mut r = gpu.renderer();
    r.set_shader(shader).unwrap();
    let scene = Scene::new(MeshKind::Plane);
    assert!(r.render_image(&scene, 32, 24).is_ok());
    gpu.device.destroy();
    let after = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        r.render_image(&scene, 32, 24)
    }));
    match after {
        Ok(Err(e)) => eprintln!("after device loss: {e}"),
        Ok(Ok(_)) => panic!("a destroyed device still returned a picture"),
        Err(_) => panic!("rendering on a lost device panicked"),
    }
}

#[test]
fn a_target_the_adapter_refuses_is_an_error_not_a_blank_picture() {
    let mut r = common::renderer();
    let scene = Scene::new(MeshKind::Plane);
    // No adapter renders into a shared-exponent format.
    match r.render_texels(&scene, 16, 16, wgpu::TextureFormat::Rgb9e5Ufloat) {
        Err(RenderError::Wgpu(e)) => eprintln!("refused: {e}"),
        other => panic!("expected wgpu's refusal, got {:?}", other.map(|t| t.len())),
    }
    assert!(r.render_image(&scene, 32, 24).is_ok());
}

#[test]
fn the_linear_picture_is_the_picture_before_encoding() {
    // The linear read-back draws through the `_bits` entry points: the same pixels, unclamped.
    let mut r = common::renderer();
    for mesh in [MeshKind::Plane, MeshKind::Sphere] {
        let scene = Scene::new(mesh);
        let (w, h) = (96, 64);
        let linear = r.render_linear(&scene, w, h).unwrap();
        let picture = r.render_image(&scene, w, h).unwrap();
        let encode = |c: f32| {
            let c = c.clamp(0.0, 1.0);
            let s = if c <= 0.0031308 {
                12.92 * c
            } else {
                1.055 * c.powf(1.0 / 2.4) - 0.055
            };
            (s * 255.0).round() as i32
        };
        let worst = linear
            .iter()
            .zip(picture.pixels())
            .flat_map(|(l, p)| (0..3).map(move |c| (encode(l[c]) - p.0[c] as i32).abs()))
            .max()
            .unwrap();
        let lit = linear.iter().filter(|l| l[0] + l[1] + l[2] > 0.05).count();
        assert!(worst <= 1, "{mesh:?}: {worst} levels apart");
        assert!(lit > (w * h / 4) as usize, "{mesh:?}: {lit} pixels lit");
    }
}
