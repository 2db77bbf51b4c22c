//! The oracle's world knowledge: look-alikes, co-occurring categories, room types and RAM tag
//! names. Categories are the simulator's `snake_case` names.

use rememnav_geometry::Real;

/// Categories that are structure, not objects: never tagged, never described.
pub(crate) const STRUCTURE: [&str; 3] = ["wall", "floor", "ceiling"];

/// Whether a category is structure (wall, floor, ceiling).
pub(crate) fn is_structure(category: &str) -> bool {
    STRUCTURE.contains(&category)
}

/// target → (look-alike, similarity weight ≤ 1): what a panoramic glance may mistake for the
/// target. The closest look-alike of each target has weight 1, so that `lookalike_rate` is its
/// confusion rate.
const LOOKALIKES: &[(&str, &[(&str, Real)])] = &[
    ("chair", &[("stool", 1.0), ("seating", 1.0), ("sofa", 0.6)]),
    ("bed", &[("sofa", 1.0), ("seating", 0.5)]),
    ("sofa", &[("seating", 1.0), ("bed", 0.8), ("chair", 0.5), ("cushion", 0.3)]),
    ("tv_monitor", &[("picture", 1.0), ("window", 0.5), ("fireplace", 0.3)]),
    ("toilet", &[("sink", 1.0), ("bathtub", 0.6)]),
    ("plant", &[("lamp", 1.0), ("picture", 0.4)]),
];

/// target → (category seen with it, weight): the co-occurrence prior of navigate. Doors are
/// added for every target (doorways lead elsewhere).
const COOCCURRENCE: &[(&str, &[(&str, Real)])] = &[
    (
        "bed",
        &[
            ("nightstand", 1.0),
            ("chest_of_drawers", 0.7),
            ("clothes", 0.5),
            ("lamp", 0.4),
            ("cabinet", 0.3),
            ("cushion", 0.3),
            ("rug", 0.2),
        ],
    ),
    ("toilet", &[("shower", 1.0), ("bathtub", 1.0), ("sink", 0.9), ("towel", 0.8)]),
    (
        "tv_monitor",
        &[
            ("sofa", 0.9),
            ("seating", 0.6),
            ("desk", 0.6),
            ("cushion", 0.5),
            ("fireplace", 0.4),
            ("table", 0.3),
            ("cabinet", 0.3),
        ],
    ),
    (
        "sofa",
        &[
            ("cushion", 0.8),
            ("tv_monitor", 0.8),
            ("fireplace", 0.6),
            ("rug", 0.5),
            ("table", 0.5),
            ("seating", 0.4),
            ("lamp", 0.3),
            ("plant", 0.3),
        ],
    ),
    ("chair", &[("table", 1.0), ("desk", 0.9), ("counter", 0.4), ("cushion", 0.2)]),
    ("plant", &[("window", 0.6), ("sofa", 0.4), ("rug", 0.3), ("table", 0.3), ("picture", 0.2)]),
];

/// Weight of a visible door in every target's prior.
pub(crate) const DOOR_WEIGHT: Real = 0.3;

/// Room type → (indicator category, weight).
const ROOM_INDICATORS: &[(&str, &[(&str, Real)])] = &[
    (
        "bathroom",
        &[("toilet", 1.0), ("shower", 1.0), ("bathtub", 1.0), ("towel", 0.6), ("sink", 0.5)],
    ),
    ("bedroom", &[("bed", 1.0), ("nightstand", 0.8), ("chest_of_drawers", 0.6), ("clothes", 0.5)]),
    ("kitchen", &[("stove", 1.0), ("refrigerator", 1.0), ("counter", 0.7), ("sink", 0.4)]),
    (
        "living_room",
        &[
            ("sofa", 1.0),
            ("fireplace", 0.8),
            ("tv_monitor", 0.5),
            ("seating", 0.5),
            ("cushion", 0.3),
            ("rug", 0.2),
        ],
    ),
    ("dining_room", &[("table", 0.6), ("chair", 0.4)]),
    ("office", &[("desk", 1.0), ("shelving", 0.4)]),
];

/// A room is inferred when its indicator weights sum to at least this.
const ROOM_MIN_SCORE: Real = 0.5;

