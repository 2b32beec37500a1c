#![no_main]
//! cargo fuzz target `path_file` (see crates/parakin/tests/fuzz_harness.rs).

#[path = "../../crates/parakin/tests/fuzz_harness.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_harness::path_file(data));
