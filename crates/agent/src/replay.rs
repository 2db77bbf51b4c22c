//! Record and replay of model answers: every reasoner and tagger exchange of a run, written to
//! an append-only log, and backends that answer from that log with no server (feature `http`,
//! on by default).
//!
//! # The log
//! One JSON object per line ([`AnswerEntry`]), appended and flushed per exchange, so that a
//! crash loses at most the exchanges in flight (a cut last line is skipped when read). Each entry
//! names its **slot** — the episode seed, the decision step, the query kind and its ordinal
//! within the step (select-action can be asked twice: approach, then explore) — and holds the
//! request as the backend saw it ([`RequestDescription`]: every text field, the hash of the
//! prompt template, a hash of each image's pixels) and the outcome: the answer with its usage,
//! an unusable answer (the loop's fallback applies again on replay) or a transport error.
//!
//! # Replay
//! [`Replay`] (a [`Reasoner`] and a [`Tagger`]) looks the slot up and compares descriptions. The
//! same code and prompts give the same requests, hence the same answers, hence bit-for-bit the
//! same episodes (timings aside). A request that differs, or has no slot, is reported with what
//! differs (`field: recorded → now`) and, by [`MissingPolicy`], fails the query (a permanent
//! transport error that names it) or goes to a live backend.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rememnav_geometry::{LazyRgbImage, RgbImage, ViewLabel};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::backend::{
    BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest, NavigateAnswer,
    NavigateRequest, QueryContext, Reasoner, SelectActionAnswer, SelectActionRequest, TagRequest,
    Tagger, VerifyAnswer, VerifyRequest, ViewTags, WithUsage,
};
use crate::error::{BackendError, QueryKind};
use crate::openai::prompts::{bytes_hash, template_hashes};
use crate::usage::QueryUsage;

/// A request as the backend saw it: every text field, the prompt template's hash and the
/// images' hashes. Requests with equal descriptions get the same answer on replay.
pub type RequestDescription = serde_json::Map<String, Value>;

/// A hash of an image's size and pixels (16 hex digits).
fn image_hash(image: &RgbImage) -> String {
    let size = format!("{}x{}:", image.width(), image.height());
    bytes_hash(&[size.as_bytes(), image.as_slice().as_flattened()])
}

fn lazy_hash(image: &LazyRgbImage) -> Value {
    image_hash(image.get()).into()
}

fn tags_value(tags: Option<&[ViewTags]>) -> Value {
    tags.map_or(Value::Null, |t| t.iter().map(ViewTags::line).collect::<Vec<_>>().into())
}

fn prompt_hash(name: &str) -> Value {
    // The templates are rendered and hashed once per process, not once per query.
    static HASHES: std::sync::OnceLock<std::collections::BTreeMap<&'static str, String>> =
        std::sync::OnceLock::new();
    HASHES.get_or_init(template_hashes).get(name).cloned().map_or(Value::Null, Value::String)
}

fn describe_navigate(r: &NavigateRequest<'_>) -> RequestDescription {
    let template = if r.tags.is_some() { "navigate" } else { "navigate_without_tags" };
    let mut d = RequestDescription::new();
    d.insert("prompt".into(), prompt_hash(template));
    d.insert("target".into(), r.target.into());
    d.insert("tags".into(), tags_value(r.tags));
    d.insert("panorama".into(), lazy_hash(r.panorama));
    d
}

fn describe_correct(r: &CorrectRequest<'_>) -> RequestDescription {
    let mut d = describe_navigate(&r.navigate);
    let template = if r.context.is_some() { "correct_with_context" } else { "correct" };
    d.insert("prompt".into(), prompt_hash(template));
    d.insert("initial_direction".into(), r.initial_direction.degrees().into());
    d.insert("historical_description".into(), r.historical_description.into());
    if let Some(c) = &r.context {
        d.insert("initial_rationale".into(), c.initial_rationale.map(str::to_owned).into());
        d.insert("steps_ago".into(), c.steps_ago.into());
        d.insert("distance_m".into(), json!(c.distance_m));
    }
    d
}

