#![no_main]
//! cargo-fuzz entry for the stable target `episodes` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("episodes").expect("target episodes exists");
    if let Err(message) = (target.run)(data) {
        panic!("episodes: {message}");
    }
});
