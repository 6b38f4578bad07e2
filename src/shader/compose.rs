//! One program from the user's weave file and the renderer's library (`shaders/lib/`).
//!
//! WGSL declarations at module scope may come in any order, so the program is the files one
//! after another; what composing must keep is where each line came from. [`Composed`] maps a
//! byte of the program back to its file, line and column, so every error names the place the
//! user (or the library) wrote it, and its snippet quotes that file.

use super::Diagnostic;

/// A shader source file: the name errors give it, and its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceFile {
    pub name: String,
    pub text: String,
}

/// The library modules, by role, in the order they are composed after the user's file (the
/// files of [`punos_files::LIBRARY_FILES`], as built into punos).
pub const LIBRARY: [(&str, &str); 10] = [
    (
        "shaders/lib/bindings.wgsl",
        include_str!("../../shaders/lib/bindings.wgsl"),
    ),
    (
        "shaders/lib/waves.wgsl",
        include_str!("../../shaders/lib/waves.wgsl"),
    ),
    (
        "shaders/lib/pattern.wgsl",
        include_str!("../../shaders/lib/pattern.wgsl"),
    ),
    (
        "shaders/lib/surface.wgsl",
        include_str!("../../shaders/lib/surface.wgsl"),
    ),
    (
        "shaders/lib/shading.wgsl",
        include_str!("../../shaders/lib/shading.wgsl"),
    ),
    (
        "shaders/lib/draft.wgsl",
        include_str!("../../shaders/lib/draft.wgsl"),
    ),
    (
        "shaders/lib/plain_weave.wgsl",
        include_str!("../../shaders/lib/plain_weave.wgsl"),
    ),
    (
        "shaders/lib/prefilter.wgsl",
        include_str!("../../shaders/lib/prefilter.wgsl"),
    ),
    (
        "shaders/lib/entry.wgsl",
        include_str!("../../shaders/lib/entry.wgsl"),
    ),
    (
        "shaders/lib/bake.wgsl",
        include_str!("../../shaders/lib/bake.wgsl"),
    ),
];

/// The library as built into punos.
pub fn library() -> Vec<SourceFile> {
    LIBRARY
        .iter()
        .map(|(name, text)| SourceFile {
            name: name.to_string(),
            text: text.to_string(),
        })
        .collect()
}

/// The library a weave file at `shader` is composed with: the files beside it on disk
/// ([`punos_files::library_beside`]), each named by its path, or the library built into
/// punos where there are none. A library file that cannot be read is a diagnostic at it.
#[cfg(not(target_arch = "wasm32"))]
pub fn library_for(shader: &std::path::Path) -> Result<Vec<SourceFile>, Diagnostic> {
    let Some(paths) = punos_files::library_beside(shader) else {
        return Ok(library());
    };
    paths
        .iter()
        .map(|path| {
            let name = path.display().to_string();
            match std::fs::read_to_string(path) {
                Ok(text) => Ok(SourceFile { name, text }),
                Err(e) => Err(Diagnostic::at(&name, 1, 1, format!("cannot read it: {e}"))),
            }
        })
        .collect()
}

/// The library with `from` replaced by `to` (once) in the module whose name ends with
/// `module`; None where that module has no `from`. For tests and benchmarks that compile a
/// variant of the renderer's machinery.
pub fn library_edited(module: &str, from: &str, to: &str) -> Option<Vec<SourceFile>> {
    let mut files = library();
    let file = files.iter_mut().find(|f| f.name.ends_with(module))?;
    if !file.text.contains(from) {
        return None;
    }
    file.text = file.text.replacen(from, to, 1);
    Some(files)
}

/// The program and where each of its files starts in it.
#[derive(Clone, Debug)]
pub struct Composed {
    pub text: String,
    files: Vec<SourceFile>,
    /// Byte offset of each file's first byte in `text`.
    starts: Vec<usize>,
}

/// A place in one of the files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Place<'a> {
    pub file: &'a str,
    /// 1-based.
    pub line: u32,
    /// 1-based, in bytes of the line.
    pub column: u32,
    /// The byte offset in that file.
    pub offset: usize,
}

impl Composed {
    /// The user's file first, then the library.
    pub fn new(user: SourceFile, library: Vec<SourceFile>) -> Composed {
        let mut text = String::new();
        let mut starts = Vec::new();
        let files: Vec<SourceFile> = std::iter::once(user).chain(library).collect();
        for f in &files {
            starts.push(text.len());
            text.push_str(&f.text);
            // Each file ends its last line, so the next starts on a line of its own.
            text.push('\n');
        }
        Composed {
            text,
            files,
            starts,
        }
    }

    /// The user's file.
    pub fn user(&self) -> &SourceFile {
        &self.files[0]
    }

