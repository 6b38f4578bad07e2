//! The command-line contracts scripts rely on: exit codes, `FILE:LINE:COL: message`, JSON.

use super::common::{broken_shader, punos, temp, text};
use punos::mesh::MeshKind;
use std::path::PathBuf;
use std::process::Command;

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
    for (name, value) in [
        ("so", "0"),
        ("sa", "-1"),
        ("se", "nan"),
        ("so", "inf"),
        ("r", "-0.5"),
        ("so", "abc"),
    ] {
        let param = format!("{name}={value}");
        let o = punos(&["render", "--out", out.to_str().unwrap(), "--param", &param]);
        assert_eq!(o.status.code(), Some(1), "{param}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("parameter `{name}`")),
            "{param}: {}",
            text(&o)
        );
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
    }
    // A weave without the seed's parameters refuses them by name too.
    let o = punos(&[
        "render",
        "--out",
        out.to_str().unwrap(),
        "--shader",
        "shaders/patterns/twill_2_2.wgsl",
        "--param",
        "so=40",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("`so`"), "{}", text(&o));
    let o = punos(&[
        "render",
        "--out",
        out.to_str().unwrap(),
        "--effect",
        "normal_mode=bogus",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("not one of analytic, paper, central, screen"),
        "{}",
        text(&o)
    );
}

/// `punos probe --points points --out out` with `more` arguments.
fn probe(points: &std::path::Path, out: &std::path::Path, more: &[&str]) -> std::process::Output {
    let mut args = vec![
        "probe",
        "--points",
        points.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(more);
    punos(&args)
}

#[test]
fn probe_round_trips_a_csv_against_the_twin() {
    let input = temp("points.csv");
    std::fs::write(&input, "x,y\n0.1,0.2\n-3.5,12.25\n1000,0.7\n").unwrap();
    let out = temp("values.csv");
    let o = probe(
        &input,
        &out,
        &[
            "--param", "so=40", "--param", "sa=1", "--param", "se=1", "--param", "r=1",
        ],
    );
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

/// `probe --filter`: the filters and the quadrature over footprints from a CSV, the
/// quadrature against the f64 brute force of the seed (`filter::brute_force`), a filter beside
/// it, and a points file refused for the footprints' header.
#[test]
fn probe_takes_the_pattern_over_footprints() {
    let input = temp("footprints.csv");
    std::fs::write(
        &input,
        "x,y,dx_x,dx_y,dy_x,dy_y\n0.3,0.2,0.05,0,0,0.05\n0.3,0.2,0.5,0.1,-0.05,0.4\n",
    )
    .unwrap();
    let read = |filter: &str| -> Vec<Vec<f64>> {
        let out = temp(&format!("footprints-{filter}.csv"));
        let o = probe(&input, &out, &["--filter", filter]);
        assert!(o.status.success(), "{}", text(&o));
        let mut reader = csv::Reader::from_path(&out).unwrap();
        assert_eq!(
            reader.headers().unwrap().iter().collect::<Vec<_>>(),
            [
                "x", "y", "dx_x", "dx_y", "dy_x", "dy_y", "height", "dhdx", "dhdy", "warp",
                "cov_xx", "cov_xy", "cov_yy"
            ]
        );
        reader
            .records()
            .map(|r| r.unwrap().iter().map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let truth = read("quadrature");
    for row in &truth {
        let f = punos::weave::Footprint {
            dx: [row[2], row[3]],
            dy: [row[4], row[5]],
        };
        let exact = super::filter::brute_force(row[0], row[1], &f, 400);
        assert!((row[6] - exact[0]).abs() < 1e-3, "{row:?} {exact:?}");
        assert!((row[7] - exact[1]).abs() < 0.1, "{row:?} {exact:?}");
    }
    for filter in ["prefilter", "bandlimit"] {
        for (row, want) in read(filter).iter().zip(&truth) {
            assert!(
                (row[6] - want[6]).abs() < 5e-3,
                "{filter}: {row:?} {want:?}"
            );
        }
    }
    let points = temp("points-for-footprints.csv");
    std::fs::write(&points, "x,y\n1,2\n").unwrap();
    let o = probe(
        &points,
        &temp("never-footprints.csv"),
        &["--filter", "prefilter"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains(":1: the header must be `x,y,dx_x,dx_y,dy_x,dy_y`"),
        "{}",
        text(&o)
    );
}

/// An edited weave (the warp's shift dropped) probed over footprints: the quadrature and the
/// general filter follow the edit, band-limiting (the seed's filter) is refused with the
/// check's reason and writes nothing.
#[test]
fn probe_filters_follow_an_edited_pattern_or_refuse() {
    let dir = temp("edited-weave");
    std::fs::create_dir_all(&dir).unwrap();
    let weave = dir.join("weave.wgsl");
    let edited =
        punos::DEFAULT_SHADER.replace("sincos_cycles(t.x + warp_shift(e.x))", "sincos_cycles(t.x)");
    assert_ne!(edited, punos::DEFAULT_SHADER);
    std::fs::write(&weave, edited).unwrap();
    // A footprint in the half period of e where the seed shifts the warp.
    let input = temp("edited-footprints.csv");
    std::fs::write(&input, "x,y,dx_x,dx_y,dy_x,dy_y\n0.3,0.12,0.02,0,0,0.02\n").unwrap();
    let height = |shader: &std::path::Path, filter: &str| -> f64 {
        let out = temp(&format!("edited-{filter}.csv"));
        let o = probe(
            &input,
            &out,
            &["--filter", filter, "--shader", shader.to_str().unwrap()],
        );
        assert!(o.status.success(), "{filter}: {}", text(&o));
        let mut reader = csv::Reader::from_path(&out).unwrap();
        let row = reader.records().next().unwrap().unwrap();
        row[6].parse().unwrap()
    };
    let seed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/weave.wgsl");
    let truth = height(&weave, "quadrature");
    assert!(
        (truth - height(&seed, "quadrature")).abs() > 0.1,
        "the edit shows"
    );
    assert!((height(&weave, "prefilter") - truth).abs() < 5e-3);
    let out = temp("edited-bandlimit.csv");
    let _ = std::fs::remove_file(&out);
    let o = probe(
        &input,
        &out,
        &["--filter", "bandlimit", "--shader", weave.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("band-limiting filters the plain weave, not the loaded pattern"),
        "{}",
        text(&o)
    );
    assert!(!out.exists(), "a refused probe writes nothing");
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
        let o = probe(&input, &out, &[]);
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
    // Said once, not repeated as its own cause (the path left out: a temporary folder's
    // name may hold 120 too).
    let said = text(&o).replace(bad.to_str().unwrap(), "");
    assert_eq!(said.matches("120").count(), 1, "{}", text(&o));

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
fn a_preset_with_a_key_or_a_name_punos_does_not_know_is_refused() {
    let out = temp("unknown-key.png");
    let cases = [
        (
            "mesh = \"plane\"\nfoo = 3\n",
            "unknown key `foo` (a preset has camera, effects, light, mesh,",
        ),
        (
            "mesh = \"plane\"\n[params]\nnosuch = 1.0\n",
            "parameter `nosuch`: the shader has no such parameter",
        ),
        (
            "mesh = \"plane\"\n[params]\nso = \"big\"\n",
            "parameter `so`: \"big\" is not a number",
        ),
    ];
    for (body, needle) in cases {
        let preset = temp("unknown-key.toml");
        std::fs::write(&preset, body).unwrap();
        let o = punos(&[
            "render",
            "--from",
            preset.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{body}: {}", text(&o));
        assert!(text(&o).contains(needle), "{body}: {}", text(&o));
    }
}

/// A frame rate or a picture name that cannot be honoured is refused before anything is
/// drawn or written (no adapter opened), naming what is accepted.
#[test]
fn render_refuses_a_zero_fps_and_a_picture_not_named_png_before_drawing() {
    let dir = temp("zero-fps");
    let _ = std::fs::remove_dir_all(&dir);
    let o = punos(&[
        "render",
        "--turntable",
        "3",
        "--fps",
        "0",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("0 frames per second: a turntable's animation shows 1..=1000"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("adapter: "), "{}", text(&o));
    assert!(!dir.exists(), "--fps 0 made {}", dir.display());

    for name in ["shot.jpg", "shot", "shot.png.txt"] {
        let out = temp(name);
        let _ = std::fs::remove_file(&out);
        let o = punos(&["render", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", text(&o));
        assert!(
            text(&o).contains("the picture is written as PNG; give a name ending in .png"),
            "{name}: {}",
            text(&o)
        );
        assert!(!text(&o).contains("adapter: "), "{name}: {}", text(&o));
        assert!(!out.exists(), "{name} was written");
    }
    // The extension in any case.
    let out = temp("SHOT.PNG");
    let o = punos(&[
        "render",
        "--out",
        out.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.exists());
}

#[test]
fn app_takes_the_meshes_render_takes() {
    let o = punos(&["app", "--help"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("plane, cylinder, sphere, torus, or a mesh file"),
        "{}",
        text(&o)
    );
    // Refused as `render --mesh` refuses it, before any window opens.
    let o = punos(&["app", "--mesh", "teapot"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("\"teapot\" is neither a built-in mesh (plane, cylinder, sphere, torus)"),
        "{}",
        text(&o)
    );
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
    // Each run of the general filter's bake baked anew and was timed: p50, p95, max.
    let bake = out
        .lines()
        .find(|l| l.starts_with("general filter's bake"))
        .unwrap_or_else(|| panic!("no bake row: {out}"));
    let ms: Vec<f64> = bake
        .split_whitespace()
        .rev()
        .take(3)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(ms.iter().all(|&v| v > 0.0 && v.is_finite()), "{bake}");
}

/// The project's goldens copied into a scratch folder.
fn golden_copy(name: &str) -> PathBuf {
    let dir = temp(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for mesh in ["plane", "cylinder", "sphere"] {
        let from = format!("{}/tests/golden/{mesh}.png", env!("CARGO_MANIFEST_DIR"));
        std::fs::copy(from, dir.join(format!("{mesh}.png"))).unwrap();
    }
    dir
}

#[test]
fn check_fails_a_changed_default_writes_heat_maps_and_passes_after_bless() {
    let goldens = golden_copy("check-goldens");
    let out = temp("check-out");
    let _ = std::fs::remove_dir_all(&out);
    // The warp's red and green swapped: a colour default the picture shows.
    let shader = temp("swapped.wgsl");
    let source = punos::DEFAULT_SHADER.replacen(
        "color default=0.78,0.66,0.36",
        "color default=0.66,0.78,0.36",
        1,
    );
    std::fs::write(&shader, source).unwrap();
    let (dir, out_s, shader_s) = (
        goldens.to_str().unwrap(),
        out.to_str().unwrap(),
        shader.to_str().unwrap(),
    );
    // The goldens alone: the gate's hard cases would take most of each run (the workflow's
    // own check runs them: `the_workflow_runs_what_ci_runs_and_it_passes`).
    let check = [
        "check",
        "--golden",
        dir,
        "--shader",
        shader_s,
        "--out",
        out_s,
        "--goldens-only",
    ];

    let o = punos(&check);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for mesh in ["plane", "cylinder", "sphere"] {
        let golden = goldens.join(format!("{mesh}.png"));
        let line = stdout
            .lines()
            .find(|l| l.starts_with(golden.to_str().unwrap()))
            .unwrap_or_else(|| panic!("{mesh} not named:\n{stdout}"));
        assert!(line.contains("FAILED") && line.contains("RMSE"), "{line}");
        assert!(
            line.contains("parameter warp_color [0.78, 0.66, 0.36] -> [0.66, 0.78, 0.36]"),
            "{line}"
        );
        for picture in ["diff", "side"] {
            let path = out.join(format!("{mesh}-{picture}.png"));
            assert!(
                path.exists() && line.contains(path.to_str().unwrap()),
                "{line}"
            );
        }
    }
    let goldens_only = check.to_vec();

    // The same failures as annotations on each golden.
    let mut github = goldens_only.clone();
    github.extend(["--format", "github"]);
    let o = punos(&github);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let annotations: Vec<punos::github::Parsed> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.starts_with("::"))
        .map(|l| punos::github::parse(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    assert_eq!(annotations.len(), 3, "{}", text(&o));
    assert!(text(&o).contains("numerics gate: not run (--goldens-only)"));
    for a in &annotations {
        assert_eq!(a.name, "error");
        assert_eq!(a.property("title"), Some("visual regression"));
        let file = a.property("file").unwrap();
        assert!(
            file.starts_with(dir) && a.message.starts_with(file),
            "{a:?}"
        );
    }

    // Within tolerance (one 8-bit step of the warp's red): passes.
    let close = temp("close.wgsl");
    let source = punos::DEFAULT_SHADER.replacen(
        "color default=0.78,0.66,0.36",
        "color default=0.785,0.66,0.36",
        1,
    );
    std::fs::write(&close, source).unwrap();
    let o = punos(&[
        "check",
        "--golden",
        dir,
        "--shader",
        close.to_str().unwrap(),
        "--out",
        out_s,
        "--goldens-only",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    let mut bless = goldens_only.clone();
    bless.push("--bless");
    let o = punos(&bless);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = punos(&goldens_only);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("no input changed"));
}

#[test]
fn check_that_cannot_run_exits_2_naming_why() {
    let o = punos(&["check", "--golden", "no/such/dir"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no/such/dir"), "{}", text(&o));
    // A PNG without a scene cannot be checked.
    let dir = temp("check-plain");
    std::fs::create_dir_all(&dir).unwrap();
    image::RgbaImage::new(4, 4).save(dir.join("x.png")).unwrap();
    let o = punos(&["check", "--golden", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("x.png") && text(&o).contains("no punos scene"));
    // A shader that does not compile: the diagnostics as annotations on their line.
    let (path, line) = broken_shader();
    let o = punos(&[
        "check",
        "--golden",
        "tests/golden",
        "--shader",
        path.to_str().unwrap(),
        "--format",
        "github",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let first = String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap()
        .to_string();
    let a = punos::github::parse(&first).unwrap();
    assert_eq!(
        a.property("line"),
        Some(line.to_string().as_str()),
        "{first}"
    );
}

#[test]
fn the_workflow_runs_what_ci_runs_and_it_passes() {
    let root = env!("CARGO_MANIFEST_DIR");
    let workflow = std::fs::read_to_string(format!("{root}/.github/workflows/shader.yml")).unwrap();
    let ci = std::fs::read_to_string(format!("{root}/.ci/run")).unwrap();
    assert!(
        workflow.contains("mesa-vulkan-drivers"),
        "lavapipe installed"
    );
    // And .ci/run installs it before the gate, which would otherwise draw on whatever GL a
    // fresh machine has, unlike the goldens.
    let at = |prefix: &str| ci.lines().position(|l| l.trim().starts_with(prefix));
    let deps = at("cargo xtask deps").expect(".ci/run installs the system packages");
    let gate = at("cargo run --quiet -- ").expect(".ci/run runs the gate");
    assert!(deps < gate, ".ci/run installs the packages before the gate");
    let commands: Vec<&str> = workflow
        .lines()
        .filter_map(|l| l.trim().strip_prefix("run: cargo run --quiet -- "))
        .collect();
    assert_eq!(commands.len(), 2, "validate and check");
    // The loop over the other weaves: the same lines in both files.
    let trimmed: Vec<&str> = ci.lines().map(str::trim).collect();
    let looped: Vec<&str> = workflow
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("cargo run --quiet -- ") || l.starts_with("for weave in"))
        .collect();
    assert_eq!(looped.len(), 3, "the loop over shaders/patterns");
    for line in looped {
        assert!(trimmed.contains(&line), "`{line}` is not in .ci/run");
    }
    for command in &commands {
        let line = format!("cargo run --quiet -- {command}");
        assert!(ci.lines().any(|l| l == line), "`{line}` is not in .ci/run");
        let args: Vec<&str> = command.split_whitespace().collect();
        let o = punos(&args);
        assert!(o.status.success(), "{command}: {}", text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(!stdout.contains("::error"));
        if args[0] == "check" {
            // The numerics gate runs unless told not to.
            let gate = stdout.lines().find(|l| l.starts_with("numerics gate: "));
            assert!(gate.is_some_and(|l| l.ends_with("all clean")), "{stdout}");
        }
    }
}

#[test]
fn a_turntable_turns_in_order_closes_the_circle_and_each_frame_restores() {
    let dir = temp("turntable");
    let _ = std::fs::remove_dir_all(&dir);
    let o = punos(&[
        "render",
        "--turntable",
        "24",
        "--width",
        "512",
        "--height",
        "512",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    eprintln!("{}", text(&o));
    let frame = |k: u32| dir.join(punos::turntable::frame_name(k, 24));
    let pictures: Vec<image::RgbaImage> = (0..24)
        .map(|k| image::open(frame(k)).unwrap().to_rgba8())
        .collect();
    assert!(pictures.iter().all(|p| p.dimensions() == (512, 512)));
    // Each frame carries its scene: the camera turned by 15 degrees a frame.
    let layout = punos::shader::compile("weave.wgsl", punos::DEFAULT_SHADER)
        .unwrap()
        .layout;
    let yaw0 = punos::scene::Scene::new(punos::mesh::MeshKind::Plane)
        .camera
        .yaw;
    for k in 0..24 {
        let bytes = std::fs::read(frame(k)).unwrap();
        let meta = punos::scene_file::scene_from_png(&bytes, &layout).unwrap();
        let expect = (yaw0 + 15.0 * k as f32) % 360.0;
        assert!((meta.scene.camera.yaw - expect).abs() < 1e-3, "frame {k}");
    }
    let ssim =
        |a: usize, b: usize| punos::measure::compare::ssim(&pictures[a], &pictures[b]).unwrap();
    for k in 0..23 {
        assert_ne!(pictures[k], pictures[k + 1], "frames {k} and {}", k + 1);
    }
    // In order around the circle: the neighbours of frame 0 (one step either way, the
    // last frame being the step before a full turn) resemble it more than the far side.
    let (next, last, opposite) = (ssim(0, 1), ssim(0, 23), ssim(0, 12));
    eprintln!("SSIM to frame 0: next {next:.4}, last {last:.4}, opposite {opposite:.4}");
    assert!(
        next > opposite && last > opposite,
        "{next} {last} {opposite}"
    );
    // The scene of frame k restores frame k.
    let again = temp("turntable-again.png");
    let o = punos(&[
        "render",
        "--from",
        frame(7).to_str().unwrap(),
        "--width",
        "512",
        "--height",
        "512",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(image::open(&again).unwrap().to_rgba8(), pictures[7]);
    // The animated PNG: 24 frames, looping, frame 0 as its still.
    let file = std::fs::File::open(dir.join(punos::turntable::ANIMATION_NAME)).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let control = reader.info().animation_control.unwrap();
    assert_eq!((control.num_frames, control.num_plays), (24, 0));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    assert_eq!(buf, pictures[0].as_raw()[..]);
}

#[test]
fn check_fails_a_shader_that_goes_out_of_range_on_a_hard_case() {
    // Negative colour at huge scales only: the goldens still pass, the numerics gate must not.
    let shader = temp("negative-far.wgsl");
    let line = "return select(params.weave.weft_color, params.weave.warp_color, warp);";
    assert!(punos::DEFAULT_SHADER.contains(line));
    let source = punos::DEFAULT_SHADER.replacen(
        line,
        "let c = select(params.weave.weft_color, params.weave.warp_color, warp);\n    \
         return select(c, -c, params.weave.so > 50000.0);",
        1,
    );
    std::fs::write(&shader, source).unwrap();
    // The sphere's cases (a third of the gate: those at huge scales and the rest): the
    // whole gate of the shipped shader runs in `the_workflow_runs_what_ci_runs_and_it_passes`.
    let o = punos(&[
        "check",
        "--golden",
        "tests/golden",
        "--shader",
        shader.to_str().unwrap(),
        "--out",
        temp("negative-out").to_str().unwrap(),
        "--format",
        "github",
        "--cases",
        "Sphere",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let gate = stdout
        .lines()
        .find(|l| l.starts_with("numerics gate: "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let total = punos::robustness::hard_cases(
        &punos::shader::compile("weave.wgsl", punos::DEFAULT_SHADER)
            .unwrap()
            .layout,
    )
    .len();
    assert!(gate.contains(&format!("(of {total}, --cases)")), "{gate}");
    let goldens = stdout
        .lines()
        .find(|l| l.starts_with(&format!("checked {} goldens", MeshKind::ALL.len())))
        .unwrap();
    assert!(!goldens.contains("FAILED"), "{goldens}");
    let flagged: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("numerics gate FAILED"))
        .collect();
    assert!(!flagged.is_empty(), "{stdout}");
    assert!(
        flagged
            .iter()
            .all(|l| l.contains("Sphere") && l.contains("\"so\", \"100000\"")),
        "{stdout}"
    );
    // A filter that names no case cannot pass.
    let o = punos(&[
        "check",
        "--golden",
        "tests/golden",
        "--goldens-only",
        "--cases",
        "Sphere",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = punos(&[
        "check",
        "--golden",
        "tests/golden",
        "--cases",
        "no such case",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("none of the"), "{}", text(&o));
    let annotations = stdout
        .lines()
        .filter(|l| l.starts_with("::error"))
        .map(|l| punos::github::parse(l).unwrap())
        .filter(|a| a.property("title") == Some("numerics gate"))
        .count();
    assert_eq!(annotations, flagged.len());
}

/// A mesh file renders, its screenshot records the file and its hash, `render --from`
/// restores it, and refuses it, naming it, once the file has changed.
#[test]
fn render_draws_a_mesh_file_and_refuses_it_once_changed() {
    let mesh = temp("basket.glb");
    std::fs::copy("assets/meshes/basket.glb", &mesh).unwrap();
    let shot = temp("basket.png");
    let o = punos(&[
        "render",
        "--mesh",
        mesh.to_str().unwrap(),
        "--out",
        shot.to_str().unwrap(),
        "--width",
        "160",
        "--height",
        "120",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let png = std::fs::read(&shot).unwrap();
    let meta = punos::scene_file::read_png_metadata(&png).unwrap();
    let hash = meta
        .scene
        .mesh_hash
        .clone()
        .expect("the mesh's hash is recorded");
    assert!(
        meta.scene.mesh.to_string().ends_with("basket.glb"),
        "{:?}",
        meta.scene.mesh
    );
    let image = image::load_from_memory(&png).unwrap().to_rgba8();
    let background = *image.get_pixel(0, 0);
    let covered = image.pixels().filter(|p| **p != background).count();
    assert!(
        covered > 160 * 120 / 10,
        "the basket covers {covered} pixels"
    );

    let again = temp("again.png");
    let from = |out: &PathBuf| {
        punos(&[
            "render",
            "--from",
            shot.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--width",
            "160",
            "--height",
            "120",
        ])
    };
    let o = from(&again);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        png,
        "the same scene draws the same picture"
    );

    // The lowest bit of the first position: the same mesh to the eye, another file.
    let mut bytes = std::fs::read(&mesh).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    bytes[28 + json_len] ^= 1;
    std::fs::write(&mesh, &bytes).unwrap();
    let o = from(&temp("changed.png"));
    assert!(!o.status.success());
    let err = text(&o);
    assert!(
        err.contains("basket.glb")
            && err.contains("changed since the scene was saved")
            && err.contains(punos::shader::short_hash(&hash)),
        "{err}"
    );

    // The shipped preset names the sample relative to itself.
    let o = punos(&[
        "render",
        "--from",
        "assets/presets/basket-mesh.toml",
        "--out",
        temp("preset.png").to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for (mesh, want) in [
        ("teapot", "neither a built-in mesh"),
        ("notes.txt", "expected a .gltf, .glb or .obj"),
        ("missing/basket.glb", "cannot read it"),
    ] {
        let o = punos(&[
            "render",
            "--mesh",
            mesh,
            "--out",
            temp("x.png").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(text(&o).contains(want), "{mesh}: {}", text(&o));
    }
}

#[test]
fn desktop_gl_draws_every_filter_and_bakes_as_vulkan_does() {
    // Mesa's desktop GL names no float colour buffer extension, so wgpu renders no float
    // target there: the check and the bakes, which read values back, draw f32 bits into
    // unsigned targets instead. Before that, every band-limited scene failed on GL.
    let run = |backend: &str, name: &str, args: &[&str]| {
        let out = temp(name);
        let o = Command::new(env!("CARGO_BIN_EXE_punos"))
            .args(args)
            .arg("--out")
            .arg(&out)
            .env("WGPU_BACKEND", backend)
            .output()
            .expect("punos runs");
        assert!(o.status.success(), "{backend}: {}", text(&o));
        let adapter = if backend == "gl" { "(Gl," } else { "(Vulkan," };
        assert!(text(&o).contains(adapter), "not on {backend}: {}", text(&o));
        (out, text(&o))
    };
    let size = ["--width", "96", "--height", "72"];
    for mode in ["bandlimit", "prefilter"] {
        let mut args = vec!["render", "--from", "assets/presets/linen.toml"];
        args.extend(size);
        let effect = format!("aa_mode={mode}");
        args.extend(["--effect", &effect]);
        let (gl, said) = run("gl", &format!("gl-{mode}.png"), &args);
        // The check passed: band-limiting drew, not the general filter in its place.
        assert!(!said.contains("drawn prefilter"), "{said}");
        let (vk, _) = run("vulkan", &format!("vk-{mode}.png"), &args);
        let (gl, vk) = (
            image::open(gl).unwrap().to_rgba8(),
            image::open(vk).unwrap().to_rgba8(),
        );
        let rmse = punos::measure::compare::rmse(&gl, &vk).unwrap();
        assert!(rmse < 2e-3, "{mode}: GL against Vulkan RMSE {rmse}");
    }
    // A draft of 5 threads a repeat: its thread index wraps below zero at each repeat's edge,
    // where GLSL's `%` of a negative int is undefined (the satin's threads were misplaced on GL).
    let mut args = vec!["render", "--shader", "shaders/patterns/satin_5.wgsl"];
    args.extend(size);
    let (gl, _) = run("gl", "gl-satin.png", &args);
    let (vk, _) = run("vulkan", "vk-satin.png", &args);
    let (gl, vk) = (
        image::open(gl).unwrap().to_rgba8(),
        image::open(vk).unwrap().to_rgba8(),
    );
    let rmse = punos::measure::compare::rmse(&gl, &vk).unwrap();
    assert!(rmse < 2e-3, "satin: GL against Vulkan RMSE {rmse}");
    // The EXR maps come from the moments' float bake (the PNG maps from 8-bit targets).
    let bake = ["bake", "--size", "256", "--format", "exr"];
    let (gl, _) = run("gl", "gl-bake", &bake);
    let (vk, _) = run("vulkan", "vk-bake", &bake);
    let floats = |path: PathBuf| -> Vec<f32> {
        let image = super::common::read_exr(&std::fs::read(path).unwrap());
        let channels = image.layer_data.channel_data.list;
        channels
            .iter()
            .flat_map(|c| c.sample_data.values_as_f32())
            .collect()
    };
    for map in ["height.exr", "normal_gl.exr", "basecolor.exr"] {
        let (a, b) = (floats(gl.join(map)), floats(vk.join(map)));
        assert_eq!(a.len(), b.len(), "{map}");
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-4, "{map}: GL and Vulkan differ by {worst}");
    }
}

#[test]
fn every_golden_holds_on_desktop_gl() {
    // GLSL leaves arithmetic undefined that WGSL defines (`%` of a negative int misplaced the
    // satin's threads there): the goldens, made on lavapipe, hold on desktop GL too, for the
    // shipped weave and every weave of shaders/patterns.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut sets = vec![("weave".to_string(), None)];
    for entry in std::fs::read_dir(root.join("shaders/patterns")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        sets.push((name, Some(path)));
    }
    assert!(sets.len() >= 5, "the shipped weave and the patterns");
    for (name, shader) in sets {
        let golden = match shader {
            None => root.join("tests/golden"),
            Some(_) => root.join("tests/golden").join(&name),
        };
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_punos"));
        cmd.arg("check")
            .arg("--golden")
            .arg(&golden)
            .arg("--goldens-only")
            .arg("--out")
            .arg(temp(&format!("gl-goldens-{name}")))
            .env("WGPU_BACKEND", "gl");
        if let Some(shader) = shader {
            cmd.arg("--shader").arg(shader);
        }
        let o = cmd.output().expect("punos runs");
        assert!(text(&o).contains("(Gl,"), "{name}: not on GL: {}", text(&o));
        assert!(o.status.success(), "{name} on GL: {}", text(&o));
    }
}
