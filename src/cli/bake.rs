//! `punos bake`: the loaded weave's material maps (and its glTF material) into a folder.

use super::progress::Progress;
use super::{gpu_with, load_shader, record_pattern, scene_from_file, ParamArgs, ShaderArg};
use anyhow::{bail, Context, Result};
use clap::Args;
use punos::bake::maps::NormalConvention;
use punos::bake::{self, BakeOptions, MapFormat};
use punos::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct BakeArgs {
    /// The folder the maps go into (made if missing; maps of the same names are replaced,
    /// all of them or none).
    #[arg(long)]
    out: PathBuf,
    /// Start from the scene in a punos PNG (a screenshot or a map) or a preset (TOML).
    #[arg(long)]
    from: Option<PathBuf>,
    /// Texels a side of every map (256..8192).
    #[arg(long, default_value_t = 2048)]
    size: u32,
    /// Repeats of the pattern one side of a map spans (each map tiles).
    #[arg(long, default_value_t = 1)]
    repeats: u32,
    /// The normal map's green channel: OpenGL (glTF, Blender) or DirectX (Unreal).
    #[arg(long, value_enum, default_value_t = NormalConvention::Gl)]
    normal: NormalConvention,
    /// Bits per channel of the PNG normal and height maps, 8 or 16 (default; colour maps are
    /// 8-bit sRGB).
    #[arg(long)]
    depth: Option<u8>,
    /// PNG (what glTF references) or OpenEXR (32-bit floats: the base colour linear, the
    /// height in world units).
    #[arg(long, value_enum, default_value_t = MapFormat::Png)]
    format: MapFormat,
    /// Also write material.gltf (a plane and a sphere with the material) and geometry.bin.
    #[arg(long)]
    gltf: bool,
    #[command(flatten)]
    shader: ShaderArg,
    #[command(flatten)]
    params: ParamArgs,
}

pub fn run(args: &BakeArgs) -> Result<()> {
    let options = BakeOptions {
        size: args.size,
        repeats: args.repeats,
        normal: args.normal,
        depth: args.depth.unwrap_or(16),
        gltf: args.gltf,
        format: args.format,
    };
    // Refused before anything is compiled or drawn.
    if let (MapFormat::Exr, Some(depth)) = (args.format, args.depth) {
        bail!("--depth {depth}: EXR maps hold 32-bit floats; --depth is for PNG maps");
    }
    options.check()?;
    let shader = match (&args.from, &args.shader.shader) {
        (Some(path), None) => super::render::shader_for_scene(path)?,
        _ => load_shader(&args.shader)?,
    };
    let mut scene = match &args.from {
        Some(path) => scene_from_file(path, &shader)?,
        None => Scene::default(),
    };
    record_pattern(&args.shader, &shader, &mut scene);
    args.params.apply(&shader, &mut scene)?;
    let (_gpu, mut renderer) = gpu_with(&shader)?;
    let started = Instant::now();
    let mut progress = Progress::new("rows", args.size as u64);
    let set = bake::bake(&mut renderer, &shader, &scene, &options, &mut |done, _| {
        progress.set(done as u64)
    })?;
    progress.finish();
    let baked = started.elapsed().as_secs_f64();
    set.write(&args.out)
        .with_context(|| format!("nothing written to {}", args.out.display()))?;
    let bytes: usize = set.files.iter().map(|(_, b)| b.len()).sum();
    println!(
        "baked {} maps of {size}x{size} ({} {} a side) into {} in {baked:.2} s, {:.1} MB: {}",
        set.files
            .iter()
            .filter(|(f, _)| f.ends_with(".png") || f.ends_with(".exr"))
            .count(),
        args.repeats,
        if args.repeats == 1 {
            "repeat"
        } else {
            "repeats"
        },
        args.out.display(),
        bytes as f64 / 1e6,
        set.files
            .iter()
            .map(|(f, _)| f.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        size = args.size,
    );
    Ok(())
}
