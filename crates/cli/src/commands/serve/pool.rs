//! Buffers reused from step to step: request bodies, base64 scratch space, and the decoded
//! images of observations.
//!
//! Every step brings 10–20 MB of images. Allocated afresh each step, that memory comes back from
//! the allocator as pages the kernel must fault in and zero again, which measured (`perf`,
//! `cargo bench -p rememnav --bench serve`) as a large share of the service's CPU time. Here
//! buffers go back to a pool when a step is done and the next step takes them, already faulted
//! in. What the pools hold is bounded by a byte budget (`--buffer-pool-mib`); a buffer that does
//! not fit in it is freed.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use rememnav_geometry::{Observation, ViewObservation};

/// The byte budget shared by the pools.
#[derive(Debug)]
struct Budget {
    limit: usize,
    held: AtomicUsize,
}

/// Free buffers of `T`.
#[derive(Debug)]
pub(super) struct Pool<T> {
    free: Mutex<Vec<Vec<T>>>,
    budget: Arc<Budget>,
}

impl<T> Pool<T> {
    fn new(budget: &Arc<Budget>) -> Self {
        Self { free: Mutex::new(Vec::new()), budget: Arc::clone(budget) }
    }

    fn bytes_of(buffer: &Vec<T>) -> usize {
        buffer.capacity().saturating_mul(size_of::<T>())
    }

    /// An empty buffer with room for at least `capacity` elements: a free one that fits (the
    /// smallest such), else a new one.
    pub(super) fn take(&self, capacity: usize) -> Vec<T> {
        let reused = {
            let mut free = self.free.lock().unwrap_or_else(PoisonError::into_inner);
            let fitting = free
                .iter()
                .enumerate()
                .filter(|(_, b)| b.capacity() >= capacity)
                .min_by_key(|(_, b)| b.capacity())
                .map(|(i, _)| i);
            fitting.map(|i| free.swap_remove(i))
        };
        match reused {
            Some(mut buffer) => {
                self.budget.held.fetch_sub(Self::bytes_of(&buffer), Ordering::Relaxed);
                buffer.clear();
                buffer
            }
            None => Vec::with_capacity(capacity),
        }
    }

    /// Keeps `buffer` for a later [`Pool::take`] if the budget has room for it, else frees it.
    pub(super) fn give(&self, buffer: Vec<T>) {
        let bytes = Self::bytes_of(&buffer);
        if bytes == 0 {
            return;
        }
        let budget = &self.budget;
        let reserved = budget
            .held
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |held| {
                held.checked_add(bytes).filter(|&after| after <= budget.limit)
            })
            .is_ok();
        if reserved {
            self.free.lock().unwrap_or_else(PoisonError::into_inner).push(buffer);
        }
    }
}

/// The service's pools, one per element type, sharing one budget.
#[derive(Debug)]
pub(super) struct Pools {
    budget: Arc<Budget>,
    /// Request bodies and base64 scratch space.
    pub bytes: Pool<u8>,
    /// Colour images.
    pub rgb: Pool<[u8; 3]>,
    /// Depth images.
    pub depth: Pool<f32>,
    /// Instance-id images.
    pub ids: Pool<u32>,
}

impl Pools {
    /// Pools holding at most `limit_bytes` of free buffers together (0: none are kept).
    pub(super) fn new(limit_bytes: usize) -> Arc<Self> {
        let budget = Arc::new(Budget { limit: limit_bytes, held: AtomicUsize::new(0) });
        Arc::new(Self {
            bytes: Pool::new(&budget),
            rgb: Pool::new(&budget),
            depth: Pool::new(&budget),
            ids: Pool::new(&budget),
            budget,
        })
    }

    /// Bytes of free buffers held now (the `/metrics` gauge).
    pub(super) fn held_bytes(&self) -> usize {
        self.budget.held.load(Ordering::Relaxed)
    }

    /// Gives back the images of an observation that is done with. An image still shared
    /// elsewhere (a clone of a lazy colour image kept by a recording, say) is left to its other
    /// owners.
    pub(super) fn recycle(&self, observation: Observation) {
        for ViewObservation { rgb, depth, .. } in observation.views {
            if let Some(rgb) = rgb.into_image() {
                self.rgb.give(rgb.into_vec());
            }
            self.depth.give(depth.into_vec());
        }
        if let Some(privileged) = observation.privileged {
            for ids in privileged.semantic {
                self.ids.give(ids.into_vec());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_reused_smallest_fit_first_within_the_budget() {
        let pools = Pools::new(1000);
        let mut small = pools.bytes.take(100);
        small.extend_from_slice(&[1; 100]);
        let small_at = small.as_ptr();
        let large = pools.bytes.take(400);
        let large_at = large.as_ptr();
        pools.bytes.give(small);
        pools.bytes.give(large);
        assert_eq!(pools.held_bytes(), 500);
        // The smallest buffer that fits, emptied.
        let again = pools.bytes.take(50);
        assert_eq!((again.as_ptr(), again.len()), (small_at, 0));
        assert_eq!(pools.held_bytes(), 400);
        let large = pools.bytes.take(300);
        assert_eq!(large.as_ptr(), large_at);
        // None fits: a new one.
        assert!(pools.bytes.take(5000).capacity() >= 5000);
        assert_eq!(pools.held_bytes(), 0);
        // The budget counts bytes over every pool: 200 f32 = 800 bytes fit, 100 more u32 do not.
        pools.depth.give(Vec::with_capacity(200));
        pools.ids.give(Vec::with_capacity(100));
        assert_eq!(pools.held_bytes(), 800);
        assert_eq!(pools.ids.take(1).capacity(), 1, "the u32 buffer was freed, not kept");
    }

    #[test]
    fn a_zero_budget_keeps_nothing() {
        let pools = Pools::new(0);
        pools.rgb.give(Vec::with_capacity(10));
        assert_eq!(pools.held_bytes(), 0);
    }
}
