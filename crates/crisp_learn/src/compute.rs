//! Where the learners' tensors live: [`Compute`], the one choice between burn's CPU backend
//! (flex, always built) and its GPU backends (wgpu, CUDA; each behind the cargo feature of the
//! same name).
//!
//! Only the training graph moves. The acting copy of a policy ([`crate::sac::Policy`], the
//! actor PIP, evaluation and the workbench act with) always stays on the CPU: it runs one row
//! at a time, where a GPU's launch and read-back costs more than the product.

use burn::tensor::Device;

/// A compute device for the learners: `device = "cpu" | "wgpu" | "cuda"` in a config file,
/// `--device` on the command line. The default, the CPU, is our choice: it is the only device
/// every build has, and on this project's 2-core machines the one measured
/// (`docs/results/sac_vs_pytorch.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Compute {
    /// burn's pure-Rust CPU backend (flex), with its vectorized tanh ([`crate::nn::tanh`]).
    #[default]
    Cpu,
    /// burn's wgpu backend (cubecl): Vulkan, Metal or DirectX, whichever adapter wgpu picks
    /// (`CUBECL_WGPU_DEFAULT_DEVICE` overrides). Needs the `wgpu` cargo feature.
    Wgpu,
    /// burn's CUDA backend (cubecl), the first CUDA device. Needs the `cuda` cargo feature.
    Cuda,
}

/// Why a [`Compute`] cannot be used here.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ComputeError {
    /// This build left the backend out.
    #[error("this build has no {0} backend: rebuild with `--features {0}` (crisp_learn's feature, forwarded by crisp, crisp_cli and the workbench)")]
    NotBuilt(Compute),
    /// The backend is built, but the machine offers no device for it.
    #[error("no {0} device on this machine: {1}")]
    NoDevice(Compute, String),
}

impl Compute {
    /// Every device, in the order `--help` lists them.
    pub const ALL: [Compute; 3] = [Compute::Cpu, Compute::Wgpu, Compute::Cuda];

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Compute::Cpu => "cpu",
            Compute::Wgpu => "wgpu",
            Compute::Cuda => "cuda",
        }
    }

    /// Whether this build has the backend (the CPU always; the others with their feature).
    pub fn is_built(self) -> bool {
        match self {
            Compute::Cpu => true,
            Compute::Wgpu => cfg!(feature = "wgpu"),
            Compute::Cuda => cfg!(feature = "cuda"),
        }
    }

    /// The plain (non-autodiff) device, once this build and this machine are found to have one.
    /// Opening a GPU backend lists its devices first, so a machine without one gets an error
    /// here, never a panic inside the first tensor operation.
    pub fn plain_device(self) -> Result<Device, ComputeError> {
        if !self.is_built() {
            return Err(ComputeError::NotBuilt(self));
        }
        match self {
            Compute::Cpu => Ok(Device::flex()),
            Compute::Wgpu => gpu::wgpu(),
            Compute::Cuda => gpu::cuda(),
        }
    }

    /// The training device: [`Compute::plain_device`] with autodiff.
    pub fn train_device(self) -> Result<Device, ComputeError> {
        self.plain_device().map(Device::autodiff)
    }

    /// The device the test suites train on: `CRISP_DEVICE` (cpu, wgpu or cuda) where it is set,
    /// else the first of CUDA and wgpu that this build has and this machine offers, else the
    /// CPU. So `cargo test -p crisp_learn --features wgpu` runs the SAC tests on a GPU where
    /// there is one (lavapipe's Vulkan counts).
    pub fn for_tests() -> Result<Compute, String> {
        if let Ok(name) = std::env::var("CRISP_DEVICE") {
            let compute: Compute = name.parse()?;
            compute.plain_device().map_err(|e| format!("CRISP_DEVICE={name}: {e}"))?;
            return Ok(compute);
        }
        Ok([Compute::Cuda, Compute::Wgpu].into_iter().find(|c| c.plain_device().is_ok()).unwrap_or(Compute::Cpu))
    }
}

