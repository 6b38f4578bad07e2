//! The playground app without a window: egui_kittest drives `PunosApp` on a headless wgpu
//! device (lavapipe in CI), with the shader fed from memory.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use punos::app::{PunosApp, Shown};
use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::shader::{self, ParamValue};
use punos::source::{MemoryHandle, MemorySource, SourceEvent};
use std::cell::RefCell;
use std::rc::Rc;

const SIZE: [f32; 2] = [1280.0, 800.0];

fn harness() -> (Harness<'static, PunosApp>, MemoryHandle) {
    let (source, handle) = MemorySource::new("weave.wgsl", punos::DEFAULT_SHADER);
    let h = Harness::builder()
        .with_size(SIZE)
        .with_step_dt(0.1)
        .with_max_steps(30)
        .wgpu()
        .build_eframe(|cc| PunosApp::new(cc, Box::new(source)));
    let ctx = h.ctx.clone();
    handle.set_waker(Box::new(move || ctx.request_repaint()));
    (h, handle)
}

fn broken_shader() -> (String, u32) {
    let src =
        punos::DEFAULT_SHADER.replacen("let r = params.weave.r;", "let r = params.weave.r - ;", 1);
    let line = src.lines().position(|l| l.contains("r - ;")).unwrap() as u32 + 1;
    (src, line)
}

#[test]
fn a_field_added_to_the_shader_gets_its_control() {
    let (mut h, source) = harness();
    assert!(h.query_all_by_label("Overall scale s_o").next().is_some());
    assert!(h.query_all_by_label("Fibre sheen").next().is_none());
    let text = punos::DEFAULT_SHADER.replace(
        "    r: f32,\n",
        "    r: f32,\n    // @ui label=\"Fibre sheen\" toggle default=true\n    sheen: u32,\n",
    );
    source.push(SourceEvent::Changed(text.clone()));
    h.run();
    assert!(h.query_all_by_label("Fibre sheen").next().is_some());
    let app = h.state();
    let layout = &app.shader().layout;
    assert_eq!(
        layout.field("sheen").unwrap().offset,
        layout.field("r").unwrap().offset + 4
    );
    assert_eq!(
        app.renderer_shader_hash(),
        Some(shader::program_hash(&text))
    );
    // The new field's default reaches the uniform buffer at its offset.
    let bytes = layout.encode(&app.scene().params);
    let at = layout.field("sheen").unwrap().offset as usize;
    assert_eq!(u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()), 1);
}

#[test]
fn hot_reload_good_broken_good_keeps_the_last_good_shader() {
    let (mut h, source) = harness();
    let good = shader::program_hash(punos::DEFAULT_SHADER);
    assert_eq!(h.state().renderer_shader_hash(), Some(good.clone()));

    let (broken, line) = broken_shader();
    source.push(SourceEvent::Changed(broken));
    h.run();
    let errors = h.state().errors().to_vec();
    assert_eq!(errors[0].line, line);
    assert!(errors[0].column > 1);
    assert_eq!(h.state().renderer_shader_hash(), Some(good.clone()));
    // The errors panel shows it as file:line:col and the snippet.
    assert!(h
        .query_all_by_label_contains(&format!("weave.wgsl:{line}:{}:", errors[0].column))
        .next()
        .is_some());
    assert!(h.query_all_by_label_contains("r - ;").next().is_some());
    // The viewport still draws with the good shader.
    assert!(h
        .query_all_by_label_contains("last good shader")
        .next()
        .is_some());

    let fixed = punos::DEFAULT_SHADER.replace("default=0.78,0.66,0.36", "default=0.7,0.66,0.36");
    source.push(SourceEvent::Changed(fixed.clone()));
    h.run();
    assert!(h.state().errors().is_empty());
    assert_eq!(
        h.state().renderer_shader_hash(),
        Some(shader::program_hash(&fixed))
    );
    assert!(h.query_all_by_label_contains("r - ;").next().is_none());

    source.push(SourceEvent::Unavailable("weave.wgsl is gone".into()));
    h.run();
    assert!(h.query_all_by_label("weave.wgsl is gone").next().is_some());
    assert_eq!(
        h.state().renderer_shader_hash(),
        Some(shader::program_hash(&fixed))
    );
}

