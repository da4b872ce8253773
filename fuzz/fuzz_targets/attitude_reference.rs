//! libFuzzer entry point of the `attitude_reference` target (`cargo +nightly fuzz run --features libfuzzer attitude_reference`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(
        vd_fuzz::Target::from_name("attitude_reference").unwrap(),
        data,
    );
});
