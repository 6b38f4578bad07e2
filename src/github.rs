//! GitHub Actions workflow commands, so findings land on the line they are about in a pull
//! request: `::error file=F,line=L,col=C,title=T::message`.
//!
//! The runner splits a command at the first `::` after the name, the properties at `,` and
//! each at its first `=`, then undoes `%25`, `%0D`, `%0A` in the message and, in property
//! values, `%3A` and `%2C` too. So `%`, CR and LF are escaped everywhere, and `:` and `,`
//! in property values. [`parse`] reads a line back the same way, strictly (for tests).

use std::fmt::Write;

/// The severity of an annotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Error,
    Warning,
    Notice,
}

impl Level {
    fn command(self) -> &'static str {
        match self {
            Level::Error => "error",
            Level::Warning => "warning",
            Level::Notice => "notice",
        }
    }
}

/// Where an annotation points; every part optional.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Location {
    pub file: Option<String>,
    pub line: Option<u32>,
    pub col: Option<u32>,
    pub title: Option<String>,
}

/// Message text: `%`, CR and LF escaped.
pub fn escape_data(text: &str) -> String {
    text.replace('%', "%25")
        .replace('\r', "%0D")
        .replace('\n', "%0A")
}

/// A property value: as [`escape_data`], and `:` and `,` too.
pub fn escape_property(text: &str) -> String {
    escape_data(text).replace(':', "%3A").replace(',', "%2C")
}

/// One workflow command line (no line break at the end).
pub fn command(level: Level, at: &Location, message: &str) -> String {
    let mut properties = Vec::new();
    if let Some(file) = &at.file {
        properties.push(format!("file={}", escape_property(file)));
    }
    for (key, value) in [("line", at.line), ("col", at.col)] {
        if let Some(v) = value {
            properties.push(format!("{key}={v}"));
        }
    }
    if let Some(title) = &at.title {
        properties.push(format!("title={}", escape_property(title)));
    }
    let mut out = format!("::{}", level.command());
    if !properties.is_empty() {
        let _ = write!(out, " {}", properties.join(","));
    }
    let _ = write!(out, "::{}", escape_data(message));
    out
}

/// A shader diagnostic as an error on its line and column.
pub fn diagnostic(d: &crate::shader::Diagnostic) -> String {
    command(
        Level::Error,
        &Location {
            file: Some(d.file.clone()),
            line: Some(d.line),
            col: Some(d.column),
            title: None,
        },
        &d.message,
    )
}

/// A workflow command as the runner reads it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parsed {
    pub name: String,
    pub properties: Vec<(String, String)>,
    pub message: String,
}

impl Parsed {
    pub fn property(&self, key: &str) -> Option<&str> {
        self.properties
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Why a line is not a workflow command.
#[derive(Debug, thiserror::Error)]
pub enum ParseError {
    #[error("a raw line break ends the command early")]
    LineBreak,
    #[error("no leading ::")]
    NoPrefix,
    #[error("no :: before the message")]
    NoMessage,
    #[error("bad command name `{0}`")]
    Name(String),
    #[error("cut % escape")]
    CutEscape,
    #[error("unknown escape {0}")]
    Escape(String),
    #[error("property `{0}` has no =")]
    NoEquals(String),
    #[error("raw : in property `{0}`")]
    RawColon(String),
}

/// A workflow command read the way the runner reads one: name, properties split at `,`
/// and their first `=`, the message after the first `::` that follows the name, then
/// each `%XX` the grammar knows decoded in one left-to-right pass (`%0D %0A %25` in the
/// message; `%3A %2C` too in properties). Anything else is a parse error.
pub fn parse(line: &str) -> Result<Parsed, ParseError> {
    if line.contains(['\r', '\n']) {
        return Err(ParseError::LineBreak);
    }
    let rest = line.strip_prefix("::").ok_or(ParseError::NoPrefix)?;
    let end = rest.find("::").ok_or(ParseError::NoMessage)?;
    let (head, message) = (&rest[..end], &rest[end + 2..]);
    let (name, props) = head.split_once(' ').unwrap_or((head, ""));
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
        return Err(ParseError::Name(name.to_string()));
    }
    let decode = |text: &str, codes: &[(&str, char)]| -> Result<String, ParseError> {
        let mut out = String::new();
        let mut rest = text;
        while let Some(at) = rest.find('%') {
            out.push_str(&rest[..at]);
            let code = rest.get(at..at + 3).ok_or(ParseError::CutEscape)?;
            let (_, c) = codes
                .iter()
                .find(|(k, _)| *k == code)
                .ok_or_else(|| ParseError::Escape(code.to_string()))?;
            out.push(*c);
            rest = &rest[at + 3..];
        }
        out.push_str(rest);
        Ok(out)
    };
    let data = [("%25", '%'), ("%0D", '\r'), ("%0A", '\n')];
    let prop = [
        ("%25", '%'),
        ("%0D", '\r'),
        ("%0A", '\n'),
        ("%3A", ':'),
        ("%2C", ','),
    ];
    let mut properties = Vec::new();
    if !props.is_empty() {
        for p in props.split(',') {
            let (k, v) = p
                .split_once('=')
                .ok_or_else(|| ParseError::NoEquals(p.to_string()))?;
            if v.contains(':') {
                return Err(ParseError::RawColon(p.to_string()));
            }
            properties.push((k.to_string(), decode(v, &prop)?));
        }
    }
    Ok(Parsed {
        name: name.to_string(),
        properties,
        message: decode(message, &data)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOSTILE: [&str; 7] = [
        "plain",
        "100% sure",
        "two\nlines\r\nand CR",
        "a::b, c:d",
        "%0A literally, %25 too",
        "file,with:commas.wgsl",
        "",
    ];

    #[test]
    fn every_text_round_trips_through_the_grammar() {
        for file in HOSTILE {
            for message in HOSTILE {
                let at = Location {
                    file: Some(file.to_string()),
                    line: Some(12),
                    col: Some(3),
                    title: Some(format!("title: {message}")),
                };
                let line = command(Level::Warning, &at, message);
                let parsed = parse(&line).unwrap_or_else(|e| panic!("{line}: {e}"));
                assert_eq!(parsed.name, "warning");
                assert_eq!(parsed.message, message, "{line}");
                let expected = [
                    ("file", file.to_string()),
                    ("line", "12".into()),
                    ("col", "3".into()),
                    ("title", format!("title: {message}")),
                ];
                let got: Vec<(&str, String)> = parsed
                    .properties
                    .iter()
                    .map(|(k, v)| (k.as_str(), v.clone()))
                    .collect();
                assert_eq!(got, expected, "{line}");
            }
        }
        assert_eq!(
            command(Level::Error, &Location::default(), "m"),
            "::error::m"
        );
    }

    #[test]
    fn unescaped_text_breaks_the_grammar() {
        // The check above can fail: the same text without escaping does not parse back.
        let naive = |file: &str, message: &str| format!("::error file={file},line=1::{message}");
        for (file, message) in [
            ("a,b.wgsl", "m"),
            ("a:b.wgsl", "m"),
            ("a.wgsl", "two\nlines"),
            ("a.wgsl", "100%0A"),
        ] {
            let parsed = parse(&naive(file, message));
            let round_trips = parsed
                .as_ref()
                .is_ok_and(|p| p.property("file") == Some(file) && p.message == message);
            assert!(!round_trips, "{file} {message:?}: {parsed:?}");
        }
    }
}
