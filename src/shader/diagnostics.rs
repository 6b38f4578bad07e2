//! Shader errors as users and scripts read them: `FILE:LINE:COL: message`, naga's
//! annotated snippet, and JSON.

use serde::Serialize;
use std::fmt;

/// One problem with a shader, located in its source.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    pub file: String,
    /// 1-based; 1 when naga gives no location.
    pub line: u32,
    /// 1-based, in bytes of the line.
    pub column: u32,
    pub message: String,
    /// naga's annotated source excerpt (empty for punos's own checks without a span).
    #[serde(skip)]
    pub snippet: String,
}

impl Diagnostic {
    pub fn at(file: &str, line: u32, column: u32, message: impl Into<String>) -> Self {
        Diagnostic {
            file: file.to_string(),
            line,
            column,
            message: message.into(),
            snippet: String::new(),
        }
    }

    /// A diagnostic at a byte offset of `source`.
    pub fn at_offset(file: &str, source: &str, offset: usize, message: impl Into<String>) -> Self {
        let loc = naga::Span::new(offset as u32, offset as u32).location(source);
        Diagnostic::at(file, loc.line_number, loc.line_position, message)
    }

    pub fn from_parse_error(file: &str, source: &str, err: &naga::front::wgsl::ParseError) -> Self {
        let loc = err.location(source);
        Diagnostic {
            file: file.to_string(),
            line: loc.map_or(1, |l| l.line_number),
            column: loc.map_or(1, |l| l.line_position),
            message: err.message().to_string(),
            snippet: err.emit_to_string_with_path(source, file),
        }
    }

    pub fn from_validation_error(
        file: &str,
        source: &str,
        err: &naga::WithSpan<naga::valid::ValidationError>,
    ) -> Self {
        let loc = err.location(source);
        // ValidationError's own text is shallow ("Function 'x' is invalid"); the cause
        // chain holds the useful part.
        let mut message = err.as_inner().to_string();
        let mut cause = std::error::Error::source(err.as_inner());
        while let Some(inner) = cause {
            message.push_str(": ");
            message.push_str(&inner.to_string());
            cause = inner.source();
        }
        Diagnostic {
            file: file.to_string(),
            line: loc.map_or(1, |l| l.line_number),
            column: loc.map_or(1, |l| l.line_position),
            message,
            snippet: err.emit_to_string_with_path(source, file),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("diagnostic serialises")
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}
