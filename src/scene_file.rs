//! Scenes in files: presets as TOML, screenshots as PNG with the scene in their metadata.
//! Both go through `Scene`'s serde and `Scene::check`, so a file cannot bring in a value the
//! UI would refuse.

use crate::scene::{Light, OrbitCamera, Scene};
use crate::shader::{ParamLayout, ParamValue};
use serde::{Deserialize, Serialize};

/// The PNG iTXt keyword that holds the scene as JSON.
pub const PNG_KEY: &str = "punos:scene";

#[derive(Debug, thiserror::Error)]
pub enum SceneFileError {
    #[error("{0}")]
    Syntax(String),
    // Transparent: the message is the parameter error's own, not repeated as its source.
    #[error(transparent)]
    Invalid(#[from] crate::shader::ParamError),
    /// A preset key punos does not read: `key` with its section (`camera.fov2`), `known` the
    /// keys that section has.
    #[error("unknown key `{key}` ({section} has {known})")]
    UnknownKey {
        key: String,
        section: String,
        known: String,
    },
    #[error("the PNG carries no punos scene (no `{PNG_KEY}` text chunk)")]
    NoScene,
    #[error("PNG: {0}")]
    Png(String),
}

/// What a screenshot carries: the scene and the shader that drew it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShotMetadata {
    pub scene: Scene,
    /// SHA-256 of the shader source (`CompiledShader::hash`).
    pub shader_hash: String,
    pub width: u32,
    pub height: u32,
    /// What the picture was drawn with instead of what the scene asks, and why (`asked
    /// bandlimit, drawn prefilter: ...`); empty where the scene was drawn as it asks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub drawn: Vec<String>,
}

/// Reads the mesh file `scene` names (a path relative to `base`, the folder of the scene
/// file it came from), refusing a file whose hash is not the one the scene recorded, and
/// records its hash and full path in the scene. None: the scene draws a built-in mesh.
#[cfg(not(target_arch = "wasm32"))]
pub fn load_scene_mesh(
    scene: &mut Scene,
    base: &std::path::Path,
) -> Result<Option<crate::mesh::load::LoadedMesh>, crate::mesh::load::MeshError> {
    use crate::mesh::{load, MeshSource};
    let MeshSource::File(written) = &scene.mesh else {
        return Ok(None);
    };
    let path = base.join(written);
    let mesh = load::load_file(&path)?;
    if let Some(recorded) = &scene.mesh_hash {
        if *recorded != mesh.hash {
            return Err(load::MeshError {
                file: path.display().to_string(),
                message: format!(
                    "the mesh changed since the scene was saved (its hash was {}, it is {} now); \
                     restore the file, or name the mesh again to draw it as it is",
                    crate::shader::short_hash(recorded),
                    crate::shader::short_hash(&mesh.hash)
                ),
            });
        }
    }
    scene.mesh = MeshSource::File(std::fs::canonicalize(&path).unwrap_or(path));
    scene.mesh_hash = Some(mesh.hash.clone());
    Ok(Some(mesh))
}

/// Numbers as short as f32 allows (`0.78`, not `0.7799999713897705`): values are f32 on the
/// GPU, so nothing is lost, and preset files stay readable.
fn tidy(scene: &Scene) -> Scene {
    let short = |v: f64| -> f64 { (v as f32).to_string().parse().unwrap_or(v) };
    let mut out = scene.clone();
    for value in out.params.values_mut() {
        match value {
            ParamValue::Number(v) => *v = short(*v),
            ParamValue::Vector(vs) => vs.iter_mut().for_each(|v| *v = short(*v)),
            ParamValue::Bool(_) | ParamValue::Text(_) => {}
        }
    }
    out
}

