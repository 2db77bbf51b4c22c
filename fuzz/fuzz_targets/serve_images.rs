#![no_main]
//! cargo-fuzz entry for the stable target `serve_images` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("serve_images").expect("target serve_images exists");
    if let Err(message) = (target.run)(data) {
        panic!("serve_images: {message}");
    }
});
