//! Shader errors as users and scripts read them: `FILE:LINE:COL: message`, naga's
//! annotated snippet, and JSON.

use super::compose::Composed;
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
    /// The annotated line of the file it lies in (empty for punos's own checks without a
    /// span).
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

    /// naga's parse error, placed in the file (user's or library's) it points into.
    pub fn from_parse_error(program: &Composed, err: &naga::front::wgsl::ParseError) -> Self {
        let (span, label) = err.labels().next().map_or((0..0, ""), |(span, label)| {
            (span.to_range().unwrap_or(0..0), label)
        });
        program.at_span(span, err.message(), label)
    }

    /// naga's validation error, placed likewise, its message with the whole cause chain.
    pub fn from_validation_error(
        program: &Composed,
        err: &naga::WithSpan<naga::valid::ValidationError>,
    ) -> Self {
        // ValidationError's own text is shallow ("Function 'x' is invalid"); the cause
        // chain holds the useful part.
        let mut message = err.as_inner().to_string();
        let mut cause = std::error::Error::source(err.as_inner());
        while let Some(inner) = cause {
            message.push_str(": ");
            message.push_str(&inner.to_string());
            cause = inner.source();
        }
        match err.spans().next() {
            Some((span, label)) => program.at_span(span.to_range().unwrap_or(0..0), message, label),
            None => Diagnostic::at(&program.user().name, 1, 1, message),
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
