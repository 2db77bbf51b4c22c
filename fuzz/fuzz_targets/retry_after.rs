#![no_main]
//! cargo-fuzz entry for the stable target `retry_after` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("retry_after").expect("target retry_after exists");
    if let Err(message) = (target.run)(data) {
        panic!("retry_after: {message}");
    }
});
