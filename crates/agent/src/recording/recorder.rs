//! [`EpisodeRecorder`]: one MCAP file per episode.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::messages::{
    CompressedImage, FrameTransforms, Log, RawImage, SceneUpdate, log::Level,
};
use foxglove::{Channel, Context, Encode, McapWriterHandle, RawChannel};
use rememnav_geometry::{Action, Camera, Observation, Point3, RgbImage, ViewLabel};
use serde::Serialize;
use serde_json::Value;

use super::error::RecordingError;
use super::messages::{self, Entity, NS_PER_S, Rgba};
use super::schemas;
use crate::backend::BackendInfo;
use crate::record::{Fallback, StepRecord};
use crate::sampling::draw_candidates;

/// What a recording holds besides the always-recorded topics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordingOptions {
    /// Record each view's depth as `foxglove.RawImage` `16UC1` (millimetres) on
    /// `/views/<α>/depth`: 0.6 MB per view at 640×480 before compression.
    pub depth: bool,
    /// Record the navigability mask of the final view as `foxglove.RawImage` `mono8` on
    /// `/action/navigability`: the step's own when it computed one, else computed here with
    /// `floor_tolerance_m`.
    pub navigability: bool,
    /// The agent's `sampling.floor_tolerance_m`, for the masks the step did not compute.
    pub floor_tolerance_m: f64,
    /// JPEG quality (1..=100) of every recorded image.
    pub jpeg_quality: u8,
}

impl Default for RecordingOptions {
    /// No depth, no mask, JPEG quality 85.
    fn default() -> Self {
        Self {
            depth: false,
            navigability: false,
            floor_tolerance_m: crate::SamplingConfig::default().floor_tolerance_m,
            jpeg_quality: 85,
        }
    }
}

/// What the `episode` metadata record says about the episode and the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingMeta {
    /// The episode's id.
    pub episode_id: String,
    /// The scene's id.
    pub scene_id: String,
    /// The target category.
    pub target: String,
    /// The reasoner backend.
    pub reasoner: BackendInfo,
    /// The tagger backend, when semantic grounding runs.
    pub tagger: Option<BackendInfo>,
    /// The resolved run configuration (never secrets).
    pub config: Value,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecordingStats {
    /// Messages written per topic.
    pub messages_by_topic: BTreeMap<String, u64>,
    /// Size of the file (bytes).
    pub bytes: u64,
}

type McapHandle = McapWriterHandle<BufWriter<File>>;

/// The channels of a recording (on its own context: one file per episode) or of the live view.
pub(crate) struct Channels {
    views: Vec<Channel<CompressedImage>>,
    depth: Vec<Channel<RawImage>>,
    panorama: Channel<CompressedImage>,
    annotated: Channel<CompressedImage>,
    navigability: Option<Channel<RawImage>>,
    approach: Channel<CompressedImage>,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    decision: Arc<RawChannel>,
    log: Channel<Log>,
}

/// Writes one episode to an MCAP file, step by step.
///
/// The data goes to `<path>.partial`; [`EpisodeRecorder::finish`] writes the summary and renames
/// it to `<path>`. A recorder dropped without `finish` (an error, a panic) deletes the partial
/// file, so no half-written file is ever found under the final name.
pub struct EpisodeRecorder {
    writer: Option<McapHandle>,
    /// Kept alive as long as the writer: dropping it disconnects the channels.
    _context: Arc<Context>,
    path: PathBuf,
    partial_path: PathBuf,
    publisher: Publisher,
}

/// Turns one episode's steps into Foxglove messages on a set of channels: the recording's,
/// or the live view's. It knows nothing of where the messages go.
pub(crate) struct Publisher {
    channels: Arc<Channels>,
    options: RecordingOptions,
    /// What errors name: the recording's file, or the live view.
    label: PathBuf,
    counts: BTreeMap<String, u64>,
    last_step: Option<u32>,
    trajectory: Vec<Point3>,
    memory: Vec<MemoryMarker>,
}

impl std::fmt::Debug for EpisodeRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeRecorder")
            .field("path", &self.path)
            .field("open", &self.writer.is_some())
            .field("options", &self.publisher.options)
            .field("counts", &self.publisher.counts)
            .field("last_step", &self.publisher.last_step)
            .finish_non_exhaustive()
    }
}

