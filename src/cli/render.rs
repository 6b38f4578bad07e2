//! `punos render`: a scene into a PNG, or a turntable into a folder.

use super::progress::Progress;
use super::{
    gpu_with, load_shader, not_compiled, record_pattern, scene_file_read, ParamArgs, ShaderArg,
};
use anyhow::{bail, Context, Result};
use clap::Args;
use punos::mesh::{MeshKind, MeshSource};
use punos::scene::Scene;
use punos::shader::{self, CompiledShader};
use std::path::Path;
use std::time::Instant;

#[derive(Args)]
pub struct TurntableArgs {
    /// Render N frames around the camera's target (frame k turned by k*360/N degrees) into
    /// the folder --out: frame-000.png ... each with its scene, and turntable.png animated.
    #[arg(long, value_name = "N")]
    turntable: Option<u32>,
    /// With --turntable: the light stays fixed, or turns with the camera.
    #[arg(long, value_enum, default_value_t = punos::turntable::Light::Fixed)]
    light: punos::turntable::Light,
    /// With --turntable: frames per second of the animated PNG (1..=1000).
    #[arg(long, default_value_t = punos::turntable::DEFAULT_FPS)]
    fps: u32,
}

/// Whether `out` names a PNG (`.png`, any case): a single picture is written as PNG whatever
/// its name, so another name would mislead.
fn is_png_name(out: &Path) -> bool {
    out.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// The shader a scene file is drawn with where no `--shader` is given: the shipped weave it
/// names (its file in this checkout where there is one, else the copy built in), or the
/// default weave file.
pub(super) fn shader_for_scene(path: &Path) -> Result<CompiledShader> {
    let Some(pattern) = super::scene_pattern(path)? else {
        return load_shader(&ShaderArg::default());
    };
    let source =
        std::fs::read_to_string(pattern.path).unwrap_or_else(|_| pattern.source.to_string());
    shader::compile_beside(pattern.path, &source).map_err(|diagnostics| not_compiled(&diagnostics))
}

/// The picture's size where neither the command line nor a picture given says it.
const DEFAULT_SIZE: [u32; 2] = [800, 600];

pub fn run(
    from: Option<&Path>,
    mesh: Option<MeshSource>,
    out: &Path,
    [width, height]: [Option<u32>; 2],
    turntable: &TurntableArgs,
    shader_arg: &ShaderArg,
    params: &ParamArgs,
) -> Result<()> {
    // Refused before anything is compiled or drawn; a turntable's --out is a folder.
    punos::turntable::check_fps(turntable.fps)?;
    if turntable.turntable.is_none() && !is_png_name(out) {
        bail!(
            "--out {}: the picture is written as PNG; give a name ending in .png",
            out.display()
        );
    }
    let shader = match (from, &shader_arg.shader) {
        (Some(path), None) => shader_for_scene(path)?,
        _ => load_shader(shader_arg)?,
    };
    let (mut scene, own_size) = match from {
        Some(path) => {
            let file = scene_file_read(path, &shader)?;
            (file.scene, file.size)
        }
        None => (
            Scene::new(
                mesh.as_ref()
                    .and_then(MeshSource::builtin)
                    .unwrap_or(MeshKind::Plane),
            ),
            None,
        ),
    };
    // A picture is drawn again at its own size unless told otherwise.
    let [own_width, own_height] = own_size.unwrap_or(DEFAULT_SIZE);
    let (width, height) = (width.unwrap_or(own_width), height.unwrap_or(own_height));
    record_pattern(shader_arg, &shader, &mut scene);
    // A mesh named on the command line is read from the working folder, as it is now; one
    // a scene file names, from the scene file's folder, as it was when saved.
    let base = match (&mesh, from) {
        (Some(_), _) | (None, None) => std::path::PathBuf::new(),
        (None, Some(path)) => path.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    if let Some(mesh) = mesh {
        scene.mesh = mesh;
        scene.mesh_hash = None;
    }
    params.apply(&shader, &mut scene)?;
    let file = punos::scene_file::load_scene_mesh(&mut scene, &base)?;
    if let Some(file) = &file {
        for note in &file.notes {
            eprintln!("note: {}: {note}", file.name);
        }
        if from.is_none() {
            scene.camera = scene.home_camera(Some(file));
        }
    }
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    if let Some(file) = file {
        renderer.add_mesh(std::sync::Arc::new(file));
    }
    if let Some(frames) = turntable.turntable {
        return render_turntable(
            &mut renderer,
            &shader,
            &scene,
            frames,
            [width, height],
            turntable,
            out,
        );
    }
    // What the loaded pattern cannot be drawn with, said before the picture is made.
    let (_, substitutions) = renderer.drawn_effects(&scene)?;
    for s in &substitutions {
        eprintln!("{s}");
    }
    let started = Instant::now();
    let mut progress = Progress::new("tiles", 0);
    let image = renderer.render_image_progress(&scene, width, height, &mut |done, total| {
        progress.set_total(total as u64);
        progress.set(done as u64);
    })?;
    progress.finish();
    let render_ms = started.elapsed().as_secs_f64() * 1e3;
    // The picture carries its scene, so `render --from` and the app can restore it.
    let meta = punos::scene_file::ShotMetadata {
        scene: scene.clone(),
        shader_hash: shader.hash.clone(),
        width,
        height,
        drawn: substitutions.iter().map(ToString::to_string).collect(),
    };
    let png = punos::scene_file::encode_png(&image, &meta)?;
    std::fs::write(out, png).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "rendered {} {width}x{height} to {} in {render_ms:.1} ms (render and read-back)",
        scene.mesh,
        out.display()
    );
    Ok(())
}

fn render_turntable(
    renderer: &mut punos::gpu::Renderer,
    shader: &CompiledShader,
    scene: &Scene,
    frames: u32,
    [width, height]: [u32; 2],
    args: &TurntableArgs,
    out: &Path,
) -> Result<()> {
    use punos::turntable;
    let spec = turntable::Spec {
        frames,
        light: args.light,
        width,
        height,
    };
    let started = Instant::now();
    let first = turntable::frame(scene, 0, frames, args.light);
    let mut writer = turntable::Writer::create(out, &first, &shader.hash, spec, args.fps)?;
    let mut progress = Progress::new("frames", frames as u64);
    turntable::render(renderer, scene, spec, |k, at, image| -> Result<()> {
        writer.frame(k, &at, &image)?;
        progress.set(k as u64 + 1);
        Ok(())
    })?;
    progress.finish();
    let animation = writer.finish()?;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "turntable: {frames} frames {width}x{height} of {} in {} and {} in {seconds:.1} s \
         ({:.0} ms a frame: render, read-back, PNG encoding)",
        scene.mesh,
        out.display(),
        animation.display(),
        1e3 * seconds / frames as f64
    );
    Ok(())
}
