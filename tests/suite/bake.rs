//! Material maps: the GPU bake against an f64 brute force of the seed's own formula over
//! each texel, every map tiling for every shipped weave, the CLI's refusals leaving nothing
//! behind, and a map restoring its scene.

use super::common::{punos, renderer, temp, text};
use punos::bake::{self, maps};
use punos::gpu::bake::BakeTexel;
use punos::scene::Scene;
use punos::shader;
use punos::weave::{weave_sample, WeaveParams};

/// The texels of `scene` baked with `pattern`'s weave file.
fn texels(source: &str, scene: &Scene, side: u32, repeats: u32) -> Vec<BakeTexel> {
    let shader = shader::compile("weave.wgsl", source).unwrap();
    let mut r = renderer();
    r.set_shader(&shader).unwrap();
    bake::bake_texels(&mut r, scene, side, repeats).unwrap()
}

/// The bake averages the pattern over each texel: held to an f64 midpoint rule of 32 x 32
/// points per texel of the seed's formula (`weave::weave_sample`, written apart from the
/// shader), row 0 the map's top, at both ends of the roundness.
#[test]
fn each_texel_is_the_average_of_the_seed_over_its_footprint() {
    for r_value in [0.0, 1.0, 100.0] {
        let shader = shader::compile("weave.wgsl", punos::DEFAULT_SHADER).unwrap();
        let mut scene = Scene::default();
        scene
            .set_text(&shader.layout, "r", &r_value.to_string())
            .unwrap();
        // Three repeats over 64 texels: jump lines cross texels (at 21.3 texels a repeat).
        let (side, repeats) = (64u32, 3u32);
        let baked = texels(punos::DEFAULT_SHADER, &scene, side, repeats);
        let p = WeaveParams::of(&scene.params, &shader.layout);
        let k = [
            p.da_dx() / std::f64::consts::TAU,
            p.de_dy() / std::f64::consts::TAU,
        ];
        let per_texel = repeats as f64 / side as f64;
        let (mut worst_h, mut worst_g) = (0.0f64, 0.0f64);
        let mut mean_h = 0.0;
        for j in 0..side as usize {
            for i in 0..side as usize {
                let n = 32;
                let mut sum = [0.0; 3];
                for b in 0..n {
                    for a in 0..n {
                        let tx = (i as f64 + (a as f64 + 0.5) / n as f64) * per_texel;
                        let ty =
                            repeats as f64 - (j as f64 + (b as f64 + 0.5) / n as f64) * per_texel;
                        let s = weave_sample(tx / k[0], ty / k[1], &p);
                        for c in 0..3 {
                            sum[c] += s[c] / (n * n) as f64;
                        }
                    }
                }
                let t = &baked[j * side as usize + i];
                worst_h = worst_h.max((t.height as f64 - sum[0]).abs());
                let scale = k[0].max(k[1]) * std::f64::consts::TAU;
                worst_g = worst_g.max((t.gradient[0] as f64 - sum[1]).abs() / scale);
                worst_g = worst_g.max((t.gradient[1] as f64 - sum[2]).abs() / scale);
                mean_h += (t.height as f64 - sum[0]).abs() / (side * side) as f64;
            }
        }
        eprintln!("r {r_value}: height worst {worst_h:.2e} mean {mean_h:.2e}, gradient worst {worst_g:.2e} of 2 pi k");
        // A texel on a jump line: 34 lattice points against 1,024 grid points split it
        // differently, by up to a few percent of the jump; elsewhere they agree closely.
        assert!(worst_h < 0.03, "r {r_value}: height off by {worst_h}");
        assert!(
            mean_h < 1e-3,
            "r {r_value}: height off by {mean_h} on average"
        );
        assert!(worst_g < 0.05, "r {r_value}: gradient off by {worst_g}");
    }
}

