//! [`OracleTagger`]: RAM-like per-view tags from the privileged semantic channel.

use rememnav_geometry::Real;

use super::config::OracleConfig;
use super::noise::{Draws, Purpose, mix, name_salt};
use super::priors::{mistaken_for, ram_tag};
use super::scene::semantics;
use crate::backend::{BackendInfo, BackendResult, BoxFuture, TagRequest, Tagger, ViewTags};
use crate::error::{AgentError, QueryKind};

/// Tags each view with the categories that cover at least
/// [`tag_min_fraction`](super::OracleNoise::tag_min_fraction) of it.
///
/// * Structure (wall, floor, ceiling) is never tagged: RAM would tag it in nearly every view,
///   and it carries no direction information. Doors and windows are tagged.
/// * Each category is dropped with [`tag_miss_rate`](super::OracleNoise::tag_miss_rate), drawn
///   per (context, view, category name), so a category's fate does not depend on the others.
/// * Tags can be wrong: a target category T that is not tagged in a view is added with
///   [`tag_confusion_rate`](super::OracleNoise::tag_confusion_rate) × the largest similarity
///   weight of T's look-alikes among the view's tags (before drops), drawn per (context, view,
///   T): "bed" on a view with a sofa, "television" on one with a picture. The wrong tag comes
///   right after the look-alike it was taken from. These draws are the tagger's own, not
///   correlated with the reasoner's.
/// * Names are RAM's where its vocabulary differs: sofa → "couch", `tv_monitor` →
///   "television", toilet → "toilet bowl", plant → "houseplant", `chest_of_drawers` →
///   "dresser", picture → "picture frame", shelving → "shelf", seating → "seat", clothes →
///   "clothing", counter → "countertop"; other names with spaces for underscores.
/// * Order: most pixels first, ties by category name.
///
/// Without a privileged channel it fails with [`crate::BackendError::Unsupported`].
#[derive(Debug, Clone, PartialEq)]
pub struct OracleTagger {
    config: OracleConfig,
}

impl OracleTagger {
    /// A tagger with a validated configuration.
    ///
    /// # Errors
    /// [`AgentError::Config`] when the configuration is invalid.
    pub fn new(config: OracleConfig) -> Result<Self, AgentError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &OracleConfig {
        &self.config
    }

    fn tag_now(&self, request: &TagRequest<'_>) -> BackendResult<Vec<ViewTags>> {
        let noise = &self.config.noise;
        let scenes = semantics(request.observation, QueryKind::Tag)?;
        let draws = Draws::new(self.config.seed, request.context, QueryKind::Tag);
        Ok(scenes
            .iter()
            .map(|scene| {
                let view_salt = mix(scene.view.index() as u64);
                let present: Vec<&str> = scene.objects_at_least(noise.tag_min_fraction).collect();
                // Each target category its look-alikes here may be taken for: (target, the
                // largest weight, the look-alike with it, first in pixel order on ties).
                let mut confusable: Vec<(&str, Real, &str)> = Vec::new();
                for &category in &present {
                    for (target, weight) in mistaken_for(category) {
                        if present.contains(&target) {
                            continue;
                        }
                        match confusable.iter_mut().find(|(t, _, _)| *t == target) {
                            Some(entry) if entry.1 < weight => *entry = (target, weight, category),
                            Some(_) => {}
                            None => confusable.push((target, weight, category)),
                        }
                    }
                }
                let mut tags = Vec::new();
                for &category in &present {
                    let dropped = draws.bernoulli(
                        noise.tag_miss_rate,
                        Purpose::TagMiss,
                        view_salt ^ name_salt(category),
                    );
                    if !dropped {
                        tags.push(ram_tag(category));
                    }
                    for &(target, weight, _) in
                        confusable.iter().filter(|(_, _, source)| *source == category)
                    {
                        if draws.bernoulli(
                            noise.tag_confusion_rate * weight,
                            Purpose::TagConfusion,
                            view_salt ^ name_salt(target),
                        ) {
                            tags.push(ram_tag(target));
                        }
                    }
                }
                ViewTags { view: scene.view, tags, usage: None }
            })
            .collect())
    }
}

impl Tagger for OracleTagger {
    fn info(&self) -> BackendInfo {
        self.config.backend_info()
    }

    fn tag<'a>(
        &'a self,
        request: &'a TagRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>> {
        Box::pin(std::future::ready(self.tag_now(request)))
    }
}
