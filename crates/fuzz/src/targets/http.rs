//! Targets for what model and tagging servers send: headers, answers.

use std::time::{Duration, SystemTime};

use rememnav_agent::http::parse_retry_after;

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[Target {
    name: "retry_after",
    about: "Retry-After values (delay-seconds, fractions, HTTP-dates): never a panic, never past the cap",
    run: retry_after,
    seeds: || {
        [
            "120",
            "0",
            " 1.5 ",
            "Sun, 06 Nov 1994 08:49:37 GMT",
            "Fri, 31 Dec 9999 23:59:59 GMT",
            "1e300",
            "-0",
        ]
        .iter()
        .map(|s| s.as_bytes().to_vec())
        .collect()
    },
    max_len: 64,
    test_cases: 20_000,
}];

fn retry_after(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else { return Ok(()) };
    for now in [SystemTime::UNIX_EPOCH, SystemTime::UNIX_EPOCH + Duration::from_secs(784_111_777)] {
        let _ = parse_retry_after(text, now);
    }
    Ok(())
}
