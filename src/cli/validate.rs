//! `punos validate`: the shader checked the way the renderer needs it.

use clap::ValueEnum;
use punos::shader::{self, Diagnostic};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Text,
    Json,
    /// GitHub Actions workflow commands: `::error file=F,line=L,col=C::message`.
    Github,
}

pub fn print_diagnostics(diagnostics: &[Diagnostic], format: Format) {
    for d in diagnostics {
        match format {
            Format::Json => println!("{}", d.to_json()),
            Format::Text => println!("{d}"),
            Format::Github => println!("{}", punos::github::diagnostic(d)),
        }
    }
    if format == Format::Text {
        for d in diagnostics.iter().filter(|d| !d.snippet.is_empty()) {
            println!("\n{}", d.snippet);
        }
    }
}

pub fn run(file: &Path, format: Format) -> ExitCode {
    let label = file.display().to_string();
    let started = Instant::now();
    let result = match std::fs::read(file) {
        Err(e) => Err(vec![Diagnostic::at(
            &label,
            1,
            1,
            format!("cannot read the shader: {e}"),
        )]),
        Ok(bytes) => match String::from_utf8(bytes) {
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(&e.as_bytes()[..at]).into_owned();
                let file = shader::SourceFile {
                    name: label.clone(),
                    text,
                };
                Err(vec![
                    shader::Composed::new(file, Vec::new()).at(at, "the shader is not valid UTF-8")
                ])
            }
            Ok(source) => shader::compile_beside(&label, &source),
        },
    };
    match result {
        Ok(shader) => {
            if format == Format::Text {
                println!(
                    "{label}: valid ({} parameters, {} effects, {:.1} ms)",
                    shader.layout.fields.len(),
                    shader.layout.effects.len(),
                    started.elapsed().as_secs_f64() * 1e3
                );
            }
            ExitCode::SUCCESS
        }
        Err(diagnostics) => {
            print_diagnostics(&diagnostics, format);
            ExitCode::FAILURE
        }
    }
}
