//! Material maps of the loaded weave: the GPU bake (`gpu::bake`) turned into tileable maps an
//! engine, Blender or a web viewer reads (`maps`), a glTF 2.0 material that uses them
//! (`gltf`), and the map set written whole or not at all.

#[cfg(not(target_arch = "wasm32"))]
mod exr;
pub mod gltf;
pub mod maps;

use crate::gpu::bake::{BakeKind, BakeRun, BakeSize, BakeTexel, BakeTile, ChannelBytes};
use crate::gpu::{RenderError, Renderer};
use crate::scene::Scene;
use crate::scene_file::{SceneFileError, ShotMetadata};
use crate::shader::CompiledShader;
use maps::{Look, Map, NormalConvention};

/// The sizes a map may have, in texels a side.
pub const SIZES: std::ops::RangeInclusive<u32> = 256..=8192;
/// The repeats one side of a map may span.
pub const REPEATS: std::ops::RangeInclusive<u32> = 1..=64;

/// The files' format: PNG (8 or 16 bits, what glTF references) or OpenEXR (32-bit floats,
/// the base colour linear and the height in world units; native only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "wasm32"), derive(clap::ValueEnum))]
pub enum MapFormat {
    #[default]
    Png,
    Exr,
}

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BakeOptions {
    pub size: u32,
    pub repeats: u32,
    pub normal: NormalConvention,
    /// Bits per channel of the normal and height maps: 8 or 16.
    pub depth: u8,
    /// Also the glTF material (with the OpenGL normal map, as glTF requires).
    pub gltf: bool,
    pub format: MapFormat,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            size: 2048,
            repeats: 1,
            normal: NormalConvention::Gl,
            depth: 16,
            gltf: true,
            format: MapFormat::Png,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error("--size {0}: a map is {min}..{max} texels a side", min = SIZES.start(), max = SIZES.end())]
    Size(u32),
    #[error("--repeats {0}: a map spans {min}..{max} repeats a side", min = REPEATS.start(), max = REPEATS.end())]
    Repeats(u32),
    #[error("--depth {0}: maps have 8 or 16 bits per channel")]
    Depth(u8),
    #[error("--gltf needs --format png: a glTF 2.0 material references PNG or JPEG textures")]
    GltfNeedsPng,
    #[error("--format exr is written by the command line only")]
    ExrHere,
    #[error("{0}: {1}")]
    Exr(String, String),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Png(#[from] SceneFileError),
    #[error("{0}: {1}")]
    Io(std::path::PathBuf, std::io::Error),
}

impl BakeOptions {
    pub fn check(&self) -> Result<(), BakeError> {
        if !SIZES.contains(&self.size) {
            return Err(BakeError::Size(self.size));
        }
        if !REPEATS.contains(&self.repeats) {
            return Err(BakeError::Repeats(self.repeats));
        }
        if ![8, 16].contains(&self.depth) {
            return Err(BakeError::Depth(self.depth));
        }
        if self.format == MapFormat::Exr && self.gltf {
            return Err(BakeError::GltfNeedsPng);
        }
        if self.format == MapFormat::Exr && cfg!(target_arch = "wasm32") {
            return Err(BakeError::ExrHere);
        }
        Ok(())
    }

    /// The maps this bake writes, in order.
    pub fn maps(&self) -> Vec<Map> {
        let mut maps = vec![Map::BaseColor, Map::Normal(self.normal)];
        if self.gltf && self.normal != NormalConvention::Gl {
            maps.push(Map::Normal(NormalConvention::Gl));
        }
        maps.extend([Map::Height, Map::Roughness, Map::Occlusion, Map::Orm]);
        maps
    }

    fn sixteen(&self, map: Map) -> bool {
        self.depth == 16 && matches!(map, Map::Normal(_) | Map::Height)
    }
}

/// A baked map set: each file's name and bytes, in the order written.
pub struct MapSet {
    pub files: Vec<(String, Vec<u8>)>,
}

