#![no_main]
//! cargo-fuzz entry for the stable target `eval_config` (crates/fuzz).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let target = rememnav_fuzz::find("eval_config").expect("target eval_config exists");
    if let Err(message) = (target.run)(data) {
        panic!("eval_config: {message}");
    }
});