/// A memory node as the recording reconstructs it from the step records (Eq. 3: the pose at
/// the start of each non-stop step with the navigate description).
#[derive(Debug, Clone)]
struct MemoryMarker {
    step: u32,
    position: Point3,
    description: String,
}

const GREY: Rgba = Rgba(0.8, 0.8, 0.8, 1.0);
const BLUE: Rgba = Rgba(0.2, 0.5, 1.0, 0.9);
const RED: Rgba = Rgba(1.0, 0.15, 0.1, 0.9);
const ORANGE: Rgba = Rgba(1.0, 0.6, 0.0, 0.8);
const GREEN: Rgba = Rgba(0.1, 0.9, 0.2, 0.9);
const WHITE: Rgba = Rgba(1.0, 1.0, 1.0, 1.0);

/// Longest memory description shown as a 3D label (the full text is in the entity metadata).
const LABEL_CHARS: usize = 48;

fn view_frame(view: ViewLabel) -> String {
    format!("camera_{}", view.degrees())
}

pub(super) fn partial_path_of(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

impl EpisodeRecorder {
    /// Creates `<path>.partial`, declares every channel and writes the `episode` metadata.
    ///
    /// # Errors
    /// [`RecordingError::Io`] when the file cannot be created; [`RecordingError::Sdk`] or
    /// [`RecordingError::Json`] when the header records cannot be written.
    pub fn create(
        path: &Path,
        meta: &RecordingMeta,
        options: RecordingOptions,
    ) -> Result<Self, RecordingError> {
        let partial_path = partial_path_of(path);
        let file = File::create(&partial_path);
        let io = |source| RecordingError::Io { path: partial_path.clone(), source };
        let file = file.map_err(io)?;
        let context = Context::new();
        let channels = Channels::new(&context, options).map_err(|e| RecordingError::Sdk {
            path: partial_path.clone(),
            message: e.to_string(),
        })?;
        // Deterministic: one compression thread (the SDK names itself as the library).
        let write_options = foxglove::McapWriteOptions::new()
            .compression(Some(foxglove::McapCompression::Zstd))
            .compression_threads(0)
            .profile("");
        let writer =
            context.mcap_writer_with_options(write_options).create(BufWriter::new(file)).map_err(
                |e| RecordingError::Sdk { path: partial_path.clone(), message: e.to_string() },
            )?;
        let recorder = Self {
            writer: Some(writer),
            _context: context,
            path: path.to_owned(),
            partial_path,
            publisher: Publisher::new(Arc::new(channels), options, path.to_owned()),
        };

        // Metadata first: written later, it would close a chunk holding only schemas and
        // channels (a chunk without messages).
        let mut metadata = BTreeMap::new();
        metadata.insert("episode_id".to_owned(), meta.episode_id.clone());
        metadata.insert("scene_id".to_owned(), meta.scene_id.clone());
        metadata.insert("target".to_owned(), meta.target.clone());
        metadata
            .insert("reasoner".to_owned(), recorder.to_json_string("reasoner", &meta.reasoner)?);
        metadata.insert("tagger".to_owned(), recorder.to_json_string("tagger", &meta.tagger)?);
        metadata.insert("config".to_owned(), recorder.to_json_string("config", &meta.config)?);
        metadata.insert("recording_depth".to_owned(), options.depth.to_string());
        metadata.insert("recording_navigability".to_owned(), options.navigability.to_string());
        metadata.insert("recording_jpeg_quality".to_owned(), options.jpeg_quality.to_string());
        recorder.write_metadata("episode", metadata)?;
        Ok(recorder)
    }

    /// Records one decision step: `observation` is what the agent saw, `record` what it did
    /// (as [`crate::run_episode`]'s `on_step` gets them). Steps must come in order.
    ///
    /// # Errors
    /// [`RecordingError::StepOrder`] for a step before the last one; image, JSON and writer
    /// errors as their variants.
    pub fn record_step(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        self.publisher.publish(observation, record)
    }

    /// Writes the `outcome` metadata (each top-level key of an object as its own entry, strings
    /// unquoted, plus the whole value under `json`), the summary and the footer, and renames the
    /// file to its final name.
    ///
    /// # Errors
    /// Writer errors; [`RecordingError::Io`] when the rename fails.
    pub fn finish(mut self, outcome: Value) -> Result<RecordingStats, RecordingError> {
        let json = outcome.to_string();
        let mut metadata = BTreeMap::new();
        if let Value::Object(map) = outcome {
            for (key, value) in map {
                let text = match value {
                    Value::String(s) => s,
                    other => other.to_string(),
                };
                metadata.insert(key, text);
            }
        }
        metadata.insert("json".to_owned(), json);
        self.write_metadata("outcome", metadata)?;
        let Some(writer) = self.writer.take() else {
            unreachable!("the writer is only taken by finish, which consumes the recorder")
        };
        let buffered = writer.close().map_err(|e| RecordingError::Sdk {
            path: self.partial_path.clone(),
            message: e.to_string(),
        })?;
        let file = buffered.into_inner().map_err(|e| RecordingError::Io {
            path: self.partial_path.clone(),
            source: e.into_error(),
        })?;
        file.sync_all()
            .map_err(|source| RecordingError::Io { path: self.partial_path.clone(), source })?;
        drop(file);
        std::fs::rename(&self.partial_path, &self.path)
            .map_err(|source| RecordingError::Io { path: self.path.clone(), source })?;
        let bytes = std::fs::metadata(&self.path)
            .map_err(|source| RecordingError::Io { path: self.path.clone(), source })?
            .len();
        Ok(RecordingStats { messages_by_topic: std::mem::take(&mut self.publisher.counts), bytes })
    }

    fn to_json_string<T: Serialize>(
        &self,
        what: &str,
        value: &T,
    ) -> Result<String, RecordingError> {
        serde_json::to_string(value).map_err(|source| RecordingError::Json {
            what: what.to_owned(),
            path: self.path.clone(),
            source,
        })
    }

    fn write_metadata(
        &self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), RecordingError> {
        let Some(writer) = self.writer.as_ref() else {
            unreachable!("the writer is only taken by finish, which consumes the recorder")
        };
        writer.write_metadata(name, metadata).map_err(|e| RecordingError::Sdk {
            path: self.partial_path.clone(),
            message: e.to_string(),
        })
    }
}

impl Publisher {
    /// A publisher of one episode on `channels`; errors name `label`.
    pub(crate) fn new(channels: Arc<Channels>, options: RecordingOptions, label: PathBuf) -> Self {
        Self {
            channels,
            options,
            label,
            counts: BTreeMap::new(),
            last_step: None,
            trajectory: Vec::new(),
            memory: Vec::new(),
        }
    }

    /// Records one decision step: `observation` is what the agent saw, `record` what it did
    /// (as [`crate::run_episode`]'s `on_step` gets them). Steps must come in order.
    ///
    /// # Errors
    /// [`RecordingError::StepOrder`] for a step before the last one; image, JSON and writer
    /// errors as their variants.
    pub(crate) fn publish(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        self.publish_step(observation, record, true)
    }

    /// [`Publisher::publish`], with the step's images (views, depth, panorama, action images)
    /// only when `images`; transforms, scene, decision and log always.
    pub(crate) fn publish_step(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
        images: bool,
    ) -> Result<(), RecordingError> {
        if let Some(previous) = self.last_step
            && record.step < previous
        {
            return Err(RecordingError::StepOrder {
                step: record.step,
                previous,
                path: self.label.clone(),
            });
        }
        self.last_step = Some(record.step);
        if images {
            self.record_images(observation, record)?;
        }
        self.record_state(observation, record)
    }

    /// The views, depth, panorama and action images of a step.
    fn record_images(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        let sec = u64::from(record.step);
        let pose = &record.pose;

        // Camera views (and depth).
        // Nothing is encoded (or shaded) for a channel no sink listens to: a live view without
        // a client costs nothing.
        for (i, view_obs) in observation.views.iter().enumerate() {
            let view = view_obs.view;
            let frame = view_frame(view);
            if self.channels.views[i].has_sinks() {
                let jpeg = self.jpeg(view_obs.rgb.get(), &format!("view {}", view.degrees()))?;
                let msg = messages::compressed_image(sec, &frame, "jpeg", jpeg);
                log(&mut self.counts, &self.channels.views[i], sec, &msg);
            }
            if let Some(channel) = self.channels.depth.get(i).filter(|c| c.has_sinks()) {
                let d = &view_obs.depth;
                let msg = messages::depth_image(sec, &frame, d.width(), d.height(), d.as_slice());
                log(&mut self.counts, channel, sec, &msg);
            }
        }

        // Panorama as sent.
        if let Some(panorama) =
            record.images.panorama.as_ref().filter(|_| self.channels.panorama.has_sinks())
        {
            let jpeg = self.jpeg(panorama.get(), "panorama")?;
            let msg = messages::compressed_image(sec, "panorama", "jpeg", jpeg);
            log(&mut self.counts, &self.channels.panorama, sec, &msg);
        }

        // The final view with the arrows, the executed one highlighted.
        if let Some(view) = record.final_direction.filter(|_| {
            self.channels.annotated.has_sinks()
                || self.channels.navigability.as_ref().is_some_and(Channel::has_sinks)
        }) {
            let camera = Camera::for_view(observation.intrinsics, pose, &observation.mount, view);
            if self.channels.annotated.has_sinks() {
                let chosen = record
                    .candidates
                    .iter()
                    .find(|c| record.action == Action::Move(c.action))
                    .map(|c| c.number);
                let annotated = draw_candidates(
                    observation.view(view).rgb.get(),
                    &camera,
                    pose,
                    &record.candidates,
                    chosen,
                );
                let jpeg = self.jpeg(&annotated, "annotated")?;
                let msg = messages::compressed_image(sec, &view_frame(view), "jpeg", jpeg);
                log(&mut self.counts, &self.channels.annotated, sec, &msg);
            }
            if let Some(channel) = self.channels.navigability.as_ref().filter(|c| c.has_sinks()) {
                let computed;
                let mask = match &record.images.navigability {
                    Some(mask) => mask.as_ref(),
                    None => {
                        computed = crate::sampling::navigability_mask(
                            &observation.view(view).depth,
                            &camera,
                            pose.position.z,
                            self.options.floor_tolerance_m,
                        )
                        .map_err(|e| RecordingError::Sdk {
                            path: self.label.clone(),
                            message: format!(
                                "the navigability mask of view {}: {e}",
                                view.degrees()
                            ),
                        })?;
                        &computed
                    }
                };
                let (w, h) = (mask.width(), mask.height());
                let msg = messages::mask_image(sec, &view_frame(view), w, h, mask.as_slice());
                log(&mut self.counts, channel, sec, &msg);
            }
        }
        if let Some(approach) =
            record.approach.as_ref().filter(|_| self.channels.approach.has_sinks())
        {
            let camera =
                Camera::for_view(observation.intrinsics, pose, &observation.mount, approach.view);
            let image = draw_candidates(
                observation.view(approach.view).rgb.get(),
                &camera,
                pose,
                &approach.candidates,
                None,
            );
            let jpeg = self.jpeg(&image, "approach")?;
            let msg = messages::compressed_image(sec, &view_frame(approach.view), "jpeg", jpeg);
            log(&mut self.counts, &self.channels.approach, sec, &msg);
        }
        Ok(())
    }

    /// `/tf`, `/scene`, `/decision` and `/log` of a step.
    fn record_state(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        let sec = u64::from(record.step);
        let pose = &record.pose;

        // Transforms.
        let mut transforms =
            vec![messages::frame_transform(sec, "world", "base", &pose.world_from_body())];
        for view in ViewLabel::ALL {
            let base_from_camera = observation.mount.body_from_camera(view);
            transforms.push(messages::frame_transform(
                sec,
                "base",
                &view_frame(view),
                &base_from_camera,
            ));
        }
        log(&mut self.counts, &self.channels.tf, sec, &FrameTransforms { transforms });

        // Scene.
        self.trajectory.push(pose.position);
        if !record.stop_check && record.navigate.is_some() {
            let description = record
                .navigate
                .as_ref()
                .and_then(|q| q.answer.as_ref())
                .map(|a| a.description.clone())
                .unwrap_or_default();
            self.memory.push(MemoryMarker {
                step: record.step,
                position: pose.position,
                description,
            });
        }
        let scene = self.scene(sec, record);
        log(&mut self.counts, &self.channels.scene, sec, &scene);

        // Decision and log.
        let decision = serde_json::to_vec(record).map_err(|source| RecordingError::Json {
            what: "decision".to_owned(),
            path: self.label.clone(),
            source,
        })?;
        let at = foxglove::PartialMetadata { log_time: Some(sec * NS_PER_S) };
        self.channels.decision.log_with_meta(&decision, at);
        *self.counts.entry("/decision".to_owned()).or_insert(0) += 1;
        let line = summary_line(record);
        log(&mut self.counts, &self.channels.log, sec, &messages::log(sec, Level::Info, &line));
        for fallback in &record.fallbacks {
            let text = format!("step {}: fallback {}", record.step, fallback_text(fallback));
            let msg = messages::log(sec, Level::Warning, &text);
            log(&mut self.counts, &self.channels.log, sec, &msg);
        }
        Ok(())
    }

    fn jpeg(&self, rgb: &RgbImage, what: &str) -> Result<Vec<u8>, RecordingError> {
        let pixels = rgb.as_slice().as_flattened();
        let mut out = Vec::with_capacity(pixels.len() / 6 + 1024);
        // An `RgbImage` always holds `width × height` pixels, so the size is all that can fail.
        crate::jpeg::encode(
            &mut out,
            pixels,
            rgb.width(),
            rgb.height(),
            self.options.jpeg_quality,
            1,
        )
        .map_err(|_| RecordingError::ImageSize {
            what: what.to_owned(),
            path: self.label.clone(),
            width: rgb.width(),
            height: rgb.height(),
        })?;
        Ok(out)
    }

    /// The scene after this step: trajectory, memory nodes, this step's trigger hits and the
    /// goal buffer. Entities keep fixed ids and are all re-sent each step, so that any message
    /// alone shows the whole state (seeking in Foxglove shows the latest message).
    fn scene(&self, sec: u64, record: &StepRecord) -> SceneUpdate {
        let lift = |p: &Point3, dz: f64| Point3::new(p.x, p.y, p.z + dz);
        let mut entities = Vec::new();

        let mut trajectory = Entity::new(sec, "trajectory");
        let points: Vec<Point3> = self.trajectory.iter().map(|p| lift(p, 0.05)).collect();
        trajectory.line_strip(&points, 0.04, GREY);
        if let Some(last) = points.last() {
            trajectory.sphere(last, 0.25, WHITE);
        }
        entities.push(trajectory);

        let mut memory = Entity::new(sec, "memory");
        for node in &self.memory {
            let at = lift(&node.position, 0.3);
            memory.sphere(&at, 0.2, BLUE);
            let label: String = node.description.chars().take(LABEL_CHARS).collect();
            let ellipsis = if node.description.chars().count() > LABEL_CHARS { "…" } else { "" };
            memory.text(&lift(&at, 0.25), &format!("t={} {label}{ellipsis}", node.step), WHITE);
            memory.metadata(&format!("node_{}", node.step), &node.description);
        }
        entities.push(memory);

        let mut trigger = Entity::new(sec, "trigger");
        if let Some(t) = &record.trigger {
            trigger.metadata("view", &t.view.degrees().to_string());
            trigger.metadata("history_len", &t.history_len.to_string());
            for hit in &t.hits {
                if let Some(node) = self.memory.iter().find(|n| n.step == hit.step) {
                    trigger.sphere(&lift(&node.position, 0.3), 0.35, ORANGE);
                }
            }
            if let Some(retrieved) = &t.retrieved {
                let at = lift(&retrieved.position, 0.3);
                trigger.sphere(&at, 0.45, RED);
                trigger.line_strip(&[lift(&record.pose.position, 0.3), at], 0.03, RED);
                trigger.metadata("retrieved", &retrieved.description);
            }
        }
        entities.push(trigger);

        let mut goal = Entity::new(sec, "goal");
        for estimate in &record.goal_buffer.estimates {
            goal.cube(estimate, 0.15, ORANGE);
        }
        if let Some(mean) = &record.goal_buffer.mean {
            goal.cube(mean, 0.3, GREEN);
            goal.text(&lift(mean, 0.4), "goal mean", GREEN);
        }
        entities.push(goal);

        messages::scene_update(entities)
    }
}

impl Drop for EpisodeRecorder {
    /// An unfinished recording is deleted (the final name never appears).
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            // Closing flushes what was written; the file is removed either way.
            let _ = writer.close();
            // Nothing to report to: the recording is being abandoned anyway.
            let _ = std::fs::remove_file(&self.partial_path);
        }
    }
}

