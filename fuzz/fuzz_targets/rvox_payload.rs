#![no_main]
//! cargo-fuzz entry for the stable target `rvox_payload` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("rvox_payload").expect("target rvox_payload exists");
    if let Err(message) = (target.run)(data) {
        panic!("rvox_payload: {message}");
    }
});
