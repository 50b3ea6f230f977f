//! Device selection: `--device` (else `BURN_DEVICE`, else the CPU backend), printed by the
//! binaries. Asking for a backend that was not compiled in names the feature to enable.

use burn::prelude::Device;

/// The devices a name can ask for.
pub const HELP: &str = "cpu (= flex), flex, ndarray";

/// Parses a device name.
pub fn parse(name: &str) -> Result<Device, String> {
    let name = name.trim().to_lowercase();
    let (kind, index) = match name.split_once(':') {
        Some((k, i)) => (k.to_string(), Some(i.parse::<usize>().map_err(|_| format!("device '{name}': '{i}' is not an index"))?)),
        None => (name.clone(), None),
    };
    match kind.as_str() {
        "cpu" | "flex" => flex(),
        "ndarray" => ndarray(),
        "wgpu" | "gpu" => wgpu(index.unwrap_or(0)),
        other => Err(format!("unknown device '{other}' (expected {HELP})")),
    }
}

#[cfg(feature = "flex")]
fn flex() -> Result<Device, String> {
    Ok(Device::flex())
}
#[cfg(not(feature = "flex"))]
fn flex() -> Result<Device, String> {
    Err("the flex CPU backend is not compiled in: build with `--features flex`".into())
}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
fn ndarray() -> Result<Device, String> {
    Ok(Device::ndarray())
}
#[cfg(not(feature = "ndarray"))]
fn ndarray() -> Result<Device, String> {
    Err("the ndarray backend is not compiled in: build with `--features ndarray`".into())
}

fn wgpu(_index: usize) -> Result<Device, String> {
    Err("the wgpu backend is not wired into fit-train yet (see issue 6); use cpu".into())
}

/// `--device` if given, else `BURN_DEVICE`, else `cpu`.
pub fn select(arg: Option<&str>) -> Result<(Device, String), String> {
    let name = arg.map(str::to_string).or_else(|| std::env::var("BURN_DEVICE").ok()).unwrap_or_else(|| "cpu".into());
    parse(&name).map(|d| (d, name))
}
