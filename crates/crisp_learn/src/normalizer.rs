//! Running observation normalization, as HER's baselines code does it (paper-settings.md: eps 0.01,
//! clip 5, raw values clipped to 200 first).

/// Normalization settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormalizerConfig {
    /// Floor of the standard deviation (0.01).
    pub eps: f32,
    /// Normalized values are clipped to `[-clip, clip]` (5).
    pub clip: f32,
    /// Raw values are clipped to `[-raw_clip, raw_clip]` before anything (200).
    pub raw_clip: f32,
}

impl Default for NormalizerConfig {
    fn default() -> Self {
        Self { eps: 0.01, clip: 5.0, raw_clip: 200.0 }
    }
}

/// Running mean and standard deviation per dimension. A stored one (a checkpoint, a policy
/// file) is checked as it is read: matching lengths, finite statistics, a positive `std`, and
/// finite positive `eps`, `clip` and `raw_clip`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Stored")]
pub struct Normalizer {
    config: NormalizerConfig,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    count: f64,
    mean: Vec<f32>,
    std: Vec<f32>,
    /// A factor on each normalized value, after the clip (empty: 1 everywhere). Files written
    /// before it existed load with none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    scale: Vec<f32>,
}

/// A [`Normalizer`] as stored, before it is checked.
#[derive(serde::Deserialize)]
struct Stored {
    config: NormalizerConfig,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    count: f64,
    mean: Vec<f32>,
    std: Vec<f32>,
    #[serde(default)]
    scale: Vec<f32>,
}

impl TryFrom<Stored> for Normalizer {
    type Error = String;

    fn try_from(s: Stored) -> Result<Self, String> {
        let c = &s.config;
        for (name, v) in [("eps", c.eps), ("clip", c.clip), ("raw_clip", c.raw_clip)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("normalizer {name} = {v}: expected a finite value above 0"));
            }
        }
        let d = s.mean.len();
        for (name, len) in [("std", s.std.len()), ("sum", s.sum.len()), ("sum_sq", s.sum_sq.len())] {
            if len != d {
                return Err(format!("normalizer {name} has {len} values for a mean of {d}"));
            }
        }
        if !s.scale.is_empty() && s.scale.len() != d {
            return Err(format!("normalizer scale has {} values for a mean of {d}", s.scale.len()));
        }
        if !(s.count.is_finite() && s.count >= 0.0) {
            return Err(format!("normalizer count = {}", s.count));
        }
        if s.mean.iter().chain(&s.scale).any(|v| !v.is_finite()) || s.sum.iter().chain(&s.sum_sq).any(|v| !v.is_finite()) {
            return Err("normalizer statistics hold a non-finite value".into());
        }
        if let Some(v) = s.std.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(format!("normalizer std holds {v}: expected finite values above 0"));
        }
        Ok(Self { config: s.config, sum: s.sum, sum_sq: s.sum_sq, count: s.count, mean: s.mean, std: s.std, scale: s.scale })
    }
}

impl Normalizer {
    /// A normalizer for `dim` values (identity until it sees data).
    pub fn new(dim: usize, config: NormalizerConfig) -> Self {
        Self { config, sum: vec![0.0; dim], sum_sq: vec![0.0; dim], count: 0.0, mean: vec![0.0; dim], std: vec![1.0; dim], scale: Vec::new() }
    }

    /// The same normalizer with the normalized values of `dims` multiplied by `factor`: a block
    /// of many inputs (the maze's 121 wall cells) can be kept from drowning out a few (the
    /// gripper position) in the first layer.
    #[must_use]
    pub fn with_scale(mut self, dims: std::ops::Range<usize>, factor: f32) -> Self {
        if factor != 1.0 && !dims.is_empty() {
            if self.scale.is_empty() {
                self.scale = vec![1.0; self.dim()];
            }
            for s in &mut self.scale[dims] {
                *s = factor;
            }
        }
        self
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Adds rows (`values.len()` a multiple of the dimension) and recomputes mean and std.
    pub fn update(&mut self, values: &[f32]) {
        let dim = self.dim();
        for row in values.chunks_exact(dim) {
            for (i, &v) in row.iter().enumerate() {
                let v = f64::from(v.clamp(-self.config.raw_clip, self.config.raw_clip));
                self.sum[i] += v;
                self.sum_sq[i] += v * v;
            }
            self.count += 1.0;
        }
        if self.count > 0.0 {
            let eps2 = f64::from(self.config.eps).powi(2);
            for i in 0..dim {
                let m = self.sum[i] / self.count;
                self.mean[i] = m as f32;
                self.std[i] = (self.sum_sq[i] / self.count - m * m).max(eps2).sqrt() as f32;
            }
        }
    }

    /// Normalizes rows in place: `clip((clip_raw(x) - mean) / std, -clip, clip)`, times the
    /// dimension's scale where [`Normalizer::with_scale`] set one.
    pub fn normalize(&self, values: &mut [f32]) {
        let dim = self.dim();
        let (raw, clip) = (self.config.raw_clip, self.config.clip);
        for row in values.chunks_exact_mut(dim) {
            for (i, v) in row.iter_mut().enumerate() {
                *v = ((v.clamp(-raw, raw) - self.mean[i]) / self.std[i]).clamp(-clip, clip);
            }
            for (v, s) in row.iter_mut().zip(&self.scale) {
                *v *= s;
            }
        }
    }

    /// The factor on each normalized value (empty: 1 everywhere).
    pub fn scale(&self) -> &[f32] {
        &self.scale
    }

    /// Current mean.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// Current standard deviation.
    pub fn std(&self) -> &[f32] {
        &self.std
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalizes_with_running_statistics_eps_and_clip() {
        let mut n = Normalizer::new(2, NormalizerConfig::default());
        n.update(&[1.0, 5.0, 3.0, 5.0]);
        assert_eq!(n.mean(), &[2.0, 5.0]);
        assert_eq!(n.std(), &[1.0, 0.01], "a constant dimension gets the eps floor");
        let mut x = [4.0, 5.5];
        n.normalize(&mut x);
        assert_eq!(x, [2.0, 5.0], "(4-2)/1 = 2; (5.5-5)/0.01 = 50 clipped to 5");
        let scaled = n.clone().with_scale(1..2, 0.1);
        let mut y = [4.0, 5.5, 4.0, 4.0];
        scaled.normalize(&mut y);
        assert_eq!(y, [2.0, 0.5, 2.0, -0.5], "the second dimension of each row, clipped, then times 0.1");
        assert_eq!(n.clone().with_scale(0..2, 1.0), n, "a factor of 1 changes nothing");
    }

    #[test]
    fn a_normalizer_saved_without_scales_loads_with_none() {
        let mut n = Normalizer::new(2, NormalizerConfig::default());
        n.update(&[1.0, 5.0, 3.0, 5.0]);
        let json = serde_json::to_string(&n).expect("serializes");
        assert!(!json.contains("scale"), "no scale, no field: {json}");
        assert_eq!(serde_json::from_str::<Normalizer>(&json).expect("loads"), n);
        let scaled = n.with_scale(0..1, 0.5);
        assert_eq!(serde_json::from_str::<Normalizer>(&serde_json::to_string(&scaled).expect("serializes")).expect("loads"), scaled);
    }
}
