//! Errors that name the file, line, column and key.

use std::fmt;

/// A scene that could not be read, parsed, validated or built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// The scene file (or "<built-in>").
    pub file: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// 1-based column, where known.
    pub column: Option<usize>,
    /// Dotted key path such as `cloth.mass`, where known.
    pub key: Option<String>,
    /// What is wrong, with the allowed range where there is one.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        f.write_str(": ")?;
        if let Some(key) = &self.key {
            write!(f, "`{key}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl SceneError {
    /// An error about the file as a whole (unreadable, too large).
    pub fn file(file: &str, message: impl Into<String>) -> Self {
        SceneError { file: file.to_string(), line: None, column: None, key: None, message: message.into() }
    }
}
