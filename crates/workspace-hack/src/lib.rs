//! No code: this crate's dependencies ask for the features the `wgpu` build turns on in crates
//! both builds share, so that the two builds share them (see its Cargo.toml).