fn describe_verify(r: &VerifyRequest<'_>) -> RequestDescription {
    let mut d = RequestDescription::new();
    d.insert("prompt".into(), prompt_hash("verify"));
    d.insert("target".into(), r.target.into());
    d.insert("view".into(), r.view.degrees().into());
    d.insert("image".into(), lazy_hash(r.image));
    d
}

fn describe_select(r: &SelectActionRequest<'_>) -> RequestDescription {
    let template = match r.mode {
        crate::backend::ActionMode::Explore => "select_explore",
        crate::backend::ActionMode::Approach => "select_approach",
    };
    let mut d = RequestDescription::new();
    d.insert("prompt".into(), prompt_hash(template));
    d.insert("target".into(), r.target.into());
    d.insert("view".into(), r.view.degrees().into());
    d.insert("mode".into(), json!(r.mode));
    d.insert("candidates".into(), json!(r.candidates));
    d.insert("annotated".into(), lazy_hash(r.annotated));
    d
}

fn describe_tag(r: &TagRequest<'_>) -> RequestDescription {
    let mut d = RequestDescription::new();
    for view in ViewLabel::ALL {
        d.insert(format!("view_{}", view.degrees()), lazy_hash(&r.observation.view(view).rgb));
    }
    d
}

/// The outcome of one exchange.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Outcome {
    /// A usable answer (the answer type's JSON) and what it cost.
    Answer {
        /// The answer (for tagging: `[{view, tags, usage}]`).
        answer: Value,
        /// Its usage.
        usage: Option<QueryUsage>,
    },
    /// An answer the loop could not use.
    Unusable {
        /// Why.
        reason: String,
        /// The raw text.
        raw: Option<String>,
        /// What it cost.
        usage: Option<QueryUsage>,
    },
    /// A transport failure after the retries, or a request the backend could not serve.
    Transport {
        /// Whether it was transient.
        transient: bool,
        /// The message.
        message: String,
        /// What it cost.
        usage: Option<QueryUsage>,
    },
}

/// One line of the answer log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnswerEntry {
    /// The episode seed of the query.
    pub episode_seed: u64,
    /// The decision step.
    pub step: u32,
    /// The query.
    pub kind: QueryKind,
    /// Its ordinal among the queries of this kind in the step (0 first).
    pub ordinal: u32,
    /// The request.
    pub request: RequestDescription,
    /// What came back.
    pub outcome: Outcome,
}

type Slot = (u64, u32, QueryKind, u32);

/// Per-step ordinals of each query kind, per episode.
#[derive(Default)]
struct Ordinals(Mutex<HashMap<(u64, u32, QueryKind), u32>>);

impl Ordinals {
    fn next(&self, context: QueryContext, kind: QueryKind) -> u32 {
        let mut map = self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        // A later step of an episode forgets its earlier steps (bounded memory).
        map.retain(|(seed, step, _), _| *seed != context.episode_seed || *step == context.step);
        let n = map.entry((context.episode_seed, context.step, kind)).or_insert(0);
        let ordinal = *n;
        *n += 1;
        ordinal
    }
}

/// The append-only answer log.
pub struct AnswerLog {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl AnswerLog {
    /// Opens (creates or appends to) the log at `path`.
    ///
    /// # Errors
    /// The I/O error.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
        Ok(Self { path: path.to_owned(), file: Mutex::new(file) })
    }

