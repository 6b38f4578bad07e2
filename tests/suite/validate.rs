//! `punos validate`: exit codes, `FILE:LINE:COL: message` in every format, for the weave file
//! and for the library beside it.

use super::common::{broken_shader, punos, temp, text};
use std::path::PathBuf;

#[test]
fn validate_accepts_the_shipped_shader() {
    let o = punos(&["validate"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = punos(&["validate", "shaders/weave.wgsl", "--format", "json"]);
    assert!(o.status.success() && o.stdout.is_empty(), "{}", text(&o));
}

#[test]
fn validate_reports_a_broken_shader_with_line_and_column() {
    let (path, line) = broken_shader();
    let file = path.to_str().unwrap();
    let o = punos(&["validate", file]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let first = out.lines().next().unwrap();
    let prefix = format!("{file}:{line}:");
    assert!(first.starts_with(&prefix), "{first}");
    let column: u32 = first[prefix.len()..]
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(column > 1, "{first}");
    assert!(out.contains("r - ;"), "annotated snippet missing:\n{out}");

    let o = punos(&["validate", file, "--format", "json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(v["file"], file);
    assert_eq!(v["line"], line as u64);
    assert_eq!(v["column"], column as u64);
    assert!(v["message"].as_str().unwrap().len() > 3);
}

/// A copy of the shipped weave file with the library beside it (`DIR/weave.wgsl`,
/// `DIR/lib/`), its `module` edited by `from` -> `to`.
fn weave_with_library_edit(dir: &str, module: &str, from: &str, to: &str) -> PathBuf {
    let dir = temp(dir);
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    let files = punos::shader::compose::library_edited(module, from, to).unwrap();
    for (file, name) in files.iter().zip(punos_files::LIBRARY_FILES) {
        std::fs::write(dir.join("lib").join(name), &file.text).unwrap();
    }
    let weave = dir.join("weave.wgsl");
    std::fs::write(&weave, punos::DEFAULT_SHADER).unwrap();
    weave
}

/// The CLI composes the weave file with the library beside it on disk: a broken line there
/// is reported at that file, in every format.
#[test]
fn validate_reads_the_library_beside_the_weave_file() {
    let marker = "// The pattern interface:";
    let weave = weave_with_library_edit("libbroken", "pattern.wgsl", marker, "let broken = ;\n");
    let lib = weave.parent().unwrap().join("lib/pattern.wgsl");
    let line = std::fs::read_to_string(&lib)
        .unwrap()
        .lines()
        .position(|l| l.contains("let broken"))
        .unwrap()
        + 1;
    let o = punos(&["validate", weave.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let prefix = format!("{}:{line}:", lib.display());
    assert!(text(&o).starts_with(&prefix), "{}", text(&o));
    for format in ["json", "github"] {
        let o = punos(&["validate", weave.to_str().unwrap(), "--format", format]);
        assert_eq!(o.status.code(), Some(1));
        let expected = match format {
            "json" => format!("\"file\":\"{}\"", lib.display()),
            _ => format!("file={},line={line}", lib.display()),
        };
        assert!(text(&o).contains(&expected), "{format}: {}", text(&o));
    }
    // A library as shipped beside it: valid.
    let weave = weave_with_library_edit("libgood", "pattern.wgsl", marker, marker);
    let o = punos(&["validate", weave.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn validate_reports_a_missing_file_and_a_missing_part_of_the_pattern_interface() {
    let o = punos(&["validate", "no/such.wgsl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).starts_with("no/such.wgsl:1:1: cannot read"),
        "{}",
        text(&o)
    );
    let path = temp("nopattern.wgsl");
    std::fs::write(
        &path,
        punos::DEFAULT_SHADER.replace("fn weave_pattern(", "fn my_pattern("),
    )
    .unwrap();
    let o = punos(&["validate", path.to_str().unwrap(), "--format", "json"]);
    assert_eq!(o.status.code(), Some(1));
    let error: serde_json::Value = serde_json::from_str(text(&o).lines().next().unwrap()).unwrap();
    assert_eq!(error["file"], path.to_str().unwrap(), "{}", text(&o));
    assert!(
        error["message"]
            .as_str()
            .unwrap()
            .contains("must declare `fn weave_pattern(t: vec2<f32>) -> Yarn"),
        "{}",
        text(&o)
    );
}

#[test]
fn validate_github_format_puts_errors_on_their_line() {
    // A file name with the characters properties must escape.
    let (broken, line) = broken_shader();
    let path = temp("odd, name: a%b.wgsl");
    std::fs::copy(&broken, &path).unwrap();
    let file = path.to_str().unwrap();
    let o = punos(&["validate", file, "--format", "github"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.is_empty());
    for l in stdout.lines() {
        let a = punos::github::parse(l).unwrap_or_else(|e| panic!("{l}: {e}"));
        assert_eq!(a.name, "error");
        assert_eq!(a.property("file"), Some(file), "{l}");
        assert_eq!(a.property("line"), Some(line.to_string().as_str()), "{l}");
        let col: u32 = a.property("col").unwrap().parse().unwrap();
        assert!(col > 1, "{l}");
        assert!(a.message.len() > 3, "{l}");
    }
    let o = punos(&["validate", "--format", "github"]);
    assert!(o.status.success() && o.stdout.is_empty(), "{}", text(&o));
}
