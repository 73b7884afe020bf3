//! Multi-layer perceptrons with seeded initialization, and soft target updates.

use burn::module::{Module, Param, ParamId};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{Archive, Array, CheckpointError};

/// Hidden activation of an [`Mlp`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `tanh` (the authors' networks, paper-settings.md).
    Tanh,
    /// `relu`.
    Relu,
}

/// `tanh(x)` in operations a compiler vectorizes (no calls, no branches): with `m =
/// expm1(-2|x|)`, `tanh(|x|) = -m / (m + 2)`, the sign restored. `expm1` by the usual range
/// reduction, `-2|x| = n ln 2 + r` with `|r| <= ln 2 / 2`, so `expm1 = 2^n expm1(r) + (2^n - 1)`,
/// and `expm1(r)` by its Taylor series to `r^7` (truncation below 6e-9). `|x|` is capped at 9,
/// beyond which `tanh` is 1 in `f32`; a NaN stays NaN. Within a few ulp of libm's `tanhf`.
#[inline(always)]
fn tanh_one(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    // ln 2 in two parts, so that `n * LN2_HI` is exact for the n here (|n| <= 26).
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding and taking away 1.5 * 2^23 rounds to the nearest integer without a call.
    const ROUND: f32 = 12_582_912.0;
    let a = x.abs();
    // A comparison, not `min`, so that a NaN passes through.
    let a = if a > 9.0 { 9.0 } else { a };
    let z = -2.0 * a;
    let n = (z * LOG2_E + ROUND) - ROUND;
    let r = (z - n * LN2_HI) - n * LN2_LO;
    let p = r + r * r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0))))));
    // 2^n from its exponent bits (n is in [-26, 0]; a NaN's n converts to 0).
    let two_n = f32::from_bits(((n as i32 + 127) as u32) << 23);
    let m = two_n * p + (two_n - 1.0);
    (-m / (m + 2.0)).copysign(x)
}

/// [`tanh_one`] of every value in place. Run through `pulp`'s runtime dispatch, so the loop is
/// compiled for the best instruction set this CPU has (AVX2 here) and vectorizes eight lanes
/// wide; the results do not depend on which (no fused multiply-adds).
struct TanhInPlace<'a>(&'a mut [f32]);

impl pulp::WithSimd for TanhInPlace<'_> {
    type Output = ();

    // Inlined into pulp's dispatch, whose target features (AVX2) then apply to the loop.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for v in self.0.iter_mut() {
            *v = tanh_one(*v);
        }
    }
}

/// `tanh`'s slope `s = 1 - tanh(x)^2` and the offset `c = tanh(x) - x s` of every `x`, dispatched
/// as [`TanhInPlace`] is.
struct SlopeAndOffset<'a> {
    xs: &'a [f32],
    slope: &'a mut [f32],
    offset: &'a mut [f32],
}

impl pulp::WithSimd for SlopeAndOffset<'_> {
    type Output = ();

    // Inlined into pulp's dispatch, whose target features (AVX2) then apply to the loop.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for ((&x, s), c) in self.xs.iter().zip(self.slope.iter_mut()).zip(self.offset.iter_mut()) {
            let y = tanh_one(x);
            *s = 1.0 - y * y;
            *c = y - x * *s;
        }
    }
}

/// `tanh` of every value in place ([`tanh_one`], vectorized).
pub fn tanh_in_place(values: &mut [f32]) {
    pulp::Arch::new().dispatch(TanhInPlace(values));
}

/// For each `x`, `tanh`'s slope `s = 1 - tanh(x)^2` and the offset `c = tanh(x) - x s`, so that
/// `x s + c` is `tanh(x)` (to an ulp) with slope `s`: in one vectorized pass. Returns `(s, c)`.
fn tanh_slope_and_offset(xs: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let (mut slope, mut offset) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
    pulp::Arch::new().dispatch(SlopeAndOffset { xs, slope: &mut slope, offset: &mut offset });
    (slope, offset)
}

