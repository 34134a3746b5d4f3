//! Running statistics for observation and reward normalisation (as Gymnasium's
//! `NormalizeObservation` and `NormalizeReward` wrappers compute them).

/// Running mean and variance over batches (Chan et al.'s parallel update), starting from a
/// count of `1e-4` as Gymnasium's `RunningMeanStd` does.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        RunningMeanStd { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }

    /// Adds a batch of `rows.len() / dim` samples, row-major.
    pub fn update(&mut self, rows: &[f64]) {
        let d = self.mean.len();
        let n = rows.len() / d;
        if n == 0 {
            return;
        }
        let mut bm = vec![0.0; d];
        for r in rows.chunks_exact(d) {
            for (m, x) in bm.iter_mut().zip(r) {
                *m += x;
            }
        }
        bm.iter_mut().for_each(|m| *m /= n as f64);
        let mut bv = vec![0.0; d];
        for r in rows.chunks_exact(d) {
            for ((v, x), m) in bv.iter_mut().zip(r).zip(&bm) {
                *v += (x - m) * (x - m);
            }
        }
        bv.iter_mut().for_each(|v| *v /= n as f64);
        let bc = n as f64;
        let tot = self.count + bc;
        for j in 0..d {
            let delta = bm[j] - self.mean[j];
            let m_a = self.var[j] * self.count;
            let m_b = bv[j] * bc;
            let m2 = m_a + m_b + delta * delta * self.count * bc / tot;
            self.mean[j] += delta * bc / tot;
            self.var[j] = m2 / tot;
        }
        self.count = tot;
    }

    /// `sqrt(var + eps)` of every component.
    pub fn std(&self, eps: f64) -> Vec<f64> {
        self.var.iter().map(|v| (v + eps).sqrt()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_agree_with_the_whole() {
        let xs: Vec<f64> = (0..60).map(|i| ((i * 37) % 11) as f64 * 0.5 - 2.0).collect();
        let mut a = RunningMeanStd::new(3);
        a.update(&xs[..18]);
        a.update(&xs[18..]);
        let mut b = RunningMeanStd::new(3);
        b.update(&xs);
        for j in 0..3 {
            assert!((a.mean[j] - b.mean[j]).abs() < 1e-12);
            assert!((a.var[j] - b.var[j]).abs() < 1e-12);
            let col: Vec<f64> = xs.iter().skip(j).step_by(3).copied().collect();
            let m = col.iter().sum::<f64>() / 20.0;
            assert!((a.mean[j] - m).abs() < 1e-5);
        }
    }

    /// The statistics by hand: two batches of one dimension, Gymnasium's starting count of
    /// 1e-4 (mean 0, var 1) included, and `std` as `sqrt(var + eps)`.
    #[test]
    fn mean_var_and_std_match_a_hand_computation() {
        let mut r = RunningMeanStd::new(1);
        r.update(&[1.0, 3.0]);
        r.update(&[5.0]);
        // Pooled over the prior (count 1e-4, mean 0, var 1) and the samples 1, 3, 5.
        let (c0, n) = (1e-4, 3.0);
        let tot: f64 = c0 + n;
        let mean = 9.0 / tot;
        let m2 = c0 * 1.0 + c0 * mean * mean + [1.0f64, 3.0, 5.0].iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
        assert!((r.count - tot).abs() < 1e-12);
        assert!((r.mean[0] - mean).abs() < 1e-9, "{} vs {mean}", r.mean[0]);
        assert!((r.var[0] - m2 / tot).abs() < 1e-9, "{} vs {}", r.var[0], m2 / tot);
        let s = RunningMeanStd { mean: vec![0.0, 2.0], var: vec![4.0, 0.25], count: 5.0 };
        assert_eq!(s.std(0.0), vec![2.0, 0.5]);
        let e = s.std(1e-8);
        assert_eq!(e.len(), 2);
        assert!(e[0] > 2.0 && (e[0] - (4.0f64 + 1e-8).sqrt()).abs() < 1e-15);
        assert!((e[1] - (0.25f64 + 1e-8).sqrt()).abs() < 1e-15);
        // An empty batch changes nothing.
        let before = r.clone();
        r.update(&[]);
        assert_eq!(r, before);
    }
}