/// The shipped weave a preset (TOML) or screenshot (PNG) names, read before its scene is
/// checked against a shader (the shader to check it against may be that weave's).
pub fn pattern_named(bytes: &[u8]) -> Result<Option<String>, SceneFileError> {
    #[derive(Deserialize)]
    struct Named {
        #[serde(default)]
        pattern: Option<String>,
    }
    #[derive(Deserialize)]
    struct Shot {
        scene: Named,
    }
    if bytes.starts_with(b"\x89PNG") {
        let json = png_text(bytes, PNG_KEY)?.ok_or(SceneFileError::NoScene)?;
        let shot: Shot =
            serde_json::from_str(&json).map_err(|e| SceneFileError::Syntax(e.to_string()))?;
        return Ok(shot.scene.pattern);
    }
    let text = std::str::from_utf8(bytes).map_err(|e| SceneFileError::Syntax(e.to_string()))?;
    let named: Named = toml::from_str(text).map_err(|e| SceneFileError::Syntax(e.to_string()))?;
    Ok(named.pattern)
}

/// A preset file's text. A preset reads back only with the shader's own names: give it the
/// scene [`Scene::known_to`] that shader.
pub fn to_toml(scene: &Scene) -> String {
    toml::to_string(&tidy(scene)).expect("a scene serialises to TOML")
}

/// Reads a preset and checks it against `layout`; the error says where and what. A preset is
/// written by hand, so a key or a parameter punos does not know is a typo, refused rather
/// than left out (a screenshot's scene is read as it was written, see [`scene_from_png`]).
pub fn from_toml(text: &str, layout: &ParamLayout) -> Result<Scene, SceneFileError> {
    let scene = read_preset(text)?;
    scene.check(layout)?;
    scene.check_names(layout)?;
    Ok(scene)
}

/// A preset's scene, its keys checked, its values not yet. Parsed twice, as a scene and as a
/// table, so that a syntax or type error keeps its line (a table turned into a scene has none).
fn read_preset(text: &str) -> Result<Scene, SceneFileError> {
    let syntax = |e: toml::de::Error| SceneFileError::Syntax(e.to_string());
    let scene: Scene = toml::from_str(text).map_err(syntax)?;
    refuse_unknown_keys(&toml::from_str(text).map_err(syntax)?)?;
    Ok(scene)
}

/// Reads a preset for the window, where the weave loaded may not be the one the preset was
/// made for: the parameters and effects `layout` lacks are left out, and returned by name;
/// everything else is checked as [`from_toml`] checks it.
pub fn from_toml_leaving_out(
    text: &str,
    layout: &ParamLayout,
) -> Result<(Scene, Vec<String>), SceneFileError> {
    let scene = read_preset(text)?;
    scene.check(layout)?;
    let known = scene.known_to(layout);
    let left_out = scene
        .params
        .keys()
        .filter(|n| !known.params.contains_key(*n))
        .chain(
            scene
                .effects
                .keys()
                .filter(|n| !known.effects.contains_key(*n)),
        )
        .cloned()
        .collect();
    Ok((known, left_out))
}

/// The keys a preset may have, each with the keys of its section (an empty table for
/// `[params]` and `[effects]`, whose keys are the shader's).
fn preset_keys() -> toml::Table {
    // Every field given (none skipped as unset), in full: a field added to `Scene` must be
    // added here.
    let every = Scene {
        mesh: crate::mesh::MeshKind::Plane.into(),
        mesh_hash: Some(String::new()),
        uv_size: Some(1.0),
        pattern: Some(String::new()),
        camera: OrbitCamera::default(),
        light: Light::default(),
        params: Default::default(),
        effects: Default::default(),
    };
    toml::Table::try_from(&every).expect("a scene serialises to TOML")
}

/// Refuses a key of `preset` at the top or in `[camera]` / `[light]` that a scene does not
/// have; `[params]` and `[effects]` are checked against the shader (`Scene::check_names`).
fn refuse_unknown_keys(preset: &toml::Table) -> Result<(), SceneFileError> {
    let unknown = |key: String, section: String, known: &toml::Table| {
        let known: Vec<&str> = known.keys().map(String::as_str).collect();
        Err(SceneFileError::UnknownKey {
            key,
            section,
            known: known.join(", "),
        })
    };
    let keys = preset_keys();
    for (key, value) in preset {
        let Some(shape) = keys.get(key) else {
            return unknown(key.clone(), "a preset".into(), &keys);
        };
        let (Some(section), Some(own)) = (value.as_table(), shape.as_table()) else {
            continue;
        };
        if own.is_empty() {
            continue;
        }
        if let Some(inner) = section.keys().find(|k| !own.contains_key(*k)) {
            return unknown(format!("{key}.{inner}"), format!("[{key}]"), own);
        }
    }
    Ok(())
}

