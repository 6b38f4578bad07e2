//! A corpus of broken shaders, derived from the shipped one: every variant goes the app's
//! way, to the GPU (wgpu sees each text while naga checks it) and through compilation (naga +
//! contract + reflection); it draws only when it compiles. Nothing
//! may panic; every error is located inside the file it names (the weave file or a library
//! module); a variant that fails leaves the last
//! good shader drawing, and the parameter layout always belongs to the shader that draws.

use crate::common;

use punos::mesh::MeshKind;
use punos::scene::Scene;
use punos::shader;
use rand::{Rng, SeedableRng};

/// Identifier-or-number tokens and single punctuation characters, with their byte ranges.
fn tokens(src: &str) -> Vec<(usize, usize)> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
        } else if c.is_ascii_alphanumeric() || c == b'_' || c == b'.' {
            let start = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_' || bytes[i] == b'.')
            {
                i += 1;
            }
            out.push((start, i));
        } else {
            out.push((i, i + 1));
            i += 1;
        }
    }
    out
}

fn splice(src: &str, range: (usize, usize), with: &str) -> String {
    format!("{}{}{}", &src[..range.0], with, &src[range.1..])
}

/// Deterministic broken (or merely changed) variants of `src`, each with what was done.
fn variants(src: &str, n_random: usize) -> Vec<(String, String)> {
    let toks = tokens(src);
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x9e37_79b9);
    let mut out = Vec::new();
    for _ in 0..n_random {
        let k = rng.random_range(0..toks.len());
        let t = toks[k];
        match rng.random_range(0..4) {
            0 => out.push((
                format!("delete token {k} `{}`", &src[t.0..t.1]),
                splice(src, t, ""),
            )),
            1 if k + 1 < toks.len() => {
                let u = toks[k + 1];
                let swapped = format!("{}{}{}", &src[u.0..u.1], &src[t.1..u.0], &src[t.0..t.1]);
                out.push((
                    format!("swap tokens {k},{}", k + 1),
                    splice(src, (t.0, u.1), &swapped),
                ));
            }
            2 => {
                let mut cut = rng.random_range(0..src.len());
                while !src.is_char_boundary(cut) {
                    cut -= 1;
                }
                out.push((format!("truncate at byte {cut}"), src[..cut].to_string()));
            }
            _ => {
                let dup = &src[t.0..t.1];
                out.push((
                    format!("duplicate token {k} `{dup}`"),
                    splice(src, t, &format!("{dup} {dup}")),
                ));
            }
        }
    }
    // Type changes at every occurrence of a few types, one occurrence at a time.
    for (from, to) in [
        ("f32", "u32"),
        ("vec3<f32>", "vec2<f32>"),
        ("vec4<f32>", "vec3<f32>"),
        ("u32", "i32"),
        ("mat3x3<f32>", "mat4x4<f32>"),
    ] {
        for (at, _) in src.match_indices(from).step_by(3) {
            out.push((
                format!("type {from} -> {to} at byte {at}"),
                splice(src, (at, at + from.len()), to),
            ));
        }
    }
    // The pattern interface broken: its functions renamed or retyped, its struct renamed.
    for (from, to) in [
        ("fn weave_pattern(", "fn weave_patern("),
        ("fn yarn_colour(", "fn yarn_color("),
        ("-> Yarn {", "-> vec3<f32> {"),
        ("t: vec2<f32>) -> Yarn", "t: vec3<f32>) -> Yarn"),
        ("struct Weave {", "struct Weaves {"),
        ("threads=2,2", "threads=2"),
        ("frequency_x=", "frequency="),
    ] {
        out.push((format!("`{from}` -> `{to}`"), src.replacen(from, to, 1)));
    }
    // The parameter struct changed: fields removed, retyped, duplicated, annotations broken.
    let params_block = src.find("struct Weave {").expect("Weave exists");
    let params_end = params_block + src[params_block..].find('}').unwrap();
    let fields: Vec<&str> = src[params_block..params_end]
        .lines()
        .filter(|l| l.trim_end().ends_with(',') && !l.trim().starts_with("//"))
        .collect();
    for f in &fields {
        out.push((
            format!("remove field `{}`", f.trim()),
            src.replacen(&format!("{f}\n"), "", 1),
        ));
        out.push((
            format!("bool field `{}`", f.trim()),
            src.replacen(f, &format!("{}: bool,", f.split(':').next().unwrap()), 1),
        ));
        out.push((
            format!("duplicate field `{}`", f.trim()),
            src.replacen(f, &format!("{f}\n{f}"), 1),
        ));
    }
    for (from, to) in [
        ("range=0..100", "range=100..0"),
        ("default=40", "default=lots"),
        ("color default=0.78", "color default=red"),
        ("log", "logarithmic"),
        ("label=\"Overall scale s_o\"", "label=\"Overall scale s_o"),
    ] {
        out.push((
            format!("annotation `{from}` -> `{to}`"),
            src.replacen(from, to, 1),
        ));
    }
    out.push(("empty file".into(), String::new()));
    out.push(("only a comment".into(), "// nothing here\n".into()));
    out.push((
        "binary garbage".into(),
        "\u{0}\u{1}\u{7f}fn \u{fffd}".into(),
    ));
    out
}

