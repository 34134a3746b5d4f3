//! Interval estimates over seeds, after rliable (Agarwal et al., "Deep RL at the edge of the
//! statistical precipice", 2021), for `summary`: few seeds with wide spread are reported as an
//! interquartile mean with a bootstrap confidence interval, and two methods are compared by
//! the probability that one's run beats the other's, not by their means alone.
//!
//! - [`iqm`]: the mean of the middle half, `trim_mean(x, 0.25)` as scipy computes it (the
//!   `floor(n / 4)` lowest and highest values dropped; for 3 seeds that is the plain mean, for 5
//!   the mean of the middle 3).
//! - [`Bootstrap`]: percentile intervals from resampling the seeds with replacement. rliable's
//!   stratified bootstrap resamples runs within each task; a method on one env and objective is
//!   one task, so its strata are its seeds. Seeded: the same results, resamples and seed give
//!   the same intervals, in any order of methods (each estimate draws from its own generator,
//!   seeded from the bootstrap's seed and the estimate's name).
//! - [`probability_of_improvement`]: `P(X > Y)` for a run X of one method and a run Y of the
//!   other, ties counting one half (the Mann-Whitney U statistic over `n m`), as rliable's.
//!
//! Percentiles interpolate linearly between order statistics (numpy's default).

use rand::{Rng, SeedableRng};

/// The interquartile mean: `floor(n / 4)` values cut from each end, the mean of the rest.
/// `NaN` for no values.
pub fn iqm(xs: &[f64]) -> f64 {
    // The bootstrap calls this millions of times on a few seeds: sort on the stack then.
    let mut buf = [0.0f64; 16];
    let mut heap;
    let v: &mut [f64] = if xs.len() <= buf.len() {
        buf[..xs.len()].copy_from_slice(xs);
        &mut buf[..xs.len()]
    } else {
        heap = xs.to_vec();
        &mut heap
    };
    v.sort_unstable_by(f64::total_cmp);
    let cut = v.len() / 4;
    let mid = &v[cut..v.len() - cut];
    mid.iter().sum::<f64>() / mid.len() as f64
}

/// [`iqm`] of `xs[i]` for the indices `idx`.
fn iqm_at(xs: impl Fn(usize) -> f64, idx: &[usize]) -> f64 {
    let mut buf = [0.0f64; 16];
    if idx.len() <= buf.len() {
        for (b, &i) in buf.iter_mut().zip(idx) {
            *b = xs(i);
        }
        iqm(&buf[..idx.len()])
    } else {
        iqm(&idx.iter().map(|&i| xs(i)).collect::<Vec<_>>())
    }
}

/// The `q`-th percentile (0..=100) of `xs`, linear between order statistics.
pub fn percentile(xs: &[f64], q: f64) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The central 95% of `stats`: its 2.5th and 97.5th percentiles.
fn central95(stats: &[f64]) -> [f64; 2] {
    [percentile(stats, 2.5), percentile(stats, 97.5)]
}

/// `P(X > Y) + P(X = Y) / 2` over every pair of a value of `x` and a value of `y`.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    let mut s = 0.0;
    for a in x {
        for b in y {
            s += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    s / (x.len() * y.len()) as f64
}

/// The hypervolume of one point: the box between it and the reference (0 unless it is above
/// the reference in every objective).
pub fn box_volume(point: &[f64], reference: &[f64]) -> f64 {
    point.iter().zip(reference).map(|(p, r)| (p - r).max(0.0)).product()
}

/// Percentile-bootstrap intervals over seeds (module doc).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Bootstrap {
    pub resamples: usize,
    pub seed: u64,
}

impl Default for Bootstrap {
    /// 5,000 resamples, seed 0.
    fn default() -> Self {
        Bootstrap { resamples: 5_000, seed: 0 }
    }
}

