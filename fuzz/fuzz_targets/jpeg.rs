#![no_main]
//! cargo-fuzz entry for the stable target `jpeg` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("jpeg").expect("target jpeg exists");
    if let Err(message) = (target.run)(data) {
        panic!("jpeg: {message}");
    }
});
