use thiserror::Error;

/// What is wrong with a table, a state, a code or a scene. Each message names the field and
/// what would be accepted.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GridError {
    #[error("{field} = {value} is out of range: a table side must be 1 to {max} cells")]
    Side {
        field: &'static str,
        value: u32,
        max: u32,
    },
    #[error(
        "a {width}x{height} table has {cells} cells: a table must have 2 to {max} cells (the cup and the sponge need a cell each)"
    )]
    CellCount {
        width: u32,
        height: u32,
        cells: u32,
        max: u32,
    },
    #[error("{field} = {value} is not a cell of a {width}x{height} table: expected 0 to {last}")]
    Cell {
        field: &'static str,
        value: u32,
        width: u32,
        height: u32,
        last: u32,
    },
    #[error("{0}")]
    Unreachable(String),
    #[error("state code {code} is not a state of a {width}x{height} table: {reason}")]
    Code {
        code: u64,
        width: u32,
        height: u32,
        reason: String,
    },
    #[error("{field}: {message}")]
    Scene {
        field: &'static str,
        message: String,
    },
}