/// The scene's look, as the maps need it.
pub fn look(shader: &CompiledShader, scene: &Scene) -> Look {
    let param =
        |name: &str, default: f32| shader.layout.float(&scene.params, name).unwrap_or(default);
    Look {
        bump: param("bump", 1.0),
        shininess: param("shininess", 48.0),
    }
}

/// Bakes every texel of `scene`'s pattern into one side x side level (row-major, row 0 the
/// map's top): for tests, mips and the textured path, where the map is small enough to hold.
pub fn bake_texels(
    renderer: &mut Renderer,
    scene: &Scene,
    side: u32,
    repeats: u32,
) -> Result<Vec<BakeTexel>, RenderError> {
    let mut texels = Vec::with_capacity((side * side) as usize);
    renderer.bake(scene, BakeSize { side, repeats }, &mut |_, tile| {
        texels.extend_from_slice(tile)
    })?;
    Ok(texels)
}

/// The textured path's maps of `texels` (a side x side level, row 0 the top) with every
/// mip level down to 1 x 1, each from its own moments ([`maps::next_level`]): base colour,
/// the normal map (read back from `convention`, as an engine would read that map) and ORM.
pub fn map_images(
    mut texels: Vec<BakeTexel>,
    side: u32,
    repeats: u32,
    look: &Look,
    convention: NormalConvention,
) -> crate::gpu::textured::MapImages {
    let mut levels = Vec::new();
    let mut level_side = side as usize;
    loop {
        let rgba = |map: Map, flip_green: bool| -> Vec<u8> {
            texels
                .iter()
                .flat_map(|t| {
                    let mut v = map.values(look, t);
                    if flip_green {
                        v[1] = 1.0 - v[1];
                    }
                    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    [q(v[0]), q(v[1]), q(v[2]), 255]
                })
                .collect()
        };
        levels.push([
            rgba(Map::BaseColor, false),
            rgba(Map::Normal(convention), convention == NormalConvention::Dx),
            rgba(Map::Orm, false),
        ]);
        if level_side == 1 {
            break;
        }
        texels = maps::next_level(&texels, level_side);
        level_side /= 2;
    }
    crate::gpu::textured::MapImages {
        side,
        repeats,
        levels,
    }
}

