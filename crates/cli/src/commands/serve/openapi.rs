//! The service's `OpenAPI` document, generated from the wire types ([`super::api`]) and the
//! handlers' `#[utoipa::path]` attributes ([`super::routes`]), so that it cannot drift from the
//! code. `crates/cli/openapi.json` is a copy of it, for readers of the repository and clients'
//! code generators; a test fails when the copy differs (`rememnav serve --print-openapi >
//! crates/cli/openapi.json` refreshes it).
//!
//! The `schema_with` functions below describe the fields whose Rust type says less than the wire
//! does (a view label, a point, an instance category list).

use std::sync::LazyLock;

use rememnav_agent::ActionMode;
use rememnav_geometry::ViewLabel;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{
    AdditionalProperties, ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema, SchemaType, Type,
};
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi, PartialSchema, ToSchema};

use super::body::MAX_PART_NAME_BYTES;
use super::decode::Payload;

/// The document, pretty-printed with a final newline (what `/openapi.json` serves and
/// `--print-openapi` prints).
pub(super) static DOCUMENT: LazyLock<String> = LazyLock::new(|| {
    let mut text = ApiDoc::openapi()
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"the OpenAPI document: {e}\"}}"));
    text.push('\n');
    text
});

const DESCRIPTION: &str = "The ReMemNav agent over HTTP (`rememnav serve`). Each step, send \
the agent's pose and its six RGB-D views; get the next action. The service owns each episode's \
episodic memory, goal buffer and explored map, and the calls to the VLM and tagging servers. \
Every error is JSON, `{\"error\": {\"code\", \"message\", \"field\"?, \"kind\"?, \"query\"?}}`. \
With `--token-env VAR` every route needs `Authorization: Bearer <token>`. Generated from the \
service's code (`rememnav serve --print-openapi`).";

#[derive(OpenApi)]
#[openapi(
    info(
        title = "rememnav agent service",
        description = DESCRIPTION,
        license(name = "MIT OR Apache-2.0"),
    ),
    servers((url = "http://127.0.0.1:8765", description = "`rememnav serve`'s default address")),
    paths(
        super::routes::create,
        super::routes::show,
        super::routes::delete,
        super::routes::step,
        super::routes::healthz,
        super::routes::metrics,
        super::routes::openapi,
    ),
    components(schemas(StepMultipart)),
    modifiers(&Bearer),
    security(("bearer" = []), ()),
)]
struct ApiDoc;

/// The `bearer` security scheme the document's `security` names.
struct Bearer;

impl Modify for Bearer {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "Required on every route when the service runs with `--token-env VAR`.",
                    ))
                    .build(),
            ),
        );
    }
}

/// The `multipart/form-data` form of a step: the `StepRequest` JSON in the part named `request`,
/// whose `data` fields name the other parts (`{"part": "rgb_30"}`), which hold raw bytes (no
/// base64). The cheapest way to send numpy arrays: raw RGB8, float32 depth, uint32 ids.
pub(super) struct StepMultipart;

impl PartialSchema for StepMultipart {
    fn schema() -> RefOr<Schema> {
        ObjectBuilder::new()
            .description(Some(
                "The StepRequest JSON in the part named `request`; its `data` fields name the \
                 other parts (`{\"part\": \"rgb_30\"}`), which hold the raw bytes.",
            ))
            .property("request", utoipa::openapi::Ref::from_schema_name("StepRequest"))
            .required("request")
            .additional_properties(Some(ObjectBuilder::new().schema_type(Type::String).format(
                Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Binary,
                )),
            )))
            .into()
    }
}

impl ToSchema for StepMultipart {}

impl PartialSchema for Payload<'_> {
    fn schema() -> RefOr<Schema> {
        OneOfBuilder::new()
            .description(Some("Where a field's bytes are: in the JSON, or in a multipart part."))
            .item(ObjectBuilder::new().schema_type(Type::String).description(Some(
                "The bytes as standard base64 with padding (or a `data:<mime>;base64,` URL).",
            )))
            .item(
                ObjectBuilder::new()
                    .property(
                        "part",
                        ObjectBuilder::new()
                            .schema_type(Type::String)
                            .max_length(Some(MAX_PART_NAME_BYTES))
                            .description(Some(
                                "The name of a part of the multipart/form-data body holding \
                                 the raw bytes.",
                            )),
                    )
                    .required("part")
                    .additional_properties(Some(AdditionalProperties::FreeForm(false))),
            )
            .into()
    }
}

impl ToSchema for Payload<'_> {}

/// A view's angle in degrees, counter-clockwise from the heading: 30, 90, 150, 210, 270 or 330.
pub(super) struct ViewDegrees;

