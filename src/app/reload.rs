//! The hot-reload state machine: shader texts come in (file, editor), the one that compiles
//! and builds becomes the drawing shader, every other leaves its diagnostics and changes
//! nothing else. It knows nothing of the GPU: the app hands a candidate to the renderer and
//! reports back with [`Reload::accept`] or [`Reload::reject`].

use crate::shader::{self, CompiledShader, Diagnostic};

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
    /// Hash of the latest text offered, good or not: the same text twice is not recompiled.
    latest: String,
    /// The text `errors` belong to.
    errors_text: String,
    pub origin: Origin,
    /// Successful reloads so far (for the status line and tests).
    pub reloads: u64,
}

impl Reload {
    /// Starts with `initial` drawing (it must already be on the GPU).
    pub fn new(label: &str, initial: CompiledShader) -> Reload {
        Reload {
            label: label.to_string(),
            latest: initial.hash.clone(),
            good: initial,
            errors: Vec::new(),
            errors_text: String::new(),
            origin: Origin::File,
            reloads: 0,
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

    pub fn set_label(&mut self, label: &str) {
        self.label = label.to_string();
    }

    /// A new text: the compiled shader to hand to the renderer, or None (unchanged text, or
    /// naga refused it, in which case [`Reload::errors`] says why).
    pub fn offer(&mut self, text: &str, origin: Origin) -> Option<CompiledShader> {
        let hash = shader::source_hash(text);
        if hash == self.latest {
            return None;
        }
        self.latest = hash;
        self.origin = origin;
        match shader::compile(&self.label, text) {
            Ok(compiled) => Some(compiled),
            Err(errors) => {
                self.errors = errors;
                self.errors_text = text.to_string();
                None
            }
        }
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
        self.errors_text = shader.source.clone();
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

        let broken = crate::DEFAULT_SHADER.replacen("let x_lo = x - x_hi;", "let x_lo = x - ;", 1);
        let line = broken.lines().position(|l| l.contains("x - ;")).unwrap() as u32 + 1;
        assert!(r.offer(&broken, Origin::Editor).is_none());
        assert_eq!(r.status(), Status::Broken);
        assert_eq!(r.errors()[0].line, line);
        assert!(r.errors()[0].column > 1);
        assert!(r.errors()[0].snippet.contains("x - ;"));
        assert_eq!(r.good().hash, first_hash, "the last good shader stays");
        assert_eq!(r.errors_text(), broken);

        let fixed = crate::DEFAULT_SHADER.replace("default=0.12", "default=0.2");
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
        let text = crate::DEFAULT_SHADER.replace("default=0.12", "default=0.3");
        let candidate = r.offer(&text, Origin::File).unwrap();
        r.reject(&candidate, "device lost".into());
        assert_eq!(r.status(), Status::Broken);
        assert!(r.errors()[0].message.contains("device lost"));
        assert_eq!(r.good().hash, shader::source_hash(crate::DEFAULT_SHADER));
    }
}
