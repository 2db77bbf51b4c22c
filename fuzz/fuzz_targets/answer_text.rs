#![no_main]
//! cargo-fuzz entry for the stable target `answer_text` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("answer_text").expect("target answer_text exists");
    if let Err(message) = (target.run)(data) {
        panic!("answer_text: {message}");
    }
});
