#![no_main]
//! cargo-fuzz entry for the stable target `ram_tags` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("ram_tags").expect("target ram_tags exists");
    if let Err(message) = (target.run)(data) {
        panic!("ram_tags: {message}");
    }
});
