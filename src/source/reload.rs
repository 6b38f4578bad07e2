//! The hot-reload state machine: shader texts come in (file, editor), the one that compiles
//! and builds becomes the drawing shader, every other leaves its diagnostics and changes
//! nothing else. It knows nothing of the GPU: the app hands a candidate to the renderer and
//! reports back with [`Reload::accept`] or [`Reload::reject`].

use crate::shader::{self, CompiledShader, Composed, Diagnostic, SourceFile};
// web_time: std::time::Instant panics in the browser; on native it is std's.
use web_time::{Duration, Instant};

/// Where a text came from, for the status line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    File,
    Editor,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// The latest text is drawing.
    Current,
    /// The latest text failed; `good` (an older text) keeps drawing.
    Broken,
}

pub struct Reload {
    label: String,
    good: CompiledShader,
    errors: Vec<Diagnostic>,
    /// The latest text offered, good or not: the same text twice is not recompiled, unless
    /// the library changed since (`stale`).
    latest: String,
    stale: bool,
    /// The renderer's library the weave file is composed with.
    library: Vec<SourceFile>,
    /// The text `errors` belong to.
    errors_text: String,
    pub origin: Origin,
    /// Successful reloads so far (for the status line and tests).
    pub reloads: u64,
    /// How long naga took on the latest text.
    compile_time: Option<Duration>,
}

impl Reload {
    /// Starts with `initial` drawing (it must already be on the GPU).
    pub fn new(label: &str, initial: CompiledShader) -> Reload {
        Reload {
            label: label.to_string(),
            latest: initial.user_source.clone(),
            stale: false,
            library: shader::compose::library(),
            good: initial,
            errors: Vec::new(),
            errors_text: String::new(),
            origin: Origin::File,
            reloads: 0,
            compile_time: None,
        }
    }

    /// The shader that draws: the last one that compiled and built.
    pub fn good(&self) -> &CompiledShader {
        &self.good
    }

    /// Diagnostics of the latest text (empty when it is the one drawing).
    pub fn errors(&self) -> &[Diagnostic] {
        &self.errors
    }

    /// The text the diagnostics were found in.
    pub fn errors_text(&self) -> &str {
        &self.errors_text
    }

    pub fn status(&self) -> Status {
        if self.errors.is_empty() {
            Status::Current
        } else {
            Status::Broken
        }
    }

    /// Whether `text` differs from the latest one offered (only a new text is compiled).
    fn is_new(&self, text: &str) -> bool {
        self.stale || text != self.latest
    }

    /// The latest text offered.
    pub fn latest(&self) -> &str {
        &self.latest
    }

    /// The library from now on (the files on disk, as they change); the next text offered
    /// is compiled with it even where it is the latest. False where it is the same.
    pub fn set_library(&mut self, library: Vec<SourceFile>) -> bool {
        if library == self.library {
            return false;
        }
        self.library = library;
        self.stale = true;
        true
    }

    /// The library the weave file is composed with.
    pub fn library(&self) -> &[SourceFile] {
        &self.library
    }

    /// The program `text` makes with the library: what the GPU builds for it.
    pub fn program(&self, text: &str) -> String {
        let user = SourceFile {
            name: self.label.clone(),
            text: text.to_string(),
        };
        Composed::new(user, self.library.clone()).text
    }

    /// A new text: the compiled shader to hand to the renderer, or None (unchanged text, or
    /// naga refused it, in which case [`Reload::errors`] says why).
    pub fn offer(&mut self, text: &str, origin: Origin) -> Option<CompiledShader> {
        if !self.is_new(text) {
            return None;
        }
        self.latest = text.to_string();
        self.stale = false;
        self.origin = origin;
        let started = Instant::now();
        let user = SourceFile {
            name: self.label.clone(),
            text: text.to_string(),
        };
        let compiled = shader::compile_files(user, self.library.clone());
        self.compile_time = Some(started.elapsed());
        match compiled {
            Ok(compiled) => Some(compiled),
            Err(errors) => {
                self.errors = errors;
                self.errors_text = text.to_string();
                None
            }
        }
    }

