//! libFuzzer target: [`seek_fuzz::structured_configuration`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| seek_fuzz::structured_configuration(data));
