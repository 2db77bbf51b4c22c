//! The four prompts (paper Eq. 1, 7, 8, 12), the re-ask, and the JSON schemas of the answers.
//!
//! Written for this project after the paper and the prompts of VLMnav and WMNav
//! (`shared/reference/vlm-navigators.md` § 1.9, 2.5–2.8): a system message that says what the
//! model is, a user message with the image(s) first and then the task, the inputs, the rules
//! and the exact JSON answer. Free text comes before the decision in every answer so that the
//! model reasons before it commits (also under a strict schema, whose property order servers
//! follow). Target names are in natural language ([`target_name`]).

use rememnav_geometry::ViewLabel;
use serde_json::{Value, json};

use crate::backend::{ActionMode, CorrectionContext, ViewTags};

/// One chat: the system message and the user message's text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Prompt {
    /// The system message.
    pub system: String,
    /// The user message's text part (the images go before it).
    pub user: String,
}

/// The system message of every query.
pub const SYSTEM: &str = "You are the navigation module of a wheeled robot that searches an indoor \
home for an object. You see the home through the robot's RGB camera. Your answers are turned \
into motion, so answer with exactly the JSON object you are asked for. The robot cannot pass \
through closed doors and does not use stairs.";

/// The look-alikes a claim must rule out (WMNav's disambiguation notes, extended).
const LOOK_ALIKES: &str = "Look-alikes do not count: a chair is not a sofa, a sofa is not a \
bed, a stool or a bench is not a chair (a chair has a backrest), a cabinet, picture or window is \
not a tv screen, a sink or bathtub is not a toilet, a painting of a plant is not a plant.";

/// A dataset category in natural language: `tv_monitor` → "tv screen" (as VLMnav renames it),
/// `chest_of_drawers` → "chest of drawers"; other names with spaces for underscores.
pub fn target_name(category: &str) -> String {
    match category.trim() {
        "tv_monitor" | "tv" => "tv screen".to_owned(),
        "gym_equipment" => "gym equipment".to_owned(),
        other => other.replace('_', " ").to_lowercase(),
    }
}

fn panorama_explained(target: &str) -> String {
    format!(
        "TASK: find the nearest {target} in this home and get close to it.\n\n\
The image is a panorama of six views around you, separated by white lines. Each view has its \
angle written in white on a black box in its top-left corner: Angle 30, Angle 90 and Angle 150 in the top row, Angle 210, Angle 270 and Angle 330 in \
the bottom row. Angles are measured clockwise from the direction you face: 30 and 330 are \
ahead of you, 90 is to your right, 270 to your left, 150 and 210 behind you."
    )
}

fn tag_lines(tags: Option<&[ViewTags]>) -> String {
    match tags {
        Some(tags) if !tags.is_empty() => {
            let lines: Vec<String> = tags.iter().map(ViewTags::line).collect();
            format!(
                "\n\nObjects an automatic tagger recognised in each view (they can be wrong or \
incomplete):\n{}",
                lines.join("\n")
            )
        }
        _ => String::new(),
    }
}

/// The navigation prompt (Eq. 1): panorama, "Angle α: tags" lines, target.
pub fn navigate(target: &str, tags: Option<&[ViewTags]>) -> Prompt {
    let target = target_name(target);
    let user = format!(
        "{}{}\n\n\
Choose the one direction to go next.\n\
1. If a {target} is clearly visible in one of the views, choose that view and set \
\"target_visible\" to true. Be strict. {LOOK_ALIKES}\n\
2. Otherwise set \"target_visible\" to false and choose the direction most likely to lead to a \
{target}, using common sense about where it is found in a home. Prefer open doors, hallways \
and unexplored space over walls and dead ends.\n\n\
Answer with only this JSON object:\n\
{{\"description\": \"<one or two sentences on what is around you: the room, furniture, \
doors, openings>\", \"rationale\": \"<why this direction>\", \"target_visible\": <true or \
false>, \"direction\": <one of 30, 90, 150, 210, 270, 330>}}",
        panorama_explained(&target),
        tag_lines(tags),
    );
    Prompt { system: SYSTEM.to_owned(), user }
}

