//! malloc settings for a process that allocates and frees tensor-sized buffers all the time.
//!
//! glibc's malloc serves every block above its mmap threshold (at most 32 MB, adapted at run
//! time) with a fresh `mmap` and unmaps it on free, and it trims the heap top back to the
//! kernel; each train step then faults every page of its activations in again. Measured with
//! `fit-train --bench-step` at the paper's sizes: about 1.4 s a step with the defaults, 1.1 s with
//! both thresholds raised to 1 GiB, for 150 MB more peak memory (docs/performance.md).
//! A different global allocator (mimalloc) was measured too and was slower than this.
//!
//! The thresholds govern the main arena only. Threads that allocate while another holds the
//! main arena's lock get arenas of their own, built from 64 MB `mmap`ed heaps that glibc
//! shrinks and grows again, and evaluation runs its batches on rayon's threads: its benchmark
//! spent 3.8–4.3 s of system time (page faults, page clearing) per 16–17 s of user time.
//! One arena for the whole process (`M_ARENA_MAX = 1`) brought that to 0.4 s, and
//! evaluation's throughput from 90–93 to 100–113 assemblies/s, with the train step unchanged
//! (A/B runs beside two trainings, docs/performance.md).

/// Raises malloc's mmap and trim thresholds to 1 GiB and keeps every thread on one arena
/// (glibc on Linux; elsewhere a no-op). Call once at the start of a binary, before the first
/// tensor is made and before other threads start. Returns whether the settings were taken.
pub fn tune_for_tensors() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const THRESHOLD: libc::c_int = 1 << 30;
        // SAFETY: mallopt only changes malloc's parameters; it is safe to call at any time.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, THRESHOLD) == 1
                && libc::mallopt(libc::M_ARENA_MAX, 1) == 1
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
    fn glibc_takes_the_settings() {
        assert!(super::tune_for_tensors());
    }
}
