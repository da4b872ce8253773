//! libFuzzer entry point of the `translational_tick` target (`cargo +nightly fuzz run --features libfuzzer translational_tick`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(
        vd_fuzz::Target::from_name("translational_tick").unwrap(),
        data,
    );
});
