use std::fmt;

/// A dataset that cannot be read: where, and what would be accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetError {
    /// 1-based line of the CSV text (the header is line 1).
    pub line: usize,
    /// The column at fault, when there is one.
    pub column: Option<String>,
    pub message: String,
}

impl fmt::Display for DatasetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.column {
            Some(column) => write!(f, "line {}, column `{column}`: {}", self.line, self.message),
            None => write!(f, "line {}: {}", self.line, self.message),
        }
    }
}

impl std::error::Error for DatasetError {}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{0}")]
    Dataset(#[from] DatasetError),
    /// A model file that is not one of ours, or is damaged.
    #[error("{0}")]
    File(String),
    /// A model for another table, or a dataset that cannot train one.
    #[error("{0}")]
    Mismatch(String),
    /// The deep-learning library failed: its message, without the backtrace it carries.
    #[error("candle: {0}")]
    Candle(String),
}

impl From<candle_core::Error> for ModelError {
    fn from(e: candle_core::Error) -> ModelError {
        let text = e.to_string();
        ModelError::Candle(text.lines().next().unwrap_or_default().to_string())
    }
}
