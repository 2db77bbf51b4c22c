//! [`EpisodeStats`]: what the agent's own records say about an episode (no ground truth):
//! claims, verifications, trigger hits, corrections, fallbacks and revisits.

use rememnav_geometry::{Action, Real};
use serde::{Deserialize, Serialize};

use crate::error::QueryKind;
use crate::record::{Fallback, StepRecord};
use crate::usage::QueryUsage;

/// A step revisits when the agent stands within this planar distance of where it stood at an
/// earlier step (metres).
pub const REVISIT_RADIUS_M: Real = 1.0;

/// …at least this many steps earlier, so that the short steps of an approach or of sliding
/// along a wall do not count.
pub const REVISIT_MIN_GAP_STEPS: u32 = 3;

/// Counts over one episode's step records.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// Decision steps (including a final STOP step).
    pub steps: u32,
    /// The agent called STOP.
    pub stopped: bool,
    /// Steps whose navigate answer claimed the target visible (f = 1).
    pub target_claims: u32,
    /// Claims that verification rejected (v = 0, or not verifiable).
    pub claims_rejected: u32,
    /// Steps that approached a verified target (f̃ = 1).
    pub approach_steps: u32,
    /// Steps where the trigger found at least one hit.
    pub trigger_hits: u32,
    /// Correction queries asked.
    pub corrections: u32,
    /// Corrections that changed the direction.
    pub corrections_changed: u32,
    /// Fallbacks applied, all kinds.
    pub fallbacks: u32,
    /// …of which an unusable answer.
    pub unusable_answers: u32,
    /// …of which the chosen view had no candidate.
    pub no_candidate_views: u32,
    /// Steps that revisited a place (see [`REVISIT_RADIUS_M`], [`REVISIT_MIN_GAP_STEPS`]).
    pub revisits: u32,
    /// HTTP requests sent to the reasoner (VLM), retries and re-asks included (0 for the
    /// oracle), from [`crate::QueryRecord::usage`].
    #[serde(default)]
    pub vlm_requests: u32,
    /// HTTP requests sent to the tagger (one per view and attempt), from
    /// [`crate::StepRecord::tag_usage`].
    #[serde(default)]
    pub tag_requests: u32,
    /// Requests repeated after a transient transport failure, reasoner and tagger.
    #[serde(default)]
    pub retries: u32,
    /// Re-asks after an invalid reasoner answer.
    #[serde(default)]
    pub reasks: u32,
    /// Reasoner queries (and tagging calls) whose answer was still unusable after the re-ask,
    /// so that the documented fallback decided instead.
    #[serde(default)]
    pub parse_fallbacks: u32,
    /// Prompt tokens reported by the VLM server.
    #[serde(default)]
    pub prompt_tokens: u64,
    /// Completion tokens reported by the VLM server.
    #[serde(default)]
    pub completion_tokens: u64,
    /// Images sent, reasoner and tagger.
    #[serde(default)]
    pub images_sent: u32,
    /// Pixels of the images sent, reasoner and tagger.
    #[serde(default)]
    pub image_pixels: u64,
    /// Token counts the servers reported that are not usable
    /// ([`QueryUsage::unusable_token_counts`]): above zero, the token sums are incomplete and
    /// the episode's cost is unknown. Left out of result lines when zero.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub unusable_token_counts: u32,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl EpisodeStats {
    /// The counts of `records` (one episode, in step order).
    pub fn of(records: &[StepRecord]) -> Self {
        let mut s = Self { steps: records.len() as u32, ..Self::default() };
        s.stopped = records.last().is_some_and(|r| r.action == Action::Stop);
        for (i, r) in records.iter().enumerate() {
            let claimed = r
                .navigate
                .as_ref()
                .and_then(|q| q.answer.as_ref())
                .is_some_and(|a| a.target_visible);
            s.target_claims += u32::from(claimed);
            s.claims_rejected += u32::from(claimed && !r.verified_target);
            s.approach_steps += u32::from(r.verified_target);
            s.trigger_hits += u32::from(r.trigger.as_ref().is_some_and(|t| !t.hits.is_empty()));
            if let Some(c) = &r.correction {
                s.corrections += 1;
                let changed =
                    c.answer.as_ref().is_some_and(|a| Some(a.direction) != r.initial_direction);
                s.corrections_changed += u32::from(changed);
            }
            for (_, usage) in r.query_usages() {
                s.vlm_requests = s.vlm_requests.saturating_add(usage.requests);
                s.add_usage(usage);
            }
            if let Some(usage) = &r.tag_usage {
                s.tag_requests = s.tag_requests.saturating_add(usage.requests);
                s.add_usage(usage);
            }
            s.parse_fallbacks += r.unusable_query_count();
            s.fallbacks += r.fallbacks.len() as u32;
            for f in &r.fallbacks {
                match f {
                    Fallback::UnusableAnswer { query, .. } => {
                        s.unusable_answers += 1;
                        s.parse_fallbacks += u32::from(*query == QueryKind::Tag);
                    }
                    Fallback::NoCandidateInView { .. } | Fallback::NoApproachCandidate { .. } => {
                        s.no_candidate_views += 1;
                    }
                    Fallback::TargetNotVerifiable { .. } | Fallback::NoCandidateAnywhere { .. } => {
                    }
                }
            }
            let here = r.pose.position;
            let revisit = records[..i].iter().any(|earlier| {
                earlier.step + REVISIT_MIN_GAP_STEPS <= r.step
                    && (earlier.pose.position - here).xy().norm() < REVISIT_RADIUS_M
            });
            s.revisits += u32::from(revisit);
        }
        s
    }

    /// Adds the counts a server reported, saturating (they come from outside).
    fn add_usage(&mut self, usage: &QueryUsage) {
        self.retries = self.retries.saturating_add(usage.retries);
        self.reasks = self.reasks.saturating_add(usage.reasks);
        self.prompt_tokens = self.prompt_tokens.saturating_add(usage.prompt_tokens);
        self.completion_tokens = self.completion_tokens.saturating_add(usage.completion_tokens);
        self.images_sent = self.images_sent.saturating_add(usage.images);
        self.image_pixels = self.image_pixels.saturating_add(usage.image_pixels);
        self.unusable_token_counts =
            self.unusable_token_counts.saturating_add(usage.unusable_token_counts);
    }
}