/// The maps of `scene` as `punos bake` writes them (`options`' depth and convention, one
/// repeat a side unless `repeats`), each decoded to channels in [0, 1], row-major.
fn exported(
    shader: &shader::CompiledShader,
    scene: &Scene,
    options: &bake::BakeOptions,
) -> Vec<(maps::Map, Vec<[f32; 3]>)> {
    let mut r = renderer();
    r.set_shader(shader).unwrap();
    let set = bake::bake(&mut r, shader, scene, options, &mut |_, _| {}).unwrap();
    options
        .maps()
        .into_iter()
        .map(|map| {
            let (_, bytes) = set.files.iter().find(|(f, _)| f == map.file()).unwrap();
            let image = image::load_from_memory(bytes).unwrap().into_rgb32f();
            let sixteen =
                options.depth == 16 && matches!(map, maps::Map::Normal(_) | maps::Map::Height);
            assert_eq!(image.width(), options.size, "{}", map.file());
            let bits = if sixteen { 65535.0 } else { 255.0 };
            // Decoded to the steps the file holds (image's f32 is the step over its maximum).
            let step = |v: f32| (v * bits).round() / bits;
            let values = image.pixels().map(|p| p.0.map(step)).collect();
            (map, values)
        })
        .collect()
}

/// Every map tiles, for every shipped weave: a map of two repeats is the same one repeat
/// later (so whole repeats, hence the last column runs on into the first), and the step from
/// the last column (row) to the first is no larger than the largest step inside the map.
/// The maps are the files `punos bake` writes.
#[test]
fn every_map_of_every_shipped_weave_tiles() {
    for pattern in punos::PATTERNS {
        let shader = shader::compile(pattern.path, pattern.source).unwrap();
        let mut scene = Scene::default();
        // The threads' tints repeat with the map, not with the weave's repeat.
        scene
            .set_text(&shader.layout, "thread_colors", "off")
            .unwrap();
        let side = 256usize;
        let options = bake::BakeOptions {
            size: side as u32,
            repeats: 2,
            gltf: false,
            ..Default::default()
        };
        for (map, values) in exported(&shader, &scene, &options) {
            let v = |i: usize, j: usize| values[(j % side) * side + i % side];
            let diff =
                |a: [f32; 3], b: [f32; 3]| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max);
            let half = side / 2;
            // A value on a rounding boundary of the file's steps may round either way.
            let sixteen = matches!(map, maps::Map::Normal(_) | maps::Map::Height);
            let same = 2e-3 + if sixteen { 1.0 / 65535.0 } else { 1.0 / 255.0 };
            let (mut periodic, mut off) = (0.0f32, 0usize);
            let (mut inside, mut across) = (0.0f32, 0.0f32);
            for j in 0..side {
                for i in 0..side {
                    let d = diff(v(i, j), v(i + half, j)).max(diff(v(i, j), v(i, j + half)));
                    periodic = periodic.max(d);
                    if d > same {
                        off += 1;
                    }
                    let step = diff(v(i, j), v(i + 1, j)).max(diff(v(i, j), v(i, j + 1)));
                    if i + 1 < side && j + 1 < side {
                        inside = inside.max(step);
                    } else {
                        across = across.max(step);
                    }
                }
            }
            let name = format!("{} {}", pattern.name, map.file());
            // Exact but at a crease of a draft (where the warp and the weft are equally high
            // and the slope switches), where the f32 rounding of the phase one repeat on can
            // put one of a texel's points on the other side: a few texels, by a share of it.
            assert!(
                off * 500 < side * side && periodic < 0.05,
                "{name}: one repeat later {off} texels differ, by up to {periodic}"
            );
            assert!(
                across <= inside + same,
                "{name}: across the edge {across}, inside {inside}"
            );
        }
    }
}

