//! safetensors with their metadata in key order: the crate writes a `HashMap`'s (random)
//! order, and the same tensors must always make the same bytes.

use std::collections::{BTreeMap, HashMap};

use safetensors::View;

/// `tensors` and `metadata` in safetensors form, the metadata's keys sorted.
pub fn serialize_sorted<'a, V: View + 'a>(
    tensors: impl IntoIterator<Item = (&'a str, V)>,
    metadata: HashMap<String, String>,
) -> Result<Vec<u8>, safetensors::SafeTensorError> {
    let hashed = serde_json::to_string(&metadata).expect("serializable");
    let sorted =
        serde_json::to_string(&metadata.iter().collect::<BTreeMap<_, _>>()).expect("serializable");
    let mut bytes = safetensors::serialize(tensors, Some(metadata))?;
    let at = 8 + r#"{"__metadata__":"#.len();
    let span = at..at + hashed.len();
    assert!(
        bytes.get(span.clone()) == Some(hashed.as_bytes()) && sorted.len() == hashed.len(),
        "safetensors header layout"
    );
    bytes[span].copy_from_slice(sorted.as_bytes());
    Ok(bytes)
}
