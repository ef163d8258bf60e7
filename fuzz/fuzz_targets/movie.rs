//! libFuzzer target: [`seek_fuzz::movie`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| seek_fuzz::movie(data));