    /// The log's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn append(&self, entry: &AnswerEntry) {
        let Ok(mut line) = serde_json::to_string(entry) else { return };
        line.push('\n');
        let mut file = self.file.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Err(e) = file.write_all(line.as_bytes()).and_then(|()| file.flush()) {
            tracing::warn!("appending to the answer log {}: {e}", self.path.display());
        }
    }

    /// Reads every entry of the log at `path` (a cut last line is skipped).
    ///
    /// # Errors
    /// The I/O error, or a malformed line other than the last, naming the file and line.
    pub fn read(path: &Path) -> Result<Vec<AnswerEntry>, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("reading the answer log {}: {e}", path.display()))?;
        let lines: Vec<&str> = text.lines().collect();
        let mut out = Vec::with_capacity(lines.len());
        for (i, line) in lines.iter().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            match serde_json::from_str(line) {
                Ok(e) => out.push(e),
                Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {}
                Err(e) => return Err(format!("line {} of {}: {e}", i + 1, path.display())),
            }
        }
        Ok(out)
    }
}

fn error_outcome(error: &BackendError) -> Outcome {
    match error {
        BackendError::Unusable { reason, raw, usage, .. } => {
            Outcome::Unusable { reason: reason.clone(), raw: raw.clone(), usage: *usage }
        }
        BackendError::Transport { transient, message, usage, .. } => {
            Outcome::Transport { transient: *transient, message: message.clone(), usage: *usage }
        }
        BackendError::Unsupported { message, .. } => {
            Outcome::Transport { transient: false, message: message.clone(), usage: None }
        }
        // A refused request never reached the server; its replay is a transient failure.
        BackendError::Budget { message, usage, .. } => {
            Outcome::Transport { transient: true, message: message.clone(), usage: *usage }
        }
    }
}

fn answer_outcome<A: Serialize + WithUsage>(result: &BackendResult<A>) -> Outcome {
    match result {
        Ok(answer) => Outcome::Answer {
            answer: serde_json::to_value(answer).unwrap_or(Value::Null),
            usage: answer.usage(),
        },
        Err(e) => error_outcome(e),
    }
}

/// The tagging answer as logged: the tags of each view with their usage.
#[derive(Serialize, Deserialize)]
struct LoggedTags {
    view: ViewLabel,
    tags: Vec<String>,
    usage: Option<QueryUsage>,
}

fn tags_outcome(result: &BackendResult<Vec<ViewTags>>) -> Outcome {
    match result {
        Ok(views) => {
            let logged: Vec<LoggedTags> = views
                .iter()
                .map(|v| LoggedTags { view: v.view, tags: v.tags.clone(), usage: v.usage })
                .collect();
            Outcome::Answer {
                answer: serde_json::to_value(logged).unwrap_or(Value::Null),
                usage: None,
            }
        }
        Err(e) => error_outcome(e),
    }
}

/// A reasoner and tagger that pass every query on and log the exchange.
pub struct Recorder {
    reasoner: Option<Arc<dyn Reasoner>>,
    tagger: Option<Arc<dyn Tagger>>,
    log: Arc<AnswerLog>,
    ordinals: Ordinals,
}

impl Recorder {
    /// Records `reasoner`'s exchanges into `log`.
    pub fn reasoner(reasoner: Arc<dyn Reasoner>, log: Arc<AnswerLog>) -> Self {
        Self { reasoner: Some(reasoner), tagger: None, log, ordinals: Ordinals::default() }
    }

    /// Records `tagger`'s exchanges into `log`.
    pub fn tagger(tagger: Arc<dyn Tagger>, log: Arc<AnswerLog>) -> Self {
        Self { reasoner: None, tagger: Some(tagger), log, ordinals: Ordinals::default() }
    }

    fn log(
        &self,
        context: QueryContext,
        kind: QueryKind,
        request: RequestDescription,
        outcome: Outcome,
    ) {
        let ordinal = self.ordinals.next(context, kind);
        self.log.append(&AnswerEntry {
            episode_seed: context.episode_seed,
            step: context.step,
            kind,
            ordinal,
            request,
            outcome,
        });
    }

    fn inner_reasoner(&self, query: QueryKind) -> BackendResult<&Arc<dyn Reasoner>> {
        self.reasoner.as_ref().ok_or_else(|| BackendError::Unsupported {
            query,
            message: "this recorder wraps a tagger".into(),
        })
    }
}

