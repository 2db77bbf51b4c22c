//! Writing images and arrays: PNG (8-bit RGB, 16-bit grey) and NumPy `.npy`.

use std::path::Path;

use anyhow::Context;
use rememnav_geometry::{DepthImage, RgbImage, SemanticImage};
use rememnav_sim::format::write_atomically;

/// Encodes a NumPy `.npy` (format 1.0) file holding a C-ordered `height × width` array whose
/// little-endian element type is `descr` (`"<f4"`, `"<u4"`), with `data` already in those bytes.
pub(crate) fn npy_bytes(descr: &str, height: u32, width: u32, data: &[u8]) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    // Magic (6) + version (2) + header length (2) + header + '\n' must be a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// The depth image as `.npy` bytes (float32 metres, H×W).
pub(crate) fn depth_npy(depth: &DepthImage) -> Vec<u8> {
    let data: Vec<u8> = depth.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect();
    npy_bytes("<f4", depth.height(), depth.width(), &data)
}

/// The semantic image as `.npy` bytes (uint32 instance ids, H×W).
pub(crate) fn semantic_npy(semantic: &SemanticImage) -> Vec<u8> {
    let data: Vec<u8> = semantic.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect();
    npy_bytes("<u4", semantic.height(), semantic.width(), &data)
}

fn png_bytes(
    encode: impl FnOnce(&mut std::io::Cursor<Vec<u8>>) -> image::ImageResult<()>,
) -> anyhow::Result<Vec<u8>> {
    let mut cursor = std::io::Cursor::new(Vec::new());
    encode(&mut cursor).context("encoding PNG")?;
    Ok(cursor.into_inner())
}

/// An RGB image as PNG bytes.
pub(crate) fn rgb_png(rgb: &RgbImage) -> anyhow::Result<Vec<u8>> {
    let flat: Vec<u8> = rgb.as_slice().iter().flatten().copied().collect();
    let buf = image::RgbImage::from_raw(rgb.width(), rgb.height(), flat)
        .context("RGB buffer does not match its size")?;
    png_bytes(|c| buf.write_to(c, image::ImageFormat::Png))
}

/// Depth as a 16-bit greyscale PNG in millimetres (0 = no hit; clamped at 65.535 m).
pub(crate) fn depth_png(depth: &DepthImage) -> anyhow::Result<Vec<u8>> {
    let mm: Vec<u16> = depth
        .as_slice()
        .iter()
        .map(|&d| (f64::from(d) * 1000.0).round().clamp(0.0, 65535.0) as u16)
        .collect();
    let buf = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
        depth.width(),
        depth.height(),
        mm,
    )
    .context("depth buffer does not match its size")?;
    png_bytes(|c| buf.write_to(c, image::ImageFormat::Png))
}

/// A stable, well-spread colour for an instance id (black for 0, "nothing").
pub(crate) fn instance_color(id: u32) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    // Golden-ratio hue steps, fixed saturation/value: neighbouring ids get distinct hues.
    let hue = (f64::from(id) * 0.618_033_988_749_895).fract() * 6.0;
    let (s, v) = (0.65, 0.95);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|ch| ((ch + m) * 255.0).round() as u8)
}

/// The semantic image colourised per instance, as PNG bytes.
pub(crate) fn semantic_png(semantic: &SemanticImage) -> anyhow::Result<Vec<u8>> {
    let colors: Vec<[u8; 3]> = semantic.as_slice().iter().map(|&id| instance_color(id)).collect();
    let rgb = RgbImage::from_vec(semantic.width(), semantic.height(), colors)?;
    rgb_png(&rgb)
}

/// Writes `bytes` to `dir/name` atomically.
pub(crate) fn write(dir: &Path, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
    write_atomically(&dir.join(name), bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_describes_the_array() {
        let bytes = npy_bytes("<f4", 2, 3, &[0u8; 24]);
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"));
        assert!(header.ends_with('\n'));
        assert_eq!(bytes.len(), 10 + header_len + 24);
    }

    #[test]
    fn depth_npy_stores_little_endian_floats() {
        let depth = DepthImage::from_vec(2, 1, vec![1.5, 0.0]).unwrap();
        let bytes = depth_npy(&depth);
        let data = &bytes[bytes.len() - 8..];
        assert_eq!(f32::from_le_bytes([data[0], data[1], data[2], data[3]]), 1.5);
    }

    #[test]
    fn depth_png_is_millimetres() {
        let depth = DepthImage::from_vec(3, 1, vec![1.2345, 0.0, 100.0]).unwrap();
        let png = depth_png(&depth).unwrap();
        let img = image::load_from_memory(&png).unwrap().into_luma16();
        assert_eq!(img.as_raw(), &vec![1235, 0, 65535]);
    }

    #[test]
    fn instance_colours_are_stable_and_distinct() {
        assert_eq!(instance_color(0), [0, 0, 0]);
        assert_ne!(instance_color(1), instance_color(2));
        assert_eq!(instance_color(7), instance_color(7));
    }
}
