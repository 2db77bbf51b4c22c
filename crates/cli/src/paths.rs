//! Ids that become file names: every episode or scene id written under a run directory (maps,
//! recordings) goes through [`file_name_for_id`], so that no id can name a path outside it.

use rememnav_geometry::fnv1a;

/// The longest file stem made from an id (characters), before the hash suffix.
const MAX_STEM_CHARS: usize = 96;

/// A file name for `id` with `extension` (without its dot), safe to join to a directory: only
/// ASCII letters, digits, `_`, `-` and `.` (never leading), at most [`MAX_STEM_CHARS`] of the
/// id. An id that is already such a name is kept as it is (`builtin-03-e0012` →
/// `builtin-03-e0012.png`); any other (`../x`, `a/b`, `C:\x`, an empty or very long id, non-ASCII)
/// has its other characters replaced by `_` and a hash of the whole id appended
/// (`../x` → `_._x-<16 hex>.png`), so that distinct ids keep distinct files.
pub(crate) fn file_name_for_id(id: &str, extension: &str) -> String {
    let mut stem: String = id
        .chars()
        .take(MAX_STEM_CHARS)
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '_' })
        .collect();
    if stem.starts_with('.') {
        stem.replace_range(..1, "_");
    }
    if stem.is_empty() || stem != id {
        return format!("{stem}-{:016x}.{extension}", fnv1a(id.as_bytes()));
    }
    format!("{stem}.{extension}")
}

#[cfg(test)]
mod tests {
    use super::file_name_for_id;
    use proptest::prelude::*;

    #[test]
    fn plain_ids_are_kept_and_others_are_made_safe() {
        assert_eq!(file_name_for_id("builtin-03-e0012", "png"), "builtin-03-e0012.png");
        assert_eq!(file_name_for_id("ep_1.v2", "mcap"), "ep_1.v2.mcap");
        for id in ["../x", "a/b", "/etc/passwd", "C:\\x", "", ".", "..", ".hidden", "é", "a\0b"] {
            let name = file_name_for_id(id, "png");
            assert!(!name.contains(['/', '\\', '\0']) && !name.starts_with('.'), "{id:?} → {name}");
            assert!(
                name.to_ascii_lowercase().ends_with(".png") && name.len() > 4 + 16,
                "{id:?} → {name}"
            );
        }
        assert_ne!(file_name_for_id("a/b", "png"), file_name_for_id("a_b", "png"));
        assert_ne!(file_name_for_id("a/b", "png"), file_name_for_id("a\\b", "png"));
        let long = "x".repeat(10_000);
        assert!(file_name_for_id(&long, "mcap").len() < 128);
    }

    proptest! {
        #[test]
        fn every_id_gives_one_plain_file_name(id in any::<String>()) {
            let name = file_name_for_id(&id, "mcap");
            let path = std::path::Path::new(&name);
            prop_assert_eq!(path.components().count(), 1);
            prop_assert!(matches!(path.components().next(), Some(std::path::Component::Normal(_))));
            prop_assert!(name.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b)));
            prop_assert!(!name.starts_with('.'));
            prop_assert!(name.len() <= 96 + 17 + 5);
        }
    }
}
