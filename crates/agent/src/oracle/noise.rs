//! Stateless, seeded draws: every random number the oracles use is a pure function of
//! (config seed, episode seed, step, query kind, salt), so answers do not depend on call order.

use rememnav_geometry::Real;

use crate::backend::QueryContext;
use crate::error::QueryKind;

/// `SplitMix64`'s finaliser of `x` plus the generator's increment: a bijective 64-bit mixer.
pub(crate) fn mix(x: u64) -> u64 {
    rememnav_geometry::mix64(x.wrapping_add(rememnav_geometry::SPLITMIX64_GAMMA))
}

/// FNV-1a of a string, to salt draws by a category name.
pub(crate) fn name_salt(name: &str) -> u64 {
    rememnav_geometry::fnv1a(name.as_bytes())
}

/// What a draw is for; the code is part of the salt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Purpose {
    /// Navigate/correct overlooks the target in a view.
    TargetMiss = 1,
    /// Navigate/correct claims a look-alike in a view.
    Lookalike = 2,
    /// Softmax sampling of a direction.
    Direction = 3,
    /// The correction keeps the initial direction.
    Keep = 4,
    /// Arrow-selection bearing noise (two uniforms per index for Box–Muller).
    Select = 6,
    /// The tagger drops a category.
    TagMiss = 7,
    /// The tagger reports a target category for its look-alike.
    TagConfusion = 8,
    /// Whether a coupled draw reuses the shared perception uniform.
    Reuse = 9,
}

/// The draws of one query.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Draws {
    key: u64,
}

impl Draws {
    /// Draws of `kind` at `context` under `seed`.
    pub(crate) fn new(seed: u64, context: QueryContext, kind: QueryKind) -> Self {
        let kind_code: u64 = match kind {
            QueryKind::Navigate => 1,
            QueryKind::Correct => 2,
            QueryKind::Verify => 3,
            QueryKind::SelectAction => 4,
            QueryKind::Tag => 5,
        };
        let key =
            mix(mix(mix(mix(seed) ^ context.episode_seed) ^ u64::from(context.step)) ^ kind_code);
        Self { key }
    }

    /// The perception draws of one observation at one step, shared by every query that looks
    /// at it (navigate, correct, verify, `select_action`): a latent "how hard is this to see"
    /// uniform per (view, category) that makes their errors correlated.
    pub(crate) fn perception(seed: u64, context: QueryContext) -> Self {
        const PERCEPTION: u64 = 6;
        let key =
            mix(mix(mix(mix(seed) ^ context.episode_seed) ^ u64::from(context.step)) ^ PERCEPTION);
        Self { key }
    }

    /// A uniform for `(purpose, index)` that is `shared`'s with probability `rho` and `self`'s
    /// otherwise (the choice is itself a draw of `shared`, independent of both uniforms).
    ///
    /// With `U_s` the shared and `U` this uniform, for rates `a` and `b`:
    /// `P(U < b | U_s < a) = ρ·min(a, b)/a + (1 − ρ)·b` and
    /// `P(U < b | U_s ≥ a) = ρ·max(0, b − a)/(1 − a) + (1 − ρ)·b`; `U` stays uniform.
    pub(crate) fn coupled_uniform(
        &self,
        shared: &Draws,
        rho: Real,
        purpose: Purpose,
        index: u64,
    ) -> Real {
        if shared.bernoulli(rho, Purpose::Reuse, mix(purpose as u64) ^ index) {
            shared.uniform(purpose, index)
        } else {
            self.uniform(purpose, index)
        }
    }

    /// Uniform in `[0, 1)` for `(purpose, index)`.
    pub(crate) fn uniform(&self, purpose: Purpose, index: u64) -> Real {
        let bits = mix(self.key ^ mix((purpose as u64) << 56 ^ mix(index)));
        (bits >> 11) as Real * (1.0 / (1u64 << 53) as Real)
    }

    /// True with probability `p`.
    pub(crate) fn bernoulli(&self, p: Real, purpose: Purpose, index: u64) -> bool {
        p > 0.0 && self.uniform(purpose, index) < p
    }

