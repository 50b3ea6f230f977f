//! Device selection: `--device` (else `BURN_DEVICE`, else the CPU backend), printed by the
//! binaries. A comma-separated list (`cpu:0,cpu:1`, `wgpu:0,wgpu:1`, `cuda:0,cuda:1`) asks for
//! data-parallel training. Asking for a backend that was not compiled in is an error naming
//! the Cargo feature to enable.

use burn::prelude::Device;

/// The device names understood.
pub const HELP: &str = "cpu[:N] (= flex), flex, ndarray, wgpu[:N], vulkan[:N], metal[:N], cuda[:N]";

/// A device name that cannot be used, with what was asked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DeviceError {
    /// `kind:N` whose `N` is not a number.
    #[error("device '{name}': '{index}' is not an index")]
    BadIndex {
        /// The name as given (lower-cased).
        name: String,
        /// What followed the colon.
        index: String,
    },
    /// A kind no backend answers to.
    #[error("unknown device '{name}' (expected {HELP})")]
    Unknown {
        /// The kind as given.
        name: String,
    },
    /// A list without a name in it.
    #[error("no device in '{names}' (expected {HELP})")]
    Empty {
        /// The list as given.
        names: String,
    },
    /// Several devices where a command runs on one.
    #[error("'{names}' names {count} devices; this command runs on one")]
    Several {
        /// The list as given.
        names: String,
        /// How many it names.
        count: usize,
    },
    /// A backend this binary was built without.
    #[error("the {backend} backend is not compiled in: build with `--features {feature}`")]
    NotCompiled {
        /// The backend's name.
        backend: &'static str,
        /// The Cargo feature that compiles it in.
        feature: &'static str,
    },
}

/// A backend kind as named on the command line; the one place that knows the names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// `cpu` or `flex`.
    Flex,
    /// `ndarray`.
    Ndarray,
    /// `wgpu` or `gpu`.
    Wgpu,
    /// `vulkan`.
    Vulkan,
    /// `metal`.
    Metal,
    /// `cuda`.
    Cuda,
}

impl Kind {
    /// Splits `name` (`kind[:index]`, any case) into its kind and index.
    fn split(name: &str) -> Result<(Kind, Option<usize>), DeviceError> {
        let name = name.trim().to_lowercase();
        let (kind, index) = match name.split_once(':') {
            Some((k, i)) => (
                k,
                Some(i.parse::<usize>().map_err(|_| DeviceError::BadIndex {
                    name: name.clone(),
                    index: i.to_string(),
                })?),
            ),
            None => (name.as_str(), None),
        };
        let kind = match kind {
            "cpu" | "flex" => Kind::Flex,
            "ndarray" => Kind::Ndarray,
            "wgpu" | "gpu" => Kind::Wgpu,
            "vulkan" => Kind::Vulkan,
            "metal" => Kind::Metal,
            "cuda" => Kind::Cuda,
            other => {
                return Err(DeviceError::Unknown {
                    name: other.to_string(),
                });
            }
        };
        Ok((kind, index))
    }

    /// Whether the backend runs on the host's cores (and shares rayon's pool).
    fn is_cpu(self) -> bool {
        matches!(self, Kind::Flex | Kind::Ndarray)
    }
}

/// Parses one device name.
pub fn parse(name: &str) -> Result<Device, DeviceError> {
    match Kind::split(name)? {
        // The CPU backends have one device; `cpu:N` names the N-th worker of a data-parallel
        // run on it.
        (Kind::Flex, _) => flex(),
        (Kind::Ndarray, _) => ndarray(),
        (Kind::Wgpu, index) => gpu::wgpu(index),
        (Kind::Vulkan, index) => gpu::vulkan(index),
        (Kind::Metal, index) => gpu::metal(index),
        (Kind::Cuda, index) => cuda(index.unwrap_or(0)),
    }
}

/// Parses a comma-separated list of devices.
pub fn parse_list(names: &str) -> Result<Vec<Device>, DeviceError> {
    let devices = names
        .split(',')
        .filter(|n| !n.trim().is_empty())
        .map(parse)
        .collect::<Result<Vec<_>, _>>()?;
    if devices.is_empty() {
        return Err(DeviceError::Empty {
            names: names.to_string(),
        });
    }
    Ok(devices)
}

/// `--device` if given, else `BURN_DEVICE`, else `cpu`; with the name used.
pub fn select(arg: Option<&str>) -> Result<(Device, String), DeviceError> {
    let (devices, name) = select_list(arg)?;
    if devices.len() > 1 {
        return Err(DeviceError::Several {
            names: name,
            count: devices.len(),
        });
    }
    Ok((
        devices
            .into_iter()
            .next()
            .expect("parse_list returns at least one"),
        name,
    ))
}

/// Like [`select`], for a list of devices.
pub fn select_list(arg: Option<&str>) -> Result<(Vec<Device>, String), DeviceError> {
    let name = arg
        .map(str::to_string)
        .or_else(|| std::env::var("BURN_DEVICE").ok())
        .unwrap_or_else(|| "cpu".into());
    parse_list(&name).map(|d| (d, name))
}

