//! Learned affordance model files (`.safetensors`), read with the file named in any error.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use tabletop_models::AffordanceModel;

pub fn read_model(path: &Path) -> Result<AffordanceModel> {
    let name = path.display();
    let bytes = std::fs::read(path).with_context(|| format!("model {name}: cannot read it"))?;
    AffordanceModel::from_bytes(&bytes).map_err(|e| anyhow!("model {name}: {e}"))
}
