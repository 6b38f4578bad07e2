//! How the renderer draws a frame. The split draw (`PathDraw::Split`, a filter's two paths
//! drawn apart through the stencil: band-limiting's wide filter and cut, the general filter's
//! taps and sampled grid) shows exactly what one draw shows, on every mesh and on views where
//! both paths meet, and builds its pipelines once. Back faces are culled
//! only where they are hidden: from inside, the sphere still shows.

use crate::common;

use punos::bench::accuracy::scenes;
use punos::gpu::{PathDraw, Renderer};
use punos::mesh::MeshKind;
use punos::scene::{OrbitCamera, Scene};

const W: u32 = 160;
const H: u32 = 120;

fn renderer(paths: PathDraw) -> Renderer {
    let shared = common::shared();
    let mut r = shared.gpu.renderer();
    r.set_path_draw(paths);
    r.set_shader(&shared.shader).unwrap();
    r
}

/// The filters whose pixels take one of two paths.
const FILTERS: [&str; 2] = ["bandlimit", "prefilter"];

fn filtered(scene: &Scene, filter: &str) -> Scene {
    let mut s = scene.clone();
    s.set_text(&common::shared().shader.layout, "aa_mode", filter)
        .unwrap();
    s
}

fn band_limited(scene: &Scene) -> Scene {
    filtered(scene, "bandlimit")
}

/// The benchmark's views (long footprints only, both paths, short ones only), the cylinder from
/// where its inside shows, and the sphere.
fn views() -> Vec<(String, Scene)> {
    let layout = &common::shared().shader.layout;
    let mut out: Vec<(String, Scene)> = scenes(layout)
        .unwrap()
        .into_iter()
        .map(|b| (b.name.to_string(), b.scene))
        .collect();
    let mut cylinder = Scene::new(MeshKind::Cylinder);
    cylinder.camera = OrbitCamera {
        yaw: 30.0,
        pitch: 55.0,
        distance: 2.5,
        ..Default::default()
    };
    out.push(("cylinder".into(), cylinder));
    out
}

#[test]
fn the_split_draw_shows_what_one_draw_shows() {
    let mut one = renderer(PathDraw::OneDraw);
    let mut split = renderer(PathDraw::Split);
    for filter in FILTERS {
        for (name, view) in views() {
            let scene = filtered(&view, filter);
            let a = one.render_image(&scene, W, H).unwrap();
            let b = split.render_image(&scene, W, H).unwrap();
            let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
            assert_eq!(differing, 0, "{filter}, {name}: {differing} pixels differ");
        }
    }
}

#[test]
fn a_classification_that_marks_no_footprint_long_is_seen() {
    // The control for the test above: with `fs_classify` discarding every pixel the short
    // path draws all of them, and the views with long footprints change.
    let broken = common::with_library_edit("entry.wgsl", "if !long {", "if true {");
    let mut one = renderer(PathDraw::OneDraw);
    let mut split = renderer(PathDraw::Split);
    split.set_shader(&broken).unwrap();
    let with_long_footprints = ["dense", "dense-45", "grazing", "grazing-45"];
    for filter in FILTERS {
        for (name, view) in views() {
            if !with_long_footprints.contains(&name.as_str()) {
                continue;
            }
            let scene = filtered(&view, filter);
            let a = one.render_image(&scene, W, H).unwrap();
            let b = split.render_image(&scene, W, H).unwrap();
            assert_ne!(
                a, b,
                "{filter}, {name}: its long footprints took the short path and nothing changed"
            );
        }
    }
}