impl Reasoner for Recorder {
    fn info(&self) -> BackendInfo {
        self.reasoner.as_ref().map_or_else(
            || BackendInfo { kind: "none".into(), model: String::new(), settings: Value::Null },
            |r| r.info(),
        )
    }

    fn navigate<'a>(
        &'a self,
        request: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        Box::pin(async move {
            let result = self.inner_reasoner(QueryKind::Navigate)?.navigate(request).await;
            let outcome = answer_outcome(&result);
            self.log(request.context, QueryKind::Navigate, describe_navigate(request), outcome);
            result
        })
    }

    fn correct<'a>(
        &'a self,
        request: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        Box::pin(async move {
            let result = self.inner_reasoner(QueryKind::Correct)?.correct(request).await;
            let outcome = answer_outcome(&result);
            let context = request.navigate.context;
            self.log(context, QueryKind::Correct, describe_correct(request), outcome);
            result
        })
    }

    fn verify<'a>(
        &'a self,
        request: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        Box::pin(async move {
            let result = self.inner_reasoner(QueryKind::Verify)?.verify(request).await;
            let outcome = answer_outcome(&result);
            self.log(request.context, QueryKind::Verify, describe_verify(request), outcome);
            result
        })
    }

    fn select_action<'a>(
        &'a self,
        request: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        Box::pin(async move {
            let result = self.inner_reasoner(QueryKind::SelectAction)?.select_action(request).await;
            let outcome = answer_outcome(&result);
            self.log(request.context, QueryKind::SelectAction, describe_select(request), outcome);
            result
        })
    }
}

impl Tagger for Recorder {
    fn info(&self) -> BackendInfo {
        self.tagger.as_ref().map_or_else(
            || BackendInfo { kind: "none".into(), model: String::new(), settings: Value::Null },
            |t| t.info(),
        )
    }

    fn tag<'a>(
        &'a self,
        request: &'a TagRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>> {
        Box::pin(async move {
            let tagger = self.tagger.as_ref().ok_or_else(|| BackendError::Unsupported {
                query: QueryKind::Tag,
                message: "this recorder wraps a reasoner".into(),
            })?;
            let result = tagger.tag(request).await;
            let outcome = tags_outcome(&result);
            self.log(request.context, QueryKind::Tag, describe_tag(request), outcome);
            result
        })
    }
}

/// What replay does with a request that is not in the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingPolicy {
    /// Fail the query with a permanent transport error naming what differs.
    Fail,
    /// Ask the live backend.
    Live,
}

/// Answers from a recorded log (see the [module docs](crate::replay)).
pub struct Replay {
    entries: HashMap<Slot, AnswerEntry>,
    info: BackendInfo,
    policy: MissingPolicy,
    live_reasoner: Option<Arc<dyn Reasoner>>,
    live_tagger: Option<Arc<dyn Tagger>>,
    ordinals: Ordinals,
    missing: Mutex<Vec<String>>,
}

impl Replay {
    /// Replays `entries` (the later of two entries of one slot wins: a resumed run re-ran the
    /// episode). `info` names the recorded backend; with [`MissingPolicy::Live`], missing
    /// requests go to `live_reasoner` / `live_tagger`.
    pub fn new(
        entries: Vec<AnswerEntry>,
        info: BackendInfo,
        policy: MissingPolicy,
        live_reasoner: Option<Arc<dyn Reasoner>>,
        live_tagger: Option<Arc<dyn Tagger>>,
    ) -> Self {
        let entries =
            entries.into_iter().map(|e| ((e.episode_seed, e.step, e.kind, e.ordinal), e)).collect();
        Self {
            entries,
            info,
            policy,
            live_reasoner,
            live_tagger,
            ordinals: Ordinals::default(),
            missing: Mutex::new(Vec::new()),
        }
    }

    /// The reports of the requests that were not in the recording so far.
    pub fn missing(&self) -> Vec<String> {
        self.missing.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone()
    }