/// The correction prompt (Eq. 7): the navigation inputs (panorama, tag lines, target), the
/// direction being revised and the retrieved historical description `d_{i*}`.
///
/// With `context` (only when [`crate::AgentConfig::correction_context`] is on) it also says how
/// many steps ago and how far away the retrieved place is, and quotes the initial rationale when
/// the context carries one (never after a rejected claim).
pub fn correct(
    target: &str,
    tags: Option<&[ViewTags]>,
    initial_direction: ViewLabel,
    historical_description: &str,
    context: Option<&CorrectionContext<'_>>,
) -> Prompt {
    let target = target_name(target);
    let a = initial_direction.degrees();
    let (because, place) = match context {
        None => (String::new(), "a place you have already visited".to_owned()),
        Some(c) => {
            let because = match c.initial_rationale.map(str::trim) {
                Some(r) if !r.is_empty() => format!(" because: \"{r}\""),
                _ => String::new(),
            };
            let steps = if c.steps_ago == 1 {
                "1 step".to_owned()
            } else {
                format!("{} steps", c.steps_ago)
            };
            (because, format!("a place you visited {steps} ago, {:.1} m from here,", c.distance_m))
        }
    };
    let user = format!(
        "{}{}\n\n\
You first chose direction {a}{because}.\n\
But {place} lies in direction {a}. There you described the scene as:\n\"{}\"\n\n\
Going that way again probably repeats exploration. Reconsider the direction: keep {a} only if \
it still leads to unexplored space where a {target} is likely; otherwise choose the direction \
most likely to lead to a {target} that you have not explored.\n\n\
Answer with only this JSON object:\n\
{{\"rationale\": \"<why this direction>\", \"direction\": <one of 30, 90, 150, 210, 270, \
330>}}",
        panorama_explained(&target),
        tag_lines(tags),
        historical_description.trim(),
    );
    Prompt { system: SYSTEM.to_owned(), user }
}

/// The single-view verification prompt (Eq. 8).
pub fn verify(target: &str, view: ViewLabel) -> Prompt {
    let target = target_name(target);
    let user = format!(
        "TASK: check whether this image really shows a {target}.\n\n\
The image is your view at Angle {}. A {target} was reported in it, and you are about to walk \
up to it. Look carefully before you do. {LOOK_ALIKES} Answer \"verified\": true only if you \
are sure that a real {target} is in the image; if it is too small, too dark, cut off or \
otherwise unclear, answer false.\n\n\
Answer with only this JSON object:\n\
{{\"rationale\": \"<what you see and why it is or is not a {target}>\", \"verified\": <true or \
false>}}",
        view.degrees()
    );
    Prompt { system: SYSTEM.to_owned(), user }
}

/// The action-selection prompt over `n` numbered arrows (Eq. 12), exploring or approaching.
pub fn select_action(target: &str, view: ViewLabel, n: usize, mode: ActionMode) -> Prompt {
    let target = target_name(target);
    let arrows = format!(
        "The image is your view at Angle {}. It shows {n} red arrow{} on the floor, each labelled \
with a number in a white circle. Each arrow is a move you can make: you would end up at its \
tip.",
        view.degrees(),
        if n == 1 { "" } else { "s" }
    );
    let user = match mode {
        ActionMode::Explore => format!(
            "TASK: find the nearest {target} in this home. You have decided to explore in this \
direction.\n\n{arrows}\n\n\
Choose the arrow that best continues the search for a {target}: towards open space, doorways, \
hallways and unexplored areas, away from walls and dead ends.\n\n\
Answer with only this JSON object:\n\
{{\"rationale\": \"<what you see and why this arrow>\", \"action\": <an arrow number from 1 to \
{n}>}}"
        ),
        ActionMode::Approach => format!(
            "TASK: get as close as possible to the {target} in this view.\n\n{arrows}\n\n\
Choose the arrow whose tip is closest to the {target}: close enough that a person standing \
there could touch it. If no arrow ends near the {target}, answer 0.\n\n\
Answer with only this JSON object:\n\
{{\"rationale\": \"<where the {target} is and why this arrow>\", \"action\": <an arrow number \
from 0 to {n}>}}"
        ),
    };
    Prompt { system: SYSTEM.to_owned(), user }
}

/// The follow-up after an invalid answer; it quotes the error.
pub fn reask(error: &str) -> String {
    format!(
        "Your answer could not be used: {error}. Answer again with only the JSON object asked \
for above, with every field filled in and nothing before or after it."
    )
}

/// The strict JSON schema of an answer: `(name, schema)` for `response_format.json_schema`.
/// Every property is required and `additionalProperties` is false (OpenAI strict mode).
pub fn schema(kind: SchemaKind) -> (&'static str, Value) {
    let directions: Vec<u16> = ViewLabel::ALL.iter().map(|v| v.degrees()).collect();
    let text = json!({"type": "string"});
    let object = |name: &'static str, properties: Value, required: &[&str]| {
        (
            name,
            json!({
                "type": "object",
                "properties": properties,
                "required": required,
                "additionalProperties": false,
            }),
        )
    };
    match kind {
        SchemaKind::Navigate => object(
            "navigate_decision",
            json!({
                "description": text,
                "rationale": text,
                "target_visible": {"type": "boolean"},
                "direction": {"type": "integer", "enum": directions},
            }),
            &["description", "rationale", "target_visible", "direction"],
        ),
        SchemaKind::Correct => object(
            "corrected_direction",
            json!({"rationale": text, "direction": {"type": "integer", "enum": directions}}),
            &["rationale", "direction"],
        ),
        SchemaKind::Verify => object(
            "target_verification",
            json!({"rationale": text, "verified": {"type": "boolean"}}),
            &["rationale", "verified"],
        ),
        SchemaKind::SelectAction { n, mode } => {
            let low = u32::from(mode == ActionMode::Explore);
            let numbers: Vec<u32> = (low..=n as u32).collect();
            object(
                "arrow_choice",
                json!({"rationale": text, "action": {"type": "integer", "enum": numbers}}),
                &["rationale", "action"],
            )
        }
    }
}