/// Encodes `image` as PNG with `meta` in an iTXt chunk (before the pixels, so readers find
/// it without decoding them).
pub fn encode_png(
    image: &image::RgbaImage,
    meta: &ShotMetadata,
) -> Result<Vec<u8>, SceneFileError> {
    encode_png_with(image, meta, &[])
}

/// [`encode_png`] with more iTXt chunks, `(keyword, text)`.
pub fn encode_png_with(
    image: &image::RgbaImage,
    meta: &ShotMetadata,
    extra: &[(&str, String)],
) -> Result<Vec<u8>, SceneFileError> {
    let mut out = Vec::new();
    let mut png = PngFrames::new(&mut out, meta, None, extra)?;
    png.frame(image)?;
    png.finish()?;
    Ok(out)
}

/// `meta` as a picture carries it (under [`PNG_KEY`]).
pub fn metadata_json(meta: &ShotMetadata) -> String {
    serde_json::to_string(&ShotMetadata {
        scene: tidy(&meta.scene),
        ..meta.clone()
    })
    .expect("metadata serialises")
}

/// A PNG encoder of `color` and `depth` with `meta` (and `extra`) in iTXt chunks; `srgb`
/// marks the pixels as sRGB colour (a normal or height map is data, not colour).
fn encoder_with_meta<W: std::io::Write>(
    out: W,
    meta: &ShotMetadata,
    color: png::ColorType,
    depth: png::BitDepth,
    srgb: bool,
    extra: &[(&str, String)],
) -> Result<png::Encoder<'static, W>, SceneFileError> {
    let mut encoder = png::Encoder::new(out, meta.width, meta.height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    if srgb {
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    }
    encoder
        .add_itxt_chunk(PNG_KEY.into(), metadata_json(meta))
        .map_err(png_error)?;
    for (keyword, text) in extra {
        encoder
            .add_itxt_chunk(keyword.to_string(), text.clone())
            .map_err(png_error)?;
    }
    encoder
        .add_text_chunk(
            "Software".into(),
            format!("punos {}", env!("CARGO_PKG_VERSION")),
        )
        .map_err(png_error)?;
    Ok(encoder)
}

/// A material map as PNG (grey or RGB, 8 or 16 bits: 16-bit samples big-endian, as PNG
/// stores them) carrying `meta` like a screenshot, so `render --from` restores its scene.
pub fn encode_map_png(
    meta: &ShotMetadata,
    channels: usize,
    sixteen: bool,
    srgb: bool,
    data: &[u8],
) -> Result<Vec<u8>, SceneFileError> {
    let color = if channels == 1 {
        png::ColorType::Grayscale
    } else {
        png::ColorType::Rgb
    };
    let depth = if sixteen {
        png::BitDepth::Sixteen
    } else {
        png::BitDepth::Eight
    };
    let mut out = Vec::new();
    let mut encoder = encoder_with_meta(&mut out, meta, color, depth, srgb, &[])?;
    // Maps are large and read once: fast deflate, a few percent larger.
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().map_err(png_error)?;
    writer.write_image_data(data).map_err(png_error)?;
    writer.finish().map_err(png_error)?;
    Ok(out)
}

/// A PNG written frame by frame: one frame for a still, or an animated PNG (looping) that
/// never holds more than one frame in memory. It carries `meta` like a still.
pub struct PngFrames<W: std::io::Write> {
    writer: png::Writer<W>,
    size: (u32, u32),
}

fn png_error(e: png::EncodingError) -> SceneFileError {
    SceneFileError::Png(e.to_string())
}

impl<W: std::io::Write> PngFrames<W> {
    /// `animation`: the number of frames and how long each shows, in milliseconds.
    pub fn new(
        out: W,
        meta: &ShotMetadata,
        animation: Option<(u32, u16)>,
        extra: &[(&str, String)],
    ) -> Result<PngFrames<W>, SceneFileError> {
        let mut encoder = encoder_with_meta(
            out,
            meta,
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            true,
            extra,
        )?;
        if let Some((frames, ms)) = animation {
            encoder.set_animated(frames, 0).map_err(png_error)?;
            encoder.set_frame_delay(ms, 1000).map_err(png_error)?;
        }
        Ok(PngFrames {
            writer: encoder.write_header().map_err(png_error)?,
            size: (meta.width, meta.height),
        })
    }

