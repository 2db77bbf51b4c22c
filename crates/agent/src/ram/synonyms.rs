//! RAM's vocabulary mapped to the dataset categories the agent looks for (RAM has "couch",
//! not "sofa"; "television", "monitor", "screen", not "tv"; "toilet bowl", not "toilet").

/// (RAM tag, category), lower case. Only tags that stand for a target category are listed;
/// every other tag passes through unchanged.
pub const RAM_SYNONYMS: &[(&str, &str)] = &[
    ("couch", "sofa"),
    ("sofa", "sofa"),
    ("loveseat", "sofa"),
    ("sofa bed", "sofa"),
    ("sectional", "sofa"),
    ("television", "tv_monitor"),
    ("tv", "tv_monitor"),
    ("monitor", "tv_monitor"),
    ("computer monitor", "tv_monitor"),
    ("screen", "tv_monitor"),
    ("computer screen", "tv_monitor"),
    ("flat screen", "tv_monitor"),
    ("toilet", "toilet"),
    ("toilet bowl", "toilet"),
    ("toilet seat", "toilet"),
    ("urinal", "toilet"),
    ("houseplant", "plant"),
    ("plant", "plant"),
    ("potted plant", "plant"),
    ("flower pot", "plant"),
    ("bed", "bed"),
    ("bunk bed", "bed"),
    ("chair", "chair"),
    ("armchair", "chair"),
    ("office chair", "chair"),
    ("dining chair", "chair"),
    ("swivel chair", "chair"),
    ("rocking chair", "chair"),
    ("dresser", "chest_of_drawers"),
    ("chest of drawers", "chest_of_drawers"),
    ("picture frame", "picture"),
    ("painting", "picture"),
    ("shelf", "shelving"),
    ("bookshelf", "shelving"),
    ("countertop", "counter"),
    ("clothing", "clothes"),
    ("bathtub", "bathtub"),
    ("bath", "bathtub"),
];

/// The category a RAM tag stands for, `None` when it stands for none (matched case-insensitively,
/// surrounding whitespace ignored).
pub fn category_for_tag(tag: &str) -> Option<&'static str> {
    let tag = tag.trim().to_lowercase();
    RAM_SYNONYMS.iter().find(|(t, _)| *t == tag).map(|(_, c)| *c)
}

/// The tags as the agent shows them: a tag that stands for a category becomes the category's
/// natural name ([`crate::openai::target_name`]: couch → "sofa", television → "tv screen"),
/// others are kept; duplicates after mapping are dropped, first occurrence kept.
pub fn map_tags(tags: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(tags.len());
    for tag in tags {
        let shown =
            category_for_tag(tag).map_or_else(|| tag.trim().to_owned(), crate::openai::target_name);
        if !shown.is_empty() && !out.contains(&shown) {
            out.push(shown);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ram_words_become_categories() {
        assert_eq!(category_for_tag("Couch"), Some("sofa"));
        assert_eq!(category_for_tag("television"), Some("tv_monitor"));
        assert_eq!(category_for_tag(" toilet bowl "), Some("toilet"));
        assert_eq!(category_for_tag("lamp"), None);
        let tags: Vec<String> =
            ["armchair", "couch", "lamp", "sofa", "television", "monitor"].map(String::from).into();
        assert_eq!(map_tags(&tags), ["chair", "sofa", "lamp", "tv screen"]);
    }
}
