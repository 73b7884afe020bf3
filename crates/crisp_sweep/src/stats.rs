//! Statistics over seeds: the interquartile mean and its bootstrap confidence band, as
//! Agarwal et al. (2021, "Deep RL at the edge of the statistical precipice") recommend for few
//! seeds.

use rand::{Rng as _, SeedableRng as _};

/// Bootstrap resamples of [`iqm_band`] (ours: the band's ends move by under 0.01 between
/// seeds of the resampler at this count on 3-10 values in [0, 1]).
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The interquartile mean: the mean of the values left after cutting `floor(n / 4)` from each
/// end of the sorted values (scipy's `trim_mean(x, 0.25)`, which rliable's IQM uses). With
/// fewer than four values nothing is cut, and it is the mean. `None` for no values.
pub fn iqm(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let kept = &v[cut..v.len() - cut];
    Some(kept.iter().sum::<f64>() / kept.len() as f64)
}

/// The 95 % percentile bootstrap interval of [`iqm`]: `resamples` resamplings of the values
/// with replacement from a stream seeded by `seed`, the 2.5th and 97.5th percentiles of their
/// IQMs. `None` for no values.
pub fn iqm_band(values: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    if values.is_empty() || resamples == 0 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0.0; values.len()];
    let mut iqms: Vec<f64> = (0..resamples)
        .map(|_| {
            for s in &mut sample {
                *s = values[rng.random_range(0..values.len())];
            }
            iqm(&sample).unwrap_or(f64::NAN)
        })
        .collect();
    iqms.sort_by(f64::total_cmp);
    Some((percentile(&iqms, 0.025), percentile(&iqms, 0.975)))
}

/// The `q` quantile of sorted values, linearly interpolated (numpy's default).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_iqm_cuts_a_quarter_from_each_end_as_scipy_does() {
        // scipy.stats.trim_mean([1, 2, 3, 4, 100, 6, 7, 8], 0.25) = mean(3, 4, 6, 7) = 5.0
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 100.0, 6.0, 7.0, 8.0]), Some(5.0));
        // Three seeds: nothing cut.
        assert_eq!(iqm(&[0.0, 0.5, 1.0]), Some(0.5));
        // Five: floor(5/4) = 1 cut from each end.
        assert_eq!(iqm(&[9.0, 0.0, 1.0, 2.0, 3.0]), Some(2.0));
        assert_eq!(iqm(&[]), None);
    }

    #[test]
    fn the_bootstrap_band_holds_the_iqm_is_repeatable_and_collapses_on_equal_values() {
        let v = [0.2, 0.4, 0.5, 0.9, 0.3];
        let (lo, hi) = iqm_band(&v, BOOTSTRAP_RESAMPLES, 0).expect("values");
        let m = iqm(&v).expect("values");
        assert!(lo <= m && m <= hi && lo < hi, "{lo} {m} {hi}");
        assert!(lo >= 0.2 && hi <= 0.9);
        assert_eq!(iqm_band(&v, BOOTSTRAP_RESAMPLES, 0), Some((lo, hi)));
        assert_eq!(iqm_band(&[0.5; 3], 100, 1), Some((0.5, 0.5)));
        assert_eq!(percentile(&[0.0, 1.0, 2.0, 3.0], 0.5), 1.5);
    }
}