    pub fn frame(&mut self, image: &image::RgbaImage) -> Result<(), SceneFileError> {
        if image.dimensions() != self.size {
            return Err(SceneFileError::Png(format!(
                "a {}x{} frame in a {}x{} picture",
                image.width(),
                image.height(),
                self.size.0,
                self.size.1
            )));
        }
        self.writer
            .write_image_data(image.as_raw())
            .map_err(png_error)
    }

    /// Ends the file; an animation must have had all its frames.
    pub fn finish(self) -> Result<(), SceneFileError> {
        self.writer.finish().map_err(png_error)
    }
}

/// The text of a PNG's iTXt or tEXt chunk `keyword`, if it has one.
pub fn png_text(bytes: &[u8], keyword: &str) -> Result<Option<String>, SceneFileError> {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let reader = decoder
        .read_info()
        .map_err(|e| SceneFileError::Png(e.to_string()))?;
    let info = reader.info();
    info.utf8_text
        .iter()
        .find(|c| c.keyword == keyword)
        .map(|c| c.get_text().map_err(|e| SceneFileError::Png(e.to_string())))
        .or_else(|| {
            info.uncompressed_latin1_text
                .iter()
                .find(|c| c.keyword == keyword)
                .map(|c| Ok(c.text.clone()))
        })
        .transpose()
}

/// The metadata of a punos PNG, unchecked (the caller checks the scene against the shader
/// it will draw with, see [`scene_from_png`]).
pub fn read_png_metadata(bytes: &[u8]) -> Result<ShotMetadata, SceneFileError> {
    let json = png_text(bytes, PNG_KEY)?.ok_or(SceneFileError::NoScene)?;
    serde_json::from_str(&json).map_err(|e| SceneFileError::Syntax(format!("{PNG_KEY}: {e}")))
}

/// The scene in a punos PNG, checked against `layout`.
pub fn scene_from_png(bytes: &[u8], layout: &ParamLayout) -> Result<ShotMetadata, SceneFileError> {
    let meta = read_png_metadata(bytes)?;
    meta.scene.check(layout)?;
    Ok(meta)
}