#[test]
fn five_hundred_mutants_never_crash_and_keep_the_last_good_shader() {
    let good = punos::DEFAULT_SHADER;
    let all = variants(good, 470);
    assert!(all.len() >= 500, "only {} variants", all.len());
    let mut renderer = common::renderer();
    let baseline = shader::compile("weave.wgsl", good).unwrap();
    renderer.set_shader(&baseline).unwrap();
    let scene = Scene::new(MeshKind::Sphere);
    let (mut broken, mut accepted) = (0, 0);
    for (what, src) in &all {
        let drawing_before = renderer.shader().unwrap().hash.clone();
        let build = renderer.start_build(&punos::shader::program_text(src));
        match shader::compile("weave.wgsl", src) {
            Err(diagnostics) => {
                broken += 1;
                assert!(!diagnostics.is_empty(), "{what}: no diagnostics");
                for d in &diagnostics {
                    // Each error lies in the file it names: the weave file or a library module.
                    let file = if d.file == "weave.wgsl" {
                        src.as_str()
                    } else {
                        shader::compose::LIBRARY
                            .iter()
                            .find(|(name, _)| *name == d.file)
                            .unwrap_or_else(|| panic!("{what}: no file {}", d.file))
                            .1
                    };
                    let lines = file.lines().count().max(1) as u32;
                    assert!(
                        d.line >= 1 && d.line <= lines + 1,
                        "{what}: line {} of {lines}: {d}",
                        d.line
                    );
                    let line_len = file.lines().nth(d.line as usize - 1).map_or(0, str::len) as u32;
                    assert!(
                        d.column >= 1 && d.column <= line_len + 1,
                        "{what}: column {} of {line_len}: {d}",
                        d.column
                    );
                    assert!(!d.message.is_empty(), "{what}");
                }
                // The failed edit changes nothing on the GPU side.
                assert_eq!(renderer.shader().unwrap().hash, drawing_before, "{what}");
            }
            Ok(compiled) => {
                accepted += 1;
                match renderer.finish_build(&compiled, build) {
                    Ok(_) => {
                        assert_eq!(renderer.shader().unwrap().layout, compiled.layout, "{what}")
                    }
                    Err(_) => assert_eq!(renderer.shader().unwrap().hash, drawing_before, "{what}"),
                }
            }
        }
        // Whatever happened, something valid draws, with the layout of the shader drawing.
        if accepted > 0 && (broken + accepted) % 50 == 0 {
            let img = renderer.render_image(&scene, 32, 24).unwrap();
            assert_eq!(img.width(), 32, "{what}");
        }
    }
    eprintln!(
        "{} variants: {broken} rejected with located errors, {accepted} compiled",
        all.len()
    );
    assert!(
        broken > all.len() * 3 / 4,
        "too few variants were broken: {broken}"
    );
    // Back to the good shader, which still draws a weave.
    renderer.set_shader(&baseline).unwrap();
    let img = renderer.render_image(&scene, 64, 48).unwrap();
    let centre = img.get_pixel(32, 24);
    assert!(centre.0[..3].iter().any(|&c| c > 60), "{centre:?}");
}
