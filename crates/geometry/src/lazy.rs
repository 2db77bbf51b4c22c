//! Images computed when first looked at.
//!
//! An observation's colour images are the most expensive part of rendering, and many consumers
//! never look at them (the oracle backends read depth and semantics; an evaluation without
//! recordings draws no panorama for them). [`LazyImage`] holds either a finished image or the
//! recipe for one; [`LazyImage::get`] runs the recipe once, on first use, and every later call
//! (from any thread, on any clone) returns the same image. Whether an image was computed early
//! or late does not change a single pixel.

use std::sync::{Arc, Mutex, OnceLock};

use crate::image::ImageBuf;

/// The recipe of a deferred image.
type Recipe<T> = Box<dyn FnOnce() -> ImageBuf<T> + Send>;

struct Inner<T> {
    image: OnceLock<ImageBuf<T>>,
    recipe: Mutex<Option<Recipe<T>>>,
}

/// A `width × height` image that is either ready or computed on first use. Clones share the
/// image: it is computed at most once, on the first [`LazyImage::get`] from any thread, and
/// whether it was computed early or late does not change a pixel.
///
/// Observations' colour images are the most expensive part of rendering, and many consumers
/// never look at them (the oracle backends read depth and semantics; an evaluation without
/// recordings draws no panorama for them), so renderers hand them out lazily.
pub struct LazyImage<T> {
    width: u32,
    height: u32,
    inner: Arc<Inner<T>>,
}

/// A [`LazyImage`] of sRGB colour.
pub type LazyRgbImage = LazyImage<[u8; 3]>;

impl<T> Clone for LazyImage<T> {
    fn clone(&self) -> Self {
        Self { width: self.width, height: self.height, inner: Arc::clone(&self.inner) }
    }
}

impl<T: Send + Sync> LazyImage<T> {
    /// An image that is already computed.
    pub fn ready(image: ImageBuf<T>) -> Self {
        let (width, height) = (image.width(), image.height());
        let cell = OnceLock::new();
        let _ = cell.set(image);
        Self { width, height, inner: Arc::new(Inner { image: cell, recipe: Mutex::new(None) }) }
    }

    /// An image of `width × height` that `recipe` computes on first use.
    ///
    /// `recipe` must return an image of exactly that size: [`LazyImage::get`] panics otherwise,
    /// since the size was promised to every reader before the image existed (a bug of the code
    /// that built the recipe, never of its input).
    pub fn deferred(
        width: u32,
        height: u32,
        recipe: impl FnOnce() -> ImageBuf<T> + Send + 'static,
    ) -> Self {
        Self {
            width,
            height,
            inner: Arc::new(Inner {
                image: OnceLock::new(),
                recipe: Mutex::new(Some(Box::new(recipe))),
            }),
        }
    }

    /// Width in pixels (known without computing the image).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels (known without computing the image).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The image, computed now if it was not yet.
    ///
    /// # Panics
    /// When the recipe returns an image of another size than promised, or panicked on an
    /// earlier call.
    pub fn get(&self) -> &ImageBuf<T> {
        self.inner.image.get_or_init(|| {
            let recipe = self
                .inner
                .recipe
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .take()
                .expect("the recipe of a lazy image panicked on an earlier call");
            let image = recipe();
            assert_eq!(
                (image.width(), image.height()),
                (self.width, self.height),
                "a lazy image's recipe returned another size than it promised"
            );
            image
        })
    }

    /// The image if it is computed, without computing it.
    pub fn get_if_ready(&self) -> Option<&ImageBuf<T>> {
        self.inner.image.get()
    }

    /// Whether the image is computed.
    pub fn is_ready(&self) -> bool {
        self.inner.image.get().is_some()
    }

    /// The computed image, taken out, when this is its last handle (no clone is alive) and it
    /// was computed; `None` otherwise (the image stays with the other handles, or is never
    /// computed). For reusing an image's buffer once every reader is done with it.
    pub fn into_image(self) -> Option<ImageBuf<T>> {
        Arc::into_inner(self.inner).and_then(|inner| inner.image.into_inner())
    }
}

impl<T: Send + Sync> From<ImageBuf<T>> for LazyImage<T> {
    fn from(image: ImageBuf<T>) -> Self {
        Self::ready(image)
    }
}

impl<T> std::fmt::Debug for LazyImage<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LazyImage")
            .field("type", &std::any::type_name::<T>())
            .field("width", &self.width)
            .field("height", &self.height)
            .field("ready", &self.inner.image.get().is_some())
            .finish_non_exhaustive()
    }
}

/// Compares the images (computing both if needed).
impl<T: PartialEq + Send + Sync> PartialEq for LazyImage<T> {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.inner, &other.inner) || self.get() == other.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn a_deferred_image_is_computed_once_on_first_use_and_shared_by_clones() {
        let calls = Arc::new(AtomicUsize::new(0));
        let counter = Arc::clone(&calls);
        let lazy = LazyImage::deferred(3, 2, move || {
            counter.fetch_add(1, Ordering::SeqCst);
            ImageBuf::filled(3, 2, 7u8).unwrap()
        });
        let copy = lazy.clone();
        assert_eq!((lazy.width(), lazy.height()), (3, 2));
        assert!(!lazy.is_ready() && lazy.get_if_ready().is_none());
        assert_eq!(calls.load(Ordering::SeqCst), 0);
        let threads: Vec<_> = (0..4)
            .map(|_| {
                let l = copy.clone();
                std::thread::spawn(move || *l.get().get(2, 1).unwrap())
            })
            .collect();
        for t in threads {
            assert_eq!(t.join().unwrap(), 7);
        }
        assert_eq!(lazy.get().as_slice(), &[7; 6]);
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        assert!(copy.is_ready());
    }

    #[test]
    fn the_last_handle_of_a_computed_image_takes_it_out() {
        let ready = LazyImage::ready(ImageBuf::filled(2, 1, 5u8).unwrap());
        let clone = ready.clone();
        assert!(ready.into_image().is_none(), "a clone is alive");
        assert_eq!(clone.into_image().unwrap().as_slice(), &[5, 5]);
        let never = LazyImage::deferred(2, 1, || ImageBuf::filled(2, 1, 1u8).unwrap());
        assert!(never.into_image().is_none(), "never computed");
    }

    #[test]
    fn ready_and_deferred_images_compare_by_pixels() {
        let a = LazyImage::ready(ImageBuf::filled(2, 2, 1u32).unwrap());
        let b = LazyImage::deferred(2, 2, || ImageBuf::filled(2, 2, 1u32).unwrap());
        let c = LazyImage::deferred(2, 2, || ImageBuf::filled(2, 2, 2u32).unwrap());
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(format!("{c:?}").contains("ready: true"));
    }

    #[test]
    #[should_panic(expected = "another size")]
    fn a_recipe_that_breaks_its_size_promise_is_a_bug() {
        let lazy = LazyImage::deferred(2, 2, || ImageBuf::filled(3, 2, 0u8).unwrap());
        let _ = lazy.get();
    }
}
