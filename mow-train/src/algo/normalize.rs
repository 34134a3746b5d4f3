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
}