/// target → (room type, affinity ≤ 1).
const ROOM_AFFINITY: &[(&str, &[(&str, Real)])] = &[
    ("bed", &[("bedroom", 1.0), ("hallway", 0.2)]),
    ("toilet", &[("bathroom", 1.0), ("hallway", 0.2)]),
    ("tv_monitor", &[("living_room", 1.0), ("bedroom", 0.6), ("office", 0.4)]),
    ("sofa", &[("living_room", 1.0), ("office", 0.2)]),
    ("chair", &[("dining_room", 1.0), ("office", 0.9), ("living_room", 0.5), ("kitchen", 0.5)]),
    ("plant", &[("living_room", 0.8), ("dining_room", 0.5), ("hallway", 0.4), ("office", 0.3)]),
];

/// Category → RAM tag where RAM's vocabulary differs (RAM has no "sofa", "tv" or plain
/// "toilet" tag; `shared/reference/vlm-navigators.md` § 4.3).
const RAM_NAMES: &[(&str, &str)] = &[
    ("sofa", "couch"),
    ("tv_monitor", "television"),
    ("toilet", "toilet bowl"),
    ("plant", "houseplant"),
    ("chest_of_drawers", "dresser"),
    ("picture", "picture frame"),
    ("shelving", "shelf"),
    ("seating", "seat"),
    ("clothes", "clothing"),
    ("counter", "countertop"),
];

/// Further names (RAM tags, common synonyms) → category.
const SYNONYMS: &[(&str, &str)] = &[
    ("tv", "tv_monitor"),
    ("monitor", "tv_monitor"),
    ("screen", "tv_monitor"),
    ("tv monitor", "tv_monitor"),
    ("toilet seat", "toilet"),
    ("potted plant", "plant"),
    ("chest of drawers", "chest_of_drawers"),
];