/// The library with `from` replaced by `to` in `module`.
fn library_with(module: &str, from: &str, to: &str) -> Vec<shader::SourceFile> {
    shader::compose::library_edited(module, from, to).expect("the marker is in the library")
}

#[test]
fn an_edit_of_the_library_is_followed_and_a_broken_one_keeps_the_last_good() {
    let (mut h, source) = harness();
    let program = |library: Vec<shader::SourceFile>| {
        let user = shader::SourceFile {
            name: "weave.wgsl".into(),
            text: punos::DEFAULT_SHADER.into(),
        };
        shader::source_hash(&shader::Composed::new(user, library).text)
    };
    // The same library as built in: nothing to rebuild.
    source.push(SourceEvent::Library(shader::compose::library()));
    h.run();
    assert_eq!(
        h.state().renderer_shader_hash(),
        Some(shader::program_hash(punos::DEFAULT_SHADER))
    );
    let marker = "// The pattern interface:";
    let edited = library_with(
        "pattern.wgsl",
        marker,
        "// edited on disk\n// The pattern interface:",
    );
    source.push(SourceEvent::Library(edited.clone()));
    h.run();
    assert_eq!(
        h.state().renderer_shader_hash(),
        Some(program(edited.clone()))
    );
    // A broken library file: its own file and line, and the last good program draws.
    let broken = library_with(
        "pattern.wgsl",
        marker,
        "let broken = ;\n// The pattern interface:",
    );
    let line = broken[2]
        .text
        .lines()
        .position(|l| l.contains("broken"))
        .unwrap() as u32
        + 1;
    source.push(SourceEvent::Library(broken));
    h.run();
    let errors = h.state().errors().to_vec();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(
        (errors[0].file.as_str(), errors[0].line),
        ("shaders/lib/pattern.wgsl", line)
    );
    assert_eq!(h.state().renderer_shader_hash(), Some(program(edited)));
    assert!(h
        .query_all_by_label_contains(&format!("shaders/lib/pattern.wgsl:{line}:"))
        .next()
        .is_some());
}

#[test]
fn the_viewport_shows_what_the_renderer_draws_and_only_redraws_on_change() {
    let (source, _handle) = MemorySource::new("weave.wgsl", punos::DEFAULT_SHADER);
    let shown: Rc<RefCell<Option<Shown>>> = Rc::default();
    let seen = shown.clone();
    let mut h = Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = PunosApp::new(cc, Box::new(source));
            app.set_scene(Scene::new(MeshKind::Sphere)).unwrap();
            app.on_shown(move |s| *seen.borrow_mut() = Some(s.clone()));
            app
        });
    h.run();
    let shown = shown.borrow().clone().expect("the viewport was shown");
    let [x, y, w, hgt] = shown.viewport;
    assert!(w > 400 && hgt > 300, "{:?}", shown.viewport);

    let draws = h.state().draws();
    h.run_steps(5);
    assert_eq!(h.state().draws(), draws, "redrawn although nothing changed");

    let ui = h.render().expect("kittest renders");
    assert_eq!(shown.pixels_per_point, 1.0);
    let crop = image::imageops::crop_imm(&ui, x, y, w, hgt).to_image();
    let gpu = punos::gpu::Gpu::headless().unwrap();
    let mut renderer = gpu.renderer();
    renderer.set_shader(h.state().shader()).unwrap();
    let direct = renderer.render_image(&shown.scene, w, hgt).unwrap();
    let ssim = punos::measure::compare::ssim(&crop, &direct).unwrap();
    assert!(ssim > 0.97, "viewport vs headless render: SSIM {ssim}");

    // A parameter change redraws once.
    let mut scene = h.state().scene().clone();
    scene
        .set_param(&h.state().shader().layout, "so", &ParamValue::Number(10.0))
        .unwrap();
    h.state_mut().set_scene(scene).unwrap();
    h.run();
    assert_eq!(h.state().draws(), draws + 1);
}