    /// Where byte `offset` of the program was written.
    pub fn place(&self, offset: usize) -> Place<'_> {
        let offset = offset.min(self.text.len().saturating_sub(1));
        let i = self
            .starts
            .partition_point(|&s| s <= offset)
            .saturating_sub(1);
        let file = &self.files[i];
        let local = (offset - self.starts[i]).min(file.text.len());
        let before = &file.text[..floor_char_boundary(&file.text, local)];
        let line = before.matches('\n').count() as u32 + 1;
        let column = (before.len() - before.rfind('\n').map_or(0, |n| n + 1)) as u32 + 1;
        Place {
            file: &file.name,
            line,
            column,
            offset: local,
        }
    }

    /// The program's byte offset of the first `needle` in the user's file, else anywhere,
    /// outside line comments (the weave file's header names what it declares).
    pub fn find(&self, needle: &str) -> Option<usize> {
        find_in_code(&self.user().text, needle).or_else(|| find_in_code(&self.text, needle))
    }

    /// A diagnostic at byte `offset` of the program, with no snippet.
    pub fn at(&self, offset: usize, message: impl Into<String>) -> Diagnostic {
        let p = self.place(offset);
        Diagnostic::at(p.file, p.line, p.column, message)
    }

    /// A diagnostic at the program's span `range`, its snippet quoting the file it lies in
    /// with `label` under the span.
    pub fn at_span(
        &self,
        range: std::ops::Range<usize>,
        message: impl Into<String>,
        label: &str,
    ) -> Diagnostic {
        let message = message.into();
        let p = self.place(range.start);
        let file = &self
            .files
            .iter()
            .find(|f| f.name == p.file)
            .expect("placed")
            .text;
        let line_start = file[..p.offset].rfind('\n').map_or(0, |n| n + 1);
        let line_end = file[p.offset..]
            .find('\n')
            .map_or(file.len(), |n| p.offset + n);
        let line_text = &file[line_start..line_end];
        let width = (range.end.saturating_sub(range.start))
            .clamp(1, line_end.saturating_sub(p.offset).max(1));
        let gutter = " ".repeat(p.line.to_string().len());
        let caret_pad: String = line_text[..p.offset - line_start]
            .chars()
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        let snippet = format!(
            "error: {message}\n{gutter}--> {}:{}:{}\n{gutter} |\n{} | {line_text}\n{gutter} | {caret_pad}{} {label}",
            p.file,
            p.line,
            p.column,
            p.line,
            "^".repeat(width),
        );
        Diagnostic {
            snippet,
            ..Diagnostic::at(p.file, p.line, p.column, message)
        }
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The byte offset of the first `needle` in `text` that no `//` before it on its line
/// comments out.
fn find_in_code(text: &str, needle: &str) -> Option<usize> {
    text.match_indices(needle).map(|(at, _)| at).find(|&at| {
        let line_start = text[..at].rfind('\n').map_or(0, |n| n + 1);
        !text[line_start..at].contains("//")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> SourceFile {
        SourceFile {
            name: name.into(),
            text: text.into(),
        }
    }

    /// The library built in is the checkout's `shaders/lib/`, file for file, and read
    /// from disk beside the shipped weave file it is the same.
    #[test]
    fn the_built_in_library_is_the_one_on_disk() {
        let names: Vec<&str> = LIBRARY
            .iter()
            .map(|(name, _)| name.trim_start_matches("shaders/lib/"))
            .collect();
        assert_eq!(names, punos_files::LIBRARY_FILES);
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let on_disk = library_for(&root.join("shaders/weave.wgsl")).unwrap();
        let texts: Vec<&str> = on_disk.iter().map(|f| f.text.as_str()).collect();
        let built: Vec<&str> = LIBRARY.iter().map(|(_, text)| *text).collect();
        assert_eq!(texts, built);
        assert!(on_disk[0].name.ends_with("shaders/lib/bindings.wgsl"));
        // Elsewhere, the library built in.
        let elsewhere = library_for(&std::env::temp_dir().join("weave.wgsl")).unwrap();
        assert_eq!(elsewhere, library());
    }

    #[test]
    fn places_map_back_to_each_file() {
        let c = Composed::new(
            file("user.wgsl", "a\nbc"),
            vec![file("lib/x.wgsl", "x\n\nyz\n")],
        );
        let at = |needle: &str| c.place(c.text.find(needle).unwrap());
        assert_eq!(
            (at("bc").file, at("bc").line, at("bc").column),
            ("user.wgsl", 2, 1)
        );
        assert_eq!(c.place(c.text.find("bc").unwrap() + 1).column, 2);
        let yz = at("yz");
        assert_eq!((yz.file, yz.line, yz.column), ("lib/x.wgsl", 3, 1));
    }

    #[test]
    fn a_location_is_found_in_code_not_in_a_comment() {
        let c = Composed::new(
            file(
                "user.wgsl",
                "// fn weave_pattern: the weave\nstruct S {}\nfn weave_pattern() {}\n",
            ),
            vec![file("lib/x.wgsl", "// fn g\nfn g() {}\n")],
        );
        let at = |needle: &str| c.place(c.find(needle).unwrap());
        assert_eq!(
            (at("fn weave_pattern").line, at("fn weave_pattern").column),
            (3, 1)
        );
        let g = at("fn g");
        assert_eq!((g.file, g.line), ("lib/x.wgsl", 2));
        assert!(c.find("fn h").is_none());
    }

    #[test]
    fn a_snippet_quotes_its_own_file() {
        let c = Composed::new(
            file("user.wgsl", "fn f() {}\n"),
            vec![file("lib/x.wgsl", "\nlet broken = ;\n")],
        );
        let at = c.text.find("= ;").unwrap();
        let d = c.at_span(at..at + 3, "expected expression", "here");
        assert_eq!((d.file.as_str(), d.line, d.column), ("lib/x.wgsl", 2, 12));
        assert!(d.snippet.contains("2 | let broken = ;"), "{}", d.snippet);
        assert!(d.snippet.contains("lib/x.wgsl:2:12"), "{}", d.snippet);
    }
}
