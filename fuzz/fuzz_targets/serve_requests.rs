#![no_main]
//! cargo-fuzz entry for the stable target `serve_requests` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("serve_requests").expect("target serve_requests exists");
    if let Err(message) = (target.run)(data) {
        panic!("serve_requests: {message}");
    }
});
