//! The camera frames of a physical dataset: safetensors shards beside its CSV index. A shard
//! holds the frames of a run of consecutive rows, one tensor per camera and image, named
//! `<camera>.<image>`, the first axis the row: `depth` float32 `[rows, H, W]` (metres along the
//! optical axis, 0 where nothing is in range), `segmentation` uint16 `[rows, H, W]` (ids named
//! by the `segments` metadata), `rgb` uint8 `[rows, H, W, 3]`. Any safetensors reader opens it
//! (Python's `safetensors.numpy.load_file`, or `tabletop.load_dataset`).

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// What the file's `format` metadata says of every frame shard.
pub const FRAMES_FORMAT: &str = "tabletop-frames";
const FRAMES_VERSION: &str = "1";

/// The image kinds a shard may hold, in file order.
pub const IMAGE_KINDS: [&str; 3] = ["rgb", "depth", "segmentation"];

/// A camera of a dataset: its name, size, and its whole configuration as the scene gave it
/// (a `[[physics.camera]]` table as JSON), so that a model trained on it can render the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraSpec {
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// The images of it the dataset keeps (names of [`IMAGE_KINDS`]).
    pub images: Vec<String>,
    pub config: serde_json::Value,
}

impl CameraSpec {
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    pub fn has(&self, image: &str) -> bool {
        self.images.iter().any(|i| i == image)
    }
}

/// One camera's images of the rows of a shard, each row after the other; an image not kept is
/// empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CameraFrames {
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    pub segmentation: Vec<u16>,
}

/// The frames of rows `first_row..first_row + rows` of a dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameShard {
    pub first_row: u64,
    pub rows: usize,
    pub cameras: Vec<CameraSpec>,
    /// Per camera of `cameras`, its images.
    pub frames: Vec<CameraFrames>,
    /// The name of each segmentation id.
    pub segments: Vec<String>,
}

impl FrameShard {
    /// An empty shard starting at `first_row`.
    pub fn new(first_row: u64, cameras: Vec<CameraSpec>, segments: Vec<String>) -> FrameShard {
        FrameShard {
            first_row,
            rows: 0,
            frames: vec![CameraFrames::default(); cameras.len()],
            cameras,
            segments,
        }
    }

