//! The weave file's `// @pattern` line: the repeat's frequency per axis, its threads, and the
//! analytic filter it claims.
//!
//! ```text
//! // @pattern frequency_x="so / (tau * sa)" frequency_y="so / (tau * se)" threads=2,2 [analytic=plain_weave roundness="r"]
//! ```
//!
//! A frequency is in repeats per pattern unit: an expression of the `Weave` fields with
//! `+ - * / ( )`, numbers, `pi` and `tau`. The CPU evaluates it in double-double (the phase
//! reduction needs the frequency beyond f64, see `phase::reduce_offset`), so the shader and
//! the CPU use the one frequency the file declares, whatever its parameters are called.

use crate::double_double::DoubleDouble;

/// The most threads a repeat holds along either axis (`threads=N,M`). The general filter's maps
/// hold a thread in at least `PREFILTER_SIDE / MAX_THREADS` texels (`gpu::prefilter`).
pub const MAX_THREADS: u32 = 64;

/// An arithmetic expression over parameter names.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Number(f64),
    Name(String),
    Neg(Box<Expr>),
    Binary(Box<Expr>, char, Box<Expr>),
}

/// What is wrong with a `@pattern` line.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PatternDeclError {
    #[error("the weave file needs one `// @pattern frequency_x=\"...\" frequency_y=\"...\" threads=N,M` line (the repeat per axis)")]
    Missing,
    #[error("more than one `// @pattern` line")]
    Twice,
    #[error("`@pattern` needs `{0}`")]
    MissingKey(&'static str),
    #[error("unknown `@pattern` key `{0}`")]
    UnknownKey(String),
    #[error("`{key}`: {why} in `{text}`")]
    Expression {
        key: String,
        text: String,
        why: String,
    },
    #[error("`{key}`: `{name}` is not an f32 field of `Weave` or `Params` (nor pi or tau)")]
    UnknownName { key: String, name: String },
    #[error("`threads={0}` needs two whole numbers from 1 to {MAX_THREADS}, as `threads=2,2`")]
    Threads(String),
    #[error("`analytic={0}`: the only analytic filter is `plain_weave`")]
    UnknownAnalytic(String),
    #[error(
        "`analytic=plain_weave` needs `roundness=\"EXPR\"` and `threads=2,2` (the plain weave's)"
    )]
    PlainWeaveShape,
    #[error(transparent)]
    Annotation(#[from] super::annotation::AnnotationError),
}

impl PatternDeclError {
    /// Where in the line's text `text` the error lies, where it names a place: the key's
    /// value for a bad name (the name itself) or expression, the key for an unknown one.
    pub fn offset_in(&self, text: &str) -> Option<usize> {
        let key_at = |key: &str| text.find(&format!("{key}="));
        match self {
            PatternDeclError::UnknownName { key, name } => {
                let value = key_at(key)? + key.len() + 1;
                let name_at = text[value..]
                    .match_indices(name.as_str())
                    .map(|(at, _)| value + at)
                    .find(|&at| {
                        let word = |c: char| c.is_alphanumeric() || c == '_';
                        let before = text[..at].chars().next_back().is_none_or(|c| !word(c));
                        let after = text[at + name.len()..]
                            .chars()
                            .next()
                            .is_none_or(|c| !word(c));
                        before && after
                    });
                Some(name_at.unwrap_or(value))
            }
            PatternDeclError::Expression { key, .. } => key_at(key).map(|at| at + key.len() + 1),
            PatternDeclError::UnknownKey(key) => key_at(key),
            _ => None,
        }
    }
}

/// The analytic filter a weave file claims.
#[derive(Clone, Debug, PartialEq)]
pub enum Analytic {
    /// The seed's plain weave, sin(a + pi floor(sin e)) + r |sin e|, with its roundness r.
    PlainWeave { roundness: Expr },
}

/// The weave file's declaration of its repeat.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternDecl {
    /// Repeats per pattern unit along x and y.
    pub frequency: [Expr; 2],
    /// Threads per repeat along x (warp) and y (weft).
    pub threads: [u32; 2],
    pub analytic: Option<Analytic>,
}

/// The `// @pattern` line of `source`: its byte offset (of the text after the marker) and text.
pub fn pattern_line(source: &str) -> Result<(usize, String), PatternDeclError> {
    let mut found = None;
    let mut offset = 0;
    for line in source.split_inclusive('\n') {
        if let Some(rest) = line.trim_start().strip_prefix("// @pattern") {
            if found.is_some() {
                return Err(PatternDeclError::Twice);
            }
            let at = offset + line.find("// @pattern").unwrap_or(0) + "// @pattern".len();
            found = Some((at, rest.trim_end().to_string()));
        }
        offset += line.len();
    }
    found.ok_or(PatternDeclError::Missing)
}