#[test]
fn editor_edits_apply_live_and_save_once() {
    let (mut h, source) = harness();
    let (broken, line) = broken_shader();
    h.state_mut().type_in_editor(&broken);
    h.step();
    // Not applied while typing continues...
    assert!(h.state().errors().is_empty());
    h.run_steps(4);
    // ...then applied after the pause.
    assert_eq!(h.state().errors()[0].line, line);

    let fixed = punos::DEFAULT_SHADER.replace("default=0.78,0.66,0.36", "default=0.72,0.66,0.36");
    h.state_mut().type_in_editor(&fixed);
    h.run_steps(4);
    assert!(h.state().errors().is_empty());
    assert_eq!(
        h.state().renderer_shader_hash(),
        Some(shader::program_hash(&fixed))
    );
    h.state_mut().save_editor();
    h.run();
    assert_eq!(source.saved(), vec![fixed.clone()]);
    assert!(h.state().messages().last().unwrap().starts_with("saved"));

    // A file change while the editor has unsaved edits does not overwrite them.
    h.state_mut().type_in_editor("// mine\n");
    source.push(SourceEvent::Changed(punos::DEFAULT_SHADER.to_string()));
    h.run();
    assert_eq!(h.state().editor_text(), "// mine\n");
    // Nor do the edits overwrite that version of the file unasked: a save is refused...
    h.state_mut().save_editor();
    h.run();
    assert_eq!(source.saved().len(), 1);
    assert!(
        h.state()
            .messages()
            .last()
            .unwrap()
            .starts_with("not saved: the file changed on disk"),
        "{:?}",
        h.state().messages()
    );
    // ...until the user saves them over it.
    h.state_mut().save_editor_over();
    h.run();
    assert_eq!(source.saved().last().map(String::as_str), Some("// mine\n"));
}

#[test]
fn screenshots_and_presets_restore_scenes() {
    let (mut h, _source) = harness();
    let layout = h.state().shader().layout.clone();
    let mut scene = Scene::new(MeshKind::Cylinder);
    scene.camera.yaw = 77.0;
    scene
        .set_effect(&layout, "normal_mode", &ParamValue::Text("paper".into()))
        .unwrap();
    let meta = punos::scene_file::ShotMetadata {
        scene: scene.clone(),
        shader_hash: h.state().shader().hash.clone(),
        width: 4,
        height: 4,
        drawn: Vec::new(),
    };
    let png = punos::scene_file::encode_png(&image::RgbaImage::new(4, 4), &meta).unwrap();
    h.state_mut().open_scene_file("shot.png", &png);
    h.run();
    assert_eq!(h.state().scene().mesh, MeshKind::Cylinder);
    assert_eq!(h.state().scene().camera.yaw, 77.0);
    assert_eq!(
        layout.effect_value(&h.state().scene().effects, "normal_mode"),
        Some(ParamValue::Text("paper".into()))
    );

    let before = h.state().scene().clone();
    h.state_mut()
        .open_scene_file("bad.toml", b"mesh = \"plane\"\n[params]\nso = -4.0\n");
    h.run();
    assert_eq!(
        h.state().scene(),
        &before,
        "a malformed preset changed the scene"
    );
    let msg = h.state().messages().last().unwrap().clone();
    assert!(
        msg.contains("parameter `so`") && msg.contains("nothing changed"),
        "{msg}"
    );

    // The side panel scrolls: bring the preset button into view first, as a user would.
    h.get_by_label("tatami").scroll_to_me();
    h.run();
    h.get_by_label("tatami").click();
    h.run();
    assert!(h.state().messages().last().unwrap().contains("tatami"));
    assert_ne!(h.state().scene(), &before);

    // A preset of another weave brings that weave along, and a plain weave's preset brings
    // the plain weave back: neither leaves out a name.
    for (name, weave) in [("denim", "twill_2_2"), ("tatami", "plain")] {
        h.get_by_label(name).scroll_to_me();
        h.run();
        h.get_by_label(name).click();
        h.run();
        let last = h.state().messages().last().unwrap().clone();
        assert!(
            last == format!("loaded preset `{name}`"),
            "{:?}",
            h.state().messages()
        );
        let pattern = punos::Pattern::named(weave).unwrap();
        assert_eq!(h.state().editor_text(), pattern.source, "{name}");
    }
}

