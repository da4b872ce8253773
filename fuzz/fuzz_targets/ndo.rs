//! libFuzzer entry point of the `ndo` target (`cargo +nightly fuzz run --features libfuzzer ndo`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("ndo").unwrap(), data);
});
