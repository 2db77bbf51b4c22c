//! The bounded episodic memory 𝓜ₜ (paper Eq. 2–3).

use std::collections::VecDeque;

use rememnav_geometry::Point3;
use serde::{Deserialize, Serialize};

use crate::error::MemoryError;

/// The paper's memory capacity K (§Memory-Based Decision Correction).
pub const DEFAULT_CAPACITY: usize = 10;

/// One visited node: where the agent stood and what the VLM said it saw there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemoryNode {
    /// **p**ᵢʷ: the agent's floor position in the world frame when the node was stored.
    pub position: Point3,
    /// dᵢ: the VLM's panoramic scene description at that step.
    pub description: String,
    /// The decision step t at which the node was stored (0-based).
    pub step: u32,
}

/// 𝓜ₜ = ⟨(**p**ᵢʷ, dᵢ)⟩ for i = max(1, t−K+1)…t: the last K visited nodes, oldest first.
///
/// Updated first-in-first-out: `𝓜ₜ = Tail_K(𝓜ₜ₋₁ ⊕ (pₜ, dₜ))` ([`push`](Self::push)).
///
/// Within a decision step, the trigger must read 𝓜ₜ₋₁ — the memory *before* the current node is
/// appended — so that the current node never matches itself. Call the trigger first and
/// [`push`](Self::push) afterwards, or use [`history_before`](Self::history_before) with the
/// current step when the node has already been pushed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodicMemory {
    capacity: usize,
    nodes: VecDeque<MemoryNode>,
}

impl Default for EpisodicMemory {
    /// An empty memory with K = [`DEFAULT_CAPACITY`].
    fn default() -> Self {
        Self { capacity: DEFAULT_CAPACITY, nodes: VecDeque::with_capacity(DEFAULT_CAPACITY) }
    }
}

impl EpisodicMemory {
    /// An empty memory holding at most `capacity` nodes.
    ///
    /// # Errors
    /// [`MemoryError::ZeroCapacity`] when `capacity` is 0.
    pub fn new(capacity: usize) -> Result<Self, MemoryError> {
        if capacity == 0 {
            return Err(MemoryError::ZeroCapacity { capacity });
        }
        // Do not pre-allocate huge capacities a user may set for an ablation.
        Ok(Self { capacity, nodes: VecDeque::with_capacity(capacity.min(1024)) })
    }

    /// K, the most nodes kept.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of nodes held (at most K).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether no node is held.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Appends a node and evicts the oldest when more than K are held (`Tail_K(𝓜 ⊕ node)`).
    /// Returns the evicted node, if any.
    ///
    /// # Errors
    /// [`MemoryError::NonFinitePosition`] when the position has a NaN or infinite coordinate
    /// (nothing is appended).
    pub fn push(&mut self, node: MemoryNode) -> Result<Option<MemoryNode>, MemoryError> {
        let p = node.position;
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(MemoryError::NonFinitePosition {
                what: "memory node position",
                position: [p.x, p.y, p.z],
            });
        }
        self.nodes.push_back(node);
        Ok(if self.nodes.len() > self.capacity { self.nodes.pop_front() } else { None })
    }

    /// The nodes, oldest first. Index `i` of this iterator is the node index that
    /// [`TriggerHit::index`](crate::TriggerHit::index) reports.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &MemoryNode> + DoubleEndedIterator {
        self.nodes.iter()
    }

    /// The node at index `i` (0 = oldest).
    pub fn get(&self, i: usize) -> Option<&MemoryNode> {
        self.nodes.get(i)
    }

    /// The most recently stored node.
    pub fn latest(&self) -> Option<&MemoryNode> {
        self.nodes.back()
    }

    /// 𝓜ₜ₋₁ seen from step `t`: the nodes stored at steps before `t`, oldest first.
    pub fn history_before(&self, step: u32) -> impl Iterator<Item = &MemoryNode> {
        self.nodes.iter().filter(move |n| n.step < step)
    }

    /// Forgets every node (a new episode).
    pub fn clear(&mut self) {
        self.nodes.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(step: u32) -> MemoryNode {
        MemoryNode {
            position: Point3::new(f64::from(step), 0.0, 0.0),
            description: format!("node {step}"),
            step,
        }
    }

    #[test]
    fn evicts_oldest_first_at_capacity() {
        let mut m = EpisodicMemory::new(3).unwrap();
        for t in 0..3 {
            assert_eq!(m.push(node(t)).unwrap(), None);
        }
        assert_eq!(m.push(node(3)).unwrap(), Some(node(0)));
        assert_eq!(m.push(node(4)).unwrap(), Some(node(1)));
        let steps: Vec<u32> = m.iter().map(|n| n.step).collect();
        assert_eq!(steps, vec![2, 3, 4], "Tail_K keeps the newest K, oldest first");
        assert_eq!(m.len(), 3);
        assert_eq!(m.latest().unwrap().step, 4);
        assert_eq!(m.get(0).unwrap().step, 2);
    }

    #[test]
    fn default_capacity_is_ten() {
        let mut m = EpisodicMemory::default();
        for t in 0..25 {
            m.push(node(t)).unwrap();
        }
        assert_eq!(m.capacity(), 10);
        assert_eq!(m.iter().map(|n| n.step).collect::<Vec<_>>(), (15..25).collect::<Vec<_>>());
    }

    #[test]
    fn history_before_excludes_the_current_node() {
        let mut m = EpisodicMemory::new(10).unwrap();
        for t in 0..5 {
            m.push(node(t)).unwrap();
        }
        let steps: Vec<u32> = m.history_before(4).map(|n| n.step).collect();
        assert_eq!(steps, vec![0, 1, 2, 3]);
    }

    #[test]
    fn bad_inputs_are_rejected() {
        assert_eq!(
            EpisodicMemory::new(0).unwrap_err().to_string(),
            "memory capacity K must be at least 1, got 0"
        );
        let mut m = EpisodicMemory::default();
        let mut bad = node(0);
        bad.position.y = f64::NAN;
        assert!(m.push(bad).is_err());
        assert!(m.is_empty(), "a refused node is not stored");
    }
}
