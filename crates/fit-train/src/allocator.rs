//! malloc settings for a process that allocates and frees tensor-sized buffers all the time.
//!
//! glibc's malloc serves every block above its mmap threshold (at most 32 MB, adapted at run
//! time) with a fresh `mmap` and unmaps it on free, and it trims the heap top back to the
//! kernel; each train step then faults every page of its activations in again. Measured with
//! `fit-train --bench-step` at the paper's sizes: about 1.4 s a step with the defaults, 1.1 s with
//! both thresholds raised to 1 GiB, for 150 MB more peak memory (docs/performance.md).
//! A different global allocator (mimalloc) was measured too and was slower than this.

/// Raises malloc's mmap and trim thresholds to 1 GiB (glibc on Linux; elsewhere a no-op).
/// Call once at the start of a binary, before the first tensor is made. Returns whether the
/// settings were taken.
pub fn tune_for_tensors() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const THRESHOLD: libc::c_int = 1 << 30;
        // SAFETY: mallopt only changes malloc's parameters; it is safe to call at any time.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, THRESHOLD) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_thresholds() {
        assert!(super::tune_for_tensors());
    }
}
