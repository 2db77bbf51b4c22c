#![no_main]
//! cargo-fuzz entry for the stable target `eval_results` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("eval_results").expect("target eval_results exists");
    if let Err(message) = (target.run)(data) {
        panic!("eval_results: {message}");
    }
});