    /// [`Reload::offer`] on a second thread while `build` (the GPU's side of the same text)
    /// runs on this one: a reload waits for the slower of the two, not for both in turn.
    /// `build` runs only for a new text; its result comes back with the compiled shader.
    /// A browser has no thread to spare: there naga goes first, and a text it refuses never
    /// reaches the page's GPU.
    pub fn offer_while<B>(
        &mut self,
        text: &str,
        origin: Origin,
        build: impl FnOnce() -> B,
    ) -> Option<(CompiledShader, B)> {
        if !self.is_new(text) {
            return None;
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            // `compiled` is None where no thread could start.
            let (compiled, built) = std::thread::scope(|s| {
                let naga = std::thread::Builder::new()
                    .name("punos naga".into())
                    .spawn_scoped(s, || self.offer(text, origin));
                let built = build();
                // `compile` turns naga's panics into diagnostics; nothing else panics there.
                (naga.ok().map(|n| n.join().unwrap_or(None)), built)
            });
            let compiled = match compiled {
                Some(compiled) => compiled,
                None => self.offer(text, origin),
            };
            Some((compiled?, built))
        }
        #[cfg(target_arch = "wasm32")]
        {
            let compiled = self.offer(text, origin)?;
            Some((compiled, build()))
        }
    }

    /// How long naga took on the latest text offered.
    pub fn compile_time(&self) -> Option<Duration> {
        self.compile_time
    }

    /// The renderer built `shader`: it draws from now on.
    pub fn accept(&mut self, shader: CompiledShader) {
        self.good = shader;
        self.errors.clear();
        self.errors_text.clear();
        self.reloads += 1;
    }

    /// The GPU refused a shader naga accepted: keep the old one, show why.
    pub fn reject(&mut self, shader: &CompiledShader, message: String) {
        self.errors = vec![Diagnostic::at(
            &self.label,
            1,
            1,
            format!("the GPU refused the shader: {message}"),
        )];
        self.errors_text = shader.user_source.clone();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn initial() -> CompiledShader {
        shader::compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap()
    }

    #[test]
    fn good_broken_good() {
        let mut r = Reload::new("weave.wgsl", initial());
        let first_hash = r.good().hash.clone();
        // The same text again does nothing.
        assert!(r.offer(crate::DEFAULT_SHADER, Origin::File).is_none());
        assert_eq!(r.status(), Status::Current);

        let broken = crate::DEFAULT_SHADER.replacen(
            "let r = params.weave.r;",
            "let r = params.weave.r - ;",
            1,
        );
        let line = broken.lines().position(|l| l.contains("r - ;")).unwrap() as u32 + 1;
        assert!(r.offer(&broken, Origin::Editor).is_none());
        assert_eq!(r.status(), Status::Broken);
        assert_eq!(r.errors()[0].line, line);
        assert!(r.errors()[0].column > 1);
        assert!(r.errors()[0].snippet.contains("r - ;"));
        assert_eq!(r.good().hash, first_hash, "the last good shader stays");
        assert_eq!(r.errors_text(), broken);

        let fixed =
            crate::DEFAULT_SHADER.replace("default=0.78,0.66,0.36", "default=0.7,0.66,0.36");
        let next = r.offer(&fixed, Origin::File).expect("compiles");
        r.accept(next);
        assert_eq!(r.status(), Status::Current);
        assert!(r.errors().is_empty());
        assert_ne!(r.good().hash, first_hash);
        assert_eq!(r.reloads, 1);
    }

    #[test]
    fn a_gpu_refusal_keeps_the_old_shader() {
        let mut r = Reload::new("weave.wgsl", initial());
        let text =
            crate::DEFAULT_SHADER.replace("default=0.78,0.66,0.36", "default=0.75,0.66,0.36");
        let candidate = r.offer(&text, Origin::File).unwrap();
        r.reject(&candidate, "device lost".into());
        assert_eq!(r.status(), Status::Broken);
        assert!(r.errors()[0].message.contains("device lost"));
        assert_eq!(r.good().hash, shader::program_hash(crate::DEFAULT_SHADER));
    }

    #[test]
    fn offer_while_builds_beside_naga_and_only_for_a_new_text() {
        let mut r = Reload::new("weave.wgsl", initial());
        let mut builds = 0;
        assert!(r
            .offer_while(crate::DEFAULT_SHADER, Origin::File, || builds += 1)
            .is_none());
        assert_eq!(builds, 0, "the same text builds nothing");

        let text =
            crate::DEFAULT_SHADER.replace("default=0.78,0.66,0.36", "default=0.72,0.66,0.36");
        let (compiled, built_on) = r
            .offer_while(&text, Origin::File, std::thread::current)
            .expect("compiles");
        assert_eq!(compiled.user_source, text);
        assert_eq!(
            built_on.id(),
            std::thread::current().id(),
            "the GPU side runs on the caller's thread"
        );
        assert!(r.compile_time().is_some());

        let broken = text.replacen("let r = params.weave.r;", "let r = params.weave.r - ;", 1);
        assert!(r
            .offer_while(&broken, Origin::Editor, || builds += 1)
            .is_none());
        assert_eq!(builds, 1, "a new text is built even if naga refuses it");
        assert_eq!(r.status(), Status::Broken);
        assert!(r.errors()[0].snippet.contains("r - ;"));
    }
}
