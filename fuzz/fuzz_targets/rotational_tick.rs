//! libFuzzer entry point of the `rotational_tick` target (`cargo +nightly fuzz run --features libfuzzer rotational_tick`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("rotational_tick").unwrap(), data);
});
