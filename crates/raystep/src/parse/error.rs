//! The reader's errors: located inside the file ([`Located`]), then named with it ([`SceneError`]).

use crate::scene::Span;
use crate::text::printable;

/// A scene-file error with its location (1-based line and column; 0:0 when there is no position,
/// e.g. the file cannot be read).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct SceneError {
    /// The file, as named to the reader.
    pub file: String,
    /// 1-based line (0 when there is no position).
    pub line: u32,
    /// 1-based column (0 when there is no position).
    pub col: u32,
    /// What is wrong, in one line.
    pub message: String,
}

impl std::fmt::Display for SceneError {
    /// One line, whatever the parts contain: control characters (a newline in a file name, an
    /// escape sequence in a scene's string) are escaped.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let file = printable(&self.file);
        let message = printable(&self.message);
        if self.line == 0 {
            write!(f, "{file}: {message}")
        } else {
            write!(f, "{file}:{}:{}: {message}", self.line, self.col)
        }
    }
}

/// An error inside the reader, before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// Where in the file.
    pub span: Span,
    /// What is wrong, in one line.
    pub message: String,
}

impl Located {
    pub(super) fn in_file(self, file: &str) -> SceneError {
        SceneError {
            file: file.to_string(),
            line: self.span.line,
            col: self.span.col,
            message: self.message,
        }
    }
}
