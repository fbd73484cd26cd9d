//! Nothing to call: this crate exists for its `Cargo.toml` (see there).
