//! The fuzz target of `arson_decoders::config` (what it feeds, and why, is said there).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| arson_decoders::config(data));
