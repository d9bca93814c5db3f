//! Running the vectorised loops with the widest vector instructions the CPU has.
//!
//! The build targets the x86-64 baseline (SSE2, four `f32` lanes), so that the binary runs on
//! every x86-64 CPU. [`wide`] runs a closure compiled a second time with AVX2 (eight lanes)
//! where the CPU has it, chosen at run time: on the 2-core benchmark machine that makes an
//! XPBD step at N = 128 about a fifth faster on one thread. Results do not change: Rust never
//! contracts a multiply and an add into a fused one, and vector square roots and divisions
//! are correctly rounded at every width, so both versions compute the same bits.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set to run every loop as built, for comparisons ([`set_wide`]).
static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Lets [`wide`] use the wider instructions (the default) or not, process-wide: for
/// measuring what they bring and checking that they change no result.
pub fn set_wide(enabled: bool) {
    BASELINE_ONLY.store(!enabled, Ordering::Relaxed);
}

/// Calls `f`, compiled with AVX2 and FMA where the CPU supports them (detected once; the
/// check is a load and a bit test), else as built. Everything `f` calls that should use the
/// wide instructions must be inlined into it (`#[inline(always)]`); functions it calls out of
/// line run as built.
#[inline(always)]
pub fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2() {
            // SAFETY: the CPU has the features `with_avx2` is compiled for.
            return unsafe { with_avx2(f) };
        }
    }
    f()
}

/// `f()` compiled with AVX2 and FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// True when [`wide`] runs with AVX2: the CPU has it and [`set_wide`] did not turn it off.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn has_avx2() -> bool {
    !BASELINE_ONLY.load(Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// The instructions [`wide`] runs with now, for reports: "AVX2", "SSE2", or "baseline" off
/// x86-64.
pub fn describe() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2() { "AVX2" } else { "SSE2" }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "baseline"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_and_baseline_loops_give_the_same_bits() {
        let x: Vec<f32> = (0..1000).map(|i| (i as f32 * 0.731).sin() * 3.0).collect();
        let kernel = |x: &[f32]| -> Vec<f32> { x.iter().map(|&v| (v * v + 1.0).sqrt() / (v * 0.5 + 2.0) - v * 0.25).collect() };
        let wide_result = wide(|| kernel(&x));
        let baseline = kernel(&x);
        assert!(wide_result.iter().zip(&baseline).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn describe_names_the_instructions_wide_runs_with() {
        let cpu = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        set_wide(false);
        assert_eq!(describe(), "SSE2");
        set_wide(true);
        assert_eq!(describe(), if cpu { "AVX2" } else { "SSE2" });
    }
}
