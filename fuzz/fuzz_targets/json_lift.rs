#![no_main]
//! cargo-fuzz entry for the stable target `json_lift` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("json_lift").expect("target json_lift exists");
    if let Err(message) = (target.run)(data) {
        panic!("json_lift: {message}");
    }
});
