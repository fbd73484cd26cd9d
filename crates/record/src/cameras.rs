//! The cameras in a recording: each one's pinhole and pose at every frame, so that the viewer
//! draws its frustum in 3D, and its RGB, depth and segmentation images at every grid step.

use rerun::datatypes::{ChannelDatatype, ImageFormat};
use rerun::{
    AnnotationContext, DepthImage, Image, Pinhole, RecordingStream, Rgba32, SegmentationImage,
};
use tabletop_camera::{Frame, Images, Renderer, look};
use tabletop_physics::World;

use crate::RecordError;
use crate::scene::transform;

/// The renderer of a recording's cameras, what it renders, and whether images are due.
pub(crate) struct CameraLog {
    renderer: Renderer,
    images: Images,
    frame: Frame,
    /// Images are logged at the next frame: set at each grid step and each episode's start.
    pub due: bool,
}

/// A camera's entity path.
pub fn camera_path(name: &str) -> String {
    format!("world/cameras/{name}")
}

impl CameraLog {
    /// Logs each camera's intrinsics and the segmentation's names and colours (static).
    pub fn new(
        s: &RecordingStream,
        renderer: Renderer,
        images: Images,
    ) -> Result<CameraLog, RecordError> {
        let labels: Vec<(u16, &str, Rgba32)> = renderer
            .segments()
            .iter()
            .enumerate()
            .map(|(id, name)| {
                let [r, g, b] = look::segment_color(id as u16);
                (id as u16, name.as_str(), Rgba32::from_rgb(r, g, b))
            })
            .collect();
        for camera in renderer.cameras() {
            let path = camera_path(camera.name());
            let (w, h) = (camera.width() as f32, camera.height() as f32);
            let f = camera.focal_length();
            s.log_static(
                path.as_str(),
                &Pinhole::from_focal_length_and_resolution([f, f], [w, h])
                    .with_camera_xyz(rerun::components::ViewCoordinates::RDF)
                    .with_image_plane_distance(0.1),
            )?;
            s.log_static(
                format!("{path}/segmentation"),
                &AnnotationContext::new(labels.clone()),
            )?;
        }
        Ok(CameraLog {
            renderer,
            images,
            frame: Frame::default(),
            due: true,
        })
    }

    /// Logs each camera's pose and, when due (or `force`), its images.
    pub fn log(
        &mut self,
        s: &RecordingStream,
        world: &World,
        force: bool,
    ) -> Result<(), RecordError> {
        let images = force || self.due;
        self.due = false;
        for camera in 0..self.renderer.cameras().len() {
            let c = &self.renderer.cameras()[camera];
            let path = camera_path(c.name());
            s.log(path.as_str(), &transform(&c.pose(world)))?;
            if !images {
                continue;
            }
            self.renderer
                .render_into(world, camera, self.images, &mut self.frame);
            let size = [self.frame.width as u32, self.frame.height as u32];
            let frame = &self.frame;
            if self.images.rgb {
                s.log(
                    format!("{path}/rgb"),
                    &Image::from_rgb24(frame.rgb.clone(), size),
                )?;
            }
            if self.images.depth {
                let bytes: Vec<u8> = frame.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
                s.log(
                    format!("{path}/depth"),
                    &DepthImage::from_data_type_and_bytes(bytes, size, ChannelDatatype::F32)
                        .with_meter(1.0),
                )?;
            }
            if self.images.segmentation {
                let bytes: Vec<u8> = frame
                    .segmentation
                    .iter()
                    .flat_map(|id| id.to_le_bytes())
                    .collect();
                s.log(
                    format!("{path}/segmentation"),
                    &SegmentationImage::new(
                        bytes,
                        ImageFormat::segmentation(size, ChannelDatatype::U16),
                    ),
                )?;
            }
        }
        Ok(())
    }
}
