//! libFuzzer entry point of the `allocation` target (`cargo +nightly fuzz run --features libfuzzer allocation`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("allocation").unwrap(), data);
});
