//! libFuzzer entry point of the `smo` target (`cargo +nightly fuzz run --features libfuzzer smo`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("smo").unwrap(), data);
});
