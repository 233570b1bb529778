//! Library errors. Input problems say which file, line and field is wrong; nothing here panics on bad data.

use std::fmt;
use std::path::PathBuf;

/// A number from the user's input as a message shows it: as written where that is short, with an exponent
/// where `{}` would print hundreds of digits (1e300) or a long run of zeros (1e-9).
pub fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) { format!("{v}") } else { format!("{v:e}") }
}

/// A computed number for a message with `decimals` places, or as many in an exponent form (1.00e300) where
/// the places would run to hundreds of digits or show only zeros.
pub fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() || v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v:.decimals$}")
    } else {
        format!("{v:.decimals$e}")
    }
}

/// Something wrong in what the user gave us, located as precisely as we can.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file (or a label such as "default eye" for built-in data).
    pub file: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// Dotted field path (`thickness.central_mm`) or CSV column, where known.
    pub field: Option<String>,
    pub message: String,
}

impl InputError {
    pub fn new(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self { file: file.into(), line: None, field: None, message: message.into() }
    }
    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }
    pub fn with_line(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }
    pub fn field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "field `{field}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for InputError {}

/// 1-based line of the value at a dotted path such as `thickness.central_mm` or `incisions[2].arc_deg` in
/// JSON text, found by locating each key in turn (serde_json keeps no spans). `key[k]` moves to the k-th
/// object (0-based) of the array under `key`.
pub fn json_line_of(text: &str, path: &str) -> Option<usize> {
    let mut pos = 0;
    for part in path.split('.') {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        pos += text[pos..].find(&format!("\"{key}\""))?;
        if let Some(k) = index {
            for _ in 0..=k {
                pos += 1 + text[pos + 1..].find('{')?;
            }
        }
    }
    Some(text[..pos].matches('\n').count() + 1)
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("cannot encode image {path}: {message}")]
    Image { path: PathBuf, message: String },
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
