//! The schema of the one channel of our own, `/decision`: the step record as JSON with the JSON
//! Schema `schemas/Decision.json`. Every other channel carries a Foxglove message, whose
//! (protobuf) schema the SDK writes.

/// The schema name of the `/decision` channel.
pub const DECISION_SCHEMA_NAME: &str = "rememnav.Decision";

/// The JSON Schema of the `/decision` channel's messages.
pub const DECISION_SCHEMA: &str = include_str!("schemas/Decision.json");