/// `tanh(x)` with `tanh`'s gradient: the values from [`tanh_in_place`], and, where `x` is in an
/// autodiff graph, `x * s + c` with `s = 1 - tanh(x)^2` and `c = tanh(x) - x s` computed off the
/// graph in one vectorized pass ([`tanh_slope_and_offset`]). Its value is `tanh(x)` to an ulp
/// and its derivative with respect to `x` is `s`, `tanh'(x)`: two graph operations forward
/// and one multiply backward, where burn's own `tanh` computes scalar `tanhf` forward and again
/// backward, then three more passes for `1 - y^2`.
///
/// Off the CPU ([`crate::compute::is_cpu`]) it is burn's own `tanh`, a kernel on the device:
/// reading the tensor back to the host would cost more than the op.
pub fn tanh(x: Tensor<2>) -> Tensor<2> {
    let (dims, device) = (x.dims(), x.device());
    if !crate::compute::is_cpu(&device) {
        return x.tanh();
    }
    let mut values = crate::values(x.clone().detach());
    if !x.is_tracked() {
        tanh_in_place(&mut values);
        return Tensor::from_data(TensorData::new(values, dims), &device);
    }
    let (slope, offset) = tanh_slope_and_offset(&values);
    let slope = Tensor::from_data(TensorData::new(slope, dims), &device);
    let offset = Tensor::from_data(TensorData::new(offset, dims), &device);
    x * slope + offset
}

/// A fully connected network: `hidden.len()` hidden layers with an activation, then a linear
/// output layer.
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
    #[module(skip)]
    activation: Activation,
}

/// A linear layer with weights drawn from `U(-k, k)`, `k = 1/sqrt(d_in)` (burn's and
/// `PyTorch`'s default), from a seeded stream.
pub fn linear(d_in: usize, d_out: usize, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
    let k = 1.0 / (d_in as f32).sqrt();
    let mut layer = LinearConfig::new(d_in, d_out).init(device);
    let w: Vec<f32> = (0..d_in * d_out).map(|_| rng.random_range(-k..k)).collect();
    let b: Vec<f32> = (0..d_out).map(|_| rng.random_range(-k..k)).collect();
    layer.weight = Param::from_tensor(Tensor::from_data(TensorData::new(w, [d_in, d_out]), device));
    layer.bias = Some(Param::from_tensor(Tensor::from_data(TensorData::new(b, [d_out]), device)));
    layer
}

impl Mlp {
    /// `d_in -> hidden[0] -> ... -> d_out`.
    pub fn new(d_in: usize, hidden: &[usize], d_out: usize, activation: Activation, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let mut dims = vec![d_in];
        dims.extend_from_slice(hidden);
        dims.push(d_out);
        let layers = dims.windows(2).map(|w| linear(w[0], w[1], rng, device)).collect();
        Self { layers, activation }
    }

    /// `[batch, d_in] -> [batch, d_out]`.
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = match self.activation {
                    Activation::Tanh => tanh(x),
                    Activation::Relu => burn::tensor::activation::relu(x),
                };
            }
        }
        x
    }

    /// Soft target update `self = (1 - tau) * self + tau * online`, on detached copies (the
    /// target never carries gradients). With `tau = 0.2` this is the authors'
    /// `target = 0.8 * target + 0.2 * online`.
    #[must_use]
    pub fn soft_update(mut self, online: &Mlp, tau: f32) -> Self {
        for (t, o) in self.layers.iter_mut().zip(&online.layers) {
            let w = t.weight.val().detach() * (1.0 - tau) + o.weight.val().detach() * tau;
            t.weight = Param::from_tensor(w.detach()).set_require_grad(false);
            if let (Some(tb), Some(ob)) = (&t.bias, &o.bias) {
                let b = tb.val().detach() * (1.0 - tau) + ob.val().detach() * tau;
                t.bias = Some(Param::from_tensor(b.detach()).set_require_grad(false));
            }
        }
        self
    }

    /// A detached copy of `online` (weights copied, no shared graph, no gradients).
    pub fn copy_of(online: &Mlp) -> Self {
        let layers = online
            .layers
            .iter()
            .map(|l| {
                // A fresh layer, not a clone: cloning a trained module and detaching it has
                // broken gradients on the original in burn 0.22 (seen when this was built).
                let [d_in, d_out] = l.weight.val().dims();
                let mut c = LinearConfig::new(d_in, d_out).init(&l.weight.val().device());
                c.weight = Param::from_tensor(l.weight.val().detach()).set_require_grad(false);
                c.bias = l.bias.as_ref().map(|b| Param::from_tensor(b.val().detach()).set_require_grad(false));
                c
            })
            .collect();
        Self { layers, activation: online.activation }
    }
}