/// One map's values, borrowed for its encoding.
#[derive(Clone, Copy)]
enum Values<'a> {
    Bytes(&'a [u8]),
    #[cfg(not(target_arch = "wasm32"))]
    Floats(&'a [f32]),
}

/// A map set being baked: the GPU's run, and every map's values filled as its tiles come
/// back. [`MapBake::step`] advances it; the window steps it once a frame, the CLI to the end.
pub struct MapBake {
    run: BakeRun,
    options: BakeOptions,
    maps: Vec<Map>,
    values: MapValues,
    meta: ShotMetadata,
    gltf: Vec<(String, Vec<u8>)>,
}

/// Every map's values: the bytes of its PNG (from the GPU's maps), or the floats of its EXR
/// (from the texels' moments, through the host's twin).
enum MapValues {
    Png(Vec<Vec<u8>>),
    #[cfg(not(target_arch = "wasm32"))]
    Exr {
        look: Look,
        floats: Vec<Vec<f32>>,
    },
}

impl MapBake {
    /// Starts baking the maps of `scene` with `options`.
    pub fn start(
        renderer: &mut Renderer,
        shader: &CompiledShader,
        scene: &Scene,
        options: &BakeOptions,
    ) -> Result<MapBake, BakeError> {
        options.check()?;
        let side = options.size;
        let texels = side as usize * side as usize;
        let maps = options.maps();
        let (values, kind) = match options.format {
            MapFormat::Png => (
                MapValues::Png(
                    maps.iter()
                        .map(|m| {
                            let bytes = if options.sixteen(*m) { 2 } else { 1 };
                            vec![0u8; texels * m.channels().0 * bytes]
                        })
                        .collect(),
                ),
                BakeKind::Maps,
            ),
            #[cfg(target_arch = "wasm32")]
            MapFormat::Exr => return Err(BakeError::ExrHere),
            #[cfg(not(target_arch = "wasm32"))]
            MapFormat::Exr => (
                MapValues::Exr {
                    look: look(shader, scene),
                    floats: maps
                        .iter()
                        .map(|m| vec![0.0; texels * m.channels().0])
                        .collect(),
                },
                BakeKind::Moments,
            ),
        };
        let size = BakeSize {
            side,
            repeats: options.repeats,
        };
        Ok(MapBake {
            run: renderer.start_bake(scene, size, kind)?,
            options: *options,
            maps,
            values,
            meta: ShotMetadata {
                scene: scene.clone(),
                shader_hash: shader.hash.clone(),
                width: side,
                height: side,
                drawn: Vec::new(),
            },
            gltf: if options.gltf {
                gltf::material(shader, scene, options)
            } else {
                Vec::new()
            },
        })
    }

    /// Rows of the maps baked so far, of all.
    pub fn progress(&self) -> (u32, u32) {
        (self.run.rows_done(), self.options.size)
    }

    /// Takes the next tile the GPU has back (`wait`: waits for it, native only); the
    /// encoded set once the last is in.
    pub fn step(&mut self, renderer: &Renderer, wait: bool) -> Result<Option<MapSet>, BakeError> {
        if let Some(tile) = self.run.step(renderer, wait)? {
            self.fill(&tile);
        }
        if !self.run.done() {
            return Ok(None);
        }
        let (meta, options) = (&self.meta, &self.options);
        let encode = |map: &Map, values: Values| {
            let (channels, srgb) = map.channels();
            let file = map.file_for(options.format);
            let bytes = match values {
                Values::Bytes(data) => crate::scene_file::encode_map_png(
                    meta,
                    channels,
                    options.sixteen(*map),
                    srgb,
                    data,
                )?,
                #[cfg(not(target_arch = "wasm32"))]
                Values::Floats(floats) => exr::encode(meta, map.stem(), channels, floats)
                    .map_err(|e| BakeError::Exr(file.clone(), e.to_string()))?,
            };
            Ok::<_, BakeError>((file, bytes))
        };
        let values: Vec<Values> = match &self.values {
            MapValues::Png(bytes) => bytes.iter().map(|b| Values::Bytes(b)).collect(),
            #[cfg(not(target_arch = "wasm32"))]
            MapValues::Exr { floats, .. } => floats.iter().map(|f| Values::Floats(f)).collect(),
        };
        let maps = self.maps.iter().zip(values);
        // The maps encoded side by side where there are threads: the GPU is done.
        #[cfg(not(target_arch = "wasm32"))]
        let encoded: Vec<_> = std::thread::scope(|scope| {
            let threads: Vec<_> = maps
                .map(|(map, values)| scope.spawn(move || encode(map, values)))
                .collect();
            threads
                .into_iter()
                .map(|t| t.join().expect("a map's encoding does not panic"))
                .collect()
        });
        #[cfg(target_arch = "wasm32")]
        let encoded: Vec<_> = maps.map(|(map, values)| encode(map, values)).collect();
        let mut files = encoded.into_iter().collect::<Result<Vec<_>, _>>()?;
        files.append(&mut self.gltf);
        Ok(Some(MapSet { files }))
    }

    /// Every map's values of `tile`.
    fn fill(&mut self, tile: &BakeTile) {
        match &mut self.values {
            MapValues::Png(pixels) => fill_png(&self.maps, &self.options, pixels, tile),
            #[cfg(not(target_arch = "wasm32"))]
            MapValues::Exr { look, floats } => {
                let texels = tile.moments();
                let side = self.options.size as usize;
                for (map, out) in self.maps.iter().zip(floats.iter_mut()) {
                    let (channels, _) = map.channels();
                    let out = &mut out[tile.first_row as usize * side * channels..];
                    for (t, px) in texels.iter().zip(out.chunks_exact_mut(channels)) {
                        px.copy_from_slice(&map.float_values(look, t)[..channels]);
                    }
                }
            }
        }
    }
}

/// Every PNG map's pixels of `tile`: the channels each file takes, as the GPU wrote them (an
/// 8-bit normal or height is its 16-bit value rounded to 8 bits), the maps side by side
/// on threads where there are threads.
fn fill_png(maps: &[Map], options: &BakeOptions, pixels: &mut [Vec<u8>], tile: &BakeTile) {
    let side = options.size as usize;
    let fill_map = move |map: &Map, out: &mut Vec<u8>| {
        let (channels, _) = map.channels();
        let sixteen = options.sixteen(*map);
        let stride = channels * if sixteen { 2 } else { 1 };
        let out = &mut out[tile.first_row as usize * side * stride..];
        for (c, source) in map.sources().iter().take(channels).enumerate() {
            let pixels = out.chunks_exact_mut(stride);
            match source.location() {
                ChannelBytes::Sixteen { target, at, flip } => {
                    for (px, t) in pixels.zip(tile.target(target).chunks_exact(4)) {
                        let v = u16::from_be_bytes([t[at], t[at + 1]]);
                        let v = if flip { u16::MAX - v } else { v };
                        if sixteen {
                            px[2 * c..2 * c + 2].copy_from_slice(&v.to_be_bytes());
                        } else {
                            px[c] = ((v as u32 * 255 + 32767) / 65535) as u8;
                        }
                    }
                }
                // Eight-bit channels go to eight-bit maps only.
                ChannelBytes::Eight { target, at } => {
                    for (px, t) in pixels.zip(tile.target(target).chunks_exact(4)) {
                        px[c] = t[at];
                    }
                }
                // The maps start as zeros.
                ChannelBytes::Zero => {}
            }
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    std::thread::scope(|scope| {
        for (map, out) in maps.iter().zip(pixels.iter_mut()) {
            scope.spawn(move || fill_map(map, out));
        }
    });
    #[cfg(target_arch = "wasm32")]
    for (map, out) in maps.iter().zip(pixels.iter_mut()) {
        fill_map(map, out);
    }
}

/// Bakes the maps of `scene` with `options` to the end (`progress(rows done, rows)` after
/// each tile), each encoded with the scene in it.
pub fn bake(
    renderer: &mut Renderer,
    shader: &CompiledShader,
    scene: &Scene,
    options: &BakeOptions,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<MapSet, BakeError> {
    let mut job = MapBake::start(renderer, shader, scene, options)?;
    loop {
        if let Some(set) = job.step(renderer, true)? {
            return Ok(set);
        }
        let (done, all) = job.progress();
        progress(done, all);
    }
}

impl MapSet {
    /// Writes the set into `dir` whole or not at all: into a folder beside it first, then
    /// each file moved into place. A failure before the moves (a disk that fills, say)
    /// leaves `dir` as it was, or absent where it was, and nothing of the set beside it.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn write(&self, dir: &std::path::Path) -> Result<(), BakeError> {
        use std::path::PathBuf;
        let io = |p: &std::path::Path| {
            let p: PathBuf = p.to_path_buf();
            move |e| BakeError::Io(p, e)
        };
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let staging = dir.with_file_name(format!(".{name}.punos-bake-{}", std::process::id()));
        let result = (|| {
            std::fs::create_dir_all(&staging).map_err(io(&staging))?;
            for (file, bytes) in &self.files {
                // Named as the file it would have become: the staging folder is ours.
                std::fs::write(staging.join(file), bytes).map_err(io(&dir.join(file)))?;
            }
            std::fs::create_dir_all(dir).map_err(io(dir))?;
            for (file, _) in &self.files {
                let path = dir.join(file);
                std::fs::rename(staging.join(file), &path).map_err(io(&path))?;
            }
            Ok(())
        })();
        let _ = std::fs::remove_dir_all(&staging);
        result
    }

    /// The set as one zip (what the web page downloads).
    pub fn zip(&self) -> Vec<u8> {
        use std::io::Write;
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        // PNGs are compressed already.
        let stored = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        for (file, bytes) in &self.files {
            zip.start_file(file.as_str(), stored)
                .expect("a zip in memory");
            zip.write_all(bytes).expect("a zip in memory");
        }
        zip.finish().expect("a zip in memory").into_inner()
    }
}
