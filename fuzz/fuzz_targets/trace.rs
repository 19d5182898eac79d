//! The fuzz target of `arson_decoders::trace` (what it feeds, and why, is said there).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| arson_decoders::trace(data));