fn table<'t>(rows: &'t [(&str, &'t [(&str, Real)])], key: &str) -> &'t [(&'t str, Real)] {
    rows.iter().find(|(k, _)| *k == key).map_or(&[], |(_, v)| v)
}

/// The look-alikes of `target` with their similarity weights (empty for unknown targets).
pub(crate) fn lookalikes(target: &str) -> &'static [(&'static str, Real)] {
    table(LOOKALIKES, target)
}

/// The targets `category` may be taken for, with its similarity weight to each (sofa → bed 1,
/// chair 0.6), in table order.
pub(crate) fn mistaken_for(category: &str) -> impl Iterator<Item = (&'static str, Real)> + '_ {
    LOOKALIKES.iter().filter_map(move |(target, alikes)| {
        alikes.iter().find(|(c, _)| *c == category).map(|(_, w)| (*target, *w))
    })
}

/// Whether `text` names `category` as whole words, by its words or its RAM tag
/// ("Angle 90: bed, nightstand" names bed, "(bedroom)" does not; "couch" names sofa).
pub(crate) fn mentions(text: &str, category: &str) -> bool {
    let tokens = |t: &str| -> Vec<String> {
        t.split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .map(str::to_lowercase)
            .collect()
    };
    let haystack = tokens(text);
    [words(category), ram_tag(category)].iter().any(|name| {
        let needle = tokens(name);
        !needle.is_empty() && haystack.windows(needle.len()).any(|w| w == needle.as_slice())
    })
}

/// Similarity of `category` to `target` (0 when it is no look-alike).
#[cfg(test)]
pub(crate) fn lookalike_weight(target: &str, category: &str) -> Real {
    lookalikes(target).iter().find(|(c, _)| *c == category).map_or(0.0, |(_, w)| *w)
}

/// The co-occurrence weight of `category` for `target` (doors for every target).
pub(crate) fn cooccurrence_weight(target: &str, category: &str) -> Real {
    if category == "door" {
        return DOOR_WEIGHT;
    }
    table(COOCCURRENCE, target).iter().find(|(c, _)| *c == category).map_or(0.0, |(_, w)| *w)
}

/// The room type suggested by the categories visible in a view: the room whose indicators
/// weigh most (at least 0.5), else `"hallway"` when a door is visible, else `None`.
pub(crate) fn infer_room(visible: &[&str]) -> Option<&'static str> {
    let mut best: Option<(&'static str, Real)> = None;
    for (room, indicators) in ROOM_INDICATORS {
        let score: Real = visible
            .iter()
            .map(|c| indicators.iter().find(|(i, _)| i == c).map_or(0.0, |(_, w)| *w))
            .sum();
        if score >= ROOM_MIN_SCORE && best.is_none_or(|(_, b)| score > b) {
            best = Some((room, score));
        }
    }
    match best {
        Some((room, _)) => Some(room),
        None => visible.contains(&"door").then_some("hallway"),
    }
}

/// How likely `target` is found in `room` (0 for unknown pairs).
pub(crate) fn room_affinity(target: &str, room: &str) -> Real {
    table(ROOM_AFFINITY, target).iter().find(|(r, _)| *r == room).map_or(0.0, |(_, w)| *w)
}

/// The RAM-like tag of a category: RAM's word where it differs (sofa → couch, `tv_monitor` →
/// television, toilet → toilet bowl, plant → houseplant, …), else the name with spaces.
pub(crate) fn ram_tag(category: &str) -> String {
    RAM_NAMES
        .iter()
        .find(|(c, _)| *c == category)
        .map_or_else(|| category.replace('_', " "), |(_, tag)| (*tag).to_owned())
}

/// The category a tag or target name stands for: the inverse of [`ram_tag`] plus synonyms,
/// else the lower-cased name with underscores for spaces ("couch" → sofa, "television" →
/// `tv_monitor`, "bed" → bed).
pub(crate) fn category_for_name(name: &str) -> String {
    let name = name.trim().to_lowercase();
    if let Some((category, _)) = RAM_NAMES.iter().find(|(_, tag)| *tag == name) {
        return (*category).to_owned();
    }
    if let Some((_, category)) = SYNONYMS.iter().find(|(s, _)| *s == name) {
        return (*category).to_owned();
    }
    name.replace(' ', "_")
}

/// A category as words for descriptions and rationales (`tv_monitor` → "tv monitor").
pub(crate) fn words(category: &str) -> String {
    category.replace('_', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ram_names_round_trip_and_synonyms_resolve() {
        for goal in ["chair", "bed", "plant", "toilet", "tv_monitor", "sofa", "chest_of_drawers"] {
            assert_eq!(category_for_name(&ram_tag(goal)), goal);
        }
        assert_eq!(ram_tag("sofa"), "couch");
        assert_eq!(ram_tag("tv_monitor"), "television");
        assert_eq!(ram_tag("toilet"), "toilet bowl");
        assert_eq!(ram_tag("nightstand"), "nightstand");
        assert_eq!(category_for_name(" Sofa "), "sofa");
        assert_eq!(category_for_name("TV"), "tv_monitor");
        assert_eq!(category_for_name("potted plant"), "plant");
    }

    #[test]
    fn look_alikes_and_priors() {
        assert!(lookalike_weight("bed", "sofa") > 0.5);
        assert_eq!(lookalike_weight("bed", "bed"), 0.0);
        assert!(lookalike_weight("tv_monitor", "picture") > 0.5);
        assert!(cooccurrence_weight("bed", "nightstand") > cooccurrence_weight("bed", "rug"));
        assert_eq!(cooccurrence_weight("unknown", "door"), DOOR_WEIGHT);
        assert_eq!(cooccurrence_weight("bed", "stove"), 0.0);
    }

    #[test]
    fn mentions_match_whole_words_and_ram_names() {
        assert!(mentions("Angle 90: bed, nightstand (bedroom); open floor to 2.0 m.", "bed"));
        assert!(!mentions("Angle 90: nightstand (bedroom); open floor to 2.0 m.", "bed"));
        assert!(mentions("Angle 30: tv monitor, sofa (living room)", "tv_monitor"));
        assert!(mentions("a couch by the window", "sofa"));
        assert!(!mentions("Angle 30: monitor", "tv_monitor"));
        assert_eq!(mistaken_for("sofa").collect::<Vec<_>>(), [("chair", 0.6), ("bed", 1.0)]);
        assert_eq!(mistaken_for("nightstand").count(), 0);
    }

    #[test]
    fn rooms_are_inferred_from_what_is_visible() {
        let room = infer_room;
        assert_eq!(room(&["bed", "nightstand"]), Some("bedroom"));
        assert_eq!(room(&["toilet", "door"]), Some("bathroom"));
        assert_eq!(room(&["door"]), Some("hallway"));
        assert_eq!(room(&["lamp"]), None);
        assert_eq!(room_affinity("bed", "bedroom"), 1.0);
        assert_eq!(room_affinity("bed", "kitchen"), 0.0);
    }
}
