//! Where the learners' tensors live: [`Compute`], the one choice between burn's CPU backend
//! (flex, always built) and its wgpu backend (behind the `wgpu` cargo feature): cubecl's kernels
//! over Vulkan (NVIDIA and AMD GPUs included), Metal or DirectX.
//!
//! burn's CUDA backend is left out on purpose: its build fetches a prebuilt LLVM from the
//! network (cubecl-cuda's build dependency `tracel-llvm-bundler`), and nothing this project
//! builds may download anything. `--device cuda` says so and points at wgpu.
//!
//! Only the training graph moves. The acting copy of a policy ([`crate::sac::Policy`], the
//! actor PIP, evaluation and the workbench act with) always stays on the CPU: it runs one row
//! at a time, where a GPU's launch and read-back costs more than the product.

use burn::tensor::Device;

/// A compute device for the learners: `device = "cpu" | "wgpu"` in a config file,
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
}

/// Why a [`Compute`] cannot be used here.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ComputeError {
    /// This build left the backend out.
    #[error("this build has no {0} backend: rebuild with `--features {0}` (crisp_learn's feature, forwarded by crisp and crisp_cli)")]
    NotBuilt(Compute),
    /// The backend is built, but the machine offers no device for it.
    #[error("no {0} device on this machine: {1}")]
    NoDevice(Compute, String),
}

impl Compute {
    /// Every device, in the order `--help` lists them.
    pub const ALL: [Compute; 2] = [Compute::Cpu, Compute::Wgpu];

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Compute::Cpu => "cpu",
            Compute::Wgpu => "wgpu",
        }
    }

    /// Whether this build has the backend (the CPU always; wgpu with its feature).
    pub fn is_built(self) -> bool {
        match self {
            Compute::Cpu => true,
            Compute::Wgpu => cfg!(feature = "wgpu"),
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
        }
    }

    /// The training device: [`Compute::plain_device`] with autodiff.
    pub fn train_device(self) -> Result<Device, ComputeError> {
        self.plain_device().map(Device::autodiff)
    }

    /// The device the test suites train on: `CRISP_DEVICE` (cpu or wgpu) where it is set, else
    /// wgpu where this build has it and this machine offers an adapter, else the CPU. So
    /// `cargo test -p crisp_learn --features wgpu` runs the SAC tests on a GPU where there is
    /// one (lavapipe's Vulkan counts).
    pub fn for_tests() -> Result<Compute, String> {
        if let Ok(name) = std::env::var("CRISP_DEVICE") {
            let compute: Compute = name.parse()?;
            compute.plain_device().map_err(|e| format!("CRISP_DEVICE={name}: {e}"))?;
            return Ok(compute);
        }
        Ok(if Compute::Wgpu.plain_device().is_ok() { Compute::Wgpu } else { Compute::Cpu })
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

/// Why `cuda` is not a device here.
const CUDA: &str = "no cuda device: burn's CUDA backend fetches a prebuilt LLVM from the network when it builds, which this project does not allow; on an NVIDIA GPU use wgpu (Vulkan), a build with `--features wgpu`";

impl std::fmt::Display for Compute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Compute {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "cuda" {
            return Err(CUDA.to_owned());
        }
        Self::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| format!("unknown device {s:?}; expected cpu or wgpu"))
    }
}

#[cfg(feature = "wgpu")]
mod gpu {
    use super::{Compute, ComputeError};
    use burn::tensor::{Device, DeviceKind, DeviceType};

    /// The adapter wgpu picks, once its runtime lists one; listed without panicking (a runtime
    /// that fails to start, a driver library that is missing, is a machine without a device).
    pub(super) fn wgpu() -> Result<Device, ComputeError> {
        let found = std::panic::catch_unwind(|| Device::enumerate(DeviceType::Wgpu).into_vec().len()).map_err(|panic| ComputeError::NoDevice(Compute::Wgpu, panic_text(&panic)))?;
        if found == 0 {
            return Err(ComputeError::NoDevice(Compute::Wgpu, "wgpu lists no adapter".to_owned()));
        }
        Ok(Device::wgpu(DeviceKind::DefaultDevice))
    }

    fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
        panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned())).unwrap_or_else(|| "its runtime failed to start".to_owned())
    }
}

#[cfg(not(feature = "wgpu"))]
mod gpu {
    use super::{Compute, ComputeError};
    use burn::tensor::Device;

    pub(super) fn wgpu() -> Result<Device, ComputeError> {
        Err(ComputeError::NotBuilt(Compute::Wgpu))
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
        assert!(e.contains("tpu") && e.contains("cpu or wgpu"), "{e}");
        assert!("cuda".parse::<Compute>().unwrap_err().contains("use wgpu"));
    }

    #[test]
    fn a_backend_this_build_lacks_is_an_error_that_names_its_feature() {
        assert!(Compute::Cpu.plain_device().is_ok());
        if !Compute::Wgpu.is_built() {
            let e = Compute::Wgpu.train_device().unwrap_err();
            assert_eq!(e, ComputeError::NotBuilt(Compute::Wgpu));
            assert!(e.to_string().contains("--features wgpu"), "{e}");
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