impl PartialSchema for ViewDegrees {
    fn schema() -> RefOr<Schema> {
        let degrees: Vec<u16> = ViewLabel::ALL.iter().map(|v| v.degrees()).collect();
        ObjectBuilder::new()
            .schema_type(Type::Integer)
            .enum_values(Some(degrees))
            .description(Some(
                "A view's angle in degrees, counter-clockwise from the heading: 30, 90, 150, \
                 210, 270 or 330.",
            ))
            .into()
    }
}

impl ToSchema for ViewDegrees {}

/// Whether the arrows explore or approach the verified target.
pub(super) struct ActionModeName;

impl PartialSchema for ActionModeName {
    fn schema() -> RefOr<Schema> {
        let names = [ActionMode::Explore, ActionMode::Approach]
            .map(|mode| serde_json::to_value(mode).unwrap_or(serde_json::Value::Null));
        ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(names))
            .description(Some(
                "`explore`: exploration arrows; `approach`: approach arrows towards the verified \
                 target.",
            ))
            .into()
    }
}

impl ToSchema for ActionModeName {}

/// A point [x, y, z] in metres, in the world frame (Z up).
pub(super) struct Point;

impl PartialSchema for Point {
    fn schema() -> RefOr<Schema> {
        ArrayBuilder::new()
            .items(ObjectBuilder::new().schema_type(Type::Number))
            .min_items(Some(3))
            .max_items(Some(3))
            .description(Some("A point [x, y, z] in metres, in the world frame (Z up)."))
            .into()
    }
}

impl ToSchema for Point {}

/// The camera's horizontal field of view (`schema_with` has no doc comment to read: the
/// description is here).
pub(super) fn hfov_rad() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Number, Type::Null]))
        .exclusive_minimum(Some(0.0))
        .exclusive_maximum(Some(std::f64::consts::PI))
        .description(Some("Horizontal field of view in radians, in (0, π)."))
}

/// The camera's pitch.
pub(super) fn tilt_rad() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Number, Type::Null]))
        .exclusive_minimum(Some(-std::f64::consts::FRAC_PI_2))
        .exclusive_maximum(Some(std::f64::consts::FRAC_PI_2))
        .description(Some(
            "Pitch of the optical axis in radians (negative looks down), in (−π/2, π/2).",
        ))
}

/// The constant `true` (the field's description).
pub(super) fn always_true() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::Boolean)
        .enum_values(Some([true]))
        .description(Some("Always `true`."))
}

/// The constant `false`.
pub(super) fn always_false() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::Boolean)
        .enum_values(Some([false]))
        .description(Some("Always `false`."))
}

/// The constant `"ok"`.
pub(super) fn ok() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(["ok"]))
        .description(Some("Always `ok`."))
}

/// The error's `kind`.
pub(super) fn error_kind() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(["backend_transient", "backend"]))
        .description(Some(
            "For backend_failed: 504 backend_transient (timeouts, 5xx or 429 after the retries: \
             try again later), 502 backend (the server refused or broke the contract).",
        ))
}

#[cfg(test)]
mod tests {
    use serde_json::Value;

    use super::DOCUMENT;
    use crate::commands::serve::api;

    fn document() -> Value {
        serde_json::from_str(&DOCUMENT).unwrap()
    }

    #[test]
    fn the_checked_in_document_is_the_generated_one() {
        let checked_in = include_str!("../../../openapi.json");
        if checked_in != DOCUMENT.as_str() {
            let line = checked_in
                .lines()
                .zip(DOCUMENT.lines())
                .position(|(a, b)| a != b)
                .unwrap_or_else(|| checked_in.lines().count().min(DOCUMENT.lines().count()));
            panic!(
                "crates/cli/openapi.json differs from the document the code generates (first at \
                 line {}: {:?} there, {:?} generated); refresh it with `cargo run -p rememnav -- \
                 serve --print-openapi > crates/cli/openapi.json` and review the diff",
                line + 1,
                checked_in.lines().nth(line).unwrap_or(""),
                DOCUMENT.lines().nth(line).unwrap_or(""),
            );
        }
    }

