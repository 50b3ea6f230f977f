//! End-to-end tests of the binaries and the training engine on procedural data, by theme:
//! training (`train`: fit-train, its configs, benchmarks and refusals), evaluation (`eval`:
//! fit-eval's tables, references and refusals), completing a user's assembly (`complete`:
//! fit-complete), determinism (`determinism`: resume, thread counts, several workers) and the
//! GPU path (`gpu`, with the `wgpu` feature: CPU ↔ wgpu parity). One test binary, so the
//! workspace links it once; the fixtures (procedural chairs prepared small, a tiny run trained
//! once and shared) are in `tests/util`.

#[allow(dead_code)]
#[path = "../util/mod.rs"]
mod util;

mod complete;
mod determinism;
mod eval;
#[cfg(feature = "wgpu")]
mod gpu;
mod train;
