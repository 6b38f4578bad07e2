//! The web bundle (`web/dist`): the punos library compiled to wasm, its JS bindings
//! (wasm-bindgen as a library, at the version the wasm was built with) and `web/index.html`,
//! shrunk by binaryen's `wasm-opt` (npm's JS/wasm build, pinned in `xtask/package-lock.json`).
//! No trunk, no C++ build, no separately installed tools.

use crate::{root, run, step};
use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

const TARGET: &str = "wasm32-unknown-unknown";
/// Cargo profile for the wasm (see Cargo.toml): small code, thin LTO, 16 codegen units.
const PROFILE: &str = "web";

/// Where the bundle goes; `punos serve` looks there by default.
pub fn dist() -> PathBuf {
    root().join("web/dist")
}

/// The workspace's target folder as cargo sees it (CARGO_TARGET_DIR, config, default).
fn target_dir() -> Result<PathBuf> {
    let out = Command::new("cargo")
        .current_dir(root())
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .output()
        .context("running cargo metadata")?;
    if !out.status.success() {
        bail!("cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    }
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    Ok(PathBuf::from(
        meta["target_directory"]
            .as_str()
            .context("cargo metadata has no target_directory")?,
    ))
}

fn ensure_wasm_target() -> Result<()> {
    let out = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output();
    match out {
        Ok(o)
            if String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l == TARGET) =>
        {
            Ok(())
        }
        Ok(_) => run(Command::new("rustup").args(["target", "add", TARGET])),
        // Without rustup the toolchain is managed elsewhere; cargo will say if it lacks it.
        Err(_) => Ok(()),
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// Builds the bundle (cargo's own freshness check makes an unchanged rebuild quick; the
/// bindings are regenerated only when the wasm or the page changed). Returns its folder.
pub fn build() -> Result<PathBuf> {
    ensure_wasm_target()?;
    step(
        "web bundle: the wasm (wasm32, thin LTO on 16 codegen units)",
        "the first time about 3.5 min on 2 cores, then seconds",
        || {
            run(Command::new("cargo").current_dir(root()).args([
                "rustc",
                "--package",
                "punos",
                "--lib",
                "--crate-type",
                "cdylib",
                "--target",
                TARGET,
                "--profile",
                PROFILE,
            ]))
        },
    )?;
    let wasm = target_dir()?.join(TARGET).join(PROFILE).join("punos.wasm");
    if !wasm.is_file() {
        bail!("the build did not produce {}", wasm.display());
    }
    let dist = dist();
    let page = root().join("web/index.html");
    let stamp = dist.join("punos_bg.wasm");
    let fresh = match (modified(&stamp), modified(&wasm), modified(&page)) {
        (Some(out), Some(wasm_time), Some(page_time)) => {
            out >= wasm_time && out >= page_time && dist.join("index.html").is_file()
        }
        _ => false,
    };
    if !fresh {
        step(
            "web bundle: bindings and wasm-opt",
            "about 40 s, only when the wasm changed",
            || {
                bindgen(&wasm, &dist)?;
                std::fs::copy(&page, dist.join("index.html"))
                    .with_context(|| format!("copying {}", page.display()))?;
                optimise(&stamp)
            },
        )?;
        report_sizes(&dist)?;
    } else {
        println!("web bundle {}: up to date", dist.display());
    }
    Ok(dist)
}

fn bindgen(wasm: &Path, dist: &Path) -> Result<()> {
    if dist.exists() {
        std::fs::remove_dir_all(dist).with_context(|| format!("clearing {}", dist.display()))?;
    }
    std::fs::create_dir_all(dist)?;
    eprintln!("+ wasm-bindgen {} -> {}", wasm.display(), dist.display());
    wasm_bindgen_cli_support::Bindgen::new()
        .input_path(wasm)
        .web(true)?
        .typescript(false)
        .omit_default_module_path(false)
        .out_name("punos")
        .generate(dist)
        .context("wasm-bindgen")
}

/// npm's `binaryen` package: binaryen's tools compiled to JS and wasm, so they install in
/// seconds instead of a C++ build of ten minutes. Pinned at 132 in `xtask/package-lock.json`:
/// Debian 12's binaryen 108 emits a module whose externref table does not load
/// (`WebAssembly.Table.set(): Argument 1 is invalid for table`), and the browser tests load
/// the optimised bundle, so an optimiser that breaks it fails them. `None` without npm.
fn wasm_opt() -> Result<Option<PathBuf>> {
    let dir = root().join("xtask");
    let bin = dir.join("node_modules/binaryen/bin/wasm-opt");
    if bin.is_file() {
        return Ok(Some(bin));
    }
    if Command::new("npm").arg("--version").output().is_err() {
        return Ok(None);
    }
    run(Command::new("npm").current_dir(&dir).args([
        "ci",
        "--no-audit",
        "--no-fund",
        "--loglevel=error",
    ]))?;
    Ok(Some(bin))
}

/// `wasm-opt -O1`: 34 s on the thin-LTO wasm (8.98 MB from cargo, 2.55 MB over the wire) for
/// 7.12 MB, 2.22 MB. On an earlier fat-LTO wasm -O1 was the smallest over the wire as well as
/// the quickest of -O1, -O2, -Os and -Oz (42 s against 79-113 s). Skipped with a note where
/// npm is missing: the page works unshrunk.
fn optimise(wasm: &Path) -> Result<()> {
    let Some(tool) = wasm_opt()? else {
        eprintln!(
            "punos: no npm here, so the wasm is not shrunk (install nodejs and npm for wasm-opt)"
        );
        return Ok(());
    };
    let before = std::fs::metadata(wasm)?.len();
    let shrunk = wasm.with_extension("opt.wasm");
    // rustc's wasm32 baseline features, which binaryen does not assume.
    run(Command::new("node")
        .arg(&tool)
        .arg(wasm)
        .arg("-o")
        .arg(&shrunk)
        .args([
            "-O1",
            "--enable-bulk-memory",
            "--enable-mutable-globals",
            "--enable-nontrapping-float-to-int",
            "--enable-sign-ext",
            "--enable-reference-types",
            "--enable-multivalue",
            "--strip-debug",
            "--strip-producers",
        ]))?;
    std::fs::rename(&shrunk, wasm)?;
    let after = std::fs::metadata(wasm)?.len();
    eprintln!("wasm-opt: {before} -> {after} bytes");
    Ok(())
}

/// The bytes brotli makes of `bytes` at quality 5, as `punos serve` sends them.
fn brotli_len(bytes: &[u8]) -> Result<usize> {
    let mut encoder = brotli::CompressorWriter::new(Vec::new(), 1 << 16, 5, 22);
    encoder.write_all(bytes)?;
    encoder.flush()?;
    Ok(encoder.into_inner().len())
}

/// Prints each file and the total, raw and over the wire (brotli at the server's quality).
fn report_sizes(dist: &Path) -> Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dist)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    let (mut raw, mut wire) = (0, 0);
    for entry in entries {
        let bytes = std::fs::read(entry.path())?;
        let b = brotli_len(&bytes)?;
        println!(
            "  {:<16} {:>10} bytes raw {:>10} bytes brotli",
            entry.file_name().to_string_lossy(),
            bytes.len(),
            b
        );
        raw += bytes.len();
        wire += b;
    }
    println!(
        "web bundle {}: {raw} bytes raw ({:.2} MB), {wire} bytes over the wire (brotli 5, as \
         served: {:.2} MB)",
        dist.display(),
        raw as f64 / 1e6,
        wire as f64 / 1e6
    );
    Ok(())
}

/// `punos serve`, in this process: builds the bundle when needed (unless `--bundle DIR` names
/// one), then serves it with `--shader FILE` (default `shaders/weave.wgsl`) on `--port N`
/// (default 8421, 0 picks a free one). The server is a small crate of its own, so the page's
/// URL waits for nothing but the wasm: no native build of the whole app. Its last line is the
/// page's URL. Relative paths are from the checkout's root, as `punos serve` run there.
pub fn serve(args: &[String]) -> Result<()> {
    std::env::set_current_dir(root()).context("entering the checkout")?;
    let mut port = punos_serve::DEFAULT_PORT;
    let mut shader = PathBuf::from("shaders/weave.wgsl");
    let mut bundle = None;
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        let (name, inline) = match arg.split_once('=') {
            Some((name, value)) => (name, Some(value.to_string())),
            None => (arg.as_str(), None),
        };
        let mut value = || {
            inline
                .clone()
                .or_else(|| args.next().cloned())
                .with_context(|| format!("{name} needs a value"))
        };
        match name {
            "--port" => {
                let text = value()?;
                port = text
                    .parse()
                    .with_context(|| format!("--port `{text}` is not a port number"))?;
            }
            "--shader" => shader = value()?.into(),
            "--bundle" => bundle = Some(PathBuf::from(value()?)),
            _ => bail!("cargo xtask serve: unknown argument `{arg}` (takes --port N, --shader FILE, --bundle DIR)"),
        }
    }
    let bundle = match bundle {
        Some(dir) => dir,
        None => build()?,
    };
    let library = punos_files::library_beside(&shader).unwrap_or_default();
    Ok(punos_serve::run(punos_serve::Config {
        bundle,
        shader,
        library,
        port,
    })?)
}