/// Logs `msg` on `channel` at step time `sec` and counts it.
fn log<T: Encode>(counts: &mut BTreeMap<String, u64>, channel: &Channel<T>, sec: u64, msg: &T) {
    channel.log_with_meta(msg, foxglove::PartialMetadata { log_time: Some(sec * NS_PER_S) });
    *counts.entry(channel.topic().to_owned()).or_insert(0) += 1;
}

impl Channels {
    /// Every channel of a recording with `options`, on `context`.
    pub(crate) fn new(
        context: &Arc<Context>,
        options: RecordingOptions,
    ) -> Result<Self, foxglove::FoxgloveError> {
        let typed = |topic: String| context.channel_builder(topic);
        let views = ViewLabel::ALL
            .iter()
            .map(|v| typed(format!("/views/{}/image", v.degrees())).build())
            .collect();
        let depth = if options.depth {
            ViewLabel::ALL
                .iter()
                .map(|v| typed(format!("/views/{}/depth", v.degrees())).build())
                .collect()
        } else {
            Vec::new()
        };
        let decision = context
            .channel_builder("/decision")
            .message_encoding("json")
            .schema(foxglove::Schema::new(
                schemas::DECISION_SCHEMA_NAME,
                "jsonschema",
                schemas::DECISION_SCHEMA.as_bytes().to_vec(),
            ))
            .build_raw()?;
        Ok(Self {
            views,
            depth,
            panorama: typed("/panorama".to_owned()).build(),
            annotated: typed("/action/annotated".to_owned()).build(),
            navigability: options
                .navigability
                .then(|| typed("/action/navigability".to_owned()).build()),
            approach: typed("/action/approach".to_owned()).build(),
            tf: typed("/tf".to_owned()).build(),
            scene: typed("/scene".to_owned()).build(),
            decision,
            log: typed("/log".to_owned()).build(),
        })
    }
}

