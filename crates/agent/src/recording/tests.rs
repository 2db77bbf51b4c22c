#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;

use serde_json::{Value, json};

use super::recorder::partial_path_of;
use super::{EpisodeRecorder, RecordingMeta, RecordingOptions};
use crate::backend::BackendInfo;

fn meta() -> RecordingMeta {
    RecordingMeta {
        episode_id: "ep".to_owned(),
        scene_id: "scene".to_owned(),
        target: "chair".to_owned(),
        reasoner: BackendInfo {
            kind: "oracle".to_owned(),
            model: "m".to_owned(),
            settings: json!({}),
        },
        tagger: None,
        config: json!({ "k": 1 }),
    }
}

#[test]
fn defaults_are_no_depth_no_mask_and_quality_85() {
    let expected = RecordingOptions {
        depth: false,
        navigability: false,
        floor_tolerance_m: crate::SamplingConfig::default().floor_tolerance_m,
        jpeg_quality: 85,
    };
    assert_eq!(RecordingOptions::default(), expected);
}

#[test]
fn partial_path_appends_a_suffix() {
    assert_eq!(partial_path_of(Path::new("/a/b.mcap")), Path::new("/a/b.mcap.partial"));
}

#[test]
fn decision_schema_requires_exactly_the_step_record_fields() {
    let schema: Value = serde_json::from_str(super::DECISION_SCHEMA).unwrap();
    assert_eq!(schema["title"], super::DECISION_SCHEMA_NAME);
    let mut required: Vec<&str> =
        schema["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let mut properties: Vec<&str> =
        schema["properties"].as_object().unwrap().keys().map(String::as_str).collect();
    required.sort_unstable();
    properties.sort_unstable();
    assert_eq!(required, properties);
}

#[test]
fn an_empty_recording_finishes_and_a_dropped_one_vanishes() {
    let dir = std::env::temp_dir().join(format!("rememnav-recording-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("empty.mcap");
    let stats = EpisodeRecorder::create(&path, &meta(), RecordingOptions::default())
        .unwrap()
        .finish(json!({ "success": true }))
        .unwrap();
    assert!(stats.messages_by_topic.is_empty());
    assert_eq!(stats.bytes, std::fs::metadata(&path).unwrap().len());
    assert!(!partial_path_of(&path).exists());

    let dropped = dir.join("dropped.mcap");
    drop(EpisodeRecorder::create(&dropped, &meta(), RecordingOptions::default()).unwrap());
    assert!(!dropped.exists());
    assert!(!partial_path_of(&dropped).exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn create_in_a_missing_directory_names_the_path() {
    let err = EpisodeRecorder::create(
        Path::new("/nonexistent-dir/x.mcap"),
        &meta(),
        RecordingOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("/nonexistent-dir/x.mcap.partial"), "{err}");
}
