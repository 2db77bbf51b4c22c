#![no_main]
//! cargo-fuzz entry for the stable target `rvox` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("rvox").expect("target rvox exists");
    if let Err(message) = (target.run)(data) {
        panic!("rvox: {message}");
    }
});
