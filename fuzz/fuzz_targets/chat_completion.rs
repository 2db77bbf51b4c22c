#![no_main]
//! cargo-fuzz entry for the stable target `chat_completion` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("chat_completion").expect("target chat_completion exists");
    if let Err(message) = (target.run)(data) {
        panic!("chat_completion: {message}");
    }
});