    /// Standard normal (Box–Muller) for `(purpose, index)`.
    pub(crate) fn normal(&self, purpose: Purpose, index: u64) -> Real {
        let u1 = 1.0 - self.uniform(purpose, index.wrapping_mul(2));
        let u2 = self.uniform(purpose, index.wrapping_mul(2).wrapping_add(1));
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Index into `scores` sampled from `softmax(scores / temperature)` (argmax, first on ties,
    /// when the temperature is 0). `None` when every score is `None` (excluded).
    pub(crate) fn softmax_choice(
        &self,
        scores: &[Option<Real>],
        temperature: Real,
        purpose: Purpose,
    ) -> Option<usize> {
        let best = scores.iter().enumerate().filter_map(|(i, s)| s.map(|s| (i, s))).fold(
            None,
            |acc: Option<(usize, Real)>, (i, s)| match acc {
                Some((_, b)) if b >= s => acc,
                _ => Some((i, s)),
            },
        )?;
        if temperature <= 0.0 {
            return Some(best.0);
        }
        let weights: Vec<Real> =
            scores.iter().map(|s| s.map_or(0.0, |s| ((s - best.1) / temperature).exp())).collect();
        let total: Real = weights.iter().sum();
        let mut target = self.uniform(purpose, 0) * total;
        for (i, w) in weights.iter().enumerate() {
            if *w > 0.0 {
                if target < *w {
                    return Some(i);
                }
                target -= w;
            }
        }
        Some(best.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(episode_seed: u64, step: u32) -> QueryContext {
        QueryContext { episode_seed, step }
    }

    #[test]
    fn draws_are_pure_functions_of_their_inputs() {
        let a = Draws::new(1, ctx(2, 3), QueryKind::Navigate);
        let b = Draws::new(1, ctx(2, 3), QueryKind::Navigate);
        assert_eq!(a.uniform(Purpose::Direction, 5), b.uniform(Purpose::Direction, 5));
        let others = [
            Draws::new(2, ctx(2, 3), QueryKind::Navigate),
            Draws::new(1, ctx(3, 3), QueryKind::Navigate),
            Draws::new(1, ctx(2, 4), QueryKind::Navigate),
            Draws::new(1, ctx(2, 3), QueryKind::Correct),
            Draws::perception(1, ctx(2, 3)),
        ];
        let x = a.uniform(Purpose::Direction, 5);
        for o in others {
            assert_ne!(o.uniform(Purpose::Direction, 5), x);
        }
        assert_ne!(a.uniform(Purpose::Direction, 6), x);
        assert_ne!(a.uniform(Purpose::Keep, 5), x);
    }

    #[test]
    fn uniforms_and_normals_have_the_right_moments() {
        let d = Draws::new(9, ctx(0, 0), QueryKind::Tag);
        let n = 20_000;
        let u: Vec<Real> = (0..n).map(|i| d.uniform(Purpose::TagMiss, i)).collect();
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
        let mean = u.iter().sum::<Real>() / n as Real;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        let z: Vec<Real> = (0..n).map(|i| d.normal(Purpose::Select, i)).collect();
        let mean = z.iter().sum::<Real>() / n as Real;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / n as Real;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "{mean} {var}");
    }

    #[test]
    fn coupled_uniforms_have_the_documented_conditional_rates() {
        // a = 0.4, b = 0.2, ρ = 0.6: P(U < b | U_s < a) = 0.6·0.5 + 0.4·0.2 = 0.38 and
        // P(U < b | U_s ≥ a) = 0 + 0.4·0.2 = 0.08; the marginal stays b = 0.2.
        let (a, b, rho) = (0.4, 0.2, 0.6);
        let (mut both, mut first, mut second_only, mut second) = (0usize, 0usize, 0usize, 0usize);
        let n = 20_000u32;
        for step in 0..n {
            let shared = Draws::perception(3, ctx(1, step));
            let own = Draws::new(3, ctx(1, step), QueryKind::Verify);
            let u_s = shared.uniform(Purpose::Lookalike, 7);
            let u = own.coupled_uniform(&shared, rho, Purpose::Lookalike, 7);
            first += usize::from(u_s < a);
            second += usize::from(u < b);
            both += usize::from(u_s < a && u < b);
            second_only += usize::from(u_s >= a && u < b);
        }
        let given = both as Real / first as Real;
        let given_not = second_only as Real / (n as usize - first) as Real;
        let marginal = second as Real / Real::from(n);
        assert!((given - 0.38).abs() < 0.025, "{given}");
        assert!((given_not - 0.08).abs() < 0.015, "{given_not}");
        assert!((marginal - 0.2).abs() < 0.015, "{marginal}");
        // ρ = 1 reuses the shared uniform, ρ = 0 never does.
        let shared = Draws::perception(3, ctx(1, 0));
        let own = Draws::new(3, ctx(1, 0), QueryKind::Verify);
        let u_s = shared.uniform(Purpose::TargetMiss, 2);
        assert_eq!(own.coupled_uniform(&shared, 1.0, Purpose::TargetMiss, 2), u_s);
        assert_eq!(
            own.coupled_uniform(&shared, 0.0, Purpose::TargetMiss, 2),
            own.uniform(Purpose::TargetMiss, 2)
        );
    }

    #[test]
    fn softmax_choice_respects_exclusions_and_zero_temperature() {
        let d = Draws::new(0, ctx(0, 0), QueryKind::Navigate);
        let scores = [Some(1.0), None, Some(3.0), Some(3.0)];
        assert_eq!(d.softmax_choice(&scores, 0.0, Purpose::Direction), Some(2));
        assert_eq!(d.softmax_choice(&[None, None], 1.0, Purpose::Direction), None);
        let mut counts = [0usize; 4];
        for step in 0..4000 {
            let d = Draws::new(0, ctx(0, step), QueryKind::Navigate);
            counts[d.softmax_choice(&scores, 1.0, Purpose::Direction).unwrap()] += 1;
        }
        assert_eq!(counts[1], 0);
        // p(0) = e^-2 / (e^-2 + 2) ≈ 0.0634.
        let p0 = counts[0] as Real / 4000.0;
        assert!((p0 - 0.0634).abs() < 0.02, "{counts:?}");
    }
}