/// `--format exr`: every map as 32-bit floats, the moments turned by the host's twin (the
/// base colour linear, the height in world units: bump strength times the pattern's height),
/// R, G, B channels or Y for one, and the scene in the `punos:scene` attribute.
#[test]
fn exr_maps_hold_the_texels_as_floats_with_the_scene() {
    use exr::prelude::*;
    let shader = shader::compile("weave.wgsl", punos::DEFAULT_SHADER).unwrap();
    let mut scene = Scene::default();
    scene.set_text(&shader.layout, "bump", "2.5").unwrap();
    let side = 256u32;
    let moments = texels(punos::DEFAULT_SHADER, &scene, side, 1);
    let look = bake::look(&shader, &scene);
    let options = bake::BakeOptions {
        size: side,
        gltf: false,
        format: bake::MapFormat::Exr,
        ..Default::default()
    };
    let mut r = renderer();
    r.set_shader(&shader).unwrap();
    let set = bake::bake(&mut r, &shader, &scene, &options, &mut |_, _| {}).unwrap();
    drop(r);
    assert_eq!(set.files.len(), options.maps().len());
    for map in options.maps() {
        let name = map.file_for(bake::MapFormat::Exr);
        let (_, bytes) = set.files.iter().find(|(f, _)| *f == name).unwrap();
        let image = super::common::read_exr(bytes);
        let layer = &image.layer_data;
        assert_eq!(layer.size, Vec2(side as usize, side as usize), "{name}");
        let (channels, _) = map.channels();
        let names: Vec<String> = layer
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        let expected: &[&str] = if channels == 1 {
            &["Y"]
        } else {
            &["B", "G", "R"]
        };
        assert_eq!(names, expected, "{name}");
        // Sorted B, G, R: channel c of the map is list entry channels - 1 - c.
        let mut worst = 0.0f32;
        for c in 0..channels {
            let samples: Vec<f32> = layer.channel_data.list[channels - 1 - c]
                .sample_data
                .values_as_f32()
                .collect();
            for (t, v) in moments.iter().zip(&samples) {
                worst = worst.max((map.float_values(&look, t)[c] - v).abs());
            }
        }
        assert!(worst == 0.0, "{name}: off by {worst}");
        let meta = match layer.attributes.other.get(&Text::from("punos:scene")) {
            Some(AttributeValue::Text(t)) => t.to_string(),
            other => panic!("{name}: no scene ({other:?})"),
        };
        let meta: punos::scene_file::ShotMetadata = serde_json::from_str(&meta).unwrap();
        assert_eq!(meta.shader_hash, shader.hash, "{name}");
        assert_eq!(meta.scene.params, scene.params, "{name}");
    }
    // The height in world units: 2.5 times the pattern's [0, 1].
    let highest = moments.iter().map(|t| t.height).fold(0.0f32, f32::max);
    let height = bake::maps::Map::Height.float_values(&look, &moments[0])[0];
    assert!((height - 2.5 * moments[0].height).abs() < 1e-6 && highest > 0.9);
}

/// The maps the GPU writes in one pass (`bake_maps`) are its texels' moments turned into
/// maps by the host's twin (`bake::maps`, which the textured path's mip levels use): within
/// one step of each channel, for every map of every shipped weave, 8 and 16 bits, both
/// normal conventions.
#[test]
fn the_maps_written_are_the_moments_as_the_host_turns_them() {
    for pattern in punos::PATTERNS {
        let shader = shader::compile(pattern.path, pattern.source).unwrap();
        let scene = Scene::default();
        let side = 256u32;
        let moments = texels(pattern.source, &scene, side, 1);
        let look = bake::look(&shader, &scene);
        for (depth, normal) in [
            (16, maps::NormalConvention::Gl),
            (8, maps::NormalConvention::Dx),
        ] {
            let options = bake::BakeOptions {
                size: side,
                depth,
                normal,
                gltf: false,
                ..Default::default()
            };
            for (map, values) in exported(&shader, &scene, &options) {
                let sixteen =
                    depth == 16 && matches!(map, maps::Map::Normal(_) | maps::Map::Height);
                let step = if sixteen { 1.0 / 65535.0 } else { 1.0 / 255.0 };
                let (channels, _) = map.channels();
                let mut worst = 0.0f32;
                for (t, v) in moments.iter().zip(&values) {
                    let twin = map.values(&look, t);
                    for c in 0..channels {
                        worst = worst.max((twin[c].clamp(0.0, 1.0) - v[c]).abs());
                    }
                }
                let name = format!("{} {} at {depth} bits", pattern.name, map.file());
                assert!(
                    worst <= step * 1.01,
                    "{name}: off by {} steps",
                    worst / step
                );
            }
        }
    }
}

