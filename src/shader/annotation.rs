//! The `// @ui` and `// @effect` comments: finding them in the source and parsing them
//! (format documented at the top of `shaders/weave.wgsl`).

use std::collections::BTreeMap;

/// One parsed `// @ui` annotation, before it is matched with the field's type.
#[derive(Default)]
pub(super) struct Annotation {
    pub label: Option<String>,
    pub range: Option<(f32, f32)>,
    pub default: Option<String>,
    pub options: Option<Vec<String>>,
    pub log: bool,
    /// `step=S`: the slider moves in steps of S.
    pub step: Option<f32>,
    pub toggle: bool,
    pub color: bool,
    /// `effect=NAME[:option]` on a parameter.
    pub effect: Option<(String, Option<String>)>,
    /// `tangents` (None inside) or `tangents=a|b` on an effect.
    pub tangents: Option<Option<Vec<String>>>,
}

/// What is wrong with a `// @ui` or `// @effect` annotation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AnnotationError {
    #[error("expected a key before `=`")]
    MissingKey,
    #[error("unterminated quote in `{0}`")]
    UnterminatedQuote(String),
    #[error("`{0}` needs a value")]
    MissingValue(String),
    #[error("range `{0}` is not LO..HI")]
    RangeForm(String),
    #[error("range `{0}` needs finite LO <= HI")]
    RangeBounds(String),
    #[error("options `{0}` has an empty name")]
    EmptyOption(String),
    #[error("step `{0}` needs a finite number above 0")]
    Step(String),
    #[error("unknown annotation key `{0}`")]
    UnknownKey(String),
}

/// Splits `key=value key="quoted value" flag` into pairs.
pub(super) fn annotation_tokens(
    text: &str,
) -> Result<Vec<(String, Option<String>)>, AnnotationError> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        let Some(_) = chars.peek() else { break };
        let key: String =
            std::iter::from_fn(|| chars.next_if(|c| !c.is_whitespace() && *c != '=')).collect();
        if key.is_empty() {
            return Err(AnnotationError::MissingKey);
        }
        if chars.next_if_eq(&'=').is_none() {
            out.push((key, None));
            continue;
        }
        let value: String = if chars.next_if_eq(&'"').is_some() {
            let v: String = std::iter::from_fn(|| chars.next_if(|c| *c != '"')).collect();
            if chars.next().is_none() {
                return Err(AnnotationError::UnterminatedQuote(key));
            }
            v
        } else {
            std::iter::from_fn(|| chars.next_if(|c| !c.is_whitespace())).collect()
        };
        out.push((key, Some(value)));
    }
    Ok(out)
}

pub(super) fn parse_annotation(text: &str) -> Result<Annotation, AnnotationError> {
    let mut a = Annotation::default();
    for (key, value) in annotation_tokens(text)? {
        let need = |v: Option<String>| v.ok_or_else(|| AnnotationError::MissingValue(key.clone()));
        match key.as_str() {
            "label" => a.label = Some(need(value)?),
            "default" => a.default = Some(need(value)?),
            "range" => {
                let v = need(value)?;
                let (lo, hi) = v
                    .split_once("..")
                    .ok_or_else(|| AnnotationError::RangeForm(v.clone()))?;
                let parse = |s: &str| s.parse::<f32>().ok().filter(|f| f.is_finite());
                match (parse(lo), parse(hi)) {
                    (Some(lo), Some(hi)) if lo <= hi => a.range = Some((lo, hi)),
                    _ => return Err(AnnotationError::RangeBounds(v)),
                }
            }
            "options" => {
                let v = need(value)?;
                let options: Vec<String> = v.split('|').map(str::to_string).collect();
                if options.iter().any(String::is_empty) {
                    return Err(AnnotationError::EmptyOption(v));
                }
                a.options = Some(options);
            }
            "step" => {
                let v = need(value)?;
                match v.parse::<f32>() {
                    Ok(s) if s.is_finite() && s > 0.0 => a.step = Some(s),
                    _ => return Err(AnnotationError::Step(v)),
                }
            }
            "log" => a.log = true,
            "toggle" => a.toggle = true,
            "color" => a.color = true,
            "effect" => {
                let v = need(value)?;
                a.effect = Some(match v.split_once(':') {
                    Some((name, option)) => (name.to_string(), Some(option.to_string())),
                    None => (v, None),
                });
            }
            "tangents" => {
                a.tangents = Some(value.map(|v| v.split('|').map(str::to_string).collect()))
            }
            _ => return Err(AnnotationError::UnknownKey(key)),
        }
    }
    Ok(a)
}

/// The `// @ui` line above each field of `struct <name>`, by field name, with the byte
/// offset of the annotation text (for error locations).
pub(super) fn annotations_in(source: &str, struct_name: &str) -> BTreeMap<String, (usize, String)> {
    let mut found = BTreeMap::new();
    let header = format!("struct {struct_name}");
    let mut offset = 0;
    let mut inside = false;
    let mut pending: Option<(usize, String)> = None;
    for line in source.split_inclusive('\n') {
        let trimmed = line.trim();
        if !inside {
            if trimmed.starts_with(&header) && trimmed[header.len()..].trim_start().starts_with('{')
            {
                inside = true;
            }
        } else if trimmed.starts_with('}') {
            break;
        } else if let Some(rest) = trimmed.strip_prefix("// @ui") {
            let start = offset + line.find("// @ui").unwrap_or(0) + "// @ui".len();
            pending = Some((start, rest.to_string()));
        } else if let Some((name, _)) = trimmed.split_once(':') {
            if !trimmed.starts_with("//") {
                if let Some(p) = pending.take() {
                    found.insert(name.trim().to_string(), p);
                }
            }
        }
        offset += line.len();
    }
    found
}

/// The `// @effect` line above each `override` declaration, by name, with the byte offset of
/// the annotation text.
pub(super) fn effect_annotations(source: &str) -> BTreeMap<String, (usize, String)> {
    let mut found = BTreeMap::new();
    let mut offset = 0;
    let mut pending: Option<(usize, String)> = None;
    for line in source.split_inclusive('\n') {
        let trimmed = line.trim();
        if let Some(rest) = trimmed.strip_prefix("// @effect") {
            let start = offset + line.find("// @effect").unwrap_or(0) + "// @effect".len();
            pending = Some((start, rest.to_string()));
        } else if let Some(rest) = trimmed.strip_prefix("override ") {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if let Some(p) = pending.take() {
                found.insert(name, p);
            }
        } else if !trimmed.starts_with("//") {
            pending = None;
        }
        offset += line.len();
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_handle_quotes_and_flags() {
        let t = annotation_tokens(r#"label="Overall scale" range=0..1 log"#).unwrap();
        assert_eq!(t[0], ("label".into(), Some("Overall scale".into())));
        assert_eq!(t[1], ("range".into(), Some("0..1".into())));
        assert_eq!(t[2], ("log".into(), None));
        assert!(annotation_tokens(r#"label="open"#).is_err());
    }

    #[test]
    fn bad_annotations_are_errors() {
        assert!(parse_annotation("range=5..1").is_err());
        assert!(parse_annotation("range=0..inf").is_err());
        assert!(parse_annotation("colour").is_err());
        assert!(parse_annotation("options=a||b").is_err());
    }

    #[test]
    fn a_step_is_positive_and_finite() {
        assert_eq!(parse_annotation("step=0.5").unwrap().step, Some(0.5));
        for bad in [
            "step=0", "step=-1", "step=inf", "step=NaN", "step=x", "step",
        ] {
            assert!(parse_annotation(bad).is_err(), "{bad}");
        }
    }
}
