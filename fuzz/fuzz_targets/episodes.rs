//! libFuzzer target: [`seek_fuzz::episodes`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| seek_fuzz::episodes(data));