/// The browser tests (`tests/browser`, node's test runner driving Debian's Chromium through
/// playwright-core; Khronos' glTF-Validator on baked materials) against the bundle and the
/// debug `punos` that `cargo test` built.
pub fn browser_tests(xdg: &Path) -> Result<()> {
    start_browser_tests(xdg)?.finish()
}

/// The browser tests, running: their report comes when they end ([`BrowserTests::finish`]).
pub struct BrowserTests {
    /// Waits for node and says when it ended.
    ended: std::thread::JoinHandle<std::io::Result<(std::process::ExitStatus, std::time::Instant)>>,
    log: PathBuf,
    started: std::time::Instant,
}

/// Builds the bundle if needed and starts the browser tests in the background, their report
/// going to a file so that it is printed whole once they end, not between other output.
pub fn start_browser_tests(xdg: &Path) -> Result<BrowserTests> {
    let dist = build()?;
    let dir = root().join("tests/browser");
    let installed = ["playwright-core", "gltf-validator"]
        .iter()
        .all(|m| dir.join("node_modules").join(m).is_dir());
    if !installed {
        run(Command::new("npm")
            .current_dir(&dir)
            .args(["ci", "--no-audit", "--no-fund"]))?;
    }
    let bin = target_dir()?.join("debug/punos");
    let mut tests: Vec<_> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".test.mjs"))
        .collect();
    tests.sort();
    let log = xdg.join("browser-tests.log");
    let out = std::fs::File::create(&log).with_context(|| format!("creating {}", log.display()))?;
    let mut cmd = Command::new("node");
    cmd.current_dir(&dir)
        .env("XDG_RUNTIME_DIR", xdg)
        .env("PUNOS_BIN", &bin)
        .env("PUNOS_BUNDLE", &dist)
        .env("PUNOS_SHADER", root().join("shaders/weave.wgsl"))
        .args(["--test", "--test-concurrency=1", "--test-reporter=spec"])
        .args(&tests)
        .stdout(out.try_clone()?)
        .stderr(out);
    eprintln!("punos: browser tests (headless Chromium, WebGPU and WebGL2) (about 2 min) started");
    eprintln!("+ {cmd:?}");
    let mut child = cmd.spawn().with_context(|| format!("starting {cmd:?}"))?;
    let started = std::time::Instant::now();
    let ended = std::thread::spawn(move || Ok((child.wait()?, std::time::Instant::now())));
    Ok(BrowserTests {
        ended,
        log,
        started,
    })
}

impl BrowserTests {
    /// Waits for the tests, prints their report and says whether they passed.
    pub fn finish(self) -> Result<()> {
        let (status, ended) = self
            .ended
            .join()
            .map_err(|_| anyhow::anyhow!("the browser tests' waiter panicked"))?
            .context("waiting for the browser tests")?;
        let report = std::fs::read_to_string(&self.log).unwrap_or_default();
        print!("{report}");
        let s = (ended - self.started).as_secs();
        eprintln!(
            "punos: browser tests (headless Chromium, WebGPU and WebGL2): done in {}m{:02}s",
            s / 60,
            s % 60
        );
        if !status.success() {
            bail!("the browser tests failed with {status}");
        }
        Ok(())
    }
}