impl PatternDecl {
    /// Parses the text of a `@pattern` line; `is_float` says which names are f32 parameters.
    pub fn parse(text: &str, is_float: impl Fn(&str) -> bool) -> Result<Self, PatternDeclError> {
        let (mut fx, mut fy, mut threads, mut analytic, mut roundness) =
            (None, None, None, None, None);
        for (key, value) in super::annotation::annotation_tokens(text)? {
            let value = value.unwrap_or_default();
            let expr = |key: &str| -> Result<Expr, PatternDeclError> {
                let e = parse_expr(&value).map_err(|why| PatternDeclError::Expression {
                    key: key.to_string(),
                    text: value.clone(),
                    why,
                })?;
                if let Some(name) = e.names().into_iter().find(|n| !is_float(n)) {
                    return Err(PatternDeclError::UnknownName {
                        key: key.to_string(),
                        name,
                    });
                }
                Ok(e)
            };
            match key.as_str() {
                "frequency_x" => fx = Some(expr("frequency_x")?),
                "frequency_y" => fy = Some(expr("frequency_y")?),
                "roundness" => roundness = Some(expr("roundness")?),
                "threads" => {
                    let parsed: Option<Vec<u32>> =
                        value.split(',').map(|n| n.trim().parse().ok()).collect();
                    threads = match parsed.as_deref() {
                        Some(&[x, y])
                            if (1..=MAX_THREADS).contains(&x) && (1..=MAX_THREADS).contains(&y) =>
                        {
                            Some([x, y])
                        }
                        _ => return Err(PatternDeclError::Threads(value)),
                    };
                }
                "analytic" => analytic = Some(value),
                _ => return Err(PatternDeclError::UnknownKey(key)),
            }
        }
        let threads = threads.ok_or(PatternDeclError::MissingKey("threads=N,M"))?;
        let analytic = match (analytic.as_deref(), roundness) {
            (None, None) => None,
            (Some("plain_weave"), Some(roundness)) if threads == [2, 2] => {
                Some(Analytic::PlainWeave { roundness })
            }
            (Some("plain_weave") | None, _) => return Err(PatternDeclError::PlainWeaveShape),
            (Some(other), _) => return Err(PatternDeclError::UnknownAnalytic(other.to_string())),
        };
        Ok(PatternDecl {
            frequency: [
                fx.ok_or(PatternDeclError::MissingKey("frequency_x=\"EXPR\""))?,
                fy.ok_or(PatternDeclError::MissingKey("frequency_y=\"EXPR\""))?,
            ],
            threads,
            analytic,
        })
    }
}

impl Expr {
    /// The parameter names it reads (not pi or tau).
    pub fn names(&self) -> Vec<String> {
        match self {
            Expr::Number(_) => Vec::new(),
            Expr::Name(n) if n == "pi" || n == "tau" => Vec::new(),
            Expr::Name(n) => vec![n.clone()],
            Expr::Neg(e) => e.names(),
            Expr::Binary(a, _, b) => [a.names(), b.names()].concat(),
        }
    }

    /// Its value in double-double, each parameter's value from `value`.
    pub fn eval(&self, value: &impl Fn(&str) -> f64) -> DoubleDouble {
        match self {
            Expr::Number(v) => DoubleDouble::from(*v),
            Expr::Name(n) if n == "tau" => DoubleDouble::TAU,
            Expr::Name(n) if n == "pi" => DoubleDouble::TAU.mul_f64(0.5),
            Expr::Name(n) => DoubleDouble::from(value(n)),
            Expr::Neg(e) => -e.eval(value),
            Expr::Binary(a, op, b) => {
                let (a, b) = (a.eval(value), b.eval(value));
                match op {
                    '+' => a + b,
                    '-' => a - b,
                    '*' => a * b,
                    _ => a / b,
                }
            }
        }
    }
}

/// Parses `+ - * / ( )`, numbers and names, with the usual precedence.
pub fn parse_expr(text: &str) -> Result<Expr, String> {
    let tokens = tokenize(text)?;
    let mut p = Parser { tokens, at: 0 };
    let e = p.sum()?;
    match p.tokens.get(p.at) {
        None => Ok(e),
        Some(t) => Err(format!("unexpected `{t}`")),
    }
}

