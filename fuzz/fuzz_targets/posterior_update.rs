//! libFuzzer target: [`seek_fuzz::posterior_update`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| seek_fuzz::posterior_update(data));