/// The size of rayon's pool for a data-parallel run of several CPU workers in one process
/// (`names` as given to [`parse_list`]), or `None` when the default pool (one thread a core)
/// is kept: a single device, or any device that is not a CPU backend.
///
/// Each worker runs its element-wise ops on its own thread and shares the pool for GEMM and
/// the k-d trees; with the pool at one thread a core the pool's idle workers spin against the
/// busy ones. The cores divided among the workers (at least one) took the chair preset's epoch
/// from 25.8–26.9 s to 23.7–24.2 s on two workers and two cores, with the same numbers
/// (docs/performance.md).
pub fn cpu_pool_threads(names: &str, cores: usize) -> Option<usize> {
    let kinds: Vec<Kind> = names
        .split(',')
        .filter(|n| !n.trim().is_empty())
        .map(|n| Kind::split(n).map(|(kind, _)| kind))
        .collect::<Result<_, _>>()
        .ok()?;
    (kinds.len() > 1 && kinds.iter().all(|k| k.is_cpu())).then(|| (cores / kinds.len()).max(1))
}

#[cfg(feature = "flex")]
fn flex() -> Result<Device, DeviceError> {
    Ok(Device::flex())
}
#[cfg(not(feature = "flex"))]
fn flex() -> Result<Device, DeviceError> {
    Err(DeviceError::NotCompiled {
        backend: "flex CPU",
        feature: "flex",
    })
}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
fn ndarray() -> Result<Device, DeviceError> {
    Ok(Device::ndarray())
}
#[cfg(not(feature = "ndarray"))]
fn ndarray() -> Result<Device, DeviceError> {
    Err(DeviceError::NotCompiled {
        backend: "ndarray",
        feature: "ndarray",
    })
}

#[cfg(feature = "cuda")]
fn cuda(index: usize) -> Result<Device, DeviceError> {
    Ok(Device::cuda(index))
}
#[cfg(not(feature = "cuda"))]
fn cuda(_index: usize) -> Result<Device, DeviceError> {
    Err(DeviceError::NotCompiled {
        backend: "CUDA",
        feature: "cuda",
    })
}

mod gpu {
    //! The wgpu family. Without an index the backend picks its default adapter (on machines
    //! without a GPU, Mesa's software Vulkan driver); `:N` asks for the N-th discrete GPU.
    #[allow(unused_imports)]
    use super::DeviceError;
    #[allow(unused_imports)]
    use burn::prelude::Device;
    #[cfg(any(feature = "wgpu", feature = "vulkan", feature = "metal"))]
    use burn::tensor::DeviceKind;

    #[cfg(any(feature = "wgpu", feature = "vulkan", feature = "metal"))]
    fn kind(index: Option<usize>) -> DeviceKind {
        index
            .map(DeviceKind::DiscreteGpu)
            .unwrap_or(DeviceKind::DefaultDevice)
    }

    macro_rules! family {
        ($name:ident, $feature:literal) => {
            #[cfg(feature = $feature)]
            pub fn $name(index: Option<usize>) -> Result<Device, DeviceError> {
                Ok(Device::$name(kind(index)))
            }
            #[cfg(not(feature = $feature))]
            pub fn $name(_index: Option<usize>) -> Result<Device, DeviceError> {
                Err(DeviceError::NotCompiled {
                    backend: $feature,
                    feature: $feature,
                })
            }
        };
    }

    family!(wgpu, "wgpu");
    family!(vulkan, "vulkan");
    family!(metal, "metal");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_names_every_kind_and_only_kinds() {
        // HELP is written by hand beside `Kind::split`: each name it gives must parse, and
        // together they must cover every kind.
        let mut kinds = Vec::new();
        for entry in HELP.split(", ") {
            let name = entry.split(['[', ' ']).next().unwrap();
            let (kind, _) = Kind::split(name).unwrap_or_else(|e| panic!("HELP's {name}: {e}"));
            kinds.push(kind);
        }
        for kind in [
            Kind::Flex,
            Kind::Ndarray,
            Kind::Wgpu,
            Kind::Vulkan,
            Kind::Metal,
            Kind::Cuda,
        ] {
            assert!(kinds.contains(&kind), "HELP does not name {kind:?}");
        }
    }

    #[test]
    fn lists_and_errors() {
        assert_eq!(parse_list("cpu:0, cpu:1").unwrap().len(), 2);
        assert_eq!(
            parse("tpu").unwrap_err(),
            DeviceError::Unknown { name: "tpu".into() }
        );
        assert!(
            parse("tpu")
                .unwrap_err()
                .to_string()
                .contains("unknown device 'tpu'")
        );
        assert!(
            parse("cpu:x")
                .unwrap_err()
                .to_string()
                .contains("not an index")
        );
        assert!(matches!(parse_list(" , "), Err(DeviceError::Empty { .. })));
        assert_eq!(cpu_pool_threads("cpu:0,cpu:1", 2), Some(1));
        assert_eq!(cpu_pool_threads("CPU:0, cpu:1", 8), Some(4));
        assert_eq!(cpu_pool_threads("cpu:0,cpu:1,cpu:2", 2), Some(1));
        assert_eq!(cpu_pool_threads("cpu", 2), None);
        assert_eq!(cpu_pool_threads("cpu:0,", 2), None);
        assert_eq!(cpu_pool_threads("cuda:0,cuda:1", 2), None);
        assert_eq!(cpu_pool_threads("cpu:0,wgpu:0", 2), None);
        assert_eq!(cpu_pool_threads("flex:0,ndarray", 2), Some(1));
        assert_eq!(cpu_pool_threads("tpu:0,tpu:1", 2), None);
        #[cfg(not(feature = "wgpu"))]
        assert!(
            parse("wgpu:0")
                .unwrap_err()
                .to_string()
                .contains("--features wgpu")
        );
        #[cfg(not(feature = "cuda"))]
        assert_eq!(
            parse("cuda:1").unwrap_err(),
            DeviceError::NotCompiled {
                backend: "CUDA",
                feature: "cuda"
            }
        );
    }
}