/// A parameter holding `data` with the given burn id (so optimizer records keyed by id apply).
fn restored_param<const D: usize>(id: u64, data: TensorData, device: &Device) -> Param<Tensor<D>> {
    let (_, value, mapper) = Param::from_tensor(Tensor::<D>::from_data(data, device)).consume();
    Param::from_mapped_value(ParamId::from(id), value, mapper)
}

impl Mlp {
    /// Stores the weights as `<prefix>.<layer>.weight` (`[d_in, d_out]`) and `.bias`, with
    /// their parameter ids.
    pub fn save(&self, prefix: &str, archive: &mut Archive) {
        for (i, l) in self.layers.iter().enumerate() {
            let w = l.weight.val();
            let name = format!("{prefix}.{i}.weight");
            archive.param_ids.insert(name.clone(), l.weight.id.val());
            archive.weights.insert(name, Array::F32 { shape: w.dims().to_vec(), data: crate::values(w.detach()) });
            if let Some(b) = &l.bias {
                let name = format!("{prefix}.{i}.bias");
                archive.param_ids.insert(name.clone(), b.id.val());
                archive.weights.insert(name, Array::F32 { shape: b.val().dims().to_vec(), data: crate::values(b.val().detach()) });
            }
        }
    }

    /// Checks, before any network is built, that `archive` holds under `prefix` exactly the
    /// layers of an `Mlp::new(d_in, hidden, d_out, ..)`: every width at least 1, each weight
    /// `[d_in, d_out]` and bias `[d_out]` with that many finite values, and no further layer.
    /// A file's metadata can then never make a network larger than the weights it stores.
    pub fn check_stored(prefix: &str, archive: &Archive, d_in: usize, hidden: &[usize], d_out: usize) -> Result<(), CheckpointError> {
        let mut dims = vec![d_in];
        dims.extend_from_slice(hidden);
        dims.push(d_out);
        if let Some(i) = dims.iter().position(|&d| d == 0) {
            return Err(archive.state_error(format!("{prefix}: layer width {i} is 0 (widths {dims:?})")));
        }
        let extra = format!("{prefix}.{}.weight", dims.len() - 1);
        if archive.weights.contains_key(&extra) {
            return Err(archive.state_error(format!("{extra}: more layers stored than the shape {dims:?} has")));
        }
        for (i, w) in dims.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let n = a.checked_mul(b).ok_or_else(|| archive.state_error(format!("{prefix}.{i}: [{a}, {b}] is too large")))?;
            for (name, shape, len) in [(format!("{prefix}.{i}.weight"), vec![a, b], n), (format!("{prefix}.{i}.bias"), vec![b], b)] {
                let (found, data) = archive.f32s(true, &name, Some(len))?;
                if found != shape {
                    return Err(archive.state_error(format!("{name}: shape {found:?}, expected {shape:?}")));
                }
                if let Some(v) = data.iter().find(|v| !v.is_finite()) {
                    return Err(archive.state_error(format!("{name}: holds a non-finite weight ({v})")));
                }
            }
        }
        Ok(())
    }

    /// Restores weights saved by [`Mlp::save`] into a network of the same shape. `trainable`
    /// networks get gradients back; targets stay detached.
    pub fn load(&mut self, prefix: &str, archive: &Archive, trainable: bool) -> Result<(), CheckpointError> {
        for (i, l) in self.layers.iter_mut().enumerate() {
            let device = l.weight.val().device();
            let [d_in, d_out] = l.weight.val().dims();
            let name = format!("{prefix}.{i}.weight");
            let (shape, data) = archive.f32s(true, &name, Some(d_in * d_out))?;
            if shape != [d_in, d_out] {
                return Err(archive.state_error(format!("{name}: shape {shape:?}, expected [{d_in}, {d_out}]")));
            }
            if let Some(v) = data.iter().find(|v| !v.is_finite()) {
                return Err(archive.state_error(format!("{name}: holds a non-finite weight ({v})")));
            }
            let id = archive.param_ids.get(&name).copied().unwrap_or_else(|| ParamId::new().val());
            let w: Param<Tensor<2>> = restored_param(id, TensorData::new(data.to_vec(), [d_in, d_out]), &device);
            l.weight = if trainable { w } else { w.set_require_grad(false) };
            let name = format!("{prefix}.{i}.bias");
            let (_, data) = archive.f32s(true, &name, Some(d_out))?;
            if let Some(v) = data.iter().find(|v| !v.is_finite()) {
                return Err(archive.state_error(format!("{name}: holds a non-finite weight ({v})")));
            }
            let id = archive.param_ids.get(&name).copied().unwrap_or_else(|| ParamId::new().val());
            let b: Param<Tensor<1>> = restored_param(id, TensorData::new(data.to_vec(), [d_out]), &device);
            l.bias = Some(if trainable { b } else { b.set_require_grad(false) });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vectorized_tanh_is_libms_tanh_to_a_few_ulp() {
        let mut xs: Vec<f32> = (-24_000..=24_000).map(|i| i as f32 * 5e-4).collect();
        xs.extend([0.0, -0.0, 1e-6, -1e-6, 1e-30, 3e-4, 8.9, 9.02, -9.02, 30.0, -30.0, 1e30, f32::MAX, f32::MIN]);
        let mut ys = xs.clone();
        tanh_in_place(&mut ys);
        for (&x, &y) in xs.iter().zip(&ys) {
            let want = x.tanh();
            assert!((y - want).abs() <= 4.0 * f32::EPSILON * want.abs().max(f32::MIN_POSITIVE), "tanh({x}) = {y}, libm {want}");
            assert_eq!(y.is_sign_negative(), want.is_sign_negative(), "sign of tanh({x})");
        }
        // A NaN stays NaN, whichever lane it falls in.
        let mut v = [0.5, f32::NAN, 0.1, 0.2, 0.3, 0.4, 0.6, 0.7, f32::NAN];
        tanh_in_place(&mut v);
        assert!(v[1].is_nan() && v[8].is_nan() && !v[0].is_nan());
    }

    #[test]
    fn tanh_has_tanhs_values_and_gradient_on_the_autodiff_device() {
        let device = crate::train_device();
        let n = 37 * 5;
        let raw: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin() * 4.0).collect();
        let weights: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).cos()).collect();
        let leaf = || crate::matrix(&raw, 37, 5, &device).require_grad();
        let w = crate::matrix(&weights, 37, 5, &device);

        let (x_ours, x_burn) = (leaf(), leaf());
        let ours = tanh(x_ours.clone() * 0.7);
        let burn = (x_burn.clone() * 0.7).tanh();
        let (yo, yb) = (crate::values(ours.clone().detach()), crate::values(burn.clone().detach()));
        for (a, b) in yo.iter().zip(&yb) {
            assert!((a - b).abs() <= 1e-6, "{a} vs {b}");
        }
        // A loss that weights each value differently, so every entry of the gradient counts.
        let go = x_ours.grad(&(ours * w.clone()).sum().backward()).map(crate::values);
        let gb = x_burn.grad(&(burn * w).sum().backward()).map(crate::values);
        let (go, gb) = (go.expect("a gradient through nn::tanh"), gb.expect("a gradient through burn's tanh"));
        assert_eq!(go.len(), n);
        for (a, b) in go.iter().zip(&gb) {
            assert!((a - b).abs() <= 1e-5, "gradient {a} vs {b}");
        }

        // Off the graph (the plain device the policy acts on) it is the values alone.
        let plain = crate::matrix(&raw, 37, 5, &Device::flex());
        assert!(!plain.is_tracked());
        let mut want = raw.clone();
        tanh_in_place(&mut want);
        assert_eq!(crate::values(tanh(plain)), want);
    }
}
