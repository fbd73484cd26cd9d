//! A camera's frame: the images asked for, each row-major from the top-left pixel.

/// The depth of a pixel that sees nothing between the camera's `near` and `far`.
pub const NO_DEPTH: f32 = 0.0;

/// Which images to render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Images {
    pub rgb: bool,
    pub depth: bool,
    pub segmentation: bool,
}

impl Images {
    pub const ALL: Images = Images {
        rgb: true,
        depth: true,
        segmentation: true,
    };
    pub const RGB: Images = Images {
        rgb: true,
        depth: false,
        segmentation: false,
    };
    pub const DEPTH: Images = Images {
        rgb: false,
        depth: true,
        segmentation: false,
    };
    pub const SEGMENTATION: Images = Images {
        rgb: false,
        depth: false,
        segmentation: true,
    };
    /// The names [`Images::parse`] takes.
    pub const NAMES: [&'static str; 3] = ["rgb", "depth", "segmentation"];

    /// Images by name (`rgb`, `depth`, `segmentation`).
    pub fn parse<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<Images, String> {
        let mut images = Images::default();
        for name in names {
            match name {
                "rgb" => images.rgb = true,
                "depth" => images.depth = true,
                "segmentation" => images.segmentation = true,
                other => {
                    return Err(format!(
                        "image `{other}` is unknown: expected {}",
                        Images::NAMES.join(", ")
                    ));
                }
            }
        }
        Ok(images)
    }

    pub fn any(&self) -> bool {
        self.rgb || self.depth || self.segmentation
    }

    /// The names of the images asked for, in [`Images::NAMES`] order.
    pub fn names(&self) -> Vec<&'static str> {
        [self.rgb, self.depth, self.segmentation]
            .into_iter()
            .zip(Images::NAMES)
            .filter_map(|(on, name)| on.then_some(name))
            .collect()
    }
}

/// One rendered frame. An image not asked for is empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    /// H×W×3 bytes.
    pub rgb: Vec<u8>,
    /// H×W metres along the optical axis; [`NO_DEPTH`] where nothing is in range.
    pub depth: Vec<f32>,
    /// H×W ids, named by [`crate::Renderer::segments`]; 0 is the background.
    pub segmentation: Vec<u16>,
}

impl Frame {
    /// Sizes the images asked for (keeping their allocations), empties the others.
    pub(crate) fn prepare(&mut self, width: usize, height: usize, images: Images) {
        self.width = width;
        self.height = height;
        let n = width * height;
        let fit = |on: bool, len: usize| if on { len } else { 0 };
        self.rgb.resize(fit(images.rgb, 3 * n), 0);
        self.depth.resize(fit(images.depth, n), NO_DEPTH);
        self.segmentation.resize(fit(images.segmentation, n), 0);
    }
}
