//! Empty: its build-dependencies (proc-macro2 with `span-locations`) are the point (see
//! Cargo.toml).

fn main() {}