#[test]
fn the_cli_bakes_a_set_that_restores_its_scene_and_refuses_bad_input_leaving_nothing() {
    let out = temp("bake-good");
    let _ = std::fs::remove_dir_all(&out);
    let o = punos(&[
        "bake",
        "--out",
        out.to_str().unwrap(),
        "--size",
        "256",
        "--gltf",
        "--param",
        "r=0.5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(1 repeat a side)"), "{}", text(&o));
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "basecolor.png",
            "geometry.bin",
            "height.png",
            "material.gltf",
            "normal_gl.png",
            "occlusion.png",
            "orm.png",
            "roughness.png",
        ]
    );
    // 16-bit height by default, the scene inside every map.
    let height = image::open(out.join("height.png")).unwrap();
    assert_eq!(height.color(), image::ColorType::L16);
    assert_eq!((height.width(), height.height()), (256, 256));
    let shot = temp("from-map.png");
    let o = punos(&[
        "render",
        "--from",
        out.join("normal_gl.png").to_str().unwrap(),
        "--out",
        shot.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let meta = punos::scene_file::read_png_metadata(&std::fs::read(&shot).unwrap()).unwrap();
    let shader = shader::compile("weave.wgsl", punos::DEFAULT_SHADER).unwrap();
    assert_eq!(shader.layout.float(&meta.scene.params, "r"), Some(0.5));

    let blocker = temp("bake-blocker");
    std::fs::write(&blocker, "a file where the folder would go").unwrap();
    let broken = temp("broken-bake.wgsl");
    std::fs::write(
        &broken,
        punos::DEFAULT_SHADER.replace("let r = params.weave.r;", "let r = ;"),
    )
    .unwrap();
    let no_repeat = temp("no-repeat.wgsl");
    std::fs::write(
        &no_repeat,
        punos::DEFAULT_SHADER.replace("// @pattern ", "// pattern "),
    )
    .unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["--size", "0"], "--size 0: a map is 256..8192"),
        (&["--format", "exr", "--gltf"], "--gltf needs --format png"),
        (
            &["--format", "exr", "--depth", "8"],
            "EXR maps hold 32-bit floats",
        ),
        (&["--size", "100000"], "--size 100000"),
        (&["--repeats", "0"], "--repeats 0"),
        (&["--depth", "12"], "--depth 12"),
        (&["--shader", broken.to_str().unwrap()], "broken-bake.wgsl:"),
        (&["--shader", no_repeat.to_str().unwrap()], "@pattern"),
        (&["--into", blocker.to_str().unwrap()], "bake-blocker"),
    ];
    for (args, expected) in cases {
        let target = temp("bake-refused");
        let _ = std::fs::remove_dir_all(&target);
        // `--into DIR`: this case's own folder instead.
        let out = match args {
            ["--into", dir] => dir,
            _ => target.to_str().unwrap(),
        };
        let args: &[&str] = if args[0] == "--into" { &[] } else { args };
        let mut all = vec!["bake", "--out", out];
        if !args.contains(&"--size") {
            all.extend(["--size", "256"]);
        }
        all.extend_from_slice(args);
        let o = punos(&all);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(text(&o).contains(expected), "{args:?}: {}", text(&o));
        assert!(!target.exists(), "{args:?} left {}", target.display());
    }
    // Nothing of a refused bake beside the folders either.
    let parent = out.parent().unwrap();
    let staging: Vec<_> = std::fs::read_dir(parent)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("punos-bake"))
        .collect();
    assert!(staging.is_empty(), "{staging:?}");
}

