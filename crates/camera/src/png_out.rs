//! Frames as PNG files: RGB as 8-bit colour, depth as 16-bit millimetres (0 where nothing is in
//! range, as depth sensors write it), segmentation as 16-bit ids.

use std::io::Write;

use crate::frame::Frame;

fn encode(
    out: impl Write,
    frame: &Frame,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let mut encoder = png::Encoder::new(out, frame.width as u32, frame.height as u32);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer
        .write_image_data(data)
        .map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)
}

/// The RGB image.
pub fn write_rgb_png(out: impl Write, frame: &Frame) -> std::io::Result<()> {
    encode(
        out,
        frame,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &frame.rgb,
    )
}

/// The depth image in millimetres, rounded, saturating at 65.535 m.
pub fn write_depth_png(out: impl Write, frame: &Frame) -> std::io::Result<()> {
    let data: Vec<u8> = frame
        .depth
        .iter()
        .flat_map(|&d| ((d * 1000.0).round().clamp(0.0, 65535.0) as u16).to_be_bytes())
        .collect();
    encode(
        out,
        frame,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &data,
    )
}

/// The segmentation ids.
pub fn write_segmentation_png(out: impl Write, frame: &Frame) -> std::io::Result<()> {
    let data: Vec<u8> = frame
        .segmentation
        .iter()
        .flat_map(|id| id.to_be_bytes())
        .collect();
    encode(
        out,
        frame,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &data,
    )
}