/// FNV-1a of `name`: each estimate's generator is seeded from it and the bootstrap's seed.
fn fnv(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

impl Bootstrap {
    fn rng(&self, name: &str) -> rand::rngs::StdRng {
        rand::rngs::StdRng::seed_from_u64(self.seed ^ fnv(name))
    }

    /// `n` indices drawn with replacement from `0..n`.
    fn draw(rng: &mut impl Rng, n: usize) -> Vec<usize> {
        (0..n).map(|_| rng.random_range(0..n)).collect()
    }

    /// The 95% interval of `stat` over `xs`'s seeds: `[2.5th, 97.5th]` percentile of the statistic
    /// over the resamples. `name` seeds the draws.
    pub fn ci95(&self, name: &str, xs: &[f64], stat: impl Fn(&[f64]) -> f64) -> [f64; 2] {
        let mut rng = self.rng(name);
        let stats: Vec<f64> = (0..self.resamples)
            .map(|_| {
                let s: Vec<f64> = Self::draw(&mut rng, xs.len()).into_iter().map(|i| xs[i]).collect();
                stat(&s)
            })
            .collect();
        central95(&stats)
    }

    /// The 95% interval of the IQM of every objective of `per_seed` (seeds x objectives): one
    /// resample of the seeds serves every objective, as the seeds are the runs.
    pub fn iqm_ci95(&self, name: &str, per_seed: &[Vec<f64>]) -> Vec<[f64; 2]> {
        let k = per_seed.first().map_or(0, Vec::len);
        let mut rng = self.rng(name);
        let mut stats = vec![Vec::with_capacity(self.resamples); k];
        for _ in 0..self.resamples {
            let idx = Self::draw(&mut rng, per_seed.len());
            for (j, st) in stats.iter_mut().enumerate() {
                st.push(iqm_at(|i| per_seed[i][j], &idx));
            }
        }
        stats.iter().map(|s| central95(s)).collect()
    }

    /// Per objective, the 95% interval of `IQM(b) - IQM(a)`, the seeds of `a` and of `b`
    /// resampled independently.
    pub fn iqm_difference_ci95(&self, name: &str, a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<[f64; 2]> {
        let k = a.first().map_or(0, Vec::len);
        let mut rng = self.rng(name);
        let mut stats = vec![Vec::with_capacity(self.resamples); k];
        for _ in 0..self.resamples {
            let (ia, ib) = (Self::draw(&mut rng, a.len()), Self::draw(&mut rng, b.len()));
            for (j, st) in stats.iter_mut().enumerate() {
                st.push(iqm_at(|i| b[i][j], &ib) - iqm_at(|i| a[i][j], &ia));
            }
        }
        stats.iter().map(|s| central95(s)).collect()
    }

    /// The 95% interval of [`probability_of_improvement`] of `x` over `y`, both resampled.
    pub fn poi_ci95(&self, name: &str, x: &[f64], y: &[f64]) -> [f64; 2] {
        let mut rng = self.rng(name);
        let stats: Vec<f64> = (0..self.resamples)
            .map(|_| {
                let xs: Vec<f64> = Self::draw(&mut rng, x.len()).into_iter().map(|i| x[i]).collect();
                let ys: Vec<f64> = Self::draw(&mut rng, y.len()).into_iter().map(|i| y[i]).collect();
                probability_of_improvement(&xs, &ys)
            })
            .collect();
        central95(&stats)
    }
}

/// `b` dominates `a` with 95% confidence: every objective's interval of `IQM(b) - IQM(a)` lies at
/// or above 0, and at least one lies above it.
pub fn dominates_with_confidence(diff_ci: &[[f64; 2]]) -> bool {
    diff_ci.iter().all(|c| c[0] >= 0.0) && diff_ci.iter().any(|c| c[0] > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_trims_a_quarter_from_each_end_as_scipy_does() {
        // scipy.stats.trim_mean([...], 0.25): n = 5 cuts 1 from each end, n = 3 none, n = 8 two.
        assert_eq!(iqm(&[10.0, 1.0, 3.0, 2.0, 100.0]), 5.0);
        assert_eq!(iqm(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 80.0]), 4.5);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        // numpy.percentile([1, 2, 3, 4], [0, 2.5, 50, 97.5, 100]) = 1, 1.075, 2.5, 3.925, 4.
        let x = [4.0, 1.0, 3.0, 2.0];
        for (q, want) in [(0.0, 1.0), (2.5, 1.075), (50.0, 2.5), (97.5, 3.925), (100.0, 4.0)] {
            assert!((percentile(&x, q) - want).abs() < 1e-12, "{q}: {}", percentile(&x, q));
        }
    }

    #[test]
    fn probability_of_improvement_counts_pairs_and_half_ties() {
        // 3 x 2 pairs: 5 > {1, 7}: 1; 7 vs {1, 7}: 1 + 0.5; 0 vs both: 0 -> 2.5 / 6.
        assert!((probability_of_improvement(&[5.0, 7.0, 0.0], &[1.0, 7.0]) - 2.5 / 6.0).abs() < 1e-15);
        assert_eq!(probability_of_improvement(&[2.0], &[1.0]), 1.0);
        assert_eq!(probability_of_improvement(&[1.0, 1.0], &[1.0]), 0.5);
    }

    #[test]
    fn the_bootstrap_is_seeded_brackets_the_estimate_and_narrows_with_agreement() {
        let b = Bootstrap { resamples: 2000, seed: 7 };
        let xs = [1.0, 2.0, 3.0, 4.0, 10.0];
        let ci = b.ci95("m", &xs, iqm);
        assert_eq!(ci, b.ci95("m", &xs, iqm), "same seed, same interval");
        let draws = |name: &str| Bootstrap::draw(&mut b.rng(name), 50);
        assert_eq!(draws("m"), draws("m"));
        assert_ne!(draws("m"), draws("other"), "another estimate draws otherwise");
        assert!(ci[0] <= iqm(&xs) && iqm(&xs) <= ci[1] && ci[0] >= 1.0 && ci[1] <= 10.0, "{ci:?}");
        // Equal seeds: a zero-width interval; the per-objective form agrees with the scalar one.
        assert_eq!(b.ci95("m", &[2.0; 5], iqm), [2.0, 2.0]);
        let per_seed: Vec<Vec<f64>> = xs.iter().map(|&x| vec![x, -x]).collect();
        let two = b.iqm_ci95("m", &per_seed);
        assert_eq!(two[0], ci, "objective 0 draws the same resamples as the scalar interval");
        assert!((two[1][0] + ci[1]).abs() < 1e-12 && (two[1][1] + ci[0]).abs() < 1e-12, "{two:?}");
    }

    #[test]
    fn dominance_with_confidence_needs_every_difference_at_or_above_zero_and_one_above() {
        let b = Bootstrap { resamples: 2000, seed: 1 };
        let a: Vec<Vec<f64>> = (0..5).map(|s| vec![1.0 + 0.1 * s as f64, 5.0]).collect();
        // b is ahead by 10 on objective 0 in every seed and equal on objective 1: dominates.
        let better: Vec<Vec<f64>> = a.iter().map(|p| vec![p[0] + 10.0, p[1]]).collect();
        let d = b.iqm_difference_ci95("a vs b", &a, &better);
        assert!(d[0][0] > 0.0 && d[1] == [0.0, 0.0], "{d:?}");
        assert!(dominates_with_confidence(&d));
        // Equal everywhere: no objective above 0.
        assert!(!dominates_with_confidence(&b.iqm_difference_ci95("a vs a", &a, &a)));
        // Ahead on one, behind on the other: no.
        let mixed: Vec<Vec<f64>> = a.iter().map(|p| vec![p[0] + 10.0, p[1] - 1.0]).collect();
        assert!(!dominates_with_confidence(&b.iqm_difference_ci95("a vs m", &a, &mixed)));
    }

    #[test]
    fn a_seed_s_box_is_the_product_of_its_margins_over_the_reference() {
        assert_eq!(box_volume(&[3.0, 5.0], &[1.0, 1.0]), 8.0);
        assert_eq!(box_volume(&[3.0, 0.5], &[1.0, 1.0]), 0.0);
    }
}