#[test]
fn the_turntable_button_writes_frames_that_carry_their_scenes() {
    let (mut h, _source) = harness();
    h.run();
    let before: Vec<_> = std::fs::read_dir("screenshots")
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    h.get_by_label("Turntable").click();
    let mut saved = None;
    for _ in 0..600 {
        h.run();
        saved = h
            .state()
            .messages()
            .iter()
            .find(|m| m.starts_with("turntable"))
            .cloned();
        if saved
            .as_ref()
            .is_some_and(|m| m.contains("saved") || m.contains("not"))
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let saved = saved.expect("the turntable reported back");
    let dir = std::fs::read_dir("screenshots")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| !before.contains(p) && p.to_string_lossy().contains("turntable-"))
        .unwrap_or_else(|| panic!("no folder: {saved}"));
    let frames: Vec<_> = (0..24)
        .map(|k| dir.join(punos::turntable::frame_name(k, 24)))
        .collect();
    let layout = h.state().shader().layout.clone();
    let yaw = h.state().scene().camera.yaw;
    let result = std::panic::catch_unwind(|| {
        assert!(saved.contains("turntable of 24 frames saved"), "{saved}");
        for (k, frame) in frames.iter().enumerate() {
            let bytes = std::fs::read(frame).unwrap();
            let meta = punos::scene_file::scene_from_png(&bytes, &layout).unwrap();
            let expect = (yaw + 15.0 * k as f32) % 360.0;
            assert!((meta.scene.camera.yaw - expect).abs() < 1e-3, "frame {k}");
        }
        assert!(dir.join(punos::turntable::ANIMATION_NAME).exists());
    });
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = std::fs::remove_dir("screenshots");
    result.unwrap();
}

/// The mesh menu: the torus is a built-in; "Open mesh..." takes a path; a broken file keeps
/// the mesh that draws; the opened file stays in the menu beside the built-ins.
#[test]
fn the_mesh_menu_opens_mesh_files_and_keeps_the_last_good_one() {
    let (mut h, _source) = harness();
    h.get_by_label("torus").click();
    h.run();
    assert_eq!(h.state().scene().mesh, MeshKind::Torus);

    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/meshes/basket.glb");
    h.get_by_label("Open mesh...").click();
    h.run();
    // The path field has the focus once it opens: type into it.
    h.input_mut().events.push(egui::Event::Text(sample.into()));
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    let scene = h.state().scene().clone();
    assert!(scene.mesh.builtin().is_none(), "{:?}", scene.mesh);
    let file = h.state().mesh_file().expect("the mesh file is loaded");
    assert_eq!(scene.mesh_hash.as_deref(), Some(file.hash.as_str()));
    let message = h.state().messages().last().unwrap().clone();
    assert!(
        message.contains("5312 triangles") && message.contains("MikkTSpace"),
        "{message}"
    );
    assert!(
        h.query_all_by_label("UV size").next().is_some(),
        "no UV size control"
    );

    // A broken file: a message, and the basket still draws.
    h.state_mut()
        .open_mesh("broken.glb", b"glTF\x02\x00\x00\x00garbage", None);
    h.run();
    assert_eq!(h.state().scene(), &scene);
    let message = h.state().messages().last().unwrap().clone();
    assert!(
        message.contains("broken.glb") && message.contains("the mesh that draws stays"),
        "{message}"
    );

    // Back to a built-in and to the file, from the menu.
    h.get_by_label("sphere").click();
    h.run();
    assert_eq!(h.state().scene().mesh, MeshKind::Sphere);
    h.get_by_label("basket.glb").click();
    h.run();
    assert_eq!(h.state().scene().mesh_hash, scene.mesh_hash);
    assert_eq!(
        h.state().scene().mesh,
        scene.mesh,
        "the path the scene recorded"
    );
}