/// Presets shipped with punos, embedded so they are there in any build (the web one too).
pub const BUILTIN_PRESETS: [(&str, &str); 7] = [
    ("tatami", include_str!("../assets/presets/tatami.toml")),
    ("basket", include_str!("../assets/presets/basket.toml")),
    ("linen", include_str!("../assets/presets/linen.toml")),
    ("denim", include_str!("../assets/presets/denim.toml")),
    ("drill", include_str!("../assets/presets/drill.toml")),
    ("hopsack", include_str!("../assets/presets/hopsack.toml")),
    ("satin", include_str!("../assets/presets/satin.toml")),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::MeshKind;

    fn layout() -> ParamLayout {
        crate::shader::compile("weave.wgsl", crate::DEFAULT_SHADER)
            .unwrap()
            .layout
    }

    fn sample_scene(layout: &ParamLayout) -> Scene {
        let mut scene = Scene::new(MeshKind::Sphere);
        scene.camera.yaw = -33.5;
        scene.light.elevation = 12.0;
        for (name, value) in [
            ("so", ParamValue::Number(123.0)),
            ("r", ParamValue::Number(0.3)),
            ("warp_color", ParamValue::Vector(vec![0.1, 0.5, 0.9])),
        ] {
            scene.set_param(layout, name, &value).unwrap();
        }
        scene.set_text(layout, "normal_mode", "central").unwrap();
        scene.set_text(layout, "parallax", "on").unwrap();
        scene.set_text(layout, "aa_mode", "bandlimit").unwrap();
        scene
    }

    #[test]
    fn toml_round_trip() {
        let layout = layout();
        let scene = sample_scene(&layout);
        let text = to_toml(&scene);
        assert!(text.contains("warp_color = [0.1, 0.5, 0.9]"), "{text}");
        assert!(
            text.contains("[effects]") && text.contains("aa_mode = \"bandlimit\""),
            "{text}"
        );
        let back = from_toml(&text, &layout).unwrap();
        assert_eq!(layout.encode(&back.params), layout.encode(&scene.params));
        // A value an earlier shader had is left out of the preset, which would refuse it.
        let mut stale = scene.clone();
        stale.params.insert("gone".into(), ParamValue::Number(1.0));
        assert!(from_toml(&to_toml(&stale), &layout).is_err());
        let known = from_toml(&to_toml(&stale.known_to(&layout)), &layout).unwrap();
        assert!(!known.params.contains_key("gone"));
        assert_eq!(layout.encode(&known.params), layout.encode(&scene.params));
        assert_eq!(back.effects, scene.effects);
        assert_eq!(back.mesh, scene.mesh);
        assert_eq!(back.camera, scene.camera);
        assert_eq!(back.light, scene.light);
    }

    #[test]
    fn malformed_presets_are_refused_with_the_reason() {
        let layout = layout();
        let cases = [
            ("mesh = \"teapot\"\n", "neither a built-in mesh"),
            ("mesh = \"plane\"\nuv_size = -1.0\n", "uv_size"),
            ("mesh = \"plane\"\n[params]\nso = 0.0\n", "parameter `so`"),
            ("mesh = \"plane\"\n[params]\nso = nan\n", "parameter `so`"),
            ("mesh = \"plane\"\n[camera]\npitch = 95.0\n", "camera.pitch"),
            (
                "mesh = \"plane\"\n[params]\nphase_mode = \"x\"\n",
                "phase_mode",
            ),
            ("mesh = \"plane\"\n[params\n", "line 2"),
            (
                "mesh = \"plane\"\n[effects]\naa_mode = \"fxaa\"\n",
                "aa_mode",
            ),
            (
                "mesh = \"plane\"\n[effects]\nparallax = 3\n",
                "effect `parallax`: 3 is not true or false",
            ),
            // A value of the wrong type, said as the preset writes it.
            (
                "mesh = \"plane\"\n[params]\nso = \"big\"\n",
                "parameter `so`: \"big\" is not a number",
            ),
            (
                "mesh = \"plane\"\n[params]\nwarp_color = 0.5\n",
                "parameter `warp_color`: 0.5 is not a colour",
            ),
            (
                "mesh = \"plane\"\n[effects]\naa_mode = true\n",
                "effect `aa_mode`: true is not one of ",
            ),
        ];
        for (text, needle) in cases {
            let err = from_toml(text, &layout).unwrap_err().to_string();
            assert!(err.contains(needle), "{text:?}: {err}");
        }
    }

    #[test]
    fn the_window_leaves_out_what_its_weave_lacks_and_says_so() {
        let layout = layout();
        let text = "mesh = \"plane\"\n[params]\nso = 30.0\nnosuch = 1.0\n[effects]\ngone = true\n";
        assert!(from_toml(text, &layout).is_err());
        let (scene, left_out) = from_toml_leaving_out(text, &layout).unwrap();
        assert_eq!(left_out, vec!["nosuch".to_string(), "gone".to_string()]);
        assert_eq!(scene.params.get("so"), Some(&ParamValue::Number(30.0)));
        assert!(!scene.params.contains_key("nosuch") && scene.effects.is_empty());
        // A key that is no name of a shader is still refused, and a bad value.
        assert!(from_toml_leaving_out("mesh = \"plane\"\nfoo = 3\n", &layout).is_err());
        assert!(from_toml_leaving_out("mesh = \"plane\"\n[params]\nso = -1.0\n", &layout).is_err());
    }

    #[test]
    fn presets_refuse_keys_and_names_punos_does_not_know() {
        let layout = layout();
        let cases = [
            (
                "mesh = \"plane\"\nfoo = 3\n",
                "unknown key `foo` (a preset has camera, effects, light, mesh, mesh_hash, \
                 params, pattern, uv_size)",
            ),
            (
                "mesh = \"plane\"\n[camera]\nzoom = 2.0\n",
                "unknown key `camera.zoom` ([camera] has distance, fov, pitch, target, yaw)",
            ),
            (
                "mesh = \"plane\"\n[light]\ncolor = 1.0\n",
                "unknown key `light.color` ([light] has azimuth, elevation, intensity)",
            ),
            // As `--param nosuch=1` is refused.
            (
                "mesh = \"plane\"\n[params]\nnosuch = 1.0\n",
                "parameter `nosuch`: the shader has no such parameter",
            ),
            (
                "mesh = \"plane\"\n[effects]\nnosuch = true\n",
                "effect `nosuch`: the shader has no such effect",
            ),
            (
                "mesh = \"plane\"\n[params]\nparallax = true\n",
                "parameter `parallax`: it is an effect: it goes under [effects]",
            ),
            (
                "mesh = \"plane\"\n[effects]\nso = 40.0\n",
                "effect `so`: it is a parameter: it goes under [params]",
            ),
        ];
        for (text, needle) in cases {
            let err = from_toml(text, &layout).unwrap_err().to_string();
            assert_eq!(err, needle, "{text:?}");
        }
        // A weave without the seed's parameters refuses them too.
        let twill = crate::Pattern::named("twill_2_2").unwrap();
        let twill = crate::shader::compile(twill.path, twill.source)
            .unwrap()
            .layout;
        let err = from_toml("mesh = \"plane\"\n[params]\nso = 40.0\n", &twill).unwrap_err();
        assert!(err.to_string().contains("parameter `so`"), "{err}");
    }

    #[test]
    fn a_screenshot_keeps_values_of_an_earlier_shader() {
        // A shader may lose a parameter a screenshot has: its scene still loads.
        let layout = layout();
        let mut meta = ShotMetadata {
            scene: Scene::default(),
            shader_hash: "abc123".into(),
            width: 2,
            height: 2,
            drawn: Vec::new(),
        };
        meta.scene
            .params
            .insert("gone".into(), ParamValue::Number(1.0));
        meta.scene
            .effects
            .insert("gone_too".into(), ParamValue::Bool(true));
        let bytes = encode_png(&image::RgbaImage::new(2, 2), &meta).unwrap();
        let back = scene_from_png(&bytes, &layout).unwrap();
        assert_eq!(back.scene.params, meta.scene.params);
    }

    #[test]
    fn png_metadata_round_trip() {
        let layout = layout();
        let scene = sample_scene(&layout);
        let image = image::RgbaImage::from_fn(7, 5, |x, y| {
            image::Rgba([x as u8 * 30, y as u8 * 40, 9, 255])
        });
        let meta = ShotMetadata {
            scene: scene.clone(),
            shader_hash: "abc123".into(),
            width: 7,
            height: 5,
            drawn: Vec::new(),
        };
        let bytes = encode_png(&image, &meta).unwrap();
        // Ordinary readers still see the picture.
        let decoded = image::load_from_memory(&bytes).unwrap().to_rgba8();
        assert_eq!(decoded, image);
        let back = scene_from_png(&bytes, &layout).unwrap();
        assert_eq!(back.shader_hash, "abc123");
        assert_eq!((back.width, back.height), (7, 5));
        assert_eq!(
            layout.encode(&back.scene.params),
            layout.encode(&scene.params)
        );
        assert_eq!(back.scene.camera, scene.camera);
        assert_eq!(back.scene.effects, scene.effects);

        let mut plain = Vec::new();
        image
            .write_to(
                &mut std::io::Cursor::new(&mut plain),
                image::ImageFormat::Png,
            )
            .unwrap();
        assert!(matches!(
            scene_from_png(&plain, &layout),
            Err(SceneFileError::NoScene)
        ));
        assert!(matches!(
            scene_from_png(b"not a png", &layout),
            Err(SceneFileError::Png(_))
        ));
    }

    #[test]
    fn builtin_presets_are_valid() {
        let layout = layout();
        for (name, text) in BUILTIN_PRESETS {
            // Each against the weave it names.
            let layout = match pattern_named(text.as_bytes()).unwrap() {
                Some(p) => {
                    let pattern =
                        crate::Pattern::named(&p).unwrap_or_else(|| panic!("{name}: {p}"));
                    crate::shader::compile(pattern.path, pattern.source)
                        .unwrap()
                        .layout
                }
                None => layout.clone(),
            };
            from_toml(text, &layout).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}
