//! `punos app`: the playground window.

use super::scene_from_file;
use anyhow::{bail, Context, Result};
use clap::Args;
use punos::mesh::MeshSource;
use std::path::PathBuf;

#[derive(Args, Default)]
pub struct AppArgs {
    /// The weave file to watch and edit; default the one the `--scene` names (a shipped
    /// weave's file), else `shaders/weave.wgsl`.
    #[arg(long)]
    pub shader: Option<PathBuf>,
    /// Open with the scene of a punos screenshot (PNG) or a preset (TOML).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Open on this surface: plane, cylinder, sphere, torus, or a mesh file (.gltf, .glb,
    /// .obj: a path, which is anything with an extension or a slash) drawn as "Open mesh..."
    /// does [default: plane, or the one in --scene].
    #[arg(long, value_parser = MeshSource::parse)]
    pub mesh: Option<MeshSource>,
    /// Window inner size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1400x860")]
    pub size: String,
    /// Once the viewport first shows the scene, write its rectangle (window pixels) and the
    /// scene there as JSON: for scripts that photograph the window.
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
}

fn parse_size(text: &str) -> Result<[f32; 2]> {
    let (w, h) = text
        .split_once('x')
        .with_context(|| format!("size `{text}` is not WIDTHxHEIGHT"))?;
    let side = |s: &str| -> Result<f32> {
        let v: f32 = s.trim().parse().with_context(|| format!("size `{text}`"))?;
        if !(100.0..=16384.0).contains(&v) {
            bail!("size `{text}`: each side must be in 100..16384");
        }
        Ok(v)
    };
    Ok([side(w)?, side(h)?])
}

pub fn run(args: AppArgs) -> Result<()> {
    use punos::source::FileSource;
    let size = parse_size(&args.size)?;
    let shader_path = match (&args.shader, &args.scene) {
        (Some(path), _) => path.clone(),
        (None, Some(scene)) => super::scene_pattern(scene)?
            .map_or(punos::DEFAULT_SHADER_PATH, |p| p.path)
            .into(),
        (None, None) => punos::DEFAULT_SHADER_PATH.into(),
    };
    let mut options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("punos")
            .with_inner_size(size)
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        centered: true,
        ..Default::default()
    };
    // What punos asks where the adapter has it (the status line's GPU pass time, the
    // prefilter's float maps).
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(setup) = &mut options.wgpu_options.wgpu_setup {
        let base = setup.device_descriptor.clone();
        setup.device_descriptor = std::sync::Arc::new(move |adapter| {
            let mut descriptor = base(adapter);
            descriptor.required_features |= punos::gpu::optional_features(adapter);
            descriptor
        });
    }
    eframe::run_native(
        "punos",
        options,
        Box::new(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let source = FileSource::new(&shader_path, Box::new(move || ctx.request_repaint()))?;
            let mut app = punos::app::PunosApp::new(cc, Box::new(source));
            if let Some(path) = &args.scene {
                let shader = app.shader().clone();
                let mut scene = scene_from_file(path, &shader)?;
                let base = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
                if let Some(mesh) = punos::scene_file::load_scene_mesh(&mut scene, &base)? {
                    app.add_mesh(mesh);
                }
                app.set_scene(scene)?;
            }
            match &args.mesh {
                Some(MeshSource::File(path)) => {
                    app.open_mesh(&path.display().to_string(), &[], Some(path))
                }
                Some(MeshSource::Builtin(kind)) => {
                    let mut scene = app.scene().clone();
                    scene.mesh = (*kind).into();
                    scene.mesh_hash = None;
                    // The camera of --scene stays, as `render --from --mesh` keeps it.
                    if args.scene.is_none() {
                        scene.camera = scene.home_camera(None);
                    }
                    app.set_scene(scene)?;
                }
                None => {}
            }
            if let Some(path) = args.ready_file.clone() {
                app.on_shown(move |shown| {
                    let json = serde_json::to_string(shown).expect("serialises");
                    if let Err(e) = std::fs::write(&path, json) {
                        eprintln!("error: writing {}: {e}", path.display());
                    }
                });
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window did not open: {e}"))
}
