#![no_main]
//! cargo fuzz target `robot_file` (see crates/parakin/tests/fuzz_harness.rs).

#[path = "../../crates/parakin/tests/fuzz_harness.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_harness::robot_file(data));
