#![no_main]
//! cargo-fuzz entry for the stable target `base_url` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("base_url").expect("target base_url exists");
    if let Err(message) = (target.run)(data) {
        panic!("base_url: {message}");
    }
});
