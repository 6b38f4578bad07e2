//! The command-line contracts scripts rely on: exit codes, `FILE:LINE:COL: message`, JSON.

use std::path::PathBuf;
use std::process::{Command, Output};

fn punos(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_punos"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("punos runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("punos-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The shipped shader with one line broken; returns its path and the broken line number.
fn broken_shader() -> (PathBuf, usize) {
    let src = punos::DEFAULT_SHADER.replacen("let x_lo = x - x_hi;", "let x_lo = x - ;", 1);
    let line = src.lines().position(|l| l.contains("x - ;")).unwrap() + 1;
    let path = temp("broken.wgsl");
    std::fs::write(&path, src).unwrap();
    (path, line)
}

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
    assert!(out.contains("x - ;"), "annotated snippet missing:\n{out}");

    let o = punos(&["validate", file, "--format", "json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(v["file"], file);
    assert_eq!(v["line"], line as u64);
    assert_eq!(v["column"], column as u64);
    assert!(v["message"].as_str().unwrap().len() > 3);
}

#[test]
fn validate_reports_a_missing_file_and_a_missing_entry_point() {
    let o = punos(&["validate", "no/such.wgsl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).starts_with("no/such.wgsl:1:1: cannot read"),
        "{}",
        text(&o)
    );
    let path = temp("noprobe.wgsl");
    std::fs::write(
        &path,
        punos::DEFAULT_SHADER.replace("fn probe(", "fn probe_gone("),
    )
    .unwrap();
    let o = punos(&["validate", path.to_str().unwrap(), "--format", "json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("missing entry point `probe`"),
        "{}",
        text(&o)
    );
}

#[test]
fn render_writes_a_png_and_names_the_adapter() {
    let out = temp("sphere.png");
    let o = punos(&[
        "render",
        "--mesh",
        "sphere",
        "--out",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("adapter: "), "{}", text(&o));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
}

#[test]
fn a_successful_render_without_a_session_prints_no_error() {
    // Over ssh or in a container XDG_RUNTIME_DIR is often unset; libwayland (probed by the
    // GL backend) then printed an error line on every successful run.
    let out = temp("no-session.png");
    let o = Command::new(env!("CARGO_BIN_EXE_punos"))
        .args([
            "render", "--mesh", "plane", "--width", "32", "--height", "24", "--out",
        ])
        .arg(&out)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .expect("punos runs");
    assert!(o.status.success(), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !stderr.to_lowercase().contains("error"),
        "a successful run said: {stderr}"
    );
}

#[test]
fn bad_scales_are_refused_naming_the_parameter() {
    let out = temp("bad.png");
    for (flag, value) in [
        ("--so", "0"),
        ("--sa", "-1"),
        ("--se", "nan"),
        ("--so", "inf"),
        ("--r", "-0.5"),
        ("--so", "abc"),
    ] {
        let o = punos(&["render", "--out", out.to_str().unwrap(), flag, value]);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}: {}", text(&o));
        let name = flag.trim_start_matches("--");
        assert!(
            text(&o).contains(&format!("parameter `{name}`")),
            "{flag} {value}: {}",
            text(&o)
        );
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
    }
    let o = punos(&[
        "render",
        "--out",
        out.to_str().unwrap(),
        "--param",
        "normal_mode=bogus",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("not one of analytic, paper, central, screen"),
        "{}",
        text(&o)
    );
}

#[test]
fn probe_round_trips_a_csv_against_the_twin() {
    let input = temp("points.csv");
    std::fs::write(&input, "x,y\n0.1,0.2\n-3.5,12.25\n1000,0.7\n").unwrap();
    let out = temp("values.csv");
    let o = punos(&[
        "probe",
        "--points",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--so",
        "40",
        "--sa",
        "1",
        "--se",
        "1",
        "--r",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let mut reader = csv::Reader::from_path(&out).unwrap();
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        ["x", "y", "height", "dhdx", "dhdy"]
    );
    let p = punos::weave::WeaveParams {
        so: 40.0,
        sa: 1.0,
        se: 1.0,
        r: 1.0,
    };
    let rows: Vec<Vec<f64>> = reader
        .records()
        .map(|r| r.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for row in rows {
        let want = punos::weave::weave_sample(row[0], row[1], &p);
        assert!((row[2] - want[0]).abs() < 1e-4, "{row:?} {want:?}");
        assert!(
            (row[3] - want[1]).abs() < 1e-3 * 40.0 / 3.0,
            "{row:?} {want:?}"
        );
    }
}

#[test]
fn probe_names_the_line_of_bad_input() {
    let out = temp("never.csv");
    for (body, needle) in [
        ("x,y\n1,2\n3,oops\n", ":3: y `oops` is not a number"),
        ("x,y\n1,2\nnan,1\n", ":3: x `nan` is not a finite f32"),
        ("x,y\n1e39,1\n", ":2: x `1e39` is not a finite f32"),
        // Finite in f32, but 2e38 cycles at the default 6.4 cycles per unit: the phase
        // reduction keeps its bound only to 2^27 cycles (|x| <= 2.1e7 here).
        (
            "x,y\n1,2\n3e38,1\n",
            ":3: x = 3e38 is beyond the phase precision",
        ),
        ("x,y\n0,2.2e7\n", "(|y| <= 2.108e7 here)"),
        ("a,b\n1,2\n", ":1: the header must be `x,y`"),
        ("x,y\n1,2,3\n", ":2:"),
    ] {
        let input = temp("bad-points.csv");
        std::fs::write(&input, body).unwrap();
        let o = punos(&[
            "probe",
            "--points",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{body}");
        assert!(text(&o).contains(needle), "{body}: {}", text(&o));
    }
}

#[test]
fn no_adapter_says_how_to_get_one() {
    // A backend this platform lacks stands in for a machine without any adapter.
    let o = Command::new(env!("CARGO_BIN_EXE_punos"))
        .args(["render", "--out", temp("none.png").to_str().unwrap()])
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("mesa-vulkan-drivers"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"));
}

#[test]
fn render_from_a_preset_and_from_its_png_gives_the_same_picture() {
    let first = temp("from-preset.png");
    let o = punos(&[
        "render",
        "--from",
        "assets/presets/basket.toml",
        "--out",
        first.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "64",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rendered cylinder"), "{}", text(&o));
    let second = temp("from-png.png");
    let o = punos(&[
        "render",
        "--from",
        first.to_str().unwrap(),
        "--out",
        second.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "64",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (image::open(&first).unwrap(), image::open(&second).unwrap());
    assert_eq!(a.to_rgba8(), b.to_rgba8());

    let bad = temp("bad-preset.toml");
    std::fs::write(&bad, "mesh = \"plane\"\n[light]\nelevation = 120.0\n").unwrap();
    let o = punos(&[
        "render",
        "--from",
        bad.to_str().unwrap(),
        "--out",
        second.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("light.elevation"), "{}", text(&o));
    // Said once, not repeated as its own cause.
    assert_eq!(text(&o).matches("120").count(), 1, "{}", text(&o));

    // The documented ends of the camera distance are accepted.
    for distance in ["0.001", "10000"] {
        let edge = temp("edge-preset.toml");
        std::fs::write(
            &edge,
            format!("mesh = \"plane\"\n[camera]\ndistance = {distance}\n"),
        )
        .unwrap();
        let o = punos(&[
            "render",
            "--from",
            edge.to_str().unwrap(),
            "--out",
            second.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
        ]);
        assert!(o.status.success(), "distance {distance}: {}", text(&o));
    }
}

#[test]
fn bench_reload_prints_its_split() {
    let o = punos(&[
        "bench", "reload", "--saves", "3", "--width", "64", "--height", "48",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    for needle in [
        "adapter: ",
        "punos share",
        "driver share",
        "serial baseline: total",
        "p95",
    ] {
        assert!(out.contains(needle), "{needle}: {out}");
    }
}
