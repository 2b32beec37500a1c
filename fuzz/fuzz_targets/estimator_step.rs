#![no_main]
//! cargo fuzz target `estimator_step` (see crates/parakin/tests/fuzz_harness.rs).

#[path = "../../crates/parakin/tests/fuzz_harness.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_harness::estimator_step(data));