/// [`Compute::for_tests`], looked up once per test binary.
#[cfg(test)]
pub(crate) fn test_compute() -> Compute {
    static ONCE: std::sync::OnceLock<Compute> = std::sync::OnceLock::new();
    *ONCE.get_or_init(|| Compute::for_tests().expect("the test device (CRISP_DEVICE)"))
}

/// Whether `device` (autodiff or not) is the flex CPU backend's, the one whose tensors
/// [`crate::nn::tanh`] may read and write in place.
pub fn is_cpu(device: &Device) -> bool {
    let plain = device.clone().inner();
    plain == Device::flex()
}

impl std::fmt::Display for Compute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Compute {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| format!("unknown device {s:?}; expected one of cpu, wgpu, cuda"))
    }
}

#[cfg(any(feature = "wgpu", feature = "cuda"))]
mod gpu {
    use super::{Compute, ComputeError};
    use burn::tensor::{Device, DeviceType};

    /// The first device of `filter`'s runtime, listed without panicking (a runtime that fails to
    /// start, a driver library that is missing, is a machine without that device).
    fn first(compute: Compute, filter: DeviceType, make: impl FnOnce() -> Device) -> Result<Device, ComputeError> {
        let found = std::panic::catch_unwind(|| Device::enumerate(filter).into_vec().len()).map_err(|panic| ComputeError::NoDevice(compute, panic_text(&panic)))?;
        if found == 0 {
            return Err(ComputeError::NoDevice(compute, "the runtime lists none".to_owned()));
        }
        Ok(make())
    }

    fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
        panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned())).unwrap_or_else(|| "its runtime failed to start".to_owned())
    }

    #[cfg(feature = "wgpu")]
    pub(super) fn wgpu() -> Result<Device, ComputeError> {
        first(Compute::Wgpu, DeviceType::Wgpu, || Device::wgpu(burn::tensor::DeviceKind::DefaultDevice))
    }

    #[cfg(not(feature = "wgpu"))]
    pub(super) fn wgpu() -> Result<Device, ComputeError> {
        Err(ComputeError::NotBuilt(Compute::Wgpu))
    }

    #[cfg(feature = "cuda")]
    pub(super) fn cuda() -> Result<Device, ComputeError> {
        first(Compute::Cuda, DeviceType::Cuda, || Device::cuda(0))
    }

    #[cfg(not(feature = "cuda"))]
    pub(super) fn cuda() -> Result<Device, ComputeError> {
        Err(ComputeError::NotBuilt(Compute::Cuda))
    }
}

#[cfg(not(any(feature = "wgpu", feature = "cuda")))]
mod gpu {
    use super::{Compute, ComputeError};
    use burn::tensor::Device;

    pub(super) fn wgpu() -> Result<Device, ComputeError> {
        Err(ComputeError::NotBuilt(Compute::Wgpu))
    }

    pub(super) fn cuda() -> Result<Device, ComputeError> {
        Err(ComputeError::NotBuilt(Compute::Cuda))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_unknown_ones_are_errors() {
        for c in Compute::ALL {
            assert_eq!(c.name().parse::<Compute>(), Ok(c));
        }
        let e = "tpu".parse::<Compute>().unwrap_err();
        assert!(e.contains("tpu") && e.contains("cpu, wgpu, cuda"), "{e}");
    }

    #[test]
    fn a_backend_this_build_lacks_is_an_error_that_names_its_feature() {
        assert!(Compute::Cpu.plain_device().is_ok());
        for c in [Compute::Wgpu, Compute::Cuda] {
            if !c.is_built() {
                let e = c.train_device().unwrap_err();
                assert_eq!(e, ComputeError::NotBuilt(c));
                assert!(e.to_string().contains(&format!("--features {c}")), "{e}");
            }
        }
    }

    #[test]
    fn the_cpu_device_is_known_as_the_cpu_with_or_without_autodiff() {
        assert!(is_cpu(&Device::flex()));
        assert!(is_cpu(&Compute::Cpu.train_device().unwrap()));
        if let Ok(d) = Compute::Wgpu.plain_device() {
            assert!(!is_cpu(&d));
        }
    }
}