fn tokenize(text: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    while let Some(&c) = chars.peek() {
        if c.is_whitespace() {
            chars.next();
        } else if "+-*/()".contains(c) {
            out.push(c.to_string());
            chars.next();
        } else if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
            let word: String = std::iter::from_fn(|| {
                chars.next_if(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
            })
            .collect();
            out.push(word);
        } else {
            return Err(format!("unexpected `{c}`"));
        }
    }
    if out.is_empty() {
        return Err("an empty expression".into());
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<String>,
    at: usize,
}

impl Parser {
    fn peek(&self) -> Option<&str> {
        self.tokens.get(self.at).map(String::as_str)
    }

    fn sum(&mut self) -> Result<Expr, String> {
        let mut e = self.product()?;
        while let Some(op @ ("+" | "-")) = self.peek() {
            let op = op.chars().next().expect("one char");
            self.at += 1;
            e = Expr::Binary(Box::new(e), op, Box::new(self.product()?));
        }
        Ok(e)
    }

    fn product(&mut self) -> Result<Expr, String> {
        let mut e = self.unary()?;
        while let Some(op @ ("*" | "/")) = self.peek() {
            let op = op.chars().next().expect("one char");
            self.at += 1;
            e = Expr::Binary(Box::new(e), op, Box::new(self.unary()?));
        }
        Ok(e)
    }

    fn unary(&mut self) -> Result<Expr, String> {
        let token = self.peek().ok_or("an expression ends early")?.to_string();
        self.at += 1;
        match token.as_str() {
            "-" => Ok(Expr::Neg(Box::new(self.unary()?))),
            "(" => {
                let e = self.sum()?;
                if self.peek() != Some(")") {
                    return Err("a `(` without its `)`".into());
                }
                self.at += 1;
                Ok(e)
            }
            t if t.starts_with(|c: char| c.is_ascii_digit() || c == '.') => t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Expr::Number)
                .ok_or_else(|| format!("`{t}` is not a number")),
            t if t.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') => {
                Ok(Expr::Name(t.to_string()))
            }
            t => Err(format!("unexpected `{t}`")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(text: &str, so: f64) -> f64 {
        parse_expr(text)
            .unwrap()
            .eval(&|n| if n == "so" { so } else { 2.0 })
            .to_f64()
    }

    #[test]
    fn expressions_follow_precedence() {
        assert_eq!(eval("1 + 2 * 3", 0.0), 7.0);
        assert_eq!(eval("(1 + 2) * 3", 0.0), 9.0);
        assert_eq!(eval("-so / 4 - 1", 8.0), -3.0);
        assert_eq!(eval("so / (tau * sa)", std::f64::consts::TAU * 6.0), 3.0);
        for bad in ["", "1 +", "(1", "1 )", "so $ 2", "1e999"] {
            assert!(parse_expr(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_frequency_is_double_double() {
        // so / (tau sa) as the seed's twin computes it, to the last bits.
        let e = parse_expr("so / (tau * sa)").unwrap();
        let v = e.eval(&|n| if n == "so" { 1404.4899 } else { 0.1930231 });
        let want = DoubleDouble::from(1404.4899) / DoubleDouble::TAU.mul_f64(0.1930231);
        assert!(((v - want).to_f64()).abs() <= 1e-28 * want.to_f64());
    }

    #[test]
    fn declarations_name_what_is_wrong() {
        let floats = |n: &str| ["so", "sa", "se", "r"].contains(&n);
        let ok = PatternDecl::parse(
            r#"frequency_x="so / (tau * sa)" frequency_y="so/(tau*se)" threads=2,2 analytic=plain_weave roundness="r""#,
            floats,
        )
        .unwrap();
        assert_eq!(ok.threads, [2, 2]);
        assert!(ok.analytic.is_some());
        let err = |t: &str| PatternDecl::parse(t, floats).unwrap_err();
        assert_eq!(
            err(r#"frequency_x="so" frequency_y="q" threads=2,2"#),
            PatternDeclError::UnknownName {
                key: "frequency_y".into(),
                name: "q".into()
            }
        );
        assert!(matches!(
            err(r#"frequency_x="so" frequency_y="so" threads=0,2"#),
            PatternDeclError::Threads(_)
        ));
        assert!(matches!(
            err(r#"frequency_x="so" threads=2,2"#),
            PatternDeclError::MissingKey(_)
        ));
        assert_eq!(
            err(
                r#"frequency_x="so" frequency_y="so" threads=4,4 analytic=plain_weave roundness="r""#
            ),
            PatternDeclError::PlainWeaveShape
        );
        assert_eq!(pattern_line("x\n"), Err(PatternDeclError::Missing));
    }
}
