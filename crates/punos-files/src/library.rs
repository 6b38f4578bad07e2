//! Where the renderer's library lies on disk: the shader modules composed below a weave file,
//! which the window, the CLI and the server read (and watch) so that an edit of them is
//! followed as an edit of the weave file is.

use std::path::{Path, PathBuf};

/// The library's files, in the order they are composed after the weave file.
pub const LIBRARY_FILES: [&str; 10] = [
    "bindings.wgsl",
    "waves.wgsl",
    "pattern.wgsl",
    "surface.wgsl",
    "shading.wgsl",
    "draft.wgsl",
    "plain_weave.wgsl",
    "prefilter.wgsl",
    "entry.wgsl",
    "bake.wgsl",
];

/// The library beside the weave file `shader`: the folder `lib` next to it
/// (`shaders/weave.wgsl` and `shaders/lib/`) or next to its folder (`shaders/patterns/x.wgsl`
/// and `shaders/lib/`), holding every one of [`LIBRARY_FILES`]; its files in order. None
/// where there is none: a weave file elsewhere draws with the library built into punos.
pub fn library_beside(shader: &Path) -> Option<Vec<PathBuf>> {
    let dir = shader.parent()?;
    let up = dir.parent();
    [Some(dir), up]
        .into_iter()
        .flatten()
        .map(|d| d.join("lib"))
        .find(|lib| LIBRARY_FILES.iter().all(|f| lib.join(f).is_file()))
        .map(|lib| LIBRARY_FILES.iter().map(|f| lib.join(f)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beside_the_file_or_its_folder_and_complete() {
        let root = std::env::temp_dir().join(format!("punos-library-{}", std::process::id()));
        let lib = root.join("shaders/lib");
        std::fs::create_dir_all(&lib).unwrap();
        std::fs::create_dir_all(root.join("shaders/patterns")).unwrap();
        for f in &LIBRARY_FILES[1..] {
            std::fs::write(lib.join(f), "").unwrap();
        }
        let weave = root.join("shaders/weave.wgsl");
        // One file missing: not a library.
        assert_eq!(library_beside(&weave), None);
        std::fs::write(lib.join(LIBRARY_FILES[0]), "").unwrap();
        let found = library_beside(&weave).unwrap();
        assert_eq!(found[0], lib.join("bindings.wgsl"));
        assert_eq!(found.len(), LIBRARY_FILES.len());
        assert_eq!(
            library_beside(&root.join("shaders/patterns/twill.wgsl")),
            Some(found)
        );
        assert_eq!(library_beside(&root.join("weave.wgsl")), None);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
