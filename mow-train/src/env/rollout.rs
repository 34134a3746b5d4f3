//! Rollouts of whole episodes on a [`VecEnv`], summarised per objective with the episode
//! metrics of [`mow_core::objectives`] (length for MEL, sum for MER and Standup, mean per step
//! for LVel, QCtrl, QIm).

use rand::{Rng, SeedableRng};

/// The evaluation every command runs unless told otherwise (`eval`, `export`'s evaluated
/// vectors, a sweep plan's `eval`, the benchmark's fronts): this many episodes...
pub const EVAL_EPISODES: u64 = 20;
/// ... episode `e` reset with seed `EVAL_SEED + e` (also `firmware-sim run`'s and `report`'s
/// first seed), never a seed a training run's resets use.
pub const EVAL_SEED: u64 = 1000;

use crate::env::vector::VecEnv;
use crate::env::{EnvError, Robot};

/// Mean and (population) standard deviation of one objective's episode metric.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

impl MeanStd {
    pub fn of(xs: &[f64]) -> MeanStd {
        if xs.is_empty() {
            return MeanStd { mean: f64::NAN, std: f64::NAN };
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
        MeanStd { mean, std: var.sqrt() }
    }
}

/// The discount of the `discounted` returns every evaluation reports beside the plain sums:
/// 0.99, the one MORL-Baselines evaluates its fronts with (its hypervolumes are of discounted
/// vector returns), so mow's fronts and its peers' are the same quantity (docs/BENCHMARK.md).
pub const EVAL_GAMMA: f64 = 0.99;

/// Per-episode sums of the reward vector, and the episode metrics they give.
#[derive(Clone, Debug)]
pub struct EpisodeRecord {
    pub length: u32,
    pub sums: Vec<f64>,
    /// `sum_t EVAL_GAMMA^t r_t` per objective, t from 0.
    pub discounted: Vec<f64>,
}

/// An episode's returns as its steps come: the sums and the discounted sums.
#[derive(Clone, Debug)]
pub struct Returns {
    sums: Vec<f64>,
    discounted: Vec<f64>,
    weight: f64,
}

impl Returns {
    pub fn new(objectives: usize) -> Returns {
        Returns { sums: vec![0.0; objectives], discounted: vec![0.0; objectives], weight: 1.0 }
    }

    /// Adds one step's reward vector.
    pub fn add(&mut self, vector: &[f64]) {
        for ((s, d), &v) in self.sums.iter_mut().zip(self.discounted.iter_mut()).zip(vector) {
            *s += v;
            *d += self.weight * v;
        }
        self.weight *= EVAL_GAMMA;
    }

    /// The finished episode; `self` starts the next one.
    pub fn finish(&mut self, length: u32) -> EpisodeRecord {
        let n = self.sums.len();
        self.weight = 1.0;
        EpisodeRecord {
            length,
            sums: std::mem::replace(&mut self.sums, vec![0.0; n]),
            discounted: std::mem::replace(&mut self.discounted, vec![0.0; n]),
        }
    }
}

impl EpisodeRecord {
    pub fn metrics(&self, kind: Robot) -> Vec<f64> {
        kind.objectives().iter().zip(&self.sums).map(|(o, &s)| o.metric.summarise(s, self.length)).collect()
    }
}

/// Summary of a set of episodes.
#[derive(Clone, Debug)]
pub struct RolloutSummary {
    pub env: Robot,
    pub episodes: Vec<EpisodeRecord>,
    pub env_steps: u64,
    pub seconds: f64,
}

impl RolloutSummary {
    /// Mean and std of each objective's episode metric, in objective order.
    pub fn objectives(&self) -> Vec<(&'static str, MeanStd)> {
        let per_ep: Vec<Vec<f64>> = self.episodes.iter().map(|e| e.metrics(self.env)).collect();
        self.env
            .objectives()
            .iter()
            .enumerate()
            .map(|(j, o)| (o.name, MeanStd::of(&per_ep.iter().map(|m| m[j]).collect::<Vec<_>>())))
            .collect()
    }

    /// `{"env": .., "episodes": N, "objectives": {"<name>": {"mean": x, "std": y}, ...}}`.
    pub fn to_json(&self) -> serde_json::Value {
        let objectives: serde_json::Map<String, serde_json::Value> = self
            .objectives()
            .into_iter()
            .map(|(name, ms)| (name.to_string(), serde_json::json!({"mean": ms.mean, "std": ms.std})))
            .collect();
        let discounted: serde_json::Map<String, serde_json::Value> = self
            .env
            .objectives()
            .iter()
            .enumerate()
            .map(|(j, o)| {
                let ms = MeanStd::of(&self.episodes.iter().map(|e| e.discounted[j]).collect::<Vec<_>>());
                (o.name.to_string(), serde_json::json!({"mean": ms.mean, "std": ms.std}))
            })
            .collect();
        serde_json::json!({
            "env": self.env.name(),
            "episodes": self.episodes.len(),
            "objectives": objectives,
            "discounted": {"gamma": EVAL_GAMMA, "objectives": discounted},
            "env_steps": self.env_steps,
            "env_steps_per_s": self.env_steps as f64 / self.seconds.max(1e-9),
        })
    }

    pub fn to_table(&self) -> String {
        let mut s = format!(
            "{} episodes of {}\n{:<10} {:>14} {:>12}  {}\n",
            self.episodes.len(),
            self.env.gym_id(),
            "objective",
            "mean",
            "std",
            "episode metric"
        );
        for (o, (_, ms)) in self.env.objectives().iter().zip(self.objectives()) {
            s += &format!("{:<10} {:>14.4} {:>12.4}  {:?}\n", o.label, ms.mean, ms.std, o.metric);
        }
        s
    }
}

/// Plays `episodes` whole episodes with uniformly random actions in the action space (a
/// baseline that any trained policy must beat). Env `i` is seeded `seed + i`.
pub fn random_rollout(venv: &mut VecEnv, episodes: usize, seed: u64) -> Result<RolloutSummary, EnvError> {
    let start = std::time::Instant::now();
    let n = venv.num_envs();
    let a = venv.act_dim();
    let kind = venv.kind();
    let n_obj = kind.objectives().len();
    let (lo, hi) = venv.envs()[0].action_bounds();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5eed_acc0);
    venv.reset(seed)?;
    let mut sums = vec![Returns::new(n_obj); n];
    let mut done = Vec::new();
    let mut actions = vec![0.0; n * a];
    let mut env_steps = 0u64;
    while done.len() < episodes {
        for (k, x) in actions.iter_mut().enumerate() {
            let j = k % a;
            *x = rng.random_range(lo[j]..=hi[j]) as f64;
        }
        let steps = venv.step(&actions)?;
        env_steps += n as u64;
        for (i, s) in steps.iter().enumerate() {
            sums[i].add(&s.vector);
            if s.done() {
                let record = sums[i].finish(s.episode_len);
                if done.len() < episodes {
                    done.push(record);
                }
            }
        }
    }
    Ok(RolloutSummary { env: kind, episodes: done, env_steps, seconds: start.elapsed().as_secs_f64() })
}