/// While the camera is dragged over a scene too slow for the adapter (the linen preset: the
/// band-limited sphere; on lavapipe it is), the viewport draws at the preview scale; once the
/// button is released, the still frame is drawn at full resolution.
#[test]
fn a_camera_drag_draws_at_the_preview_scale_and_the_still_frame_at_full_size() {
    let (mut h, _source) = harness();
    let linen = punos::scene_file::BUILTIN_PRESETS
        .iter()
        .find(|(n, _)| *n == "linen")
        .unwrap()
        .1;
    let scene = punos::scene_file::from_toml(linen, &h.state().shader().layout).unwrap();
    h.state_mut().set_scene(scene).unwrap();
    h.run();
    let full = h.state().viewport_size();
    assert_eq!(h.state().drawn_frame(), Some((full, false)));
    let scale = h.state().preview_scale();
    let lavapipe = h.state().adapter_name().unwrap().contains("llvmpipe");
    eprintln!("viewport {full:?}, preview scale {scale}");
    if lavapipe {
        assert!(
            scale < 1.0,
            "the band-limited sphere is interactive at full size on lavapipe?"
        );
    }

    // Press in the viewport (right of the side panel, below the top bar) and drag.
    let at = egui::pos2(900.0, 400.0);
    h.input_mut().events.push(egui::Event::PointerMoved(at));
    h.input_mut().events.push(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    let yaw = h.state().scene().camera.yaw;
    for k in 1..=3 {
        h.input_mut().events.push(egui::Event::PointerMoved(
            at + egui::vec2(12.0 * k as f32, 0.0),
        ));
        h.step();
    }
    assert_ne!(
        h.state().scene().camera.yaw,
        yaw,
        "the drag turned the camera"
    );
    let (size, previewing) = h.state().drawn_frame().unwrap();
    if scale < 1.0 {
        assert!(
            previewing,
            "dragging drew {size:?}, the viewport is {full:?}"
        );
        assert!(
            size[0] < full[0] && size[1] < full[1],
            "{size:?} of {full:?}"
        );
    } else {
        assert!(!previewing);
    }
    h.input_mut().events.push(egui::Event::PointerButton {
        pos: at + egui::vec2(36.0, 0.0),
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run();
    assert_eq!(
        h.state().drawn_frame(),
        Some((full, false)),
        "the still frame"
    );
}

#[test]
fn the_bake_button_writes_a_map_set() {
    let (mut h, _source) = harness();
    h.run();
    let before: Vec<_> = std::fs::read_dir("screenshots")
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    h.state_mut().set_bake_size(256);
    h.get_by_label("Bake").click();
    let mut saved = None;
    // The bake repaints while it runs: frame by frame.
    for _ in 0..600 {
        h.step();
        saved = h
            .state()
            .messages()
            .iter()
            .find(|m| m.starts_with("maps"))
            .cloned();
        if saved.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let saved =
        saved.unwrap_or_else(|| panic!("the bake reported back: {:?}", h.state().messages()));
    assert!(saved.starts_with("maps saved to"), "{saved}");
    assert!(
        h.state()
            .messages()
            .iter()
            .any(|m| m.starts_with("baked 256x256 maps")),
        "{:?}",
        h.state().messages()
    );
    let dir = std::fs::read_dir("screenshots")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| !before.contains(p) && p.to_string_lossy().contains("maps-"))
        .unwrap_or_else(|| panic!("no folder: {saved}"));
    let result = std::panic::catch_unwind(|| {
        for file in ["basecolor.png", "normal_gl.png", "orm.png", "material.gltf"] {
            assert!(
                dir.join(file).is_file(),
                "{file} missing in {}",
                dir.display()
            );
        }
        let map = image::open(dir.join("basecolor.png")).unwrap();
        assert_eq!(map.width(), 256);
    });
    let _ = std::fs::remove_dir_all(&dir);
    result.unwrap();
}

#[test]
fn the_editor_numbers_its_lines() {
    let (mut h, _source) = harness();
    h.get_by_label("Shader editor").click();
    let (broken, line) = broken_shader();
    h.state_mut().type_in_editor(&broken);
    h.run_steps(6);
    // The gutter has a number for each line of the text, the error's among them.
    let last = broken.lines().count();
    let around = format!("{:>4}\n{line:>4}\n{:>4}", line - 1, line + 1);
    assert!(
        h.query_by_label_contains(&around).is_some(),
        "no line {line} in the gutter"
    );
    assert!(h.query_by_label_contains(&format!("{last:>4}")).is_some());
    assert!(h
        .query_by_label_contains(&format!("{:>4}", last + 2))
        .is_none());
}
