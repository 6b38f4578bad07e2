//! Smoke test of the real window: `punos app` under Xvfb, photographed with xwd, its viewport
//! compared with the headless render of the same scene; then left alone, it must use next to
//! no CPU.

use std::path::Path;
use std::process::Command;

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn the_window_shows_what_the_headless_renderer_draws() {
    if !have("xvfb-run") {
        eprintln!("skipped: xvfb-run is not installed (Debian package `xvfb`)");
        return;
    }
    for tool in ["xwd", "convert"] {
        assert!(
            have(tool),
            "{tool} is missing (packages x11-apps, imagemagick)"
        );
    }
    let dir = std::env::temp_dir().join(format!("punos-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ready = dir.join("ready.json");
    let shot = dir.join("shot.png");
    let log = dir.join("app.log");
    let cpu = dir.join("cpu.txt");
    let script = format!(
        "'{bin}' app --size 1100x720 --ready-file '{ready}' >'{log}' 2>&1 & pid=$!\n\
         for i in $(seq 1 900); do [ -s '{ready}' ] && break; kill -0 $pid 2>/dev/null || break; sleep 0.1; done\n\
         sleep 1\n\
         xwd -root -silent | convert xwd:- '{shot}'\n\
         sleep 0.5; a=$(awk '{{print $14 + $15}}' /proc/$pid/stat)\n\
         sleep 2; b=$(awk '{{print $14 + $15}}' /proc/$pid/stat)\n\
         echo \"$a $b $(getconf CLK_TCK)\" >'{cpu}'\n\
         kill $pid; wait $pid 2>/dev/null; true",
        bin = env!("CARGO_BIN_EXE_punos"),
        ready = ready.display(),
        shot = shot.display(),
        log = log.display(),
        cpu = cpu.display(),
    );
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", "sh", "-c", &script])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run starts");
    let app_log = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        ready.exists(),
        "the window never showed the scene\n{}\n{app_log}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shown: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ready).unwrap()).unwrap();
    let rect: Vec<u32> = serde_json::from_value(shown["viewport"].clone()).unwrap();
    let scene: punos::scene::Scene = serde_json::from_value(shown["scene"].clone()).unwrap();
    let screen = image::open(&shot)
        .unwrap_or_else(|e| panic!("{}: {e}\n{app_log}", shot.display()))
        .to_rgba8();
    // The window opens centred on the screen (1280x800 here).
    let window: [i32; 2] = serde_json::from_value(shown["window"].clone())
        .unwrap_or_else(|e| panic!("no window position in {shown}: {e}"));
    let size = [1100, 720];
    for axis in 0..2 {
        let centre = window[axis] + size[axis] / 2;
        let screen_centre = [640, 400][axis];
        assert!(
            (centre - screen_centre).abs() <= 40,
            "the window is not centred: inner area at {window:?}, size {size:?}"
        );
    }
    let (x, y) = (window[0] as u32 + rect[0], window[1] as u32 + rect[1]);
    let (w, h) = (rect[2], rect[3]);
    assert!(
        x + w <= screen.width() && y + h <= screen.height(),
        "{rect:?}"
    );
    let viewport = image::imageops::crop_imm(&screen, x, y, w, h).to_image();

    let shader = punos::shader::compile(
        "weave.wgsl",
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/weave.wgsl"))
            .unwrap(),
    )
    .unwrap();
    let gpu = punos::gpu::Gpu::headless().unwrap();
    let mut renderer = gpu.renderer();
    renderer.set_shader(&shader).unwrap();
    let direct = renderer.render_image(&scene, w, h).unwrap();
    let ssim = punos::measure::compare::ssim(&viewport, &direct).unwrap();
    if ssim <= 0.95 {
        viewport.save(dir.join("viewport.png")).unwrap();
        direct.save(dir.join("direct.png")).unwrap();
    }
    assert!(
        ssim > 0.95,
        "window viewport vs headless render: SSIM {ssim} (pictures in {})",
        dir.display()
    );

    // Render on demand: 2 s with nothing changing cost the app (user + system) next to nothing.
    let ticks: Vec<f64> = std::fs::read_to_string(&cpu)
        .unwrap_or_else(|e| panic!("{}: {e}\n{app_log}", cpu.display()))
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    let busy = (ticks[1] - ticks[0]) / ticks[2] / 2.0;
    eprintln!("idle window: {:.1} % of a core", busy * 100.0);
    assert!(
        busy <= 0.03,
        "the idle window used {:.1} % of a core",
        busy * 100.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `app --mesh sphere` opens on the built-in sphere with its camera, as `render --mesh` draws
/// it (it was taken for a file name once, and the plane opened).
#[test]
fn the_window_opens_on_a_built_in_mesh_named_on_the_command_line() {
    if !have("xvfb-run") {
        eprintln!("skipped: xvfb-run is not installed (Debian package `xvfb`)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("punos-window-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ready = dir.join("ready.json");
    let log = dir.join("app.log");
    let script = format!(
        "'{bin}' app --mesh sphere --size 400x300 --ready-file '{ready}' >'{log}' 2>&1 & pid=$!\n\
         for i in $(seq 1 900); do [ -s '{ready}' ] && break; kill -0 $pid 2>/dev/null || break; sleep 0.1; done\n\
         kill $pid; wait $pid 2>/dev/null; true",
        bin = env!("CARGO_BIN_EXE_punos"),
        ready = ready.display(),
        log = log.display(),
    );
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 800x600x24", "sh", "-c", &script])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run starts");
    let app_log = std::fs::read_to_string(&log).unwrap_or_default();
    let shown: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ready).unwrap_or_else(|e| {
            panic!(
                "the window never showed the scene: {e}\n{}\n{app_log}",
                String::from_utf8_lossy(&out.stderr)
            )
        }))
        .unwrap();
    let scene: punos::scene::Scene = serde_json::from_value(shown["scene"].clone()).unwrap();
    let sphere = punos::scene::Scene::new(punos::mesh::MeshKind::Sphere);
    assert_eq!(scene.mesh, sphere.mesh, "{app_log}");
    assert_eq!(scene.camera, sphere.camera);
    assert!(!app_log.contains("not a mesh"), "{app_log}");
    let _ = std::fs::remove_dir_all(&dir);
}
