//! Project chores that need more than cargo: system packages, the full test run.
//!
//!   cargo xtask serve [ARGS]   build the web bundle when needed, then `punos serve [ARGS]`
//!   cargo xtask web            build the web bundle (release wasm) into web/dist
//!   cargo xtask test           install what the tests need (if missing), then run every test
//!   cargo xtask deps           only install the system packages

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
            ensure_system_packages()?;
            test()
        }
        "web" => web::build().map(|_| ()),
        "serve" => web::serve(&rest),
        _ => {
            eprintln!("usage: cargo xtask <serve [--port N]|web|test|deps>");
            std::process::exit(2);
        }
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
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
    run(Command::new("cargo")
        .current_dir(root())
        .env("XDG_RUNTIME_DIR", &xdg)
        .args(["test", "--workspace"]))?;
    web::browser_tests(&xdg)
}
