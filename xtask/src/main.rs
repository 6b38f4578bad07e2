//! Project chores that need more than cargo: system packages, the full test run.
//!
//!   cargo xtask serve [ARGS]   build the web bundle when needed, then serve it like `punos serve [ARGS]`
//!   cargo xtask web            build the web bundle into web/dist
//!   cargo xtask test           install what the tests need (if missing), then run every test
//!   cargo xtask browser        only the browser tests
//!   cargo xtask deps           only install the system packages
//!   cargo xtask fuzz [SECONDS]  run every fuzz target SECONDS (default 60) on its kept corpus

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

mod web;

/// Debian packages the tests use: a software Vulkan driver (lavapipe) for rendering without
/// a GPU, Xvfb and screenshot tools for the window test, Chromium and Node.js for the browser
/// tests (Node.js too, where no `npm` is on PATH).
const APT_PACKAGES: &[&str] = &[
    "mesa-vulkan-drivers",
    "xvfb",
    "x11-apps",
    "imagemagick",
    "chromium",
];

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    let rest: Vec<String> = std::env::args().skip(2).collect();
    match task.as_str() {
        "deps" => ensure_system_packages(),
        "test" => {
            step(
                "system packages for the tests",
                "about 1 min if missing, else instant",
                ensure_system_packages,
            )?;
            test()
        }
        "web" => web::build().map(|_| ()),
        "browser" => web::browser_tests(&runtime_dir()?),
        "serve" => web::serve(&rest),
        "fuzz" => fuzz(
            rest.first()
                .map_or(Ok(60), |s| s.parse())
                .context("SECONDS")?,
        ),
        _ => {
            eprintln!(
                "usage: cargo xtask <serve [--port N] [--shader FILE] [--bundle DIR]|web|test|browser|deps|fuzz [SECONDS]>"
            );
            std::process::exit(2);
        }
    }
}

/// The fuzz targets (`fuzz/fuzz_targets/`), each a parser of outside input.
const FUZZ_TARGETS: &[&str] = &[
    "preset_toml",
    "png_metadata",
    "shader_source",
    "annotations",
    "probe_csv",
    "server_request",
    "mesh_file",
];

/// libFuzzer through cargo-fuzz (nightly), each target for `seconds` on `fuzz/corpus/TARGET`;
/// what it adds to a corpus is minimised again afterwards, so the kept corpus stays small.
fn fuzz(seconds: u64) -> Result<()> {
    let has = |args: &[&str]| {
        Command::new(args[0])
            .args(&args[1..])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if !has(&["rustup", "run", "nightly", "rustc", "--version"]) {
        run(Command::new("rustup").args([
            "toolchain",
            "install",
            "nightly",
            "--profile",
            "minimal",
        ]))?;
    }
    if !has(&["cargo", "fuzz", "--version"]) {
        run(Command::new("cargo").args(["install", "cargo-fuzz"]))?;
    }
    for target in FUZZ_TARGETS {
        let corpus = format!("fuzz/corpus/{target}");
        // The shipped shader seeds the shader fuzzer from where it lives (read, not written).
        let seeds: &[&str] = if *target == "shader_source" {
            &["shaders"]
        } else {
            &[]
        };
        run(Command::new("cargo")
            .current_dir(root())
            .args(["+nightly", "fuzz", "run", target, &corpus])
            .args(seeds)
            .arg("--")
            .arg(format!("-max_total_time={seconds}"))
            .args(["-timeout=10", "-rss_limit_mb=4096"]))?;
        run(Command::new("cargo")
            .current_dir(root())
            .args(["+nightly", "fuzz", "cmin", target, &corpus]))?;
    }
    Ok(())
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

/// Runs one long step of a chore, with a line naming it and what it takes (measured on a
/// fresh 2-core machine), and a line with what it took now: a newcomer knows what the wait
/// is for.
fn step<T>(name: &str, takes: &str, work: impl FnOnce() -> Result<T>) -> Result<T> {
    eprintln!("punos: {name} ({takes}) ...");
    let start = std::time::Instant::now();
    let out = work()?;
    let s = start.elapsed().as_secs();
    eprintln!("punos: {name}: done in {}m{:02}s", s / 60, s % 60);
    Ok(out)
}

fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("+ {cmd:?}");
    let status = cmd.status().with_context(|| format!("starting {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

fn installed(package: &str) -> bool {
    Command::new("dpkg-query")
        .args(["-W", "-f=${Status}", package])
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("install ok installed"))
}

fn ensure_system_packages() -> Result<()> {
    let mut missing: Vec<&str> = APT_PACKAGES
        .iter()
        .copied()
        .filter(|p| !installed(p))
        .collect();
    // A Node.js from elsewhere (with its own npm) is fine; only a machine without one needs Debian's.
    if Command::new("npm").arg("--version").output().is_err() {
        missing.extend(["nodejs", "npm"]);
    }
    if missing.is_empty() {
        return Ok(());
    }
    let is_root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0"));
    let apt = |args: &[&str]| {
        let mut cmd = if is_root {
            Command::new("apt-get")
        } else {
            let mut c = Command::new("sudo");
            c.arg("apt-get");
            c
        };
        cmd.env("DEBIAN_FRONTEND", "noninteractive").args(args);
        run(&mut cmd)
    };
    apt(&["update", "-qq"])?;
    let mut args = vec!["install", "-y", "-qq", "--no-install-recommends"];
    args.extend(&missing);
    apt(&args)
}

/// A private XDG_RUNTIME_DIR: windowing code complains when it is unset.
fn runtime_dir() -> Result<PathBuf> {
    if let Some(dir) = std::env::var_os("XDG_RUNTIME_DIR").filter(|d| Path::new(d).is_dir()) {
        return Ok(dir.into());
    }
    let dir = std::env::temp_dir().join(format!("punos-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))?;
    }
    Ok(dir)
}

fn test() -> Result<()> {
    let xdg = runtime_dir()?;
    let cargo_test = |build_only: bool| {
        let mut cmd = Command::new("cargo");
        cmd.current_dir(root())
            .env("XDG_RUNTIME_DIR", &xdg)
            .args(["test", "--workspace"]);
        if build_only {
            cmd.arg("--no-run");
        }
        run(&mut cmd)
    };
    step(
        "Rust tests: build (`cargo test --no-run`)",
        "the first time about 8 min on 2 cores, later seconds",
        || cargo_test(true),
    )?;
    // The browser tests need the debug `punos` just built; they run beside the Rust tests,
    // since neither keeps both of two cores busy on its own.
    let browser = web::start_browser_tests(&xdg)?;
    let rust = step(
        "Rust tests: run (`cargo test`)",
        "about 3.5 min on 2 cores with the browser tests beside it",
        || cargo_test(false),
    );
    let browser = browser.finish();
    rust.and(browser)
}
