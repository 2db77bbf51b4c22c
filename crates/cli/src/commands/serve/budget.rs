//! The decoding budget: what a step's images may take once decoded, per step and over every
//! step in flight, reserved before any pixel is decoded.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use axum::http::StatusCode;

use super::error::ApiError;

/// The limits and what steps in flight have reserved.
#[derive(Debug)]
pub(super) struct DecodeBudget {
    /// Bytes one step may reserve (`--max-step-decode-mib`).
    pub per_step_bytes: usize,
    /// Bytes every step in flight may reserve together (`--decode-budget-mib`).
    pub total_bytes: usize,
    reserved: AtomicUsize,
}

impl DecodeBudget {
    /// A budget of `total_bytes`, at most `per_step_bytes` a step.
    pub(super) fn new(per_step_bytes: usize, total_bytes: usize) -> Arc<Self> {
        Arc::new(Self { per_step_bytes, total_bytes, reserved: AtomicUsize::new(0) })
    }

    /// Bytes reserved now (the `/metrics` gauge).
    pub(super) fn reserved_bytes(&self) -> usize {
        self.reserved.load(Ordering::Relaxed)
    }

    /// Whether a step needing `bytes` fits one step's limit; the error names the flag.
    pub(super) fn check_step(&self, bytes: usize, field: &str) -> Result<(), ApiError> {
        if bytes > self.per_step_bytes {
            return Err(ApiError::field(
                field,
                format!(
                    "decoding this step takes up to {} MiB; the service's \
                     --max-step-decode-mib is {} MiB",
                    bytes.div_ceil(1 << 20),
                    self.per_step_bytes >> 20
                ),
            )
            .with(StatusCode::PAYLOAD_TOO_LARGE, "step_too_large"));
        }
        Ok(())
    }

    /// Reserves `bytes` for a step: refused (413) over one step's limit, and (429, try again)
    /// when the steps in flight have reserved too much of the total.
    pub(super) fn reserve(self: &Arc<Self>, bytes: usize) -> Result<Reservation, ApiError> {
        self.check_step(bytes, "views")?;
        let total = self.total_bytes;
        self.reserved
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |held| {
                held.checked_add(bytes).filter(|&after| after <= total)
            })
            .map_err(|held| {
                ApiError::new(
                    StatusCode::TOO_MANY_REQUESTS,
                    "decode_budget_exhausted",
                    format!(
                        "steps in flight hold {} of the service's --decode-budget-mib {} MiB and \
                         this step needs {} MiB more; send it again shortly",
                        held.div_ceil(1 << 20),
                        total >> 20,
                        bytes.div_ceil(1 << 20)
                    ),
                )
                .retry_after(1)
            })?;
        Ok(Reservation { budget: Arc::clone(self), bytes })
    }
}

/// Bytes of the budget held by one step; given back when dropped.
#[derive(Debug)]
pub(super) struct Reservation {
    budget: Arc<DecodeBudget>,
    bytes: usize,
}

impl Reservation {
    /// Keeps only `bytes` of the reservation (the decoding scratch space is freed, the decoded
    /// images stay until the step ends).
    pub(super) fn shrink_to(&mut self, bytes: usize) {
        let freed = self.bytes.saturating_sub(bytes);
        self.budget.reserved.fetch_sub(freed, Ordering::AcqRel);
        self.bytes -= freed;
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        self.budget.reserved.fetch_sub(self.bytes, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reservations_are_bounded_per_step_and_in_total_and_given_back() {
        let budget = DecodeBudget::new(100, 250);
        let err = budget.reserve(101).unwrap_err();
        assert_eq!((err.status, err.code), (StatusCode::PAYLOAD_TOO_LARGE, "step_too_large"));
        assert!(err.message.contains("--max-step-decode-mib"), "{}", err.message);
        let a = budget.reserve(100).unwrap();
        let mut b = budget.reserve(100).unwrap();
        assert_eq!(budget.reserved_bytes(), 200);
        let err = budget.reserve(51).unwrap_err();
        assert_eq!(
            (err.status, err.code),
            (StatusCode::TOO_MANY_REQUESTS, "decode_budget_exhausted")
        );
        assert!(err.message.contains("--decode-budget-mib"), "{}", err.message);
        assert_eq!(err.retry_after_s, Some(1));
        // Scratch space given back: 40 of b's 100 bytes stay.
        b.shrink_to(40);
        assert_eq!(budget.reserved_bytes(), 140);
        let c = budget.reserve(100).unwrap();
        assert_eq!(budget.reserved_bytes(), 240);
        b.shrink_to(1000);
        assert_eq!(budget.reserved_bytes(), 240, "shrinking never grows");
        drop((a, b, c));
        assert_eq!(budget.reserved_bytes(), 0);
    }
}
