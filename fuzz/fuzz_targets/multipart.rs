#![no_main]
//! cargo-fuzz entry for the stable target `multipart` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("multipart").expect("target multipart exists");
    if let Err(message) = (target.run)(data) {
        panic!("multipart: {message}");
    }
});
