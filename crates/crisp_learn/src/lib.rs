//! The learning pieces of CRISP, on [burn] (autodiff over the flex CPU backend, or a GPU
//! backend: [`compute`]).
//!
//! Part of CRISP Workbench. One file per algorithm core, each citing what it implements:
//! - [`nn`]: MLPs with seeded initialization, soft target updates.
//! - [`sac`]: soft actor-critic (tanh-squashed Gaussian actor, twin critics, target networks).
//! - [`discriminator`]: the LSGAN discriminator of Eq. 1 and 2 of the paper.
//! - [`bc`]: behaviour cloning with the Q-filter (paper-settings.md).
//! - [`normalizer`]: running observation normalization.
//! - [`replay`]: episodic replay with HER "future" relabeling.
//! - [`checkpoint`]: checkpoint archives (safetensors weights, burn optimizer records, JSON state).
//! - [`compute`]: the device the learners train on (CPU or wgpu).
//! - [`warm`]: one update of every learner on tiny networks, the web build's warm-up.
//!
//! Everything here is deterministic given a seed: network initialization and every sampled
//! noise come from seeded `ChaCha8` streams, never from burn's global RNG.

pub mod bc;
pub mod bench;
pub mod checkpoint;
pub mod compute;
pub mod discriminator;
pub mod nn;
pub mod normalizer;
pub mod replay;
pub mod sac;
pub mod warm;

/// burn's device handle: where tensors live ([`Compute::train_device`] makes one).
pub use burn::tensor::Device;
use burn::tensor::{Tensor, TensorData};

pub use compute::Compute;

/// The CPU training device: burn's pure-Rust CPU backend with autodiff (what
/// [`Compute::Cpu`] gives; the other devices come from [`Compute::train_device`]).
pub fn train_device() -> Device {
    Device::flex().autodiff()
}

/// A `[rows, cols]` tensor from row-major values.
pub fn matrix(values: &[f32], rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    debug_assert_eq!(values.len(), rows * cols, "matrix of {rows}x{cols}");
    Tensor::from_data(TensorData::new(values.to_vec(), [rows, cols]), device)
}

/// The values of a tensor, row-major.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    // `try_into_vec` hands over the data's own buffer where it can (`try_to_vec` copies it).
    t.into_data().try_into_vec::<f32>().unwrap_or_default()
}

/// A loss that came out NaN or infinite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} is not finite ({value})")]
pub struct NonFinite {
    /// Which loss.
    pub what: &'static str,
    /// Its value.
    pub value: f32,
}

/// Checks that a scalar loss is finite.
pub fn finite(what: &'static str, value: f32) -> Result<f32, NonFinite> {
    if value.is_finite() { Ok(value) } else { Err(NonFinite { what, value }) }
}