/// The INFO line of a step.
fn summary_line(record: &StepRecord) -> String {
    use std::fmt::Write as _;
    let mut line = format!("step {} target {:?}:", record.step, record.target);
    if record.stop_check {
        line.push_str(" STOP (goal mean within d_stop)");
        return line;
    }
    if let Some(dir) = record.initial_direction {
        let _ = write!(line, " initial {}", dir.degrees());
    }
    if let Some(nav) = record.navigate.as_ref().and_then(|q| q.answer.as_ref()) {
        let _ = write!(line, " (target visible: {})", nav.target_visible);
    }
    if record.verification.is_some() {
        let _ = write!(line, " verified {}", record.verified_target);
    }
    if let Some(t) = &record.trigger {
        let _ = write!(line, " trigger {} hits of {}", t.hits.len(), t.history_len);
        if let Some(r) = &t.retrieved {
            let _ = write!(line, " (retrieved step {})", r.hit.step);
        }
    }
    if let Some(dir) = record.final_direction {
        let _ = write!(line, " final {}", dir.degrees());
    }
    if let Some(mode) = record.mode {
        let _ = write!(line, " {mode:?}");
    }
    match &record.action {
        Action::Stop => line.push_str(" STOP"),
        Action::Move(a) => {
            let chosen = record.candidates.iter().find(|c| c.action == *a).map(|c| c.number);
            match chosen {
                Some(n) => {
                    let _ = write!(line, " arrow {n} of {}", record.candidates.len());
                }
                None => line.push_str(" fallback move"),
            }
            let _ = write!(line, " r {:.2} m θ {:.0}°", a.r_m, a.theta_rad.to_degrees());
        }
    }
    let _ = write!(line, "; memory {}", record.memory_len);
    if let Some(d) = record.goal_buffer.planar_distance_m {
        let _ = write!(line, "; goal mean {d:.2} m away");
    }
    line
}

fn fallback_text(fallback: &Fallback) -> String {
    serde_json::to_string(fallback).unwrap_or_else(|_| format!("{fallback:?}"))
}
