//! Image-sized boolean masks (the navigability mask of a view).

use crate::camera::CameraIntrinsics;
use crate::error::GeometryError;
use crate::image::check_size;

/// A `width × height` boolean image, row-major, `(column, row)` addressing with `(0, 0)` at the
/// top left — the same pixel grid as [`CameraIntrinsics`].
///
/// Used for the navigability mask `Mask_nav` that both candidate-ray sampling and the memory
/// trigger read.
#[derive(Clone, PartialEq, Eq)]
pub struct ImageMask {
    width: u32,
    height: u32,
    data: Vec<bool>,
}

impl std::fmt::Debug for ImageMask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImageMask")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("set", &self.count_set())
            .finish_non_exhaustive()
    }
}

impl ImageMask {
    /// A mask with every pixel set to `value`.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] for a zero or oversized image.
    pub fn filled(width: u32, height: u32, value: bool) -> Result<Self, GeometryError> {
        let len = check_size(width, height)?;
        Ok(Self { width, height, data: vec![value; len] })
    }

    /// A mask the size of `intrinsics`' image with every pixel set to `value`.
    pub fn for_camera(intrinsics: &CameraIntrinsics, value: bool) -> Self {
        Self {
            width: intrinsics.width(),
            height: intrinsics.height(),
            data: vec![value; intrinsics.pixel_count()],
        }
    }

    /// A mask from row-major data.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] or [`GeometryError::BufferLength`] when `data` does not hold
    /// exactly `width × height` values.
    pub fn from_vec(width: u32, height: u32, data: Vec<bool>) -> Result<Self, GeometryError> {
        let expected = check_size(width, height)?;
        if data.len() != expected {
            return Err(GeometryError::BufferLength {
                what: "mask data",
                actual: data.len(),
                expected,
                width,
                height,
            });
        }
        Ok(Self { width, height, data })
    }

    /// A mask whose pixel `(column, row)` is `f(column, row)`.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] for a zero or oversized image.
    pub fn from_fn(
        width: u32,
        height: u32,
        mut f: impl FnMut(u32, u32) -> bool,
    ) -> Result<Self, GeometryError> {
        let len = check_size(width, height)?;
        let mut data = Vec::with_capacity(len);
        for row in 0..height {
            for column in 0..width {
                data.push(f(column, row));
            }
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

    /// Whether this mask has the image size of `intrinsics`.
    pub fn matches(&self, intrinsics: &CameraIntrinsics) -> bool {
        self.width == intrinsics.width() && self.height == intrinsics.height()
    }

    /// The value at `(column, row)`; `false` outside the image.
    pub fn get(&self, column: u32, row: u32) -> bool {
        if column < self.width && row < self.height {
            self.data[row as usize * self.width as usize + column as usize]
        } else {
            false
        }
    }

    /// Sets the value at `(column, row)`; returns `false` (and changes nothing) outside the image.
    pub fn set(&mut self, column: u32, row: u32, value: bool) -> bool {
        if column < self.width && row < self.height {
            self.data[row as usize * self.width as usize + column as usize] = value;
            true
        } else {
            false
        }
    }

    /// Number of set pixels.
    pub fn count_set(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// The row-major values.
    pub fn as_slice(&self) -> &[bool] {
        &self.data
    }

    /// The row-major values, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [bool] {
        &mut self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addressing_is_column_row_row_major() {
        let mut m = ImageMask::filled(3, 2, false).unwrap();
        assert!(m.set(2, 1, true));
        assert_eq!(m.as_slice(), &[false, false, false, false, false, true]);
        assert!(m.get(2, 1));
        assert!(!m.get(1, 2), "outside reads as false");
        assert!(!m.set(3, 0, true));
        assert_eq!(m.count_set(), 1);
        let f = ImageMask::from_fn(3, 2, |c, r| c == r).unwrap();
        assert_eq!(f.as_slice(), &[true, false, false, false, true, false]);
    }

    #[test]
    fn wrong_buffer_length_is_reported() {
        let err = ImageMask::from_vec(3, 2, vec![true; 5]).unwrap_err();
        assert_eq!(err.to_string(), "mask data has 5 elements, expected 6 for a 3×2 image");
        assert!(ImageMask::filled(0, 2, true).is_err());
    }
}
