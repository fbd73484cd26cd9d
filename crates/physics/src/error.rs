use thiserror::Error;

/// What can go wrong building or stepping the world. Messages name the file or body and the
/// field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PhysicsError {
    #[error("URDF {source_name}: {message}")]
    Urdf {
        source_name: String,
        message: String,
    },
    #[error("URDF {source_name} has no link `{link}` ({field}): its links are {links}")]
    NoSuchLink {
        source_name: String,
        field: String,
        link: String,
        links: String,
    },
    #[error("{0}")]
    Config(String),
    #[error("the simulation diverged: {body} has a non-finite {what} at t = {time:.4} s")]
    NonFinite {
        body: String,
        what: &'static str,
        time: f64,
    },
}
