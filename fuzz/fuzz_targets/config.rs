//! libFuzzer entry point of the `config` target (`cargo +nightly fuzz run --features libfuzzer config`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vd_fuzz::run_or_panic(vd_fuzz::Target::from_name("config").unwrap(), data);
});
