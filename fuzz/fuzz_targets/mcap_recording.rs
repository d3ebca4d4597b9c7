#![no_main]
// The harness body is filament_qc::fuzz::mcap_recording (shared with tests/fuzz_regressions.rs).
libfuzzer_sys::fuzz_target!(|data: &[u8]| filament_qc::fuzz::mcap_recording(data));
