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

/// What request bodies being read or waiting for their step may take together, over every
/// connection (`--body-budget-mib`): without it, `--max-connections` bodies of `--max-body-mib`
/// each could be in memory at once, far more than a machine has.
#[derive(Debug)]
pub(super) struct BodyBudget {
    /// Bytes every body in memory may take together.
    pub total_bytes: usize,
    held: AtomicUsize,
}

impl BodyBudget {
    /// A budget of `total_bytes`.
    pub(super) fn new(total_bytes: usize) -> Arc<Self> {
        Arc::new(Self { total_bytes, held: AtomicUsize::new(0) })
    }

    /// Bytes held now.
    pub(super) fn held_bytes(&self) -> usize {
        self.held.load(Ordering::Relaxed)
    }

    /// An empty hold on this budget, for one body.
    pub(super) fn hold(self: &Arc<Self>) -> BodyHold {
        BodyHold { budget: Arc::clone(self), bytes: 0 }
    }
}

/// Bytes of the body budget held by one body; given back when dropped.
#[derive(Debug)]
pub(super) struct BodyHold {
    budget: Arc<BodyBudget>,
    bytes: usize,
}

impl BodyHold {
    /// Bytes held.
    pub(super) fn bytes(&self) -> usize {
        self.bytes
    }

    /// Holds `more` bytes too: refused (429, try again) when the bodies in memory would pass
    /// the budget together.
    pub(super) fn grow(&mut self, more: usize) -> Result<(), ApiError> {
        let total = self.budget.total_bytes;
        self.budget
            .held
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |held| {
                held.checked_add(more).filter(|&after| after <= total)
            })
            .map_err(|held| {
                ApiError::new(
                    StatusCode::TOO_MANY_REQUESTS,
                    "body_budget_exhausted",
                    format!(
                        "request bodies in memory hold {} of the service's --body-budget-mib {} \
                         MiB and this one needs {} MiB more; send it again shortly",
                        held.div_ceil(1 << 20),
                        total >> 20,
                        more.div_ceil(1 << 20)
                    ),
                )
                .retry_after(1)
            })?;
        self.bytes += more;
        Ok(())
    }
}

impl Drop for BodyHold {
    fn drop(&mut self) {
        self.budget.held.fetch_sub(self.bytes, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_holds_are_bounded_in_total_and_given_back() {
        let budget = BodyBudget::new(100);
        let mut a = budget.hold();
        a.grow(60).unwrap();
        let mut b = budget.hold();
        let err = b.grow(41).unwrap_err();
        assert_eq!(
            (err.status, err.code, err.retry_after_s),
            (StatusCode::TOO_MANY_REQUESTS, "body_budget_exhausted", Some(1))
        );
        assert!(err.message.contains("--body-budget-mib"), "{}", err.message);
        assert_eq!((b.bytes(), budget.held_bytes()), (0, 60), "a refused grow holds nothing");
        b.grow(40).unwrap();
        assert_eq!(budget.held_bytes(), 100);
        drop(a);
        assert_eq!(budget.held_bytes(), 40);
        b.grow(usize::MAX).unwrap_err();
        drop(b);
        assert_eq!(budget.held_bytes(), 0);
    }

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
