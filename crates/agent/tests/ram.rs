//! `RamTagger` against an in-process RAM stand-in: request shape, concurrency, the two answer
//! forms, synonyms, retries and failures.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;

use std::time::{Duration, Instant};

use common::{Reply, StandIn, closed_port, decode_data_url, observation};
use rememnav_agent::{
    BackendError, HttpPolicy, QueryContext, RamConfig, RamTagger, TagRequest, Tagger,
};
use rememnav_geometry::ViewLabel;
use serde_json::json;

fn config(url: &str) -> RamConfig {
    RamConfig {
        url: url.to_owned(),
        http: HttpPolicy {
            request_timeout_secs: 2.0,
            max_retries: 2,
            initial_backoff_secs: 0.05,
            max_backoff_secs: 0.1,
            ..HttpPolicy::default()
        },
        ..RamConfig::default()
    }
}

fn ctx() -> QueryContext {
    QueryContext { episode_seed: 0, step: 0 }
}

#[tokio::test]
async fn six_views_are_tagged_concurrently_with_the_contracts_request() {
    let server = StandIn::start(|_| {
        Reply::After(
            Duration::from_millis(300),
            Box::new(Reply::Json(
                200,
                json!({"tags": ["couch", "lamp", "sofa"], "scores": {"couch": 0.9}}),
            )),
        )
    })
    .await;
    let tagger =
        RamTagger::new(RamConfig { threshold: Some(0.7), ..config(&server.url()) }).unwrap();
    let obs = observation();
    let begin = Instant::now();
    let tags = tagger.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap();
    let elapsed = begin.elapsed();
    assert!(elapsed < Duration::from_millis(900), "six 300 ms answers took {elapsed:?}");
    assert_eq!(tags.len(), 6);
    for (t, view) in tags.iter().zip(ViewLabel::ALL) {
        assert_eq!(t.view, view);
        assert_eq!(t.tags, ["couch", "lamp", "sofa"], "as RAM returned them");
        let usage = t.usage.unwrap();
        assert_eq!((usage.requests, usage.images, usage.image_pixels), (1, 1, 160 * 120));
    }
    let seen = server.seen();
    assert_eq!(seen.len(), 6);
    for s in &seen {
        assert_eq!(s.path, "/tag");
        assert_eq!(s.body["threshold"], 0.7);
        let (format, w, h) = decode_data_url(s.body["image"].as_str().unwrap());
        assert_eq!((format, w, h), (image::ImageFormat::Jpeg, 160, 120));
    }
}

#[tokio::test]
async fn rams_own_string_and_unmapped_tags() {
    let server =
        StandIn::start(|_| Reply::Json(200, json!("television | toilet bowl | Couch"))).await;
    let obs = observation();
    let mapped =
        RamTagger::new(RamConfig { map_to_categories: true, ..config(&server.url()) }).unwrap();
    let tags = mapped.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap();
    assert_eq!(tags[0].tags, ["tv screen", "toilet", "sofa"]);
    assert_eq!(tags[0].line(), "Angle 30: tv screen, toilet, sofa");
    let raw = RamTagger::new(RamConfig { max_tags_per_view: 2, ..config(&server.url()) }).unwrap();
    let tags = raw.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap();
    assert_eq!(tags[5].tags, ["television", "toilet bowl"]);
    assert!(server.seen()[0].body.get("threshold").is_none());
}

#[tokio::test]
async fn a_503_is_retried_and_counted() {
    let server = StandIn::start(|_| Reply::Json(200, json!({"tags": []}))).await;
    server.push(Reply::Raw(503, vec![], "warming up".into()));
    let tagger = RamTagger::new(config(&server.url())).unwrap();
    let obs = observation();
    let tags = tagger.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap();
    let total =
        rememnav_agent::QueryUsage::sum(tags.iter().filter_map(|t| t.usage.as_ref())).unwrap();
    assert_eq!((total.requests, total.retries, total.images), (7, 1, 7));
    assert!(tags.iter().all(|t| t.tags.is_empty()));
}

#[tokio::test]
async fn a_body_off_the_contract_is_a_permanent_error_naming_the_view_and_url() {
    let server = StandIn::start(|_| Reply::Json(200, json!({"labels": ["x"]}))).await;
    let tagger = RamTagger::new(config(&server.url())).unwrap();
    let obs = observation();
    let err = tagger.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap_err();
    assert!(!err.is_transient());
    let text = err.to_string();
    assert!(
        text.starts_with(
            "tag request failed: view 30: the answer does not follow the RAM contract"
        ),
        "{text}"
    );
    assert!(text.ends_with(&format!("POST {}/tag", server.url())), "{text}");
    assert_eq!(err.usage().unwrap().requests, 6);
}

#[tokio::test]
async fn connection_refused_and_timeouts_are_transient() {
    let obs = observation();
    let tagger = RamTagger::new(config(&format!("http://127.0.0.1:{}", closed_port()))).unwrap();
    let err = tagger.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap_err();
    assert!(matches!(err, BackendError::Transport { transient: true, .. }), "{err}");
    assert!(err.to_string().contains("cannot connect"), "{err}");
    assert_eq!(err.usage().unwrap().requests, 18, "six views, three attempts each");

    let server = StandIn::start(|_| Reply::Hang).await;
    let mut c = config(&server.url());
    c.http.request_timeout_secs = 0.2;
    c.http.max_retries = 0;
    let err = RamTagger::new(c)
        .unwrap()
        .tag(&TagRequest { context: ctx(), observation: &obs })
        .await
        .unwrap_err();
    assert!(err.is_transient() && err.to_string().contains("no answer within"), "{err}");
}

#[tokio::test]
async fn the_tag_url_keeps_a_path_prefix_and_query_and_ignores_a_trailing_slash() {
    let server = StandIn::start(|_| Reply::Json(200, json!({"tags": ["lamp"]}))).await;
    let obs = observation();
    for (url, path, query) in [
        (format!("{}/", server.url()), "/tag", None),
        (format!("{}/ram/?token=t1", server.url()), "/ram/tag", Some("token=t1")),
        (format!("{}/ram#frag", server.url()), "/ram/tag", None),
    ] {
        let tagger = RamTagger::new(config(&url)).unwrap();
        tagger.tag(&TagRequest { context: ctx(), observation: &obs }).await.unwrap();
        let seen = server.seen();
        let last = seen.last().unwrap();
        assert_eq!((last.path.as_str(), last.query.as_deref()), (path, query), "{url}");
        let shown = format!("{tagger:?} {}", serde_json::to_string(&tagger.info()).unwrap());
        assert!(!shown.contains("token=t1"), "{shown}");
    }
}