/// A disk that fills while the set is written: a real one (a 256 KiB tmpfs in a mount
/// namespace of the test's own), or where user namespaces are not allowed, a file-size limit
/// (`ulimit -f`) that fails a write partway the same way. The bake names the file and the
/// reason, the set that was there is untouched, and nothing else is left beside it.
#[test]
fn a_disk_that_fills_leaves_the_set_that_was_there() {
    let root = temp("bake-full");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let namespaces = std::process::Command::new("unshare")
        .args(["-rm", "true"])
        .status()
        .is_ok_and(|s| s.success());
    let mode = if namespaces { "tmpfs" } else { "ulimit" };
    // The mount lives as long as the script: it looks at what is left itself.
    let script = r#"
        set -u
        if [ "$3" = tmpfs ]; then mount -t tmpfs -o size=256k tmpfs "$1" || exit 9; fi
        mkdir -p "$1/maps" && printf 'the old set' > "$1/maps/basecolor.png"
        trap '' XFSZ
        if [ "$3" = ulimit ]; then ulimit -f 256; fi
        "$2" bake --out "$1/maps" --size 512
        echo "exit status $?"
        echo "left: $(ls -A "$1") / $(ls -A "$1/maps") / $(cat "$1/maps/basecolor.png")"
    "#;
    let (program, before): (&str, &[&str]) = if namespaces {
        ("unshare", &["-rm", "sh"])
    } else {
        ("sh", &[])
    };
    let o = std::process::Command::new(program)
        .args(before)
        .args(["-c", script])
        .args([
            "sh",
            root.to_str().unwrap(),
            env!("CARGO_BIN_EXE_punos"),
            mode,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let out = text(&o);
    eprintln!("{mode}: {out}");
    let reason = match mode {
        "tmpfs" => "No space left on device",
        _ => "File too large",
    };
    let failed = out
        .lines()
        .find(|l| l.contains(reason))
        .unwrap_or_else(|| panic!("no `{reason}` in: {out}"));
    assert!(
        failed.contains("maps/") && failed.contains(".png"),
        "{failed}"
    );
    assert!(!out.contains("exit status 0"), "{out}");
    assert!(
        out.contains("left: maps / basecolor.png / the old set"),
        "{out}"
    );
}

/// The rows of a picture of the sphere within `degrees` of its equator (seen from the side:
/// the band around the middle of the sphere's silhouette).
fn equator_band(picture: &image::RgbaImage, degrees: f64) -> (u32, u32) {
    let background = picture.get_pixel(0, 0).0;
    let rows: Vec<u32> = (0..picture.height())
        .filter(|&y| (0..picture.width()).any(|x| picture.get_pixel(x, y).0 != background))
        .collect();
    let (top, bottom) = (rows[0] as f64, *rows.last().unwrap() as f64);
    let (centre, radius) = ((top + bottom) / 2.0, (bottom - top) / 2.0);
    let half = radius * degrees.to_radians().sin();
    ((centre - half).round() as u32, (2.0 * half).round() as u32)
}

/// The maps drawn back through an ordinary normal-mapped material (`fs_textured`: unit
/// tangents from the mesh, trilinear mips built from each level's moments, 4 x 4 taps a
/// pixel) against punos's own procedural picture of the same scene (4 x 4 supersampled; 16 x
/// 16 gives figures within 0.01), for every shipped weave, on the plane, the cylinder and the
/// sphere (within 30 degrees of its equator, where an engine's unit tangents and punos's
/// metric agree), with both normal conventions (the DirectX map read with its green flipped
/// back): SSIM >= 0.97 and RMSE <= 0.02 everywhere (measured 0.990-0.999 and 0.006-0.016).
#[test]
fn the_maps_drawn_back_look_like_the_weave() {
    use punos::mesh::MeshKind;
    let (width, height) = (320u32, 240u32);
    let mut worst = (1.0f64, 0.0f64, String::new());
    let mut lines = Vec::new();
    for pattern in punos::PATTERNS {
        let shader = shader::compile(pattern.path, pattern.source).unwrap();
        let mut r = renderer();
        r.set_shader(&shader).unwrap();
        for mesh in [MeshKind::Plane, MeshKind::Cylinder, MeshKind::Sphere] {
            let mut scene = Scene::new(mesh);
            scene
                .set_text(&shader.layout, "aa_mode", "supersample")
                .unwrap();
            // A random tint per thread does not repeat, so no tiling map holds it: the map
            // repeats its own repeats' tints.
            scene
                .set_text(&shader.layout, "thread_variation", "0")
                .unwrap();
            let look = bake::look(&shader, &scene);
            let (side, repeats) = (256, 1);
            let texels = bake::bake_texels(&mut r, &scene, side, repeats).unwrap();
            let procedural = r.render_image(&scene, width, height).unwrap();
            for convention in [maps::NormalConvention::Gl, maps::NormalConvention::Dx] {
                let images = bake::map_images(texels.clone(), side, repeats, &look, convention);
                r.set_material_maps(Some(&images));
                let textured = r.render_image(&scene, width, height);
                r.set_material_maps(None);
                let textured = textured.unwrap();
                let (a, b) = match mesh {
                    MeshKind::Sphere => {
                        let (y0, rows) = equator_band(&procedural, 30.0);
                        (
                            image::imageops::crop_imm(&procedural, 0, y0, width, rows).to_image(),
                            image::imageops::crop_imm(&textured, 0, y0, width, rows).to_image(),
                        )
                    }
                    _ => (procedural.clone(), textured),
                };
                let ssim = punos::measure::compare::ssim(&a, &b).unwrap();
                let rmse = punos::measure::compare::rmse(&a, &b).unwrap();
                let name = format!("{} {} {convention:?}", pattern.name, mesh.name());
                lines.push(format!("{name:<28} SSIM {ssim:.4} RMSE {rmse:.4}"));
                if ssim < worst.0 {
                    worst = (ssim, rmse, name.clone());
                }
                if pattern.name == "plain" && convention == maps::NormalConvention::Gl {
                    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
                    procedural
                        .save(dir.join(format!("procedural-{}.png", mesh.name())))
                        .unwrap();
                    b.save(dir.join(format!("textured-{}.png", mesh.name())))
                        .unwrap();
                }
            }
        }
    }
    eprintln!("{}", lines.join("\n"));
    eprintln!("worst SSIM: {worst:?}");
    for line in &lines {
        let ssim: f64 = line.split("SSIM ").nth(1).unwrap()[..6].parse().unwrap();
        let rmse: f64 = line.split("RMSE ").nth(1).unwrap().parse().unwrap();
        assert!(ssim >= 0.97 && rmse <= 0.02, "{line}");
    }
}

/// An edited weave bakes as it draws: with the warp's shift dropped from the weave file, each
/// texel is the average of the edited formula, (sin a + r |sin e| + 1) / (2 + r) in f64 here,
/// and far from the seed's bake.
#[test]
fn an_edited_pattern_bakes_as_edited() {
    use std::f64::consts::TAU;
    let edited =
        punos::DEFAULT_SHADER.replace("sincos_cycles(t.x + warp_shift(e.x))", "sincos_cycles(t.x)");
    assert_ne!(edited, punos::DEFAULT_SHADER, "the edit's marker moved");
    let scene = Scene::default();
    let (side, repeats) = (48u32, 2u32);
    let baked = texels(&edited, &scene, side, repeats);
    let seed = texels(punos::DEFAULT_SHADER, &scene, side, repeats);
    let r = 1.0;
    let (mut worst, mut moved) = (0.0f64, 0.0f64);
    for j in 0..side as usize {
        for i in 0..side as usize {
            let n = 16;
            let mut sum = 0.0;
            for b in 0..n {
                for a in 0..n {
                    let per = repeats as f64 / side as f64;
                    let tx = (i as f64 + (a as f64 + 0.5) / n as f64) * per;
                    let ty = repeats as f64 - (j as f64 + (b as f64 + 0.5) / n as f64) * per;
                    sum += ((TAU * tx).sin() + r * (TAU * ty).sin().abs() + 1.0) / (2.0 + r);
                }
            }
            let k = j * side as usize + i;
            worst = worst.max((baked[k].height as f64 - sum / (n * n) as f64).abs());
            moved = moved.max((baked[k].height - seed[k].height).abs() as f64);
        }
    }
    assert!(
        worst < 2e-3,
        "the edited bake is off its formula by {worst}"
    );
    assert!(moved > 0.3, "the edit moved the bake by only {moved}");
}