    /// The recorded entry of this query, or the report of why there is none.
    fn lookup(
        &self,
        context: QueryContext,
        kind: QueryKind,
        request: &RequestDescription,
    ) -> Result<&AnswerEntry, String> {
        let ordinal = self.ordinals.next(context, kind);
        let slot = (context.episode_seed, context.step, kind, ordinal);
        let where_ = format!(
            "{kind} query {ordinal} of step {} of the episode with seed {}",
            context.step, context.episode_seed
        );
        let Some(entry) = self.entries.get(&slot) else {
            return Err(format!("{where_} is not recorded"));
        };
        if &entry.request == request {
            return Ok(entry);
        }
        let mut keys: Vec<&String> = entry.request.keys().chain(request.keys()).collect();
        keys.sort();
        keys.dedup();
        let differs: Vec<String> = keys
            .into_iter()
            .filter(|k| entry.request.get(*k) != request.get(*k))
            .map(|k| {
                let show = |v: Option<&Value>| {
                    let s = v.map_or_else(|| "(none)".to_owned(), Value::to_string);
                    if s.chars().count() > 80 {
                        format!("{}…", s.chars().take(80).collect::<String>())
                    } else {
                        s
                    }
                };
                format!("{k}: {} → {}", show(entry.request.get(k)), show(request.get(k)))
            })
            .collect();
        Err(format!("{where_} differs from the recording ({})", differs.join("; ")))
    }

    fn report(&self, query: QueryKind, report: String) -> BackendError {
        tracing::warn!("replay: {report}");
        let message = format!("not recorded: {report}");
        self.missing.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(report);
        BackendError::Transport { query, transient: false, message, retry_after: None, usage: None }
    }

    fn replayed<A: DeserializeOwned + WithUsage>(
        query: QueryKind,
        entry: &AnswerEntry,
    ) -> BackendResult<A> {
        match &entry.outcome {
            Outcome::Answer { answer, usage } => {
                let mut a: A = serde_json::from_value(answer.clone()).map_err(|e| {
                    BackendError::Transport {
                        query,
                        transient: false,
                        message: format!("the recorded answer does not parse: {e}"),
                        retry_after: None,
                        usage: None,
                    }
                })?;
                a.set_usage(*usage);
                Ok(a)
            }
            other => Err(Self::replayed_error(query, other)),
        }
    }

    fn replayed_error(query: QueryKind, outcome: &Outcome) -> BackendError {
        match outcome {
            Outcome::Unusable { reason, raw, usage } => BackendError::Unusable {
                query,
                reason: reason.clone(),
                raw: raw.clone(),
                usage: *usage,
            },
            Outcome::Transport { transient, message, usage } => BackendError::Transport {
                query,
                transient: *transient,
                message: message.clone(),
                retry_after: None,
                usage: *usage,
            },
            Outcome::Answer { .. } => BackendError::Transport {
                query,
                transient: false,
                message: "a recorded answer where an error was expected".into(),
                retry_after: None,
                usage: None,
            },
        }
    }

    fn live_reasoner(&self, query: QueryKind, report: String) -> BackendResult<&Arc<dyn Reasoner>> {
        match (&self.live_reasoner, self.policy) {
            (Some(live), MissingPolicy::Live) => {
                tracing::info!("replay: {report}; asking the live backend");
                Ok(live)
            }
            _ => Err(self.report(query, report)),
        }
    }
}

impl Reasoner for Replay {
    fn info(&self) -> BackendInfo {
        BackendInfo {
            kind: "replay".into(),
            model: self.info.model.clone(),
            settings: json!({ "recorded": self.info, "missing": self.policy }),
        }
    }