    /// Every `$ref` of the document resolves, and every component schema is used.
    #[test]
    fn every_reference_resolves_and_every_schema_is_used() {
        fn refs(value: &Value, out: &mut Vec<String>) {
            match value {
                Value::Object(map) => {
                    if let Some(Value::String(r)) = map.get("$ref") {
                        out.push(r.clone());
                    }
                    map.values().for_each(|v| refs(v, out));
                }
                Value::Array(items) => items.iter().for_each(|v| refs(v, out)),
                _ => {}
            }
        }
        let doc = document();
        let mut found = Vec::new();
        refs(&doc, &mut found);
        for r in &found {
            let pointer = r.strip_prefix('#').unwrap_or_else(|| panic!("{r}: not local"));
            assert!(doc.pointer(pointer).is_some(), "{r} does not resolve");
        }
        for name in doc["components"]["schemas"].as_object().unwrap().keys() {
            let r = format!("#/components/schemas/{name}");
            assert!(found.contains(&r), "component {name} is never referenced");
        }
        let mut ids: Vec<&str> = doc["paths"]
            .as_object()
            .unwrap()
            .values()
            .flat_map(|item| item.as_object().unwrap().values())
            .filter_map(|op| op["operationId"].as_str())
            .collect();
        let n = ids.len();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!((ids.len(), n), (7, 7), "operation ids: {ids:?}");
    }

    /// The limits the document states are the ones the code enforces.
    #[test]
    fn the_documents_limits_are_the_codes() {
        let doc = document();
        let schema = |name: &str| doc["components"]["schemas"][name].clone();
        let create = schema("CreateEpisode");
        let max = |v: &Value| v.as_u64().and_then(|v| usize::try_from(v).ok());
        assert_eq!(max(&create["properties"]["target"]["maxLength"]), Some(api::MAX_TARGET_BYTES));
        assert_eq!(max(&create["properties"]["name"]["maxLength"]), Some(api::MAX_NAME_BYTES));
        assert_eq!(
            max(&create["properties"]["instance_categories"]["maxItems"]),
            Some(api::MAX_INSTANCE_CATEGORIES)
        );
        let description = create["properties"]["instance_categories"]["description"].to_string();
        assert!(description.contains(&format!("at most {} bytes", api::MAX_CATEGORY_BYTES)));
        let camera = schema("CameraOverrides");
        assert_eq!(
            camera["properties"]["height_m"]["maximum"].as_f64(),
            Some(api::MAX_CAMERA_HEIGHT_M)
        );
        assert_eq!(
            camera["properties"]["hfov_rad"]["exclusiveMaximum"].as_f64(),
            Some(std::f64::consts::PI)
        );
        assert_eq!(
            camera["properties"]["tilt_rad"]["exclusiveMaximum"].as_f64(),
            Some(std::f64::consts::FRAC_PI_2)
        );
        let pose = schema("Pose");
        for field in ["x", "y", "z"] {
            assert_eq!(pose["properties"][field]["maximum"].as_f64(), Some(api::MAX_COORDINATE_M));
            assert_eq!(pose["properties"][field]["minimum"].as_f64(), Some(-api::MAX_COORDINATE_M));
        }
        assert_eq!(pose["properties"]["yaw_rad"]["maximum"].as_f64(), Some(api::MAX_YAW_RAD));
        let part = &schema("Payload")["oneOf"][1]["properties"]["part"]["maxLength"];
        assert_eq!(max(part), Some(super::MAX_PART_NAME_BYTES));
    }

    /// Every error code the service's code can answer is listed in the document.
    #[test]
    fn every_error_code_of_the_code_is_documented() {
        let doc = document();
        let listed =
            doc["components"]["schemas"]["ErrorDetail"]["properties"]["code"]["description"]
                .as_str()
                .unwrap()
                .to_owned();
        let sources = [
            include_str!("api.rs"),
            include_str!("body.rs"),
            include_str!("budget.rs"),
            include_str!("decode.rs"),
            include_str!("error.rs"),
            include_str!("routes.rs"),
            include_str!("state.rs"),
        ];
        let mut codes = Vec::new();
        for source in sources {
            // `StatusCode::NAME,` then the code as a string literal.
            for (i, _) in source.match_indices("StatusCode::") {
                let rest = &source[i + "StatusCode::".len()..];
                let Some(rest) = rest
                    .trim_start_matches(|c: char| c.is_ascii_uppercase() || c == '_')
                    .strip_prefix(',')
                else {
                    continue;
                };
                let Some(literal) = rest.trim_start().strip_prefix('"') else { continue };
                let code: String =
                    literal.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
                if literal[code.len()..].starts_with('"') && !code.is_empty() {
                    codes.push(code);
                }
            }
        }
        codes.sort();
        codes.dedup();
        assert!(codes.len() > 15, "the scan found too few codes: {codes:?}");
        for code in ["backend_transient", "backend"] {
            codes.retain(|c| c != code);
        }
        codes.push("backend_failed".into());
        for code in &codes {
            assert!(listed.contains(&format!("`{code}`")), "{code} is not in ErrorDetail.code");
        }
    }
}
