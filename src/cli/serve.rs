//! `punos serve`: the web playground on 127.0.0.1.

use anyhow::Result;
use std::path::PathBuf;

pub fn run(port: u16, shader: PathBuf, bundle: PathBuf) -> Result<()> {
    let library = punos_files::library_beside(&shader).unwrap_or_default();
    Ok(punos::serve::run(punos::serve::Config {
        bundle,
        shader,
        library,
        port,
    })?)
}
