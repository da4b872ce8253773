//! libFuzzer entry point of the `vdo` target (`cargo +nightly fuzz run --features libfuzzer vdo`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("vdo").unwrap(), data);
});
