//! The firmware: the scripted sequence of [`vd_cortex_m7`] on a Cortex-M7 (QEMU `mps2-an500`),
//! every tick's output on semihosting stdout, each tick's cost in instructions measured with
//! SysTick under QEMU's `-icount`, then a summary and the controller's size; exits through
//! semihosting (status 0, or 1 on any failure).
//!
//! Cost method: with `-icount shift=ICOUNT_SHIFT` QEMU advances its virtual clock by exactly
//! `2^ICOUNT_SHIFT` ns per executed guest instruction (an I/O access ends its translation block, so
//! a SysTick read sees every instruction before it), and SysTick counts the 25 MHz system clock of
//! the AN500 model on that virtual clock. So `instructions = round(ticks · 10⁹ / (25 MHz ·
//! 2^ICOUNT_SHIFT))`, exact while one tick of the clock is shorter than one instruction (25.6
//! clock ticks per instruction here) and the interval is shorter than the 24-bit counter's wrap
//! (655 360 instructions). The read pair's own instructions (measured on an empty closure) are
//! subtracted, and the method is checked at start-up on blocks of exactly 1000 and 5000 `nop`s,
//! which must measure 1000 and 5000: run QEMU with another shift or clock and the firmware fails.
//!
//! Run: `qemu-system-arm -machine mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none
//! -semihosting-config enable=on,target=native -icount shift=10,align=off,sleep=off -kernel ELF`
//! (scripts/check_firmware.py does it).
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod firmware {
    use core::fmt::{self, Write};
    use core::panic::PanicInfo;

    use cortex_m::peripheral::SYST;
    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m_rt::entry;
    use cortex_m_semihosting::{debug, hio};
    use vd_core::CascadeController;
    use vd_cortex_m7::{Meter, Summary, run};

    /// QEMU's `-icount shift` (ns per instruction = 2^shift); must match the command line.
    const ICOUNT_SHIFT: u32 = 10;
    /// SysTick's processor clock on the AN500 model (Hz).
    const SYSCLK_HZ: u64 = 25_000_000;
    /// The 24-bit SysTick counter mask.
    const SYST_MASK: u32 = 0x00FF_FFFF;

    /// Semihosting stdout, line-buffered (one host call per line).
    struct Out {
        stream: hio::HostStream,
        buf: [u8; 256],
        len: usize,
    }

    impl Out {
        fn flush(&mut self) -> fmt::Result {
            let line = self.buf.get(..self.len).ok_or(fmt::Error)?;
            self.stream.write_all(line).map_err(|()| fmt::Error)?;
            self.len = 0;
            Ok(())
        }
    }

    impl Write for Out {
        fn write_str(&mut self, s: &str) -> fmt::Result {
            for &b in s.as_bytes() {
                if self.len == self.buf.len() {
                    self.flush()?;
                }
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = b;
                    self.len += 1;
                }
                if b == b'\n' {
                    self.flush()?;
                }
            }
            Ok(())
        }
    }

    /// Instruction counts from SysTick under `-icount`.
    struct Instructions {
        /// Instructions of an empty measurement (the two SysTick reads and the bookkeeping).
        overhead: u32,
    }

    impl Instructions {
        #[inline(always)]
        fn raw<R>(f: impl FnOnce() -> R) -> (R, u32) {
            let start = SYST::get_current();
            let r = f();
            let end = SYST::get_current();
            // SysTick counts down and wraps at 2^24
            let ticks = u64::from(start.wrapping_sub(end) & SYST_MASK);
            let per = SYSCLK_HZ << ICOUNT_SHIFT; // clock ticks per instruction × 10⁹
            let instructions = (ticks * 1_000_000_000 + per / 2) / per;
            (r, u32::try_from(instructions).unwrap_or(u32::MAX))
        }
    }

    impl Meter for Instructions {
        #[inline(always)]
        fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32) {
            let (r, n) = Self::raw(f);
            (r, n.saturating_sub(self.overhead))
        }
    }

    /// `N` `nop` instructions in a row.
    #[inline(always)]
    fn nops<const N: usize>() {
        // SAFETY: `nop` has no effect on memory, registers or flags.
        unsafe {
            core::arch::asm!(
                ".rept {n}",
                "nop",
                ".endr",
                n = const N,
                options(nomem, nostack, preserves_flags)
            )
        }
    }

    fn firmware(out: &mut Out) -> Result<(), &'static str> {
        let mut p = cortex_m::Peripherals::take().ok_or("peripherals taken twice")?;
        p.SYST.set_clock_source(SystClkSource::Core);
        p.SYST.set_reload(SYST_MASK);
        p.SYST.clear_current();
        p.SYST.enable_counter();

        let ((), overhead) = Instructions::raw(|| ());
        let mut meter = Instructions { overhead };
        let ((), n1000) = meter.measure(nops::<1000>);
        let ((), n5000) = meter.measure(nops::<5000>);
        writeln!(
            out,
            "calibration: read overhead {overhead}, 1000 nops {n1000}, 5000 nops {n5000}"
        )
        .map_err(|_| "output")?;
        if n1000 != 1000 || n5000 != 5000 {
            return Err(
                "instruction-count calibration failed (QEMU not run with -icount shift=10?)",
            );
        }

        let summary: Summary = run(out, &mut meter).map_err(|_| "the scripted run failed")?;
        let (r, t) = (summary.rotational, summary.translational);
        let lines = [("rotational", r), ("translational", t)];
        for (name, c) in lines {
            writeln!(
                out,
                "cortex-m7: {name}_tick_f32 steady median {} (min {}, max {}) worst {} at k = {} rejected {}",
                c.steady_median, c.steady_min, c.steady_max, c.worst, c.worst_k, c.rejected
            )
            .map_err(|_| "output")?;
        }
        writeln!(
            out,
            "cortex-m7: aggressive-phase rotational ticks saturated {}",
            summary.saturated
        )
        .map_err(|_| "output")?;
        writeln!(
            out,
            "cortex-m7: size_of CascadeController<f32> {}",
            core::mem::size_of::<CascadeController<f32>>()
        )
        .map_err(|_| "output")?;
        Ok(())
    }

    #[entry]
    fn main() -> ! {
        let Ok(stream) = hio::hstdout() else {
            debug::exit(debug::EXIT_FAILURE);
            loop {
                cortex_m::asm::wfi();
            }
        };
        let mut out = Out {
            stream,
            buf: [0; 256],
            len: 0,
        };
        let status = match firmware(&mut out) {
            Ok(()) => debug::EXIT_SUCCESS,
            Err(e) => {
                let _ = writeln!(out, "error: {e}");
                debug::EXIT_FAILURE
            }
        };
        let _ = out.flush();
        debug::exit(status);
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[panic_handler]
    fn panic(info: &PanicInfo) -> ! {
        if let Ok(mut stream) = hio::hstdout() {
            let _ = writeln!(stream, "panic: {info}");
        }
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!("vd-cortex-m7 is a firmware: build it with --target thumbv7em-none-eabihf");
    std::process::exit(2);
}
