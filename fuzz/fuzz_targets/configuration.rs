//! libFuzzer target: [`seek_fuzz::configuration`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| seek_fuzz::configuration(data));