    /// The shard in safetensors form; the same shard always makes the same bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let mut named: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
        for (camera, frames) in self.cameras.iter().zip(&self.frames) {
            let (h, w) = (camera.height, camera.width);
            let name = |image: &str| format!("{}.{image}", camera.name);
            if camera.has("rgb") {
                named.push((
                    name("rgb"),
                    Dtype::U8,
                    vec![self.rows, h, w, 3],
                    frames.rgb.clone(),
                ));
            }
            if camera.has("depth") {
                let bytes = frames.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
                named.push((name("depth"), Dtype::F32, vec![self.rows, h, w], bytes));
            }
            if camera.has("segmentation") {
                let bytes = frames
                    .segmentation
                    .iter()
                    .flat_map(|s| s.to_le_bytes())
                    .collect();
                named.push((
                    name("segmentation"),
                    Dtype::U16,
                    vec![self.rows, h, w],
                    bytes,
                ));
            }
        }
        let views = named
            .iter()
            .map(|(n, dtype, shape, bytes)| {
                TensorView::new(*dtype, shape.clone(), bytes)
                    .map(|v| (n.as_str(), v))
                    .map_err(|e| ModelError::File(format!("frames `{n}`: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let metadata: HashMap<String, String> = [
            ("format", FRAMES_FORMAT.to_string()),
            ("version", FRAMES_VERSION.to_string()),
            ("first_row", self.first_row.to_string()),
            ("rows", self.rows.to_string()),
            (
                "cameras",
                serde_json::to_string(&self.cameras).expect("serializable"),
            ),
            (
                "segments",
                serde_json::to_string(&self.segments).expect("serializable"),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        crate::safetensors_file::serialize_sorted(views, metadata)
            .map_err(|e| ModelError::File(format!("cannot serialize the frames: {e}")))
    }

    /// Reads a shard; anything else, or a shard whose tensors disagree with its metadata, is
    /// refused with what was expected.
    pub fn from_bytes(bytes: &[u8]) -> Result<FrameShard, ModelError> {
        let bad = |why: String| {
            ModelError::File(format!(
                "not a tabletop frame shard ({why}): expected a frames-*.safetensors file written by `tabletop dataset --cameras`"
            ))
        };
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not safetensors: {e}")))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        let field = |key: &str| {
            metadata
                .get(key)
                .cloned()
                .ok_or_else(|| bad(format!("its metadata has no `{key}`")))
        };
        if field("format")? != FRAMES_FORMAT {
            return Err(bad("its `format` metadata is not ours".into()));
        }
        let version = field("version")?;
        if version != FRAMES_VERSION {
            return Err(ModelError::File(format!(
                "frame shard format version {version} is not supported: expected {FRAMES_VERSION}"
            )));
        }
        let number = |key: &str| -> Result<u64, ModelError> {
            field(key)?
                .parse()
                .map_err(|_| bad(format!("its `{key}` metadata is not a count")))
        };
        let first_row = number("first_row")?;
        let rows = number("rows")? as usize;
        let cameras: Vec<CameraSpec> = serde_json::from_str(&field("cameras")?)
            .map_err(|e| bad(format!("its `cameras` metadata is not valid: {e}")))?;
        let segments: Vec<String> = serde_json::from_str(&field("segments")?)
            .map_err(|e| bad(format!("its `segments` metadata is not valid: {e}")))?;
        let tensors = SafeTensors::deserialize(bytes).map_err(|e| bad(e.to_string()))?;
        let mut frames = Vec::with_capacity(cameras.len());
        for camera in &cameras {
            let mut f = CameraFrames::default();
            for image in &camera.images {
                let name = format!("{}.{image}", camera.name);
                let (dtype, shape) = match image.as_str() {
                    "rgb" => (Dtype::U8, vec![rows, camera.height, camera.width, 3]),
                    "depth" => (Dtype::F32, vec![rows, camera.height, camera.width]),
                    "segmentation" => (Dtype::U16, vec![rows, camera.height, camera.width]),
                    other => {
                        return Err(bad(format!(
                            "camera `{}` keeps an unknown image `{other}`: expected {}",
                            camera.name,
                            IMAGE_KINDS.join(", ")
                        )));
                    }
                };
                let view = tensors
                    .tensor(&name)
                    .map_err(|_| bad(format!("the tensor `{name}` is missing")))?;
                if view.dtype() != dtype || view.shape() != shape.as_slice() {
                    return Err(bad(format!(
                        "the tensor `{name}` is {:?} {:?}: expected {dtype:?} {shape:?}",
                        view.dtype(),
                        view.shape()
                    )));
                }
                let data = view.data();
                match image.as_str() {
                    "rgb" => f.rgb = data.to_vec(),
                    "depth" => {
                        f.depth = data
                            .chunks_exact(4)
                            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                            .collect()
                    }
                    _ => {
                        f.segmentation = data
                            .chunks_exact(2)
                            .map(|b| u16::from_le_bytes([b[0], b[1]]))
                            .collect()
                    }
                }
            }
            frames.push(f);
        }
        Ok(FrameShard {
            first_row,
            rows,
            cameras,
            frames,
            segments,
        })
    }

    /// The shard cut to its first `rows` rows (what a resumed dataset keeps of a shard written
    /// past its last checkpoint).
    pub fn truncate(&mut self, rows: usize) {
        if rows >= self.rows {
            return;
        }
        for (camera, f) in self.cameras.iter().zip(&mut self.frames) {
            let n = rows * camera.pixels();
            f.rgb.truncate(3 * n);
            f.depth.truncate(n);
            f.segmentation.truncate(n);
        }
        self.rows = rows;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(name: &str, images: &[&str]) -> CameraSpec {
        CameraSpec {
            name: name.into(),
            width: 3,
            height: 2,
            images: images.iter().map(|s| s.to_string()).collect(),
            config: serde_json::json!({ "name": name }),
        }
    }

    fn shard() -> FrameShard {
        let cameras = vec![
            camera("front", &["depth", "segmentation"]),
            camera("wrist", &["rgb"]),
        ];
        let mut s = FrameShard::new(10, cameras, vec!["background".into(), "table".into()]);
        s.rows = 2;
        s.frames[0].depth = (0..12).map(|i| i as f32 * 0.25).collect();
        s.frames[0].segmentation = (0..12).map(|i| (i % 2) as u16).collect();
        s.frames[1].rgb = (0..36).map(|i| i as u8).collect();
        s
    }

    #[test]
    fn a_shard_reads_back_as_written_and_writes_the_same_bytes() {
        let s = shard();
        let bytes = s.to_bytes().unwrap();
        assert_eq!(bytes, s.to_bytes().unwrap());
        assert_eq!(FrameShard::from_bytes(&bytes).unwrap(), s);
    }

    #[test]
    fn truncation_keeps_whole_rows() {
        let mut s = shard();
        s.truncate(1);
        assert_eq!(s.rows, 1);
        assert_eq!(s.frames[0].depth.len(), 6);
        assert_eq!(s.frames[0].segmentation.len(), 6);
        assert_eq!(s.frames[1].rgb.len(), 18);
    }

    #[test]
    fn other_files_are_refused_with_what_was_expected() {
        let e = FrameShard::from_bytes(b"not a shard")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frames-*.safetensors"), "{e}");
        let mut s = shard();
        s.cameras[0].images.push("normals".into());
        let e = FrameShard::from_bytes(&shard_bytes_with(&s))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("normals") && e.contains("rgb, depth, segmentation"),
            "{e}"
        );
    }

    /// A shard whose metadata names an image its tensors lack.
    fn shard_bytes_with(s: &FrameShard) -> Vec<u8> {
        let mut written = s.clone();
        written.cameras[0].images.retain(|i| i != "normals");
        let bytes = written.to_bytes().unwrap();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let from = r#"[\"depth\",\"segmentation\"]"#;
        let to = r#"[\"depth\",\"segmentation\",\"normals\"]"#;
        assert!(text.contains(from));
        let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header = String::from_utf8(bytes[8..8 + header_len].to_vec())
            .unwrap()
            .replace(from, to);
        let mut out = (header.len() as u64).to_le_bytes().to_vec();
        out.extend(header.as_bytes());
        out.extend(&bytes[8 + header_len..]);
        out
    }
}
