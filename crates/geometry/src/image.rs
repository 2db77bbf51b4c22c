//! Plain image buffers: RGB, depth and semantic images of one view.

use crate::error::GeometryError;

/// A row-major `width × height` image of `T` (`(0, 0)` at the top left), the pixel grid of
/// [`CameraIntrinsics`](crate::CameraIntrinsics).
#[derive(Clone, PartialEq)]
pub struct ImageBuf<T> {
    width: u32,
    height: u32,
    data: Vec<T>,
}

/// An sRGB colour image, 8 bits per channel.
pub type RgbImage = ImageBuf<[u8; 3]>;
/// A z-depth image in metres along the optical axis; `0.0` means no hit within range.
pub type DepthImage = ImageBuf<f32>;
/// An instance-id image; `0` means no object.
pub type SemanticImage = ImageBuf<u32>;

impl<T> std::fmt::Debug for ImageBuf<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImageBuf")
            .field("type", &std::any::type_name::<T>())
            .field("width", &self.width)
            .field("height", &self.height)
            .finish_non_exhaustive()
    }
}

/// The pixel count of a `width × height` image, or an error for a zero or oversized one.
pub(crate) fn check_size(width: u32, height: u32) -> Result<usize, GeometryError> {
    if width == 0 || height == 0 || width > 65_536 || height > 65_536 {
        return Err(GeometryError::ImageSize { width, height });
    }
    Ok(width as usize * height as usize)
}

impl<T: Clone> ImageBuf<T> {
    /// An image with every pixel set to `value`.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] for a zero or oversized image.
    pub fn filled(width: u32, height: u32, value: T) -> Result<Self, GeometryError> {
        let len = check_size(width, height)?;
        Ok(Self { width, height, data: vec![value; len] })
    }
}

impl<T> ImageBuf<T> {
    /// An image from row-major pixels.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] or [`GeometryError::BufferLength`] when `data` does not hold
    /// exactly `width × height` pixels.
    pub fn from_vec(width: u32, height: u32, data: Vec<T>) -> Result<Self, GeometryError> {
        let expected = check_size(width, height)?;
        if data.len() != expected {
            return Err(GeometryError::BufferLength {
                what: "image data",
                actual: data.len(),
                expected,
                width,
                height,
            });
        }
        Ok(Self { width, height, data })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixel at `(column, row)`, or `None` outside the image.
    pub fn get(&self, column: u32, row: u32) -> Option<&T> {
        (column < self.width && row < self.height)
            .then(|| &self.data[row as usize * self.width as usize + column as usize])
    }

    /// The pixel at `(column, row)`, mutably, or `None` outside the image.
    pub fn get_mut(&mut self, column: u32, row: u32) -> Option<&mut T> {
        (column < self.width && row < self.height)
            .then(|| &mut self.data[row as usize * self.width as usize + column as usize])
    }

    /// Row-major pixels.
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// Row-major pixels, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// One row of pixels.
    ///
    /// # Panics
    /// If `row >= height`.
    pub fn row(&self, row: u32) -> &[T] {
        let w = self.width as usize;
        &self.data[row as usize * w..(row as usize + 1) * w]
    }

    /// The pixels, consuming the image.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addressing_and_size_checks() {
        let mut img = DepthImage::filled(3, 2, 0.0).unwrap();
        *img.get_mut(2, 1).unwrap() = 1.5;
        assert_eq!(img.as_slice(), &[0.0, 0.0, 0.0, 0.0, 0.0, 1.5]);
        assert_eq!(img.row(1), &[0.0, 0.0, 1.5]);
        assert_eq!(img.get(3, 0), None);
        let err = SemanticImage::from_vec(2, 2, vec![0; 3]).unwrap_err();
        assert_eq!(err.to_string(), "image data has 3 elements, expected 4 for a 2×2 image");
    }
}