#[test]
fn a_split_frame_builds_its_pipelines_once() {
    let mut r = renderer(PathDraw::Split);
    // The cylinder can show two of its surfaces at a pixel: depth, classify, wide, cut.
    let plain = Scene::new(MeshKind::Cylinder);
    r.render_image(&plain, 32, 24).unwrap();
    let before = r.pipelines_built();
    let scene = band_limited(&plain);
    // Said before the frame that builds them (the page says so while a browser compiles).
    let picture = wgpu::TextureFormat::Rgba8UnormSrgb;
    assert_eq!(r.pipelines_to_build(&scene, picture).unwrap(), 4);
    r.render_image(&scene, 32, 24).unwrap();
    assert_eq!(
        r.pipelines_built(),
        before + 4,
        "depth, classify, wide, cut"
    );
    r.render_image(&plain, 32, 24).unwrap();
    assert_eq!(r.pipelines_to_build(&scene, picture).unwrap(), 0);
    r.render_image(&scene, 32, 24).unwrap();
    assert_eq!(r.pipelines_built(), before + 4, "reused");
    // The sphere from outside, its back faces culled, shows one surface: no depth draw.
    let sphere = band_limited(&Scene::new(MeshKind::Sphere));
    let start = r.pipelines_built();
    assert_eq!(r.pipelines_to_build(&sphere, picture).unwrap(), 3);
    r.render_image(&sphere, 32, 24).unwrap();
    assert_eq!(r.pipelines_built(), start + 3, "classify, wide, cut");
    // Without band-limiting a frame is one draw whatever the renderer's choice.
    let mut one = renderer(PathDraw::OneDraw);
    one.render_image(&plain, 32, 24).unwrap();
    let start = one.pipelines_built();
    one.render_image(&scene, 32, 24).unwrap();
    assert_eq!(one.pipelines_built(), start + 1);
}

#[test]
fn from_inside_the_sphere_its_back_faces_are_drawn() {
    // Every face seen from inside is a back face: culled, the picture would be background.
    let mut inside = Scene::new(MeshKind::Sphere);
    inside.camera.distance = 0.5;
    assert!(!inside.back_faces_hidden());
    let mut r = renderer(PathDraw::OneDraw);
    let picture = r.render_image(&inside, 64, 48).unwrap();
    let background = picture.get_pixel(0, 0);
    let woven = picture.pixels().filter(|p| *p != background).count();
    assert!(
        woven > 64 * 48 / 2,
        "{woven} of {} pixels show the sphere",
        64 * 48
    );
}

/// A renderer that does not wait for the prefilter's bake (the window, the page) draws
/// supersampled, saying why, until the first maps are back; after a parameter change it draws
/// with the last maps while the new bake runs, and with the new ones once they are back: the
/// picture a waiting renderer draws at once.
#[test]
fn the_prefilter_draws_its_last_maps_while_it_bakes_new_ones() {
    let layout = &common::shared().shader.layout;
    let mut scene = Scene::new(MeshKind::Plane);
    scene.set_text(layout, "aa_mode", "prefilter").unwrap();
    // Minified, so that the pixels read the maps (a footprint of a thread or two samples the
    // pattern itself).
    scene.set_text(layout, "so", "400").unwrap();
    let frames_until_baked = |r: &mut Renderer, s: &Scene| {
        (1..=200)
            .find(|_| {
                r.render_image(s, W, H).unwrap();
                !r.checking()
            })
            .expect("the bake came back")
    };
    // A first frame says why it is drawn supersampled, unless the bake came back within it:
    // another test's thread polling the one device completes its read-backs too. A fresh
    // renderer then tries again.
    let mut r = (0..5)
        .find_map(|_| {
            let mut r = renderer(PathDraw::OneDraw);
            r.wait_for_checks(false);
            r.render_image(&scene, W, H).unwrap();
            let why = r
                .substitutions()
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>();
            if why.is_empty() {
                assert!(!r.checking(), "drawn as baked while the bake runs");
                return None;
            }
            assert!(
                why.iter()
                    .any(|w| w
                        .starts_with("asked prefilter, drawn supersample: the prefilter's bake")),
                "{why:?}"
            );
            Some(r)
        })
        .expect("a first frame drawn before its bake came back");
    frames_until_baked(&mut r, &scene);
    assert!(r.substitutions().is_empty());
    let before = r.render_image(&scene, W, H).unwrap();
    scene.set_text(layout, "r", "4").unwrap();
    let stale = r.render_image(&scene, W, H).unwrap();
    assert!(r.substitutions().is_empty(), "{:?}", r.substitutions());
    let was_baking = r.checking();
    frames_until_baked(&mut r, &scene);
    let after = r.render_image(&scene, W, H).unwrap();
    let mut waiting = renderer(PathDraw::OneDraw);
    let fresh = waiting.render_image(&scene, W, H).unwrap();
    assert_eq!(after, fresh, "the new maps, once back");
    assert_ne!(after, before, "the roundness changed the weave");
    // Drawn with the old maps (the old weave's moments) and the new parameters otherwise,
    // where the new bake had not come back by then (on lavapipe it never has).
    if was_baking {
        assert_ne!(stale, after);
    }
}