    fn navigate<'a>(
        &'a self,
        request: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        Box::pin(async move {
            let q = QueryKind::Navigate;
            match self.lookup(request.context, q, &describe_navigate(request)) {
                Ok(entry) => Self::replayed(q, entry),
                Err(report) => self.live_reasoner(q, report)?.navigate(request).await,
            }
        })
    }

    fn correct<'a>(
        &'a self,
        request: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        Box::pin(async move {
            let q = QueryKind::Correct;
            match self.lookup(request.navigate.context, q, &describe_correct(request)) {
                Ok(entry) => Self::replayed(q, entry),
                Err(report) => self.live_reasoner(q, report)?.correct(request).await,
            }
        })
    }

    fn verify<'a>(
        &'a self,
        request: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        Box::pin(async move {
            let q = QueryKind::Verify;
            match self.lookup(request.context, q, &describe_verify(request)) {
                Ok(entry) => Self::replayed(q, entry),
                Err(report) => self.live_reasoner(q, report)?.verify(request).await,
            }
        })
    }

    fn select_action<'a>(
        &'a self,
        request: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        Box::pin(async move {
            let q = QueryKind::SelectAction;
            match self.lookup(request.context, q, &describe_select(request)) {
                Ok(entry) => Self::replayed(q, entry),
                Err(report) => self.live_reasoner(q, report)?.select_action(request).await,
            }
        })
    }
}

impl Tagger for Replay {
    fn info(&self) -> BackendInfo {
        Reasoner::info(self)
    }

    fn tag<'a>(
        &'a self,
        request: &'a TagRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>> {
        Box::pin(async move {
            let q = QueryKind::Tag;
            let entry = match self.lookup(request.context, q, &describe_tag(request)) {
                Ok(entry) => entry,
                Err(report) => {
                    return match (&self.live_tagger, self.policy) {
                        (Some(live), MissingPolicy::Live) => live.tag(request).await,
                        _ => Err(self.report(q, report)),
                    };
                }
            };
            match &entry.outcome {
                Outcome::Answer { answer, .. } => {
                    let logged: Vec<LoggedTags> =
                        serde_json::from_value(answer.clone()).map_err(|e| {
                            BackendError::Transport {
                                query: q,
                                transient: false,
                                message: format!("the recorded tags do not parse: {e}"),
                                retry_after: None,
                                usage: None,
                            }
                        })?;
                    Ok(logged
                        .into_iter()
                        .map(|l| ViewTags { view: l.view, tags: l.tags, usage: l.usage })
                        .collect())
                }
                other => Err(Self::replayed_error(q, other)),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(step: u32, ordinal: u32) -> AnswerEntry {
        AnswerEntry {
            episode_seed: 7,
            step,
            kind: QueryKind::SelectAction,
            ordinal,
            request: RequestDescription::new(),
            outcome: Outcome::Unusable { reason: "r".into(), raw: None, usage: None },
        }
    }

    #[test]
    fn the_log_survives_a_cut_last_line_and_names_a_bad_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("answers.jsonl");
        let log = AnswerLog::open(&path).unwrap();
        log.append(&entry(0, 0));
        log.append(&entry(0, 1));
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"episode_seed\": 7, \"st");
        std::fs::write(&path, &text).unwrap();
        assert_eq!(AnswerLog::read(&path).unwrap(), vec![entry(0, 0), entry(0, 1)]);
        std::fs::write(&path, format!("garbage\n{text}")).unwrap();
        let err = AnswerLog::read(&path).unwrap_err();
        assert!(err.contains("line 1"), "{err}");
    }

    #[test]
    fn ordinals_count_per_step_and_kind() {
        let o = Ordinals::default();
        let c = |step| QueryContext { episode_seed: 1, step };
        assert_eq!(o.next(c(0), QueryKind::SelectAction), 0);
        assert_eq!(o.next(c(0), QueryKind::SelectAction), 1);
        assert_eq!(o.next(c(0), QueryKind::Navigate), 0);
        assert_eq!(o.next(c(1), QueryKind::SelectAction), 0);
        let other = QueryContext { episode_seed: 2, step: 0 };
        assert_eq!(o.next(other, QueryKind::SelectAction), 0);
    }
}