/// Which answer a schema describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SchemaKind {
    /// Eq. 1.
    Navigate,
    /// Eq. 7.
    Correct,
    /// Eq. 8.
    Verify,
    /// Eq. 12 over `n` arrows.
    SelectAction {
        /// Number of arrows.
        n: usize,
        /// Explore (1..=n) or approach (0..=n).
        mode: ActionMode,
    },
}

/// A stable 64-bit FNV-1a hash of `text`, as 16 hex digits (for manifests: a changed prompt
/// gives another hash on every platform and toolchain).
pub fn text_hash(text: &str) -> String {
    bytes_hash(&[text.as_bytes()])
}

/// [`text_hash`] of the concatenation of `parts`.
pub fn bytes_hash(parts: &[&[u8]]) -> String {
    let h = parts.iter().fold(rememnav_geometry::FNV1A_OFFSET, |h, part| {
        rememnav_geometry::fnv1a_continue(h, part)
    });
    format!("{h:016x}")
}

/// A hash of every prompt template and answer schema, by name: each prompt rendered with the
/// same placeholder inputs (`{target}`, `{tag}`, `{description}`, …), so that a run manifest
/// records which prompts produced its answers. Any change of wording changes the hash.
pub fn template_hashes() -> std::collections::BTreeMap<&'static str, String> {
    let tags: Vec<ViewTags> = ViewLabel::ALL
        .map(|view| ViewTags { view, tags: vec!["{tag}".into()], usage: None })
        .to_vec();
    let full = |p: Prompt| format!("{}\n---\n{}", p.system, p.user);
    let schema_text = |kind| {
        let (name, value) = schema(kind);
        format!("{name}: {value}")
    };
    let mut out = std::collections::BTreeMap::new();
    out.insert("system", text_hash(SYSTEM));
    out.insert("navigate", text_hash(&full(navigate("{target}", Some(&tags)))));
    out.insert("navigate_without_tags", text_hash(&full(navigate("{target}", None))));
    out.insert(
        "correct",
        text_hash(&full(correct("{target}", Some(&tags), ViewLabel::Deg90, "{description}", None))),
    );
    let context =
        CorrectionContext { initial_rationale: Some("{rationale}"), steps_ago: 3, distance_m: 1.5 };
    out.insert(
        "correct_with_context",
        text_hash(&full(correct(
            "{target}",
            Some(&tags),
            ViewLabel::Deg90,
            "{description}",
            Some(&context),
        ))),
    );
    out.insert("verify", text_hash(&full(verify("{target}", ViewLabel::Deg90))));
    out.insert(
        "select_explore",
        text_hash(&full(select_action("{target}", ViewLabel::Deg90, 4, ActionMode::Explore))),
    );
    out.insert(
        "select_approach",
        text_hash(&full(select_action("{target}", ViewLabel::Deg90, 4, ActionMode::Approach))),
    );
    out.insert("reask", text_hash(&reask("{error}")));
    out.insert(
        "schemas",
        text_hash(
            &[
                schema_text(SchemaKind::Navigate),
                schema_text(SchemaKind::Correct),
                schema_text(SchemaKind::Verify),
                schema_text(SchemaKind::SelectAction { n: 4, mode: ActionMode::Explore }),
                schema_text(SchemaKind::SelectAction { n: 4, mode: ActionMode::Approach }),
            ]
            .join("\n"),
        ),
    );
    out
}

#[cfg(test)]
mod hash_tests {
    use super::*;

    #[test]
    fn text_hash_is_fnv1a_64() {
        assert_eq!(text_hash(""), "cbf29ce484222325");
        assert_eq!(text_hash("a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn every_template_has_a_distinct_stable_hash() {
        let a = template_hashes();
        assert_eq!(a, template_hashes());
        assert!(a.len() >= 9);
        let distinct: std::collections::BTreeSet<&String> = a.values().collect();
        assert_eq!(distinct.len(), a.len());
        assert!(a.values().all(|h| h.len() == 16));
    }
}
