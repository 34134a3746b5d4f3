//! PPO for continuous control, read top to bottom in algorithm order (after CleanRL's
//! `ppo_continuous_action.py`):
//!
//! 1. roll out `num_envs x num_steps` with the Gaussian actor, normalising observations with
//!    running statistics and each trained objective's reward by a running std of its
//!    discounted return;
//! 2. compute values, GAE advantages and returns (time-limit truncations bootstrap from the
//!    value of the final observation);
//! 3. for `update_epochs` epochs, shuffle the batch into minibatches and take one Adam step on
//!    the clipped surrogate plus the value loss, with the global gradient norm clipped;
//! 4. log the fixed metrics (`docs/TRAINING.md`) and checkpoint.
//!
//! One critic per trained objective: single-objective PPO trains one; the actor's advantage is
//! `sum_j weight_j A^j` (PPO_MW builds on this with the matrix W).

use std::time::Instant;

use nalgebra::DMatrix;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use crate::algo::nn::{Adam, Cache, Mlp, Shape};
use crate::algo::normalize::RunningMeanStd;
use crate::deploy::policy::{PolicySnapshot, SnapshotProvenance};
use crate::env::EnvError;
use crate::env::vector::{EnvGroup, EnvStep, VecEnv};

pub use crate::algo::config::{
    Algo, DEFAULT_AOLS_WINDOW, INIT_LOG_STD_RANGE, MarginalRule, PpoConfig, PrefInput, Preset, RowSchedule, ValueUnits,
};

pub use super::error::{Refusal, TrainError};

/// Everything that changes while training; a checkpoint is this value.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainState {
    pub config: PpoConfig,
    pub update: usize,
    pub global_step: u64,
    pub actor: Mlp,
    pub log_std: Vec<f32>,
    pub critics: Vec<Mlp>,
    pub actor_opt: Adam,
    pub critic_opts: Vec<Adam>,
    pub obs_rms: RunningMeanStd,
    /// One per trained objective, over its discounted return.
    pub ret_rms: Vec<RunningMeanStd>,
    /// Indices (into the env's objectives) of the trained objectives.
    pub objectives: Vec<usize>,
    /// Weight of each trained objective's advantage in the actor's advantage (single-row
    /// algorithms: PPO and PPO-linear).
    pub adv_weights: Vec<f32>,
    /// W, I x I row-major, row-stochastic (identity for single-objective PPO).
    #[serde(default)]
    pub w: Vec<f64>,
    /// AOLS state (PPO_MW, PPO_CCS).
    #[serde(default)]
    pub aols: Option<crate::algo::ols::Aols>,
    /// Consecutive updates with Delta_r below eps.
    #[serde(default)]
    pub converged_for: usize,
    /// The env's action bounds (its actuators' control range): the rollout clips the sampled
    /// action to them and the blob carries them. Checkpoints written before these fields
    /// existed read as the humanoids' +-0.4.
    #[serde(default = "humanoid_action_low")]
    pub action_low: Vec<f32>,
    #[serde(default = "humanoid_action_high")]
    pub action_high: Vec<f32>,
    pub elapsed_s: f64,
}

const LOG_2PI: f32 = 1.837_877_1;

fn humanoid_action_low() -> Vec<f32> {
    vec![-0.4; 17]
}
fn humanoid_action_high() -> Vec<f32> {
    vec![0.4; 17]
}

impl TrainState {
    /// A checkpoint read from disk is trusted only when every array has the length its
    /// configuration gives it (the configuration's fresh state is the measure), every value is
    /// finite where a NaN would poison training, the action box is ordered, W is row-stochastic
    /// and the update counter is within the run: otherwise the first field that is not is named.
    pub fn check_shapes(&self) -> Result<(), TrainError> {
        let fresh = TrainState::new(self.config.clone())?;
        let bad = |field: &str, problem: String| {
            Err(TrainError::Refused(Refusal::CheckpointField { field: field.to_string(), problem }))
        };
        let len = |field: &str, got: usize, want: usize| -> Result<(), TrainError> {
            if got != want { bad(field, format!("{got} values where the configuration needs {want}")) } else { Ok(()) }
        };
        let finite32 = |field: &str, xs: &[f32]| -> Result<(), TrainError> {
            if let Some(i) = xs.iter().position(|x| !x.is_finite()) {
                return bad(field, format!("entry {i} is {}", xs[i]));
            }
            Ok(())
        };
        let net = |field: &str, got: &Mlp, want: &Mlp| -> Result<(), TrainError> {
            if got.shape.0 != want.shape.0 {
                return bad(
                    &format!("{field}.shape"),
                    format!("{:?} where the configuration gives {:?}", got.shape.0, want.shape.0),
                );
            }
            len(&format!("{field}.params"), got.params.len(), want.params.len())?;
            finite32(&format!("{field}.params"), &got.params)
        };
        let adam = |field: &str, got: &Adam, want: &Adam| -> Result<(), TrainError> {
            len(&format!("{field}.m"), got.m.len(), want.m.len())?;
            len(&format!("{field}.v"), got.v.len(), want.v.len())
        };
        let rms = |field: &str, got: &RunningMeanStd, want: &RunningMeanStd| -> Result<(), TrainError> {
            len(&format!("{field}.mean"), got.mean.len(), want.mean.len())?;
            len(&format!("{field}.var"), got.var.len(), want.var.len())?;
            if got.var.iter().chain(&got.mean).any(|x| !x.is_finite()) || got.var.iter().any(|&v| v < 0.0) {
                return bad(field, "a non-finite mean or a negative or non-finite variance".into());
            }
            Ok(())
        };
        net("actor", &self.actor, &fresh.actor)?;
        len("log_std", self.log_std.len(), fresh.log_std.len())?;
        finite32("log_std", &self.log_std)?;
        len("critics", self.critics.len(), fresh.critics.len())?;
        for (i, (c, f)) in self.critics.iter().zip(&fresh.critics).enumerate() {
            net(&format!("critics[{i}]"), c, f)?;
        }
        adam("actor_opt", &self.actor_opt, &fresh.actor_opt)?;
        len("critic_opts", self.critic_opts.len(), fresh.critic_opts.len())?;
        for (i, (c, f)) in self.critic_opts.iter().zip(&fresh.critic_opts).enumerate() {
            adam(&format!("critic_opts[{i}]"), c, f)?;
        }
        rms("obs_rms", &self.obs_rms, &fresh.obs_rms)?;
        len("ret_rms", self.ret_rms.len(), fresh.ret_rms.len())?;
        for (i, (r, f)) in self.ret_rms.iter().zip(&fresh.ret_rms).enumerate() {
            rms(&format!("ret_rms[{i}]"), r, f)?;
        }
        if self.objectives != fresh.objectives {
            return bad(
                "objectives",
                format!("{:?} where the configuration gives {:?}", self.objectives, fresh.objectives),
            );
        }
        len("adv_weights", self.adv_weights.len(), fresh.adv_weights.len())?;
        len("w", self.w.len(), fresh.w.len())?;
        let k = self.objectives.len();
        for (i, row) in self.w.chunks(k.max(1)).enumerate() {
            if row.iter().any(|x| !x.is_finite() || *x < 0.0) || (row.iter().sum::<f64>() - 1.0).abs() > 1e-6 {
                return bad("w", format!("row {i} is not a probability vector (non-negative, summing to 1)"));
            }
        }
        len("action_low", self.action_low.len(), fresh.action_low.len())?;
        len("action_high", self.action_high.len(), fresh.action_high.len())?;
        if let Some(j) = (0..self.action_low.len())
            .find(|&j| self.action_low[j].partial_cmp(&self.action_high[j]).is_none_or(|o| o.is_gt()))
        {
            return bad(
                "action_low",
                format!("entry {j} ({}) is not below action_high's ({})", self.action_low[j], self.action_high[j]),
            );
        }
        if self.update > self.config.num_updates() {
            return bad("update", format!("{} is past the run's {} updates", self.update, self.config.num_updates()));
        }
        match (&self.aols, &fresh.aols) {
            (None, None) => {}
            (Some(a), Some(_)) => {
                len("aols.objectives", a.objectives, k)?;
                let rows = a.values.iter().chain(&a.visited).chain(a.queue.iter().map(|c| &c.w));
                if let Some(r) = rows.into_iter().find(|r| r.len() != k) {
                    return bad("aols", format!("a vector of {} values where the run has {k} objectives", r.len()));
                }
            }
            (got, _) => {
                return bad(
                    "aols",
                    format!(
                        "{} where the algorithm {}",
                        if got.is_some() { "present" } else { "missing" },
                        if got.is_some() { "keeps none" } else { "keeps one" }
                    ),
                );
            }
        }
        Ok(())
    }

    pub fn new(config: PpoConfig) -> Result<TrainState, TrainError> {
        config.validate()?;
        let kind = config.kind()?;
        let obj = mow_core::objectives::index_of(kind.objectives(), &config.objective).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(config.seed ^ 0xa11ce);
        let act = config.activation;
        // The sizes and the action bounds are the env's (348 observations, 17 actuators in
        // +-0.4 for the humanoids with Gymnasium's default arguments).
        let env = crate::env::Env::new(kind)?;
        let (obs, acts) = (env.obs_dim(), env.act_dim());
        let (action_low, action_high) = env.action_bounds();
        // ppo-pref: the networks' input is the normalised observation, then the preference.
        let net_in = obs + if config.preference_conditioned() { kind.objectives().len() } else { 0 };
        let mut a_sizes = vec![net_in];
        a_sizes.extend(&config.actor_hidden);
        a_sizes.push(acts);
        let mut c_sizes = vec![net_in];
        c_sizes.extend(&config.critic_hidden);
        c_sizes.push(1);
        let gain = 2f32.sqrt();
        let actor = Mlp::orthogonal(Shape(a_sizes), act, gain, 0.01, &mut rng);
        let n_env_obj = kind.objectives().len();
        // Single-objective PPO trains one critic; the multi-objective algorithms one per
        // objective of the env, in the env's order.
        let objectives: Vec<usize> = if config.multi_objective() { (0..n_env_obj).collect() } else { vec![obj] };
        let critics: Vec<Mlp> =
            objectives.iter().map(|_| Mlp::orthogonal(Shape(c_sizes.clone()), act, gain, 1.0, &mut rng)).collect();
        let actor_opt = Adam::new(actor.params.len() + acts, config.learning_rate, config.adam_eps);
        let critic_opts =
            critics.iter().map(|c| Adam::new(c.params.len(), config.learning_rate, config.adam_eps)).collect();
        let k = objectives.len();
        let mut w = vec![0.0f64; k * k];
        for i in 0..k {
            w[i * k + i] = 1.0;
        }
        let adv_weights: Vec<f32> = match (&config.weights, config.algo) {
            (Some(ws), Algo::PpoLinear) => ws.iter().map(|&x| x as f32).collect(),
            _ => vec![1.0; 1].into_iter().chain(std::iter::repeat_n(0.0, k - 1)).collect(),
        };
        if let (Some(ws), Algo::PpoLinear) = (&config.weights, config.algo) {
            for i in 0..k {
                w[i * k..(i + 1) * k].copy_from_slice(ws);
            }
        }
        let aols = match config.algo {
            Algo::PpoMw => {
                let mut a = crate::algo::ols::Aols::new(k, config.aols_eps, config.max_values, false);
                a.own_weight_rule = config.marginal_rule == MarginalRule::OwnWeight;
                a.own_weight_floor = config.marginal_floor;
                a.max_visited = config.aols_window.saturating_mul(k);
                a.solver = config.aols_solver;
                a.pin_extremes = config.aols_pin_extremes;
                Some(a)
            }
            Algo::PpoCcs => Some(crate::algo::ols::Aols::new(k, 0.0, config.max_values, true)),
            _ => None,
        };
        Ok(TrainState {
            update: 0,
            global_step: 0,
            log_std: vec![config.init_log_std; acts],
            actor,
            critics,
            actor_opt,
            critic_opts,
            obs_rms: RunningMeanStd::new(obs),
            ret_rms: vec![RunningMeanStd::new(1); k],
            objectives,
            adv_weights,
            w,
            aols,
            converged_for: 0,
            action_low: action_low.to_vec(),
            action_high: action_high.to_vec(),
            elapsed_s: 0.0,
            config,
        })
    }

    /// Observation size (the normaliser's).
    pub fn obs_dim(&self) -> usize {
        self.obs_rms.mean.len()
    }

    /// Preference size: the env's objective count for `ppo-pref`, else 0.
    pub fn pref_dim(&self) -> usize {
        // The trained objectives (every objective of the env for ppo-pref); not the return
        // statistics, which a rollout holds apart while it runs.
        if self.config.preference_conditioned() { self.objectives.len() } else { 0 }
    }

    /// The networks' input size: the observation, then the preference (the actor's inputs).
    pub fn net_inputs(&self) -> usize {
        self.actor.shape.0[0]
    }

    /// Action size (the actor's output).
    pub fn act_dim(&self) -> usize {
        self.log_std.len()
    }

    fn normalise_obs(&self, raw: &[f64], out: &mut [f32]) {
        normalise_with(&self.obs_rms, self.config.obs_clip, raw, out);
    }

    /// The frozen policy of this state, as it would be exported.
    pub fn snapshot(&self) -> PolicySnapshot {
        let kind = self.config.kind().expect("validated");
        let n = kind.objectives().len();
        // The blob carries one critic per objective of the env. Objectives without a trained
        // critic get a zero critic and a unit scale; W is the identity (single-objective PPO).
        let mut critics = Vec::with_capacity(n);
        let mut scale = vec![1.0f32; n];
        for (j, scale_j) in scale.iter_mut().enumerate() {
            match self.objectives.iter().position(|&o| o == j) {
                Some(k) => {
                    let mut c = self.critics[k].to_params();
                    let s = self.ret_rms[k].std(1e-8)[0] as f32;
                    if self.config.multi_objective() && self.config.value_units == ValueUnits::Original {
                        // W works in original units: the scale is folded into the critic's
                        // last layer, so that the blob's critics, and Y = W V, read in original
                        // units (and the value scale is 1).
                        let last = c.layers.last_mut().expect("a critic has layers");
                        last.weight.iter_mut().chain(last.bias.iter_mut()).for_each(|p| *p *= s);
                    } else {
                        *scale_j = s;
                    }
                    critics.push(c);
                }
                None => {
                    let mut zero = self.critics[0].to_params();
                    for l in zero.layers.iter_mut() {
                        l.weight.iter_mut().for_each(|w| *w = 0.0);
                        l.bias.iter_mut().for_each(|b| *b = 0.0);
                    }
                    critics.push(zero);
                }
            }
        }
        let mut actor = self.actor.to_params();
        let (shift, pscale) = self.config.pref_affine(self.pref_dim());
        if self.pref_dim() > 0 && (shift, pscale) != (0.0, 1.0) {
            // The networks took the standardised preference; the blob's take it raw.
            for net in std::iter::once(&mut actor).chain(critics.iter_mut()) {
                fold_pref_input(net, self.obs_dim(), self.pref_dim(), shift, pscale);
            }
        }
        let mut w = vec![0.0f32; n * n];
        if self.w.len() == n * n && self.objectives.len() == n {
            w = self.w.iter().map(|&x| x as f32).collect();
        } else {
            for i in 0..n {
                w[i * n + i] = 1.0;
            }
        }
        PolicySnapshot {
            env: kind.blob_id(),
            activation: self.config.activation,
            obs_mean: self.obs_rms.mean.iter().map(|&m| m as f32).collect(),
            obs_inv_std: self.obs_rms.var.iter().map(|&v| mow_core::nn::inv_std(v as f32, 1e-8)).collect(),
            obs_clip: self.config.obs_clip,
            action_low: self.action_low.clone(),
            action_high: self.action_high.clone(),
            actor,
            log_std: self.log_std.clone(),
            critics,
            w,
            value_scale: scale,
            provenance: SnapshotProvenance {
                env_id: kind.blob_id(),
                algorithm: self.config.algo.name().into(),
                seed: self.config.seed,
                env_steps: self.global_step,
            },
            preference_dim: self.pref_dim(),
        }
    }
}

/// One update's metrics (the fixed names of `metrics.jsonl`, documented in docs/TRAINING.md).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct UpdateMetrics {
    pub update: usize,
    pub global_step: u64,
    pub sps: f64,
    pub time_s: f64,
    pub rollout_s: f64,
    /// Of `rollout_s`, the wall time spent inside the vector env's step (physics and the env
    /// layer on the worker threads).
    pub env_s: f64,
    pub update_s: f64,
    /// Of `update_s`, the wall time of the AOLS step (value vector, S, corners, Q); 0 for PPO.
    pub aols_s: f64,
    pub learning_rate: f32,
    /// Episodes that ended during this update's rollout.
    pub episodes: usize,
    /// Mean return (sum of the `--objective` objective's raw reward) of those episodes; null if
    /// none.
    pub episodic_return: Option<f64>,
    pub episodic_length: Option<f64>,
    /// Mean episode metric of every objective of the env (docs/ENVIRONMENTS.md), by name.
    pub objectives: std::collections::BTreeMap<String, f64>,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    pub approx_kl: f32,
    pub clipfrac: f32,
    pub explained_variance: f32,
    pub grad_norm: f32,
    /// PPO_MW / PPO_CCS / PPO-linear: W after this update (rows: objectives), by name order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub w: Option<Vec<Vec<f64>>>,
    /// PPO_MW / PPO_CCS: |S| (undominated value vectors kept), |Q| (candidate corner weights),
    /// Delta_r (maximal relative improvement; null while unbounded) and the value vector v_k
    /// this update added (in --value-units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub undominated: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub queue: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta_r: Option<f64>,
    /// PPO_MW / PPO_CCS: linear programmes the solver gave up on since the start (their corner
    /// left out of Q for that update; a failed pruning leaves S unpruned).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aols_lp_failures: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_vector: Option<Vec<f64>>,
    /// ppo-pref: per objective, the least-squares slope of the episode metric on the episode's
    /// own weight for that objective, over the episodes that ended this update (null with
    /// fewer than 3 or no spread): positive when more weight buys more of the objective, i.e.
    /// the preference steers the actor.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pref_response: Option<std::collections::BTreeMap<String, Option<f64>>>,
    /// ppo-pref: the episodes that ended this update grouped by the objective their preference
    /// weighs most (the paper's cell `D_i = {w : w_i >= w_j}`, named by objective i; ties go to
    /// the first), each with its count and the mean episode metric of every objective: the
    /// learning curve per preference. Under Dirichlet(1) each cell holds 1/I of the episodes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pref_cells: Option<std::collections::BTreeMap<String, PrefCell>>,
}

/// One cell of [`UpdateMetrics::pref_cells`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PrefCell {
    /// Episodes that ended this update with their preference in the cell.
    pub episodes: usize,
    /// Their mean episode metric per objective (as `objectives`); empty with no episode.
    pub objectives: std::collections::BTreeMap<String, f64>,
}

/// [`UpdateMetrics::pref_cells`] of finished episodes `(length, per-objective sums)` and their
/// preferences.
fn pref_cells(
    kind: crate::env::Robot,
    finished: &[(u32, Vec<f64>)],
    prefs: &[Vec<f32>],
) -> std::collections::BTreeMap<String, PrefCell> {
    let objectives = kind.objectives();
    let mut cells: Vec<(PrefCell, Vec<f64>)> =
        vec![(PrefCell::default(), vec![0.0; objectives.len()]); objectives.len()];
    for ((l, s), p) in finished.iter().zip(prefs) {
        let cell = (0..p.len()).fold(0, |best, j| if p[j] > p[best] { j } else { best });
        let Some((c, sums)) = cells.get_mut(cell) else { continue };
        c.episodes += 1;
        for (j, ob) in objectives.iter().enumerate() {
            sums[j] += ob.metric.summarise(s[j], *l);
        }
    }
    objectives
        .iter()
        .zip(cells)
        .map(|(cell_ob, (mut c, sums))| {
            if c.episodes > 0 {
                for (ob, sum) in objectives.iter().zip(sums) {
                    c.objectives.insert(ob.name.to_string(), sum / c.episodes as f64);
                }
            }
            (cell_ob.name.to_string(), c)
        })
        .collect()
}

/// The seed of the envs' first reset (env i gets this + i). Resumed runs start fresh
/// episodes from a seed that depends on the update index.
pub fn env_seed(cfg: &PpoConfig, update: usize) -> u64 {
    cfg.seed.wrapping_mul(1_000_003).wrapping_add(update as u64 * 7919)
}

/// Runs the PPO loop from `state` until `total_steps`, calling `on_update` after every update
/// (for logging and checkpoints). Deterministic for a given seed and env count.
pub fn train(
    state: &mut TrainState,
    on_update: impl FnMut(&TrainState, &UpdateMetrics) -> Result<(), TrainError> + Send,
) -> Result<(), TrainError> {
    train_with_log(state, on_update, None)
}

/// [`train`], appending every env action the rollouts send to `log` (`steps x envs x act_dim`,
/// after the clip to the env's bounds; the caller sizes it): the benchmark replays them through
/// raw physics.
pub fn train_logging_actions(
    state: &mut TrainState,
    on_update: impl FnMut(&TrainState, &UpdateMetrics) -> Result<(), TrainError> + Send,
    log: &mut Vec<f64>,
) -> Result<(), TrainError> {
    train_with_log(state, on_update, Some(log))
}

fn train_with_log(
    state: &mut TrainState,
    on_update: impl FnMut(&TrainState, &UpdateMetrics) -> Result<(), TrainError> + Send,
    log: Option<&mut Vec<f64>>,
) -> Result<(), TrainError> {
    let cfg = state.config.clone();
    let mut venv = VecEnv::new(cfg.kind()?, cfg.num_envs, cfg.threads)?;
    // The whole loop runs on one of the env workers, so that the rollout's thread steps envs
    // too and the update's two gradient halves go to a waiting worker (no third thread).
    match venv.pool() {
        Some(pool) => pool.install(|| run_updates(state, &mut venv, on_update, log)),
        None => run_updates(state, &mut venv, on_update, log),
    }
}

/// The env side of the loop, carried from one update to the next: the vector env, the cursor
/// over its envs, and the log of env actions when one is kept.
struct Envs<'v> {
    venv: &'v mut VecEnv,
    cur: EnvCursor,
    log: Option<&'v mut Vec<f64>>,
}

/// The loop, one update per turn, each phase a function below in the order it runs.
fn run_updates(
    state: &mut TrainState,
    venv: &mut VecEnv,
    mut on_update: impl FnMut(&TrainState, &UpdateMetrics) -> Result<(), TrainError>,
    log: Option<&mut Vec<f64>>,
) -> Result<(), TrainError> {
    let cfg = state.config.clone();
    let num_updates = cfg.num_updates();
    venv.reset(env_seed(&cfg, state.update))?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed.wrapping_add(0x9e37_79b9 * (state.update as u64 + 1)));
    let cur = EnvCursor::new(state, venv);
    let mut envs = Envs { venv, cur, log };
    let mut buf = RolloutBuffer::new(state, cfg.num_envs, cfg.num_steps);

    while state.update < num_updates {
        let t0 = Instant::now();
        let lr = learning_rate(&cfg, state.update, num_updates);
        state.actor_opt.lr = lr;
        state.critic_opts.iter_mut().for_each(|o| o.lr = lr);

        // 1. Rollout.
        let rollout = collect_rollout(state, &mut envs, &mut buf, &mut rng)?;
        state.global_step += cfg.batch_size() as u64;
        let rollout_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();

        // 2. Advantages and returns per trained objective.
        let (adv, ret) = advantages(state, &buf, &envs.cur);

        // 3. The actor's rows; PPO_MW and PPO_CCS first move W towards the marginal weights.
        let unit = value_units(state);
        if let Some(aols) = &state.aols {
            w_step(&mut state.w, aols, cfg.w_beta);
        }
        let rows = actor_rows(state, &buf, &adv, &unit);

        // 4. Epochs of minibatch updates.
        let losses = optimise(state, &buf, &ret, &rows, &mut rng)?;
        if state.actor.params.iter().chain(&state.log_std).any(|p| !p.is_finite()) {
            return Err(TrainError::NonFinite { update: state.update + 1, what: "an actor parameter" });
        }

        // 5. PPO_MW and PPO_CCS: the policy's value vector joins AOLS's S.
        let t_aols = Instant::now();
        let aols = aols_step(state, &buf, &unit)?;
        let aols_s = t_aols.elapsed().as_secs_f64();
        let update_s = t1.elapsed().as_secs_f64();
        state.update += 1;
        state.elapsed_s += rollout_s + update_s;

        // 6. Metrics, then the caller's logging and checkpoint.
        let timing = Timing { rollout_s, env_s: rollout.env_s, update_s, aols_s };
        let m = update_metrics(state, &buf, &ret, &rollout, &losses, aols, timing, lr);
        on_update(state, &m)?;
        if cfg.stop_after_converged > 0 && state.converged_for >= cfg.stop_after_converged {
            break; // the paper's stopping rule: Delta_r has stayed under eps
        }
    }
    Ok(())
}

/// The learning rate of update `update` (0-based): annealed linearly to 0 over the run.
fn learning_rate(cfg: &PpoConfig, update: usize, num_updates: usize) -> f32 {
    if cfg.anneal_lr { cfg.learning_rate * (1.0 - update as f32 / num_updates as f32) } else { cfg.learning_rate }
}

/// What the loop carries from one update to the next on the env side.
#[derive(Default)]
struct EnvCursor {
    /// The envs' current raw observations, `num_envs x obs_dim` row-major.
    raw_obs: Vec<f64>,
    /// Per env and trained objective: the discounted return so far (reward scaling's input).
    disc_return: Vec<Vec<f64>>,
    /// Per env: every objective's reward summed over its current episode.
    ep_sums: Vec<Vec<f64>>,
    /// Per env: whether its current observation starts an episode.
    ep_start: Vec<bool>,
    /// `ppo-pref`, per env: the preference of its current episode (empty otherwise), and the
    /// generator it draws the next one from when the episode ends.
    pref: Vec<Vec<f32>>,
    pref_rng: Vec<rand::rngs::StdRng>,
}

/// The seed of env `i`'s preference sampler when the envs are reset at update `update`
/// (derived from the run's seed, so a resume draws the same preferences as any other resume
/// from that checkpoint).
fn pref_seed(cfg: &PpoConfig, update: usize, i: usize) -> u64 {
    env_seed(cfg, update) ^ 0x7072_6566_0000_0000u64.wrapping_add(i as u64 * 0x9e37_79b9)
}

/// `--pref-input standardised`: the first layer of a network that took `(w - shift) * scale`
/// made to take `w` itself (each preference column times `scale`, the bias less `shift` times
/// the scaled column), so the blob's networks take the raw preference. Column-major weights,
/// as `Mlp::to_params` writes them: input `c`'s column is `weight[c * outputs..][..outputs]`.
fn fold_pref_input(net: &mut crate::deploy::policy::MlpParams, obs_dim: usize, k: usize, shift: f32, scale: f32) {
    let Some(l) = net.layers.first_mut() else { return };
    let o = l.outputs;
    for c in obs_dim..obs_dim + k {
        for r in 0..o {
            let w = l.weight[c * o + r] * scale;
            l.weight[c * o + r] = w;
            l.bias[r] -= w * shift;
        }
    }
}

/// The networks' input of a preference `w` (`--pref-input`, [`PpoConfig::pref_affine`]).
fn write_pref_input(cfg: &PpoConfig, w: &[f32], out: &mut [f32]) {
    let (shift, scale) = cfg.pref_affine(w.len());
    for (o, &x) in out.iter_mut().zip(w) {
        *o = (x - shift) * scale;
    }
}

/// An episode's preference (`ppo-pref`): with probability `pref_mix` one of `pref_anchors`,
/// chosen uniformly, otherwise a draw of the symmetric Dirichlet of `pref_alpha` over `k`
/// objectives. With `pref_mix` 0 no number is drawn for the choice, so the preferences are
/// those of a run before the mix existed.
fn draw_preference(rng: &mut rand::rngs::StdRng, k: usize, cfg: &PpoConfig) -> Vec<f32> {
    if cfg.pref_mix > 0.0
        && let Some(anchors) = cfg.pref_anchors.as_ref().filter(|a| !a.is_empty())
        && rng.random::<f64>() < cfg.pref_mix
    {
        return anchors[rng.random_range(0..anchors.len())].iter().map(|&x| x as f32).collect();
    }
    draw_dirichlet(rng, k, cfg.pref_alpha)
}

/// A preference drawn from the symmetric Dirichlet of `alpha` over `k` objectives.
fn draw_dirichlet(rng: &mut rand::rngs::StdRng, k: usize, alpha: f64) -> Vec<f32> {
    // Normalised Gamma(alpha, 1) draws: the Dirichlet (rand_distr's Dirichlet wants k >= 2).
    let g = rand_distr::Gamma::new(alpha, 1.0).expect("validated alpha");
    let x: Vec<f64> = (0..k).map(|_| rng.sample(g)).collect();
    let sum: f64 = x.iter().sum();
    if sum > 0.0 && sum.is_finite() { x.iter().map(|v| (v / sum) as f32).collect() } else { vec![1.0 / k as f32; k] }
}

impl EnvCursor {
    fn new(state: &TrainState, venv: &VecEnv) -> EnvCursor {
        let n = venv.num_envs();
        let n_env_obj = venv.kind().objectives().len();
        let k = state.pref_dim();
        let mut pref_rng: Vec<rand::rngs::StdRng> = if k > 0 {
            (0..n).map(|i| rand::rngs::StdRng::seed_from_u64(pref_seed(&state.config, state.update, i))).collect()
        } else {
            Vec::new()
        };
        let pref = pref_rng.iter_mut().map(|r| draw_preference(r, k, &state.config)).collect();
        EnvCursor {
            raw_obs: venv.obs().to_vec(),
            disc_return: vec![vec![0.0; state.objectives.len()]; n],
            ep_sums: vec![vec![0.0; n_env_obj]; n],
            ep_start: vec![true; n],
            pref,
            pref_rng,
        }
    }

    /// Envs `first..first + len`, as a cursor of their own (for an env group).
    fn part(&self, first: usize, len: usize) -> EnvCursor {
        let d = self.raw_obs.len() / self.ep_start.len();
        EnvCursor {
            raw_obs: self.raw_obs[first * d..(first + len) * d].to_vec(),
            disc_return: self.disc_return[first..first + len].to_vec(),
            ep_sums: self.ep_sums[first..first + len].to_vec(),
            ep_start: self.ep_start[first..first + len].to_vec(),
            pref: self.pref.get(first..first + len).map(<[_]>::to_vec).unwrap_or_default(),
            pref_rng: self.pref_rng.get(first..first + len).map(<[_]>::to_vec).unwrap_or_default(),
        }
    }

    /// Writes a group's cursor back over envs `first..`.
    fn join(&mut self, first: usize, part: &EnvCursor) {
        let (d, len) = (self.raw_obs.len() / self.ep_start.len(), part.ep_start.len());
        self.raw_obs[first * d..(first + len) * d].copy_from_slice(&part.raw_obs);
        self.disc_return[first..first + len].clone_from_slice(&part.disc_return);
        self.ep_sums[first..first + len].clone_from_slice(&part.ep_sums);
        self.ep_start[first..first + len].copy_from_slice(&part.ep_start);
        if !part.pref.is_empty() {
            self.pref[first..first + len].clone_from_slice(&part.pref);
            self.pref_rng[first..first + len].clone_from_slice(&part.pref_rng);
        }
    }
}

/// One update's rollout. Column `t * num_envs + i` is env i's step t.
pub struct RolloutBuffer {
    pub num_envs: usize,
    pub num_steps: usize,
    /// The networks' inputs, `net_inputs x batch`: the normalised observation, then (ppo-pref)
    /// the episode's preference.
    pub obs: DMatrix<f32>,
    /// Sampled actions before the env's clip to its bounds, `act_dim x batch`.
    pub act: DMatrix<f32>,
    /// log pi(a | s) under the rollout's policy.
    pub logp: Vec<f32>,
    /// Per trained objective: the reward divided by the running std of its discounted return
    /// and clipped to `reward_clip`, plus `gamma V(final observation)` where the episode hit its
    /// time limit (and `gamma V(s_t)` for a held rate at a termination).
    pub rew: Vec<Vec<f32>>,
    /// Per trained objective: the critic's value of the step's observation.
    pub val: Vec<Vec<f32>>,
    /// The episode ended with this step (terminated or truncated): GAE stops here.
    pub done: Vec<bool>,
    /// The step's observation is the first of an episode.
    pub start: Vec<bool>,
}

impl RolloutBuffer {
    fn new(state: &TrainState, num_envs: usize, num_steps: usize) -> RolloutBuffer {
        let batch = num_envs * num_steps;
        let k = state.objectives.len();
        RolloutBuffer {
            num_envs,
            num_steps,
            obs: DMatrix::zeros(state.net_inputs(), batch),
            act: DMatrix::zeros(state.act_dim(), batch),
            logp: vec![0.0; batch],
            rew: vec![vec![0.0; batch]; k],
            val: vec![vec![0.0; batch]; k],
            done: vec![false; batch],
            start: vec![false; batch],
        }
    }

    /// A buffer of no steps (a placeholder while a worker holds the real one).
    fn empty() -> RolloutBuffer {
        RolloutBuffer {
            num_envs: 0,
            num_steps: 0,
            obs: DMatrix::zeros(0, 0),
            act: DMatrix::zeros(0, 0),
            logp: Vec::new(),
            rew: Vec::new(),
            val: Vec::new(),
            done: Vec::new(),
            start: Vec::new(),
        }
    }

    /// Copies a group's buffer (its envs from `first`) into this one's columns.
    fn scatter(&mut self, part: &RolloutBuffer, first: usize) {
        let (n, p) = (self.num_envs, part.num_envs);
        for t in 0..self.num_steps {
            let (to, from) = (t * n + first, t * p);
            self.obs.columns_mut(to, p).copy_from(&part.obs.columns(from, p));
            self.act.columns_mut(to, p).copy_from(&part.act.columns(from, p));
            self.logp[to..to + p].copy_from_slice(&part.logp[from..from + p]);
            for (r, pr) in self.rew.iter_mut().zip(&part.rew) {
                r[to..to + p].copy_from_slice(&pr[from..from + p]);
            }
            self.done[to..to + p].copy_from_slice(&part.done[from..from + p]);
            self.start[to..to + p].copy_from_slice(&part.start[from..from + p]);
        }
    }
}

/// An episode that ended in a rollout: (step, env, length, every objective's reward sum, its
/// preference (ppo-pref; else empty)).
type FinishedEpisode = (usize, usize, u32, Vec<f64>, Vec<f32>);

/// What a rollout reports besides its buffer.
struct RolloutStats {
    /// Episodes that ended, in step order (and env order within a step): their length and
    /// every objective's reward sum.
    finished: Vec<(u32, Vec<f64>)>,
    /// ppo-pref: the preference of each of `finished`, in its order (empty otherwise).
    finished_pref: Vec<Vec<f32>>,
    /// Wall time inside the envs' step (with env groups: the mean over the groups).
    env_s: f64,
}

/// The running statistics a rollout moves: the observation normaliser and, per trained
/// objective, the statistics of its discounted return (reward scaling).
struct RolloutRms {
    obs: RunningMeanStd,
    ret: Vec<RunningMeanStd>,
}

/// What stepping a group of envs needs: [`VecEnv`] (every env, on the worker threads) and
/// [`EnvGroup`] (a slice of them, on the calling thread).
trait Stepper {
    fn step_all(&mut self, actions: &[f64]) -> Result<(), EnvError>;
    fn steps(&self) -> &[EnvStep];
    fn current_obs(&self) -> &[f64];
    fn last_obs(&self) -> &[f64];
}

/// Both steppers have the same four methods under other names.
macro_rules! impl_stepper {
    ($($t:ty),*) => {$(
        impl Stepper for $t {
            fn step_all(&mut self, actions: &[f64]) -> Result<(), EnvError> {
                self.step(actions).map(|_| ())
            }
            fn steps(&self) -> &[EnvStep] {
                self.last_steps()
            }
            fn current_obs(&self) -> &[f64] {
                self.obs()
            }
            fn last_obs(&self) -> &[f64] {
                self.final_obs()
            }
        }
    )*};
}
impl_stepper!(VecEnv, EnvGroup<'_>);

impl<T: Stepper> Stepper for &mut T {
    fn step_all(&mut self, actions: &[f64]) -> Result<(), EnvError> {
        (**self).step_all(actions)
    }
    fn steps(&self) -> &[EnvStep] {
        (**self).steps()
    }
    fn current_obs(&self) -> &[f64] {
        (**self).current_obs()
    }
    fn last_obs(&self) -> &[f64] {
        (**self).last_obs()
    }
}

/// What one group's loop hands back besides its buffer. Env indices are the vector env's.
#[derive(Default)]
struct GroupOut {
    /// (step, env, length, reward sums) of every episode that ended.
    finished: Vec<FinishedEpisode>,
    env_s: f64,
    /// Per step with time-limit truncations: the step, the truncated envs and their final
    /// observations normalised as at that step (their values are added after the rollout).
    truncations: Vec<(usize, Vec<usize>, Vec<f32>)>,
    /// (step, env) of every termination (for the held rates).
    terminations: Vec<(usize, usize)>,
    /// With env groups: each step's raw observations (before the step) and discounted
    /// returns (after it, per objective then env), for the shared statistics' replay.
    obs_history: Vec<f64>,
    ret_history: Vec<f64>,
    /// The env actions sent, `steps x envs x act_dim`, when the state logs them.
    actions: Vec<f64>,
}

fn normalise_with(rms: &RunningMeanStd, clip: f32, raw: &[f64], out: &mut [f32]) {
    // One output per observation entry: a slice off by the preference's width would otherwise
    // pass unnoticed (the zip below stops at the shorter).
    debug_assert_eq!(out.len(), raw.len(), "normalise: {} outputs for {} observation entries", out.len(), raw.len());
    let clip = clip as f64;
    for (j, (o, &x)) in out.iter_mut().zip(raw).enumerate() {
        let z = (x - rms.mean[j]) / (rms.var[j] + 1e-8).sqrt();
        *o = z.clamp(-clip, clip) as f32;
    }
}

/// Runs `f` over `0..n`, spread over the worker threads (at least `min_len` items per task)
/// when the caller is one of them.
fn par_map<T: Send>(n: usize, min_len: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    use rayon::prelude::*;
    if rayon::current_thread_index().is_some() {
        (0..n).into_par_iter().with_min_len(min_len).map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// Phase 1: `num_envs x num_steps` steps of the Gaussian actor, then every trained objective's
/// value of every step's observation. Observations are normalised by running statistics
/// (updated before each step); each trained objective's reward is scaled by the running std of
/// its discounted return; a time-limit truncation adds the bootstrap `gamma V(final
/// observation)` to the reward, since GAE stops at every episode end.
///
/// With `env_groups` 1 (the default) every env steps together and the statistics take all
/// envs' observations each step. With G > 1 the envs run in G groups, each on its own worker
/// thread with no barrier between the groups' steps (as EnvPool does): a group normalises and
/// scales with the statistics of the rollout's start updated by its own envs only and samples
/// from its own generator; at the rollout's end the shared statistics replay every step's
/// observations and returns of all envs in lockstep order. The numbers depend on G, never on
/// the thread count.
fn collect_rollout(
    state: &mut TrainState,
    envs: &mut Envs<'_>,
    buf: &mut RolloutBuffer,
    rng: &mut rand::rngs::StdRng,
) -> Result<RolloutStats, TrainError> {
    let groups = state.config.env_groups.max(1);
    let n = buf.num_envs;
    let log_actions = envs.log.is_some();
    let outs = if groups == 1 {
        // Lockstep: one worker over every env, with the state's own statistics, cursor,
        // buffer and generator (moved in, and back out after).
        let mut w = Worker {
            env: &mut *envs.venv,
            first: 0,
            cur: std::mem::take(&mut envs.cur),
            buf: std::mem::replace(buf, RolloutBuffer::empty()),
            rms: RolloutRms {
                obs: std::mem::replace(&mut state.obs_rms, RunningMeanStd::new(0)),
                ret: std::mem::take(&mut state.ret_rms),
            },
            rng: rng.clone(),
            keep_history: false,
            log_actions,
        };
        let out = roll_group(state, &mut w);
        (state.obs_rms, state.ret_rms) = (w.rms.obs, w.rms.ret);
        (envs.cur, *buf, *rng) = (w.cur, w.buf, w.rng);
        let out = out?;
        if let Some(log) = envs.log.as_mut() {
            log.extend_from_slice(&out.actions);
        }
        vec![out]
    } else {
        // Env groups: one worker per group, each with its own copy of the statistics and a
        // generator seeded from the rollout's, on the worker threads.
        let per = n / groups;
        let seeds: Vec<u64> = (0..groups).map(|_| rng.random()).collect();
        let shared = &*state;
        let mut workers: Vec<Worker<EnvGroup<'_>>> = envs
            .venv
            .groups(groups)?
            .into_iter()
            .zip(seeds)
            .map(|(g, seed)| Worker {
                first: g.first,
                cur: envs.cur.part(g.first, per),
                buf: RolloutBuffer::new(shared, per, buf.num_steps),
                rms: RolloutRms { obs: shared.obs_rms.clone(), ret: shared.ret_rms.clone() },
                rng: rand::rngs::StdRng::seed_from_u64(seed),
                keep_history: true,
                log_actions,
                env: g,
            })
            .collect();
        let results: Vec<Result<GroupOut, TrainError>> = if rayon::current_thread_index().is_some() {
            use rayon::prelude::*;
            workers.par_iter_mut().map(|w| roll_group(shared, w)).collect()
        } else {
            workers.iter_mut().map(|w| roll_group(shared, w)).collect()
        };
        let mut outs = Vec::with_capacity(groups);
        for (w, r) in workers.iter().zip(results) {
            envs.cur.join(w.first, &w.cur);
            buf.scatter(&w.buf, w.first);
            outs.push(r?);
        }
        drop(workers);
        replay_statistics(state, &outs, buf.num_steps, per);
        if let Some(log) = envs.log.as_mut() {
            // In lockstep order: each step's actions of every group, group order being env order.
            let a = state.act_dim();
            for t in 0..buf.num_steps {
                for out in &outs {
                    log.extend_from_slice(&out.actions[t * per * a..(t + 1) * per * a]);
                }
            }
        }
        outs
    };
    finish_values(state, buf, &outs);
    let mut finished: Vec<FinishedEpisode> = outs.iter().flat_map(|o| o.finished.clone()).collect();
    finished.sort_by_key(|f| (f.0, f.1));
    let finished_pref = if state.pref_dim() > 0 { finished.iter().map(|f| f.4.clone()).collect() } else { Vec::new() };
    Ok(RolloutStats {
        finished: finished.into_iter().map(|(_, _, l, s, _)| (l, s)).collect(),
        finished_pref,
        env_s: outs.iter().map(|o| o.env_s).sum::<f64>() / outs.len() as f64,
    })
}

/// Env groups: the shared statistics take every step's observations, then every step's
/// returns, of all envs in lockstep order (group order is env order).
fn replay_statistics(state: &mut TrainState, outs: &[GroupOut], steps: usize, per: usize) {
    let d = state.obs_dim();
    let k_obj = state.ret_rms.len();
    let mut rows = Vec::with_capacity(outs.len() * per * d);
    for t in 0..steps {
        rows.clear();
        for out in outs {
            rows.extend_from_slice(&out.obs_history[t * per * d..(t + 1) * per * d]);
        }
        state.obs_rms.update(&rows);
    }
    let mut rets = Vec::with_capacity(outs.len() * per);
    for t in 0..steps {
        for k in 0..k_obj {
            rets.clear();
            for out in outs {
                rets.extend_from_slice(&out.ret_history[(t * k_obj + k) * per..(t * k_obj + k + 1) * per]);
            }
            state.ret_rms[k].update(&rets);
        }
    }
}

/// After the rollout: the critics' values of every step's observation, one step's `num_envs`
/// columns at a time exactly as a pass inside the loop would make them (so the numbers do not
/// depend on when), the steps spread over the worker threads; then the bootstraps that need
/// them (time-limit truncations, held rates).
fn finish_values(state: &TrainState, buf: &mut RolloutBuffer, outs: &[GroupOut]) {
    let (n, d) = (buf.num_envs, state.net_inputs());
    let critics: Vec<&Mlp> = state.critics.iter().collect();
    let stacked = crate::algo::nn::stack(&critics);
    let obs = buf.obs.as_slice();
    let per_step = par_map(buf.num_steps, 8, |t| {
        let x = DMatrix::from_column_slice(d, n, &obs[t * n * d..(t + 1) * n * d]);
        crate::algo::nn::forward_many(&critics, stacked.as_ref(), &x)
            .into_iter()
            .map(|c| c.output.as_slice().to_vec())
            .collect::<Vec<Vec<f32>>>()
    });
    for (t, vs) in per_step.iter().enumerate() {
        for (k, v) in vs.iter().enumerate() {
            buf.val[k][t * n..(t + 1) * n].copy_from_slice(v);
        }
    }
    let gamma = state.config.gamma as f32;
    // Time-limit truncation: every objective bootstraps from the value of the episode's final
    // observation (one pass per step, over that step's truncated envs).
    let mut truncations: Vec<&(usize, Vec<usize>, Vec<f32>)> = outs.iter().flat_map(|o| &o.truncations).collect();
    truncations.sort_by_key(|tr| tr.0);
    for (t, envs, fin) in truncations {
        let xf = DMatrix::from_column_slice(d, envs.len(), fin);
        for (k, critic) in state.critics.iter().enumerate() {
            let v = critic.forward(&xf).output;
            for (q, &i) in envs.iter().enumerate() {
                buf.rew[k][t * n + i] += gamma * v[(0, q)];
            }
        }
    }
    // A termination does not end a rate objective (with `rates_continue_at_termination`): its
    // last rate is held, r + gamma V(s_t), whose fixed point is r / (1 - gamma). The critic at
    // the (never trained on) terminal observation is not used: it extrapolates.
    let kind = state.config.kind().expect("validated");
    for (k, &o) in state.objectives.iter().enumerate() {
        let rate = state.config.rates_continue_at_termination
            && kind.objectives()[o].metric == mow_core::objectives::EpisodeMetric::MeanPerStep;
        if rate {
            for &(t, i) in outs.iter().flat_map(|o| &o.terminations) {
                buf.rew[k][t * n + i] += gamma * buf.val[k][t * n + i];
            }
        }
    }
}

/// One worker of a rollout: the envs it steps (every env of the vector env in lockstep, or
/// one group of them), their cursor and buffer, the running statistics it normalises and
/// scales with, and its generator. Lockstep is the one-worker case of env groups.
struct Worker<S> {
    env: S,
    /// The vector env's index of the worker's first env.
    first: usize,
    cur: EnvCursor,
    buf: RolloutBuffer,
    rms: RolloutRms,
    rng: rand::rngs::StdRng,
    /// Keep each step's raw observations and returns (env groups: the shared statistics
    /// replay them after the rollout).
    keep_history: bool,
    /// Keep the env actions sent (for the benchmark's replay).
    log_actions: bool,
}

/// The loop of one worker's envs for `buf.num_steps` steps.
fn roll_group(state: &TrainState, w: &mut Worker<impl Stepper>) -> Result<GroupOut, TrainError> {
    let (first, keep_history, logging) = (w.first, w.keep_history, w.log_actions);
    let (env, cur, buf, rms, rng) = (&mut w.env, &mut w.cur, &mut w.buf, &mut w.rms, &mut w.rng);
    let cfg = &state.config;
    // The networks' input per env: the normalised observation, then the episode's preference.
    // (The normaliser is in `rms` while the rollout runs, so the sizes come from the buffer.)
    let (n, net_in, act_dim) = (buf.num_envs, buf.obs.nrows(), state.act_dim());
    let pref_dim = state.pref_dim();
    let obs_dim = net_in - pref_dim;
    let (gamma, k_obj) = (cfg.gamma, state.objectives.len());
    let n_env_obj = cfg.kind()?.objectives().len();
    let std: Vec<f32> = state.log_std.iter().map(|l| l.exp()).collect();
    let log_std_sum: f32 = state.log_std.iter().sum();
    let mut norm_obs = vec![0.0f32; n * net_in];
    let mut env_actions = vec![0.0f64; n * act_dim];
    let mut out = GroupOut::default();
    let mut rets = vec![0.0f64; n];

    for t in 0..buf.num_steps {
        for i in 0..n {
            buf.start[t * n + i] = cur.ep_start[i];
        }
        if keep_history {
            out.obs_history.extend_from_slice(&cur.raw_obs);
        }
        rms.obs.update(&cur.raw_obs);
        for i in 0..n {
            normalise_with(
                &rms.obs,
                cfg.obs_clip,
                &cur.raw_obs[i * obs_dim..(i + 1) * obs_dim],
                &mut norm_obs[i * net_in..i * net_in + obs_dim],
            );
            if pref_dim > 0 {
                write_pref_input(cfg, &cur.pref[i], &mut norm_obs[i * net_in + obs_dim..(i + 1) * net_in]);
            }
        }
        let x = DMatrix::from_column_slice(net_in, n, &norm_obs);
        let mean = state.actor.forward(&x).output;
        buf.obs.columns_mut(t * n, n).copy_from(&x);
        for i in 0..n {
            let col = t * n + i;
            let mut logp = 0.0f32;
            for j in 0..act_dim {
                let eps: f32 = rng.sample(StandardNormal);
                let a = mean[(j, i)] + std[j] * eps;
                buf.act[(j, col)] = a;
                logp += -0.5 * eps * eps;
                env_actions[i * act_dim + j] = a.clamp(state.action_low[j], state.action_high[j]) as f64;
            }
            buf.logp[col] = logp - log_std_sum - 0.5 * act_dim as f32 * LOG_2PI;
        }
        if logging {
            out.actions.extend_from_slice(&env_actions);
        }
        let te = Instant::now();
        env.step_all(&env_actions)?;
        let steps = env.steps();
        out.env_s += te.elapsed().as_secs_f64();
        cur.raw_obs.copy_from_slice(env.current_obs());
        let mut truncated = Vec::new();
        for (i, s) in steps.iter().enumerate() {
            for (e, v) in cur.ep_sums[i].iter_mut().zip(&s.vector) {
                *e += v;
            }
            for (k, &o) in state.objectives.iter().enumerate() {
                let r = s.vector[o];
                cur.disc_return[i][k] = cur.disc_return[i][k] * gamma * (1.0 - s.terminated as u8 as f64) + r;
            }
            if s.truncated && !s.terminated {
                truncated.push(i);
            }
            if s.terminated {
                out.terminations.push((t, first + i));
            }
            if s.done() {
                let sums = std::mem::replace(&mut cur.ep_sums[i], vec![0.0; n_env_obj]);
                let pref = cur.pref.get(i).cloned().unwrap_or_default();
                out.finished.push((t, first + i, s.episode_len, sums, pref));
            }
        }
        // Reward scaling: each objective's reward over the running std of its discounted return.
        for k in 0..k_obj {
            rets.iter_mut().zip(&cur.disc_return).for_each(|(r, d)| *r = d[k]);
            if keep_history {
                out.ret_history.extend_from_slice(&rets);
            }
            rms.ret[k].update(&rets);
            let sd = rms.ret[k].std(1e-8)[0];
            for (i, s) in steps.iter().enumerate() {
                let r = s.vector[state.objectives[k]] / sd;
                buf.rew[k][t * n + i] = (r as f32).clamp(-cfg.reward_clip, cfg.reward_clip);
            }
        }
        if !truncated.is_empty() {
            let mut fin = vec![0.0f32; truncated.len() * net_in];
            for (q, &i) in truncated.iter().enumerate() {
                normalise_with(
                    &rms.obs,
                    cfg.obs_clip,
                    &env.last_obs()[i * obs_dim..(i + 1) * obs_dim],
                    &mut fin[q * net_in..q * net_in + obs_dim],
                );
                if pref_dim > 0 {
                    // The final observation's value under the episode's own preference.
                    write_pref_input(cfg, &cur.pref[i], &mut fin[q * net_in + obs_dim..(q + 1) * net_in]);
                }
            }
            out.truncations.push((t, truncated.iter().map(|i| first + i).collect(), fin));
        }
        for (i, s) in steps.iter().enumerate() {
            buf.done[t * n + i] = s.done();
            if s.done() {
                cur.disc_return[i].iter_mut().for_each(|r| *r = 0.0);
                if pref_dim > 0 {
                    // The next episode's preference.
                    cur.pref[i] = draw_preference(&mut cur.pref_rng[i], pref_dim, cfg);
                }
            }
            cur.ep_start[i] = s.done();
        }
    }
    Ok(out)
}

/// Phase 2: GAE advantages and returns of every trained objective, bootstrapped at the
/// rollout's end from the value of each env's current observation.
fn advantages(state: &TrainState, buf: &RolloutBuffer, cur: &EnvCursor) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let (n, obs_dim, net_in) = (buf.num_envs, state.obs_dim(), state.net_inputs());
    let raw_obs = &cur.raw_obs;
    let mut last_norm = vec![0.0f32; n * net_in];
    for i in 0..n {
        state.normalise_obs(&raw_obs[i * obs_dim..(i + 1) * obs_dim], &mut last_norm[i * net_in..i * net_in + obs_dim]);
        if net_in > obs_dim {
            write_pref_input(&state.config, &cur.pref[i], &mut last_norm[i * net_in + obs_dim..(i + 1) * net_in]);
        }
    }
    let xl = DMatrix::from_column_slice(net_in, n, &last_norm);
    let (mut adv, mut ret) = (Vec::new(), Vec::new());
    for (k, critic) in state.critics.iter().enumerate() {
        let last_v = critic.forward(&xl).output;
        let last: Vec<f32> = (0..n).map(|i| last_v[(0, i)]).collect();
        let (a, r) = gae(&buf.rew[k], &buf.val[k], &buf.done, &last, state.config.gamma, state.config.gae_lambda);
        adv.push(a);
        ret.push(r);
    }
    (adv, ret)
}

/// GAE(lambda) of one objective over a rollout of `last_val.len()` envs (column `t * n + i` is
/// env i's step t): `delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t)` and
/// `A_t = delta_t + gamma lambda (1 - done_t) A_{t+1}`; the return is `A_t + V(s_t)`.
/// `last_val[i]` is V of env i's observation after the rollout's last step. A truncated
/// episode's bootstrap is already in its last reward ([`RolloutBuffer::rew`]).
pub fn gae(rew: &[f32], val: &[f32], done: &[bool], last_val: &[f32], gamma: f64, lambda: f64) -> (Vec<f32>, Vec<f32>) {
    let n = last_val.len();
    let t_len = rew.len() / n;
    let (mut adv, mut ret) = (vec![0.0f32; rew.len()], vec![0.0f32; rew.len()]);
    for (i, &last) in last_val.iter().enumerate() {
        let mut gae = 0.0f32;
        for t in (0..t_len).rev() {
            let col = t * n + i;
            let next_v = if t + 1 == t_len { last } else { val[col + n] };
            let nonterminal = if done[col] { 0.0 } else { 1.0 };
            let delta = rew[col] + gamma as f32 * next_v * nonterminal - val[col];
            gae = delta + (gamma * lambda) as f32 * nonterminal * gae;
            adv[col] = gae;
            ret[col] = gae + val[col];
        }
    }
    (adv, ret)
}

/// Per trained objective, the factor from the critic's normalised value to W's units:
/// the running return std with `--value-units original`, else 1.
fn value_units(state: &TrainState) -> Vec<f64> {
    (0..state.objectives.len())
        .map(|j| if state.config.value_units == ValueUnits::Original { state.ret_rms[j].std(1e-8)[0] } else { 1.0 })
        .collect()
}

/// Phase 3a (PPO_MW, PPO_CCS): every row of W (`I x I`, row-major) moves towards its
/// objective's marginal weight, `W_i <- (1 - beta) W_i + beta m_i`; a row whose cell of Q holds
/// no candidate stays where it is.
pub fn w_step(w: &mut [f64], aols: &crate::algo::ols::Aols, beta: f64) {
    let k = aols.objectives;
    for i in 0..k {
        let current: Vec<f64> = w[i * k..(i + 1) * k].to_vec();
        let m = aols.marginal_weight(i).unwrap_or(current);
        crate::algo::ols::update_row(&mut w[i * k..(i + 1) * k], &m, beta);
    }
}

/// Phase 3b: the actor's rows, each a list of (batch column, advantage). PPO and PPO-linear
/// have one (the whole batch, advantage `sum_k weight_k A^k`). PPO_MW and PPO_CCS have one per
/// objective: row i's sequence (the i-th 1/I of the batch, or all of it with
/// `--whole-batch-rows`) carries `A^i = sum_j w_ij unit_j A^j`; interleaved rows are
/// standardised each over its own sequence and then concatenated into one.
fn actor_rows(state: &TrainState, buf: &RolloutBuffer, adv: &[Vec<f32>], unit: &[f64]) -> Vec<Vec<(usize, f32)>> {
    let cfg = &state.config;
    let (k, batch) = (adv.len(), cfg.batch_size());
    if cfg.preference_conditioned() {
        // ppo-pref: each sample's advantage is its own episode's preference over the
        // per-objective GAE, in PPO-linear's units (each objective's reward over its running
        // return std), so a preference means the same in both: sum_k w_k(c) A^k(c).
        // The buffer holds the networks' input: the weight is recovered from it.
        let d = state.obs_dim();
        let (shift, scale) = cfg.pref_affine(k);
        let w =
            |j: usize, c: usize| if scale == 1.0 { buf.obs[(d + j, c)] } else { buf.obs[(d + j, c)] / scale + shift };
        return vec![(0..batch).map(|c| (c, (0..k).map(|j| w(j, c) * adv[j][c]).sum())).collect()];
    }
    if state.aols.is_none() {
        return vec![(0..batch).map(|c| (c, (0..k).map(|j| state.adv_weights[j] * adv[j][c]).sum())).collect()];
    }
    if cfg.row_schedule == RowSchedule::Mean {
        return vec![mean_row(state, adv, unit)];
    }
    let mut rows = Vec::with_capacity(k);
    for i in 0..k {
        let cols = if cfg.whole_batch_rows { 0..batch } else { i * batch / k..(i + 1) * batch / k };
        let wi: Vec<f32> = (0..k).map(|j| (state.w[i * k + j] * unit[j]) as f32).collect();
        let mut row: Vec<(usize, f32)> = cols.map(|c| (c, (0..k).map(|j| wi[j] * adv[j][c]).sum())).collect();
        if cfg.norm_adv && cfg.row_schedule == RowSchedule::Interleaved {
            // Minibatches mix rows, so each row is standardised over its own sequence.
            let a: Vec<f32> = row.iter().map(|r| r.1).collect();
            let (m, sd) = (a.iter().sum::<f32>() / a.len() as f32, variance(&a).sqrt());
            row.iter_mut().for_each(|r| r.1 = (r.1 - m) / (sd + 1e-8));
        }
        if let Some(pref) = &cfg.row_weights {
            // A preference over the rows: row i weighs I w_i / sum(w) of a uniform row.
            let scale = (k as f64 * pref[i] / pref.iter().sum::<f64>()) as f32;
            row.iter_mut().for_each(|r| r.1 *= scale);
        }
        rows.push(row);
    }
    if cfg.row_schedule == RowSchedule::Interleaved { vec![rows.concat()] } else { rows }
}

/// `--row-schedule mean`: one row over the whole batch whose sample c carries
/// `sum_i p_i Y_i(c)`, with `Y_i = sum_j w_ij unit_j A^j` standardised over the batch (with
/// `norm_adv`) and `p` the row preference normalised to sum 1 (uniform: `1/I`).
fn mean_row(state: &TrainState, adv: &[Vec<f32>], unit: &[f64]) -> Vec<(usize, f32)> {
    let cfg = &state.config;
    let (k, batch) = (adv.len(), cfg.batch_size());
    let pref: Vec<f64> = match &cfg.row_weights {
        Some(p) => p.iter().map(|x| x / p.iter().sum::<f64>()).collect(),
        None => vec![1.0 / k as f64; k],
    };
    let mut out = vec![0.0f32; batch];
    for (i, &p) in pref.iter().enumerate() {
        let wi: Vec<f32> = (0..k).map(|j| (state.w[i * k + j] * unit[j]) as f32).collect();
        let mut y: Vec<f32> = (0..batch).map(|c| (0..k).map(|j| wi[j] * adv[j][c]).sum()).collect();
        if cfg.norm_adv {
            let (m, sd) = (y.iter().sum::<f32>() / batch as f32, variance(&y).sqrt());
            y.iter_mut().for_each(|a| *a = (*a - m) / (sd + 1e-8));
        }
        for (o, a) in out.iter_mut().zip(&y) {
            *o += p as f32 * a;
        }
    }
    out.into_iter().enumerate().collect()
}

/// Sums over the minibatches of one update, for its metrics.
#[derive(Default)]
struct LossSums {
    policy: f64,
    value: f64,
    kl: f64,
    clipped: f64,
    grad_norm: f64,
    minibatches: usize,
    samples: usize,
}

/// Phase 4: `update_epochs` epochs over each row, row after row; each epoch shuffles the row
/// into minibatches of `batch / num_minibatches` samples (a row of 1/I of the batch has 1/I of
/// them) and takes one Adam step on the clipped surrogate plus the value loss, the global
/// gradient norm clipped to `max_grad_norm`. Each minibatch's gradient is computed in two fixed
/// halves (on two threads when there are two), summed in order: the numbers do not depend on
/// the thread count. The critics are fitted on every minibatch of every row.
fn optimise(
    state: &mut TrainState,
    buf: &RolloutBuffer,
    ret: &[Vec<f32>],
    rows: &[Vec<(usize, f32)>],
    rng: &mut rand::rngs::StdRng,
) -> Result<LossSums, TrainError> {
    let cfg = state.config.clone();
    let mut sums = LossSums::default();
    let data = Batch { obs: &buf.obs, act: &buf.act, logp: &buf.logp, ret, val: &buf.val };
    let mb = (cfg.batch_size() / cfg.num_minibatches).max(1);
    for row in rows {
        let mut idx = row.clone();
        for _epoch in 0..cfg.update_epochs {
            idx.shuffle(rng);
            for samples_mb in idx.chunks(mb) {
                let b = samples_mb.len();
                sums.samples += b;
                let chunk: Vec<usize> = samples_mb.iter().map(|s| s.0).collect();
                let mut a_mb: Vec<f32> = samples_mb.iter().map(|s| s.1).collect();
                if cfg.norm_adv && b > 1 {
                    let m = a_mb.iter().sum::<f32>() / b as f32;
                    let sd = (a_mb.iter().map(|a| (a - m) * (a - m)).sum::<f32>() / (b - 1) as f32).sqrt();
                    a_mb.iter_mut().for_each(|a| *a = (*a - m) / (sd + 1e-8));
                }
                let half = b.div_ceil(2);
                let (c0, c1) = chunk.split_at(half);
                let (a0, a1) = a_mb.split_at(half);
                let st: &TrainState = state;
                // The weights are fixed within the minibatch: stack their first layers once
                // for both halves.
                let nets: Vec<&Mlp> = std::iter::once(&st.actor).chain(&st.critics).collect();
                let stacked = crate::algo::nn::stack(&nets);
                let sg = |c: &[usize], a: &[f32]| shard_grad(st, stacked.as_ref(), &data, c, a, b);
                let (g0, g1) = if cfg.threads > 1 && !c1.is_empty() {
                    rayon::join(|| sg(c0, a0), || sg(c1, a1))
                } else {
                    (sg(c0, a0), sg(c1, a1))
                };
                let mut grad = g0.actor;
                for (x, y) in grad.iter_mut().zip(&g1.actor) {
                    *x += y;
                }
                let mut c_grads = g0.critics;
                for (cg, cg1) in c_grads.iter_mut().zip(&g1.critics) {
                    for (x, y) in cg.iter_mut().zip(cg1) {
                        *x += y;
                    }
                }
                let (pl, vl) = (g0.pl + g1.pl, g0.vl + g1.vl);
                sums.kl += g0.kl + g1.kl;
                sums.clipped += g0.cf + g1.cf;
                let mut all: Vec<&[f32]> = vec![&grad];
                all.extend(c_grads.iter().map(|g| g.as_slice()));
                let norm = global_norm(&all);
                if !norm.is_finite() || !pl.is_finite() || !vl.is_finite() {
                    return Err(TrainError::NonFinite { update: state.update + 1, what: "a loss or gradient" });
                }
                let scale = if norm > cfg.max_grad_norm { cfg.max_grad_norm / (norm + 1e-6) } else { 1.0 };
                if scale != 1.0 {
                    grad.iter_mut().for_each(|g| *g *= scale);
                    c_grads.iter_mut().for_each(|g| g.iter_mut().for_each(|x| *x *= scale));
                }
                state.actor_opt.step_parts(&mut [&mut state.actor.params, &mut state.log_std], &grad);
                for ((opt, critic), g) in state.critic_opts.iter_mut().zip(&mut state.critics).zip(&c_grads) {
                    opt.step(&mut critic.params, g);
                }
                sums.policy += (pl / b as f32) as f64;
                sums.value += (vl / b as f32) as f64;
                sums.grad_norm += norm as f64;
                sums.minibatches += 1;
            }
        }
    }
    Ok(sums)
}

fn global_norm(gs: &[&[f32]]) -> f32 {
    gs.iter().flat_map(|g| g.iter()).map(|x| (*x as f64) * (*x as f64)).sum::<f64>().sqrt() as f32
}

/// Fewer episode starts than this in a batch, and PPO_MW's value vector averages over every
/// state of the batch instead.
const MIN_START_STATES: usize = 8;

/// What the AOLS step reports: |S|, |Q|, Delta_r, the value vector added, LP failures so far.
struct AolsReport {
    undominated: usize,
    queue: usize,
    delta_r: f64,
    value_vector: Vec<f64>,
    lp_failures: u64,
}

/// Phase 5 (PPO_MW, PPO_CCS): the updated policy's value vector (mean critic values over the
/// batch's episode starts, in W's units) joins S for every row weight it was trained on; Q and
/// Delta_r are recomputed, and the count of updates with Delta_r below eps moves on.
fn aols_step(state: &mut TrainState, buf: &RolloutBuffer, unit: &[f64]) -> Result<Option<AolsReport>, TrainError> {
    let Some(aols) = state.aols.as_mut() else {
        return Ok(None);
    };
    let batch = buf.start.len();
    let mut cols: Vec<usize> = (0..batch).filter(|&c| buf.start[c]).collect();
    if cols.len() < MIN_START_STATES {
        cols = (0..batch).collect();
    }
    let mut x = DMatrix::<f32>::zeros(buf.obs.nrows(), cols.len());
    for (q, &c) in cols.iter().enumerate() {
        x.column_mut(q).copy_from(&buf.obs.column(c));
    }
    let v_k: Vec<f64> = state
        .critics
        .iter()
        .zip(unit)
        .map(|(c, u)| u * c.forward(&x).output.iter().map(|&v| v as f64).sum::<f64>() / cols.len() as f64)
        .collect();
    let k = v_k.len();
    let weights: Vec<Vec<f64>> = (0..k).map(|i| state.w[i * k..(i + 1) * k].to_vec()).collect();
    aols.add_policy(v_k.clone(), &weights)?;
    let dr = aols.delta_r();
    state.converged_for = if dr < state.config.aols_eps { state.converged_for + 1 } else { 0 };
    Ok(Some(AolsReport {
        undominated: aols.values.len(),
        queue: aols.queue.len(),
        delta_r: dr,
        value_vector: v_k,
        lp_failures: aols.lp_failures,
    }))
}

/// Wall times of one update.
struct Timing {
    rollout_s: f64,
    env_s: f64,
    update_s: f64,
    aols_s: f64,
}

/// Phase 6: the update's metrics (the fixed names of docs/TRAINING.md).
#[allow(clippy::too_many_arguments)]
fn update_metrics(
    state: &TrainState,
    buf: &RolloutBuffer,
    ret: &[Vec<f32>],
    rollout: &RolloutStats,
    losses: &LossSums,
    aols: Option<AolsReport>,
    timing: Timing,
    lr: f32,
) -> UpdateMetrics {
    let cfg = &state.config;
    let kind = cfg.kind().expect("validated");
    let batch = buf.logp.len();
    let (yp, yt) = (&buf.val[0], &ret[0]);
    let var_y = variance(yt);
    let ev = if var_y == 0.0 {
        f32::NAN
    } else {
        1.0 - variance(&yt.iter().zip(yp).map(|(a, b)| a - b).collect::<Vec<_>>()) / var_y
    };
    let Timing { rollout_s, env_s, update_s, aols_s } = timing;
    let mut m = UpdateMetrics {
        update: state.update,
        global_step: state.global_step,
        sps: batch as f64 / (rollout_s + update_s),
        time_s: state.elapsed_s,
        rollout_s,
        env_s,
        update_s,
        aols_s,
        learning_rate: lr,
        episodes: rollout.finished.len(),
        policy_loss: (losses.policy / losses.minibatches as f64) as f32,
        value_loss: (losses.value / losses.minibatches as f64) as f32,
        entropy: state.log_std.iter().map(|l| l + 0.5 * (LOG_2PI + 1.0)).sum(),
        approx_kl: (losses.kl / losses.samples as f64) as f32,
        clipfrac: (losses.clipped / losses.samples as f64) as f32,
        explained_variance: ev,
        grad_norm: (losses.grad_norm / losses.minibatches as f64) as f32,
        ..Default::default()
    };
    if cfg.multi_objective() {
        let k = state.objectives.len();
        m.w = Some((0..k).map(|i| state.w[i * k..(i + 1) * k].to_vec()).collect());
    }
    if let Some(a) = aols {
        m.aols_lp_failures = Some(a.lp_failures);
        m.undominated = Some(a.undominated);
        m.queue = Some(a.queue);
        m.delta_r = a.delta_r.is_finite().then_some(a.delta_r);
        m.value_vector = Some(a.value_vector);
    }
    let finished = &rollout.finished;
    if !finished.is_empty() {
        // The return of the objective named by --objective (Gymnasium's reward by default).
        let o = mow_core::objectives::index_of(kind.objectives(), &cfg.objective).unwrap_or(state.objectives[0]);
        let ne = finished.len() as f64;
        m.episodic_return = Some(finished.iter().map(|(_, s)| s[o]).sum::<f64>() / ne);
        m.episodic_length = Some(finished.iter().map(|(l, _)| *l as f64).sum::<f64>() / ne);
        for (j, ob) in kind.objectives().iter().enumerate() {
            let mean = finished.iter().map(|(l, s)| ob.metric.summarise(s[j], *l)).sum::<f64>() / ne;
            m.objectives.insert(ob.name.to_string(), mean);
        }
    }
    if state.pref_dim() > 0 {
        let prefs = &rollout.finished_pref;
        let response = kind
            .objectives()
            .iter()
            .enumerate()
            .map(|(j, ob)| {
                let pts: Vec<(f64, f64)> = finished
                    .iter()
                    .zip(prefs)
                    .map(|((l, s), p)| (p[j] as f64, ob.metric.summarise(s[j], *l)))
                    .collect();
                (ob.name.to_string(), slope(&pts))
            })
            .collect();
        m.pref_response = Some(response);
        m.pref_cells = Some(pref_cells(kind, finished, prefs));
    }
    m
}

/// The least-squares slope of y on x (None with fewer than 3 points or no spread in x).
fn slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 1e-12).then(|| sxy / sxx)
}

/// The rollout, as the update reads it.
struct Batch<'a> {
    obs: &'a DMatrix<f32>,
    act: &'a DMatrix<f32>,
    logp: &'a [f32],
    ret: &'a [Vec<f32>],
    val: &'a [Vec<f32>],
}

/// Gradients (of the minibatch mean losses, so already divided by the minibatch size `b`) and
/// loss sums of one shard of a minibatch.
struct Shard {
    actor: Vec<f32>,
    critics: Vec<Vec<f32>>,
    pl: f32,
    vl: f32,
    kl: f64,
    cf: f64,
}

/// `stacked`: `nn::stack` of [actor, critics...] at the current weights (shared by both halves
/// of a minibatch), or `None` for separate passes (the same numbers).
fn shard_grad(
    state: &TrainState,
    stacked: Option<&crate::algo::nn::Stacked>,
    data: &Batch,
    chunk: &[usize],
    adv: &[f32],
    b: usize,
) -> Shard {
    let cfg = &state.config;
    let (obs_dim, act_dim) = (data.obs.nrows(), data.act.nrows());
    let n_actor = state.actor.params.len();
    let mut out = Shard {
        actor: vec![0.0; n_actor + act_dim],
        critics: state.critics.iter().map(|c| vec![0.0; c.params.len()]).collect(),
        pl: 0.0,
        vl: 0.0,
        kl: 0.0,
        cf: 0.0,
    };
    if chunk.is_empty() {
        return out;
    }
    let n = chunk.len();
    let mut cols = Vec::with_capacity(obs_dim * n);
    for &c in chunk {
        cols.extend_from_slice(&data.obs.as_slice()[c * obs_dim..(c + 1) * obs_dim]);
    }
    let x = DMatrix::from_vec(obs_dim, n, cols);
    // The actor and the critics read the same batch: their first layers share one product
    // (crate::algo::nn::forward_many; the numbers are those of separate passes).
    let nets: Vec<&Mlp> = std::iter::once(&state.actor).chain(&state.critics).collect();
    let mut caches = crate::algo::nn::forward_many(&nets, stacked, &x);
    let critic_caches = caches.split_off(1);
    let cache = caches.pop().expect("the actor's cache");
    let std: Vec<f32> = state.log_std.iter().map(|l| l.exp()).collect();
    let log_std_sum: f32 = state.log_std.iter().sum();
    let mut d_mean = DMatrix::<f32>::zeros(act_dim, n);
    for (q, &c) in chunk.iter().enumerate() {
        let mut logp = -log_std_sum - 0.5 * act_dim as f32 * LOG_2PI;
        for (j, s) in std.iter().enumerate() {
            let z = (data.act[(j, c)] - cache.output[(j, q)]) / s;
            logp -= 0.5 * z * z;
        }
        let log_ratio = logp - data.logp[c];
        let ratio = log_ratio.exp();
        out.kl += ((ratio - 1.0) - log_ratio) as f64;
        if (ratio - 1.0).abs() > cfg.clip_coef {
            out.cf += 1.0;
        }
        let a = adv[q];
        let l1 = -a * ratio;
        let l2 = -a * ratio.clamp(1.0 - cfg.clip_coef, 1.0 + cfg.clip_coef);
        out.pl += l1.max(l2);
        // d max(l1, l2) / d logp: through l1 when it is the larger (or equal) term, else 0.
        let g = if l1 >= l2 { -a * ratio / b as f32 } else { 0.0 };
        if g != 0.0 {
            for j in 0..act_dim {
                let diff = data.act[(j, c)] - cache.output[(j, q)];
                d_mean[(j, q)] = g * diff / (std[j] * std[j]);
                out.actor[n_actor + j] += g * (diff * diff / (std[j] * std[j]) - 1.0);
            }
        }
    }
    // Entropy of a diagonal Gaussian is sum(log_std) + const and the loss has
    // -ent_coef * entropy; each shard contributes its share n / b of that gradient.
    let share = n as f32 / b as f32;
    for j in 0..act_dim {
        out.actor[n_actor + j] -= cfg.ent_coef * share;
    }
    let mut d_outs = Vec::with_capacity(critic_caches.len());
    for (k, cc) in critic_caches.iter().enumerate() {
        let mut dv = DMatrix::<f32>::zeros(1, n);
        for (q, &c) in chunk.iter().enumerate() {
            let v = cc.output[(0, q)];
            let (r, old) = (data.ret[k][c], data.val[k][c]);
            let (loss, g) = if cfg.clip_vloss {
                let vc = old + (v - old).clamp(-cfg.clip_coef, cfg.clip_coef);
                let (lu, lc) = ((v - r) * (v - r), (vc - r) * (vc - r));
                if lu >= lc {
                    (lu, v - r)
                } else {
                    let inside = (v - old).abs() < cfg.clip_coef;
                    (lc, if inside { vc - r } else { 0.0 })
                }
            } else {
                ((v - r) * (v - r), v - r)
            };
            out.vl += 0.5 * loss;
            dv[(0, q)] = cfg.vf_coef * g / b as f32;
        }
        d_outs.push(dv);
    }
    let all_caches: Vec<Cache> = std::iter::once(cache).chain(critic_caches).collect();
    let all_d: Vec<&DMatrix<f32>> = std::iter::once(&d_mean).chain(&d_outs).collect();
    let mut grads: Vec<&mut [f32]> =
        std::iter::once(&mut out.actor[..n_actor]).chain(out.critics.iter_mut().map(|g| g.as_mut_slice())).collect();
    crate::algo::nn::backward_many(&nets, &x, &all_caches, &all_d, &mut grads);
    out
}

fn variance(xs: &[f32]) -> f32 {
    let n = xs.len() as f32;
    let m = xs.iter().sum::<f32>() / n;
    xs.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::ols::LpSolver;
    use crate::env::Robot;

    /// The minibatch loss `shard_grad` differentiates, written out directly.
    fn loss(state: &TrainState, data: &Batch, chunk: &[usize], adv: &[f32]) -> f64 {
        loss_parts(state, data, chunk, adv).total
    }

    /// [`loss`] and the sums `shard_grad` reports beside its gradient: the policy and value
    /// losses summed over the samples (not divided by the minibatch size, the value loss
    /// without `vf_coef`), the KL estimate `(r - 1) - ln r` and the count of ratios beyond the
    /// clip range.
    struct LossParts {
        total: f64,
        pl: f64,
        vl: f64,
        kl: f64,
        clipped: f64,
    }

    fn loss_parts(state: &TrainState, data: &Batch, chunk: &[usize], adv: &[f32]) -> LossParts {
        let cfg = &state.config;
        let b = chunk.len();
        let mut x = DMatrix::<f32>::zeros(348, b);
        for (q, &c) in chunk.iter().enumerate() {
            x.column_mut(q).copy_from(&data.obs.column(c));
        }
        let mean = state.actor.forward(&x).output;
        let v = state.critics[0].forward(&x).output;
        let (mut total, mut pl, mut vl, mut kl, mut clipped) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for (q, &c) in chunk.iter().enumerate() {
            let mut logp = -(state.log_std.iter().sum::<f32>() as f64) - 0.5 * 17.0 * LOG_2PI as f64;
            for j in 0..17 {
                let z = (data.act[(j, c)] - mean[(j, q)]) as f64 / (state.log_std[j] as f64).exp();
                logp -= 0.5 * z * z;
            }
            let ratio = (logp - data.logp[c] as f64).exp();
            let a = adv[q] as f64;
            let clip = ratio.clamp(1.0 - cfg.clip_coef as f64, 1.0 + cfg.clip_coef as f64);
            let l = (-a * ratio).max(-a * clip);
            (pl, total) = (pl + l, total + l / b as f64);
            kl += (ratio - 1.0) - ratio.ln();
            clipped += f64::from(u8::from((ratio - 1.0).abs() > cfg.clip_coef as f64));
            let (vv, r) = (v[(0, q)] as f64, data.ret[0][c] as f64);
            let sq = if cfg.clip_vloss {
                // The clipped value loss: the larger of the squared errors of the new value and
                // of the old value moved by at most clip_coef towards it.
                let old = data.val[0][c] as f64;
                let vc = old + (vv - old).clamp(-cfg.clip_coef as f64, cfg.clip_coef as f64);
                ((vv - r) * (vv - r)).max((vc - r) * (vc - r))
            } else {
                (vv - r) * (vv - r)
            };
            total += cfg.vf_coef as f64 * 0.5 * sq / b as f64;
            vl += 0.5 * sq;
        }
        let entropy: f64 = state.log_std.iter().map(|&l| l as f64 + 0.5 * (LOG_2PI as f64 + 1.0)).sum();
        LossParts { total: total - cfg.ent_coef as f64 * entropy, pl, vl, kl, clipped }
    }

    /// GAE written as its definition, a finite sum per step up to the episode's end or the
    /// rollout's end: A_t = sum_l (gamma lambda)^l delta_{t+l}. Independent of `gae`'s
    /// backward recursion.
    fn gae_by_definition(rew: &[f64], val: &[f64], done: &[bool], last: f64, gamma: f64, lambda: f64) -> Vec<f64> {
        let t_len = rew.len();
        let delta: Vec<f64> = (0..t_len)
            .map(|t| {
                let next = if done[t] {
                    0.0
                } else if t + 1 == t_len {
                    last
                } else {
                    val[t + 1]
                };
                rew[t] + gamma * next - val[t]
            })
            .collect();
        (0..t_len)
            .map(|t| {
                let mut sum = 0.0;
                for l in 0..t_len - t {
                    sum += (gamma * lambda).powi(l as i32) * delta[t + l];
                    if done[t + l] {
                        break;
                    }
                }
                sum
            })
            .collect()
    }

    #[test]
    fn gae_and_returns_match_the_definition_with_terminations_truncations_and_the_final_bootstrap() {
        let (gamma, lambda) = (0.9, 0.8);
        // Two envs, five steps; column t * 2 + i. Env 0 terminates at t = 1 (no bootstrap)
        // and is cut by the rollout's end at t = 4 (bootstrap from last value 2.0). Env 1 hits
        // its time limit at t = 2: the rollout has added gamma V(final obs) = 0.9 * 1.5 to that
        // step's reward (0.7), and GAE must not look past it.
        let env0 = ([1.0, 2.0, 0.5, -1.0, 3.0], [0.5, 1.0, 0.2, 0.3, -0.4], [false, true, false, false, false], 2.0);
        let env1 = (
            [0.3, -0.2, 0.7 + 0.9 * 1.5, 0.1, 0.4],
            [0.1, 0.6, -0.3, 0.8, 0.2],
            [false, false, true, false, false],
            -1.0,
        );
        let mut rew = vec![0.0f32; 10];
        let mut val = vec![0.0f32; 10];
        let mut done = vec![false; 10];
        for (i, e) in [&env0, &env1].iter().enumerate() {
            for t in 0..5 {
                rew[t * 2 + i] = e.0[t] as f32;
                val[t * 2 + i] = e.1[t] as f32;
                done[t * 2 + i] = e.2[t];
            }
        }
        let (adv, ret) = gae(&rew, &val, &done, &[env0.3 as f32, env1.3 as f32], gamma, lambda);
        for (i, e) in [&env0, &env1].iter().enumerate() {
            let want = gae_by_definition(&e.0, &e.1, &e.2, e.3, gamma, lambda);
            for t in 0..5 {
                let (a, r) = (adv[t * 2 + i] as f64, ret[t * 2 + i] as f64);
                assert!((a - want[t]).abs() < 1e-5, "env {i} t {t}: {a} vs {}", want[t]);
                assert!((r - (want[t] + e.1[t])).abs() < 1e-5, "return of env {i} t {t}");
            }
        }
        // Three values by hand: the terminated step is r - V = 2 - 1; the step before it adds
        // gamma lambda of that; the rollout's last step bootstraps, 3 + 0.9 * 2 - (-0.4).
        assert!((adv[2] - 1.0).abs() < 1e-6);
        assert!((adv[0] - (1.0 + 0.9 * 1.0 - 0.5 + 0.72 * 1.0)).abs() < 1e-6);
        assert!((adv[8] - 5.2).abs() < 1e-6);
        // The truncated step of env 1 does not see env 1's next (new-episode) value 0.8.
        assert!((adv[5] - (0.7 + 1.35 + 0.3) as f32).abs() < 1e-6);
    }

    #[test]
    fn the_w_step_moves_each_row_towards_its_marginal_weight_by_beta() {
        // Q holds three candidates in objective 0's cell and one in objective 2's; objective 1's
        // cell is empty. PPO_MW's marginal weight is the candidate of largest Delta in the cell.
        let mut aols = crate::algo::ols::Aols::new(3, 1e-3, 32, false);
        let cand = |w: [f64; 3], delta| crate::algo::ols::Candidate { w: w.to_vec(), delta, optimistic: Some(1.0) };
        aols.queue = vec![
            cand([0.6, 0.4, 0.0], 2.0),
            cand([0.5, 0.2, 0.3], 0.5),
            cand([0.7, 0.3, 0.0], 0.1),
            cand([0.2, 0.3, 0.5], 1.0),
        ];
        let mut w = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        w_step(&mut w, &aols, 0.2);
        let want = [0.92, 0.08, 0.0, 0.0, 1.0, 0.0, 0.04, 0.06, 0.9];
        for (g, x) in w.iter().zip(want) {
            assert!((g - x).abs() < 1e-12, "{w:?}");
        }
        // beta 1 (the paper's literal rule) replaces the row by the marginal weight.
        w_step(&mut w, &aols, 1.0);
        assert_eq!(&w[0..3], &[0.6, 0.4, 0.0]);
        assert_eq!(&w[6..9], &[0.2, 0.3, 0.5]);
        // PPO_CCS picks the candidate with the largest w_i in the cell instead.
        aols.exact = true;
        w_step(&mut w, &aols, 1.0);
        assert!(w[0..3].iter().zip([0.7, 0.3, 0.0]).all(|(g, x)| (g - x).abs() < 1e-12), "{w:?}");
    }

    #[test]
    fn configs_without_the_newer_fields_read_as_the_literal_reading() {
        let mut v = serde_json::to_value(PpoConfig::defaults(Robot::shipped("humanoid").unwrap())).unwrap();
        let o = v.as_object_mut().unwrap();
        for k in ["row_schedule", "rates_continue_at_termination", "value_units"] {
            assert!(o.remove(k).is_some(), "{k}");
        }
        let old: PpoConfig = serde_json::from_value(v).unwrap();
        assert_eq!(old.row_schedule, RowSchedule::Sequential);
        assert!(!old.rates_continue_at_termination);
        assert_eq!(old.value_units, ValueUnits::Normalised);
        let new = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
        assert_eq!(new.row_schedule, RowSchedule::Mean);
        assert_eq!(new.value_units, ValueUnits::Original);
    }

    #[test]
    fn the_defaults_and_the_paper_preset_differ_where_documented() {
        for env in [
            Robot::shipped("humanoid").unwrap(),
            Robot::shipped("humanoid-standup").unwrap(),
            Robot::shipped("mo-humanoid").unwrap(),
        ] {
            let (d, p) = (PpoConfig::defaults(env), PpoConfig::paper(env));
            assert_eq!((p.num_steps, p.init_log_std), (2048, 0.0), "{env:?}");
            assert_eq!(
                (p.w_beta, p.row_schedule, p.value_units),
                (1.0, RowSchedule::Sequential, ValueUnits::Normalised)
            );
            assert_eq!((d.w_beta, d.row_schedule, d.value_units), (0.2, RowSchedule::Mean, ValueUnits::Original));
            assert_eq!((d.aols_window, p.aols_window), (DEFAULT_AOLS_WINDOW, 0), "bounded AOLS, the paper's unbounded");
            assert_eq!(p.num_envs, if env == Robot::shipped("humanoid-standup").unwrap() { 2 } else { 8 });
            let tuned = env == Robot::shipped("humanoid").unwrap();
            assert_eq!((d.num_steps, d.init_log_std), if tuned { (512, -0.5) } else { (2048, 0.0) }, "{env:?}");
            // Everything else is shared.
            let mut same = d.clone();
            (same.num_steps, same.init_log_std) = (p.num_steps, p.init_log_std);
            (same.w_beta, same.row_schedule, same.value_units) = (1.0, RowSchedule::Sequential, ValueUnits::Normalised);
            assert_eq!((d.aols_solver, p.aols_solver), (LpSolver::Simplex, LpSolver::Clarabel), "{env:?}");
            assert!(d.aols_pin_extremes && !p.aols_pin_extremes);
            (same.aols_window, same.aols_solver, same.aols_pin_extremes) = (0, LpSolver::Clarabel, false);
            assert_eq!(same, p, "{env:?}");
        }
    }

    /// ppo-pref: sample c's advantage is its own preference (the inputs after the
    /// observation) over the per-objective advantages, by hand.
    #[test]
    fn ppo_pref_scalarises_each_sample_by_its_own_preference() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        // The raw input: the buffer holds the weights themselves (the standardised input has
        // its own test below).
        (cfg.algo, cfg.pref_input) = (Algo::PpoPref, PrefInput::Raw);
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches) = (2, 2, 1);
        let state = TrainState::new(cfg).unwrap();
        let d = state.obs_dim();
        assert_eq!((state.pref_dim(), state.net_inputs()), (3, d + 3));
        let mut buf = RolloutBuffer::new(&state, 2, 2);
        assert_eq!(buf.obs.nrows(), d + 3);
        let prefs = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0], [0.2, 0.3, 0.5]];
        for (c, p) in prefs.iter().enumerate() {
            for (j, &w) in p.iter().enumerate() {
                buf.obs[(d + j, c)] = w;
            }
        }
        let adv = vec![vec![1.0, 2.0, 3.0, 4.0], vec![4.0, 3.0, 2.0, 1.0], vec![0.0, 0.0, 0.0, 8.0]];
        let rows = actor_rows(&state, &buf, &adv, &[1.0; 3]);
        assert_eq!(rows.len(), 1);
        let want = [1.0, 3.0, 0.5 * 3.0 + 0.5 * 2.0, 0.2 * 4.0 + 0.3 * 1.0 + 0.5 * 8.0];
        for ((c, a), w) in rows[0].iter().zip(want) {
            assert!((a - w).abs() < 1e-6, "sample {c}: {a} vs {w}");
        }
        // The sampler: on the simplex, reproducible from its seed, different per env.
        let mut r = rand::rngs::StdRng::seed_from_u64(pref_seed(&state.config, 0, 0));
        let a = draw_preference(&mut r, 3, &state.config);
        assert!(a.iter().all(|&x| x >= 0.0) && (a.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{a:?}");
        let mut r2 = rand::rngs::StdRng::seed_from_u64(pref_seed(&state.config, 0, 0));
        assert_eq!(a, draw_preference(&mut r2, 3, &state.config));
        assert_ne!(pref_seed(&state.config, 0, 0), pref_seed(&state.config, 0, 1));
        assert_ne!(pref_seed(&state.config, 0, 0), pref_seed(&state.config, 5, 0));
        // pref_response's slope: y = 2 + 3x exactly; too few points or no spread: none.
        assert_eq!(slope(&[(0.0, 2.0), (0.5, 3.5), (1.0, 5.0)]), Some(3.0));
        assert_eq!(slope(&[(0.0, 2.0), (1.0, 5.0)]), None);
        assert_eq!(slope(&[(0.3, 2.0), (0.3, 5.0), (0.3, 1.0)]), None);
    }

    /// The rollout's bootstrap: each env's last value is its critic's value of its current
    /// observation, normalised by the running statistics and followed by its preference's
    /// input, and each objective's advantages are GAE over that objective's rewards. Computed
    /// here by hand from the raw numbers (two envs with different observations and
    /// preferences, observation statistics away from 0 and 1, one value clipped).
    #[test]
    fn advantages_bootstrap_each_env_from_its_own_observation_and_preference() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        cfg.algo = Algo::PpoPref;
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches) = (2, 3, 1);
        let mut state = TrainState::new(cfg).unwrap();
        let (d, n, k) = (state.obs_dim(), 2usize, state.pref_dim());
        for j in 0..d {
            state.obs_rms.mean[j] = 0.01 * j as f64 - 0.5;
            state.obs_rms.var[j] = 0.25 + 0.001 * j as f64;
        }
        let mut raw: Vec<f64> = (0..n * d).map(|i| ((i * 37 % 101) as f64 - 50.0) * 0.03).collect();
        raw[d + 5] = 1e3; // clipped to obs_clip
        let prefs = vec![vec![0.2f32, 0.3, 0.5], vec![1.0, 0.0, 0.0]];
        let cur = EnvCursor {
            raw_obs: raw.clone(),
            disc_return: vec![vec![0.0; k]; n],
            ep_sums: vec![vec![0.0; k]; n],
            ep_start: vec![false; n],
            pref: prefs.clone(),
            pref_rng: Vec::new(),
        };
        let mut buf = RolloutBuffer::new(&state, n, 3);
        for obj in 0..k {
            for c in 0..n * 3 {
                buf.rew[obj][c] = 0.1 * (c as f32 + 1.0) - 0.2 * obj as f32;
                buf.val[obj][c] = 0.05 * c as f32 + 0.3 * obj as f32;
            }
        }
        buf.done[2] = true; // env 0 ends an episode at its second step
        let (adv, ret) = advantages(&state, &buf, &cur);
        let (shift, scale) = state.config.pref_affine(k);
        let clip = state.config.obs_clip as f64;
        for (obj, critic) in state.critics.iter().enumerate() {
            let mut last = Vec::new();
            for i in 0..n {
                let mut x: Vec<f32> = (0..d)
                    .map(|j| {
                        let z = (raw[i * d + j] - (0.01 * j as f64 - 0.5)) / (0.25 + 0.001 * j as f64 + 1e-8).sqrt();
                        z.clamp(-clip, clip) as f32
                    })
                    .collect();
                x.extend(prefs[i].iter().map(|w| (w - shift) * scale));
                last.push(critic.forward(&DMatrix::from_vec(d + k, 1, x)).output[(0, 0)]);
            }
            let (a, r) =
                gae(&buf.rew[obj], &buf.val[obj], &buf.done, &last, state.config.gamma, state.config.gae_lambda);
            for c in 0..n * 3 {
                assert!((adv[obj][c] - a[c]).abs() < 1e-5, "objective {obj} sample {c}: {} vs {}", adv[obj][c], a[c]);
                assert!((ret[obj][c] - r[c]).abs() < 1e-5);
            }
            // The two envs' bootstraps differ (so a mixed-up env index would show).
            assert!((last[0] - last[1]).abs() > 1e-4, "{last:?}");
        }
    }

    /// `optimise` (phase 4): with `norm_adv` each minibatch's advantages are standardised (mean
    /// 0, sample std 1) before the surrogate, so one whole-batch minibatch of advantages `a`
    /// moves every parameter exactly as `--no-norm-adv` does on `a` standardised by hand;
    /// without it a shift of the advantages moves the actor elsewhere; a minibatch of one sample
    /// is left as it is (its std is undefined); and each epoch takes one Adam step per minibatch
    /// of `batch / num_minibatches` samples.
    /// A Standup PPO state with a batch of 2 envs x 6 steps for `optimise`: observations,
    /// actions near the actor's mean with their log-probability under it (plus `logp_offset(c)`:
    /// ratio 1 at the first step with none, so no sample starts clipped), returns and advantages.
    fn small_batch(logp_offset: impl Fn(usize) -> f32) -> (TrainState, RolloutBuffer, Vec<Vec<f32>>, Vec<f32>) {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        cfg.algo = Algo::Ppo;
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches, cfg.update_epochs, cfg.threads) = (2, 6, 1, 2, 1);
        let state0 = TrainState::new(cfg).unwrap();
        let (d, m, batch) = (state0.obs_dim(), state0.act_dim(), 12usize);
        let mut buf = RolloutBuffer::new(&state0, 2, 6);
        for c in 0..batch {
            for j in 0..d {
                buf.obs[(j, c)] = ((c * 31 + j * 7) % 23) as f32 / 23.0 - 0.5;
            }
        }
        let mean = state0.actor.forward(&buf.obs).output;
        let std: Vec<f32> = state0.log_std.iter().map(|l| l.exp()).collect();
        for c in 0..batch {
            let mut logp = -state0.log_std.iter().sum::<f32>() - 0.5 * m as f32 * LOG_2PI;
            for j in 0..m {
                let z = ((c * 13 + j * 5) % 11) as f32 / 11.0 - 0.5;
                buf.act[(j, c)] = mean[(j, c)] + std[j] * z;
                logp -= 0.5 * z * z;
            }
            buf.logp[c] = logp + logp_offset(c);
        }
        let ret = vec![(0..batch).map(|c| 0.1 * c as f32).collect::<Vec<f32>>()];
        let adv: Vec<f32> = (0..batch).map(|c| ((c * 7) % 5) as f32 - 1.7).collect();
        (state0, buf, ret, adv)
    }

    #[test]
    fn optimise_standardises_each_minibatch_and_steps_once_per_minibatch() {
        let (state0, buf, ret, adv) = small_batch(|_| 0.0);
        let batch = adv.len();
        let row = |f: &dyn Fn(f32) -> f32| vec![(0..batch).map(|c| (c, f(adv[c]))).collect::<Vec<_>>()];
        let run = |norm: bool, minibatches: usize, rows: &[Vec<(usize, f32)>]| {
            let mut s = state0.clone();
            (s.config.norm_adv, s.config.num_minibatches) = (norm, minibatches);
            let mut rng = rand::rngs::StdRng::seed_from_u64(5);
            let sums = optimise(&mut s, &buf, &ret, rows, &mut rng).unwrap();
            (s, sums)
        };
        let params = |s: &TrainState| [s.actor.params.clone(), s.log_std.clone()].concat();
        let gap = |a: &TrainState, b: &TrainState| {
            params(a).iter().zip(params(b)).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max)
        };
        // Standardised by hand over the whole batch (one minibatch).
        let mu = adv.iter().sum::<f32>() / batch as f32;
        let sd = (adv.iter().map(|a| (a - mu) * (a - mu)).sum::<f32>() / (batch - 1) as f32).sqrt();
        let (normed, _) = run(true, 1, &row(&|a| a));
        let (by_hand, _) = run(false, 1, &row(&|a| (a - mu) / (sd + 1e-8)));
        let moved = gap(&normed, &state0);
        assert!(moved > 1e-4, "the update moved the actor by {moved}");
        assert!(gap(&normed, &by_hand) < 1e-6, "{} against a move of {moved}", gap(&normed, &by_hand));
        // Without normalisation a shift of the advantages is not undone.
        let (plain, _) = run(false, 1, &row(&|a| a));
        let (shifted, _) = run(false, 1, &row(&|a| a + 2.0));
        assert!(gap(&plain, &shifted) > 1e-4, "{}", gap(&plain, &shifted));
        // Minibatches of one sample: nothing to standardise by, and no NaN either.
        let (single, sums) = run(true, batch, &row(&|a| a));
        assert!(params(&single).iter().all(|x| x.is_finite()));
        assert_eq!((sums.minibatches, single.actor_opt.t), (2 * batch, 2 * batch as u64));
        // Three minibatches of 4 in each of the two epochs.
        let (_, sums) = run(true, 3, &row(&|a| a));
        assert_eq!((sums.minibatches, sums.samples), (6, 2 * batch));
    }

    /// One minibatch step follows the whole minibatch's gradient: the two halves' gradients
    /// and losses are summed into the actor's and each critic's Adam moments (after the global
    /// norm clip) and into the reported loss sums, as one pass over the whole minibatch gives
    /// them (up to the order of the sums).
    #[test]
    fn a_minibatch_step_follows_the_whole_minibatch_gradient() {
        // Log-probabilities off the current policy's, so the KL term is not 0 and two thirds
        // of the ratios (e^0.3, e^-0.3) are beyond the clip range.
        let (mut state0, buf, ret, adv) = small_batch(|c| 0.3 * ((c % 3) as f32 - 1.0));
        (state0.config.update_epochs, state0.config.norm_adv) = (1, false);
        let batch = adv.len();
        let mut s = state0.clone();
        let rows = vec![(0..batch).map(|c| (c, adv[c])).collect::<Vec<_>>()];
        let sums = optimise(&mut s, &buf, &ret, &rows, &mut rand::rngs::StdRng::seed_from_u64(5)).unwrap();
        let data = Batch { obs: &buf.obs, act: &buf.act, logp: &buf.logp, ret: &ret, val: &buf.val };
        let nets: Vec<&Mlp> = std::iter::once(&state0.actor).chain(&state0.critics).collect();
        let stacked = crate::algo::nn::stack(&nets);
        let chunk: Vec<usize> = (0..batch).collect();
        let g = shard_grad(&state0, stacked.as_ref(), &data, &chunk, &adv, batch);
        let all: Vec<&[f32]> =
            std::iter::once(g.actor.as_slice()).chain(g.critics.iter().map(|c| c.as_slice())).collect();
        let norm = global_norm(&all);
        let max = state0.config.max_grad_norm;
        let scale = if norm > max { max / (norm + 1e-6) } else { 1.0 };
        // Adam's first step: m = (1 - beta1) * g.
        let agree = |m: &[f32], beta1: f32, want: &[f32]| {
            let top = want.iter().fold(0.0f32, |a, x| a.max(x.abs()));
            assert!(top > 0.0);
            for (i, (m, w)) in m.iter().zip(want).enumerate() {
                assert!((m / (1.0 - beta1) - scale * w).abs() <= 1e-4 * scale * top, "entry {i}: {m} vs {w}");
            }
        };
        agree(&s.actor_opt.m, s.actor_opt.beta1, &g.actor);
        agree(&s.critic_opts[0].m, s.critic_opts[0].beta1, &g.critics[0]);
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs().max(1e-3);
        assert!(near(sums.policy, (g.pl / batch as f32) as f64), "{} vs {}", sums.policy, g.pl);
        assert!(near(sums.value, (g.vl / batch as f32) as f64), "{} vs {}", sums.value, g.vl);
        assert!(g.kl.abs() > 1e-4 && near(sums.kl, g.kl), "{} vs {}", sums.kl, g.kl);
        assert!(near(sums.grad_norm, norm as f64) && sums.clipped == g.cf);
        assert_eq!(g.cf, 8.0, "the ratios e^0.3 and e^-0.3 are clipped");
    }

    /// A non-finite loss or gradient stops the update with an error that names the update
    /// (one past the last finished): a value loss that overflows while the gradient's norm (in
    /// f64) stays finite, and a NaN return.
    #[test]
    fn optimise_refuses_a_non_finite_loss_naming_the_update() {
        let (mut state0, buf, ret, adv) = small_batch(|_| 0.0);
        state0.update = 4;
        let rows = vec![(0..adv.len()).map(|c| (c, adv[c])).collect::<Vec<_>>()];
        for bad in [1e30f32, f32::NAN] {
            let mut ret = ret.clone();
            ret[0][3] = bad;
            let mut s = state0.clone();
            let got = optimise(&mut s, &buf, &ret, &rows, &mut rand::rngs::StdRng::seed_from_u64(5));
            assert!(
                matches!(got, Err(TrainError::NonFinite { update: 5, what: "a loss or gradient" })),
                "return {bad}: {:?}",
                got.map(|_| ())
            );
        }
    }

    /// `--pref-mix`: with 0 the draws are the Dirichlet's, number for number (no extra draw);
    /// with 1 every preference is an anchor, each anchor drawn; in between, about that share.
    #[test]
    fn the_preference_mix_draws_anchors_at_its_share_and_nothing_extra_at_zero() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        cfg.algo = Algo::PpoPref;
        let anchors = vec![vec![1.0, 0.0, 0.0], vec![0.8, 0.1, 0.1], vec![0.2, 0.4, 0.4]];
        let draws = |cfg: &PpoConfig, n: usize| {
            let mut r = rand::rngs::StdRng::seed_from_u64(11);
            (0..n).map(|_| draw_preference(&mut r, 3, cfg)).collect::<Vec<_>>()
        };
        let mut r = rand::rngs::StdRng::seed_from_u64(11);
        let dirichlet: Vec<Vec<f32>> = (0..50).map(|_| draw_dirichlet(&mut r, 3, 1.0)).collect();
        assert_eq!(draws(&cfg, 50), dirichlet);
        // Anchors given but a share of 0 (validate refuses it; the sampler ignores them).
        assert_eq!(draws(&PpoConfig { pref_anchors: Some(anchors.clone()), ..cfg.clone() }, 50), dirichlet);
        let is_anchor = |w: &Vec<f32>| anchors.iter().position(|a| a.iter().zip(w).all(|(x, y)| *x as f32 == *y));
        let all = draws(&PpoConfig { pref_mix: 1.0, pref_anchors: Some(anchors.clone()), ..cfg.clone() }, 300);
        let mut count = [0usize; 3];
        for w in &all {
            count[is_anchor(w).expect("an anchor")] += 1;
        }
        assert!(count.iter().all(|&c| c > 60), "{count:?}");
        let half = draws(&PpoConfig { pref_mix: 0.5, pref_anchors: Some(anchors.clone()), ..cfg.clone() }, 1000);
        let anchored = half.iter().filter(|w| is_anchor(w).is_some()).count();
        assert!((420..=580).contains(&anchored), "{anchored} of 1000 anchored at a share of 0.5");
        assert!(half.iter().all(|w| w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f32>() - 1.0).abs() < 1e-5));
        // Validation: a share outside [0, 1], a share without anchors, anchors without a share,
        // an anchor of the wrong length or off the simplex.
        let ok = PpoConfig { pref_mix: 0.5, pref_anchors: Some(anchors.clone()), ..cfg.clone() };
        assert!(ok.validate().is_ok());
        for bad in [
            PpoConfig { pref_mix: 1.5, ..ok.clone() },
            PpoConfig { pref_mix: f64::NAN, ..ok.clone() },
            PpoConfig { pref_anchors: None, ..ok.clone() },
            PpoConfig { pref_mix: 0.0, ..ok.clone() },
            PpoConfig { pref_anchors: Some(vec![vec![0.5, 0.5]]), ..ok.clone() },
            PpoConfig { pref_anchors: Some(vec![vec![0.5, 0.6, -0.1]]), ..ok.clone() },
            PpoConfig { pref_anchors: Some(vec![vec![0.5, 0.2, 0.2]]), ..ok.clone() },
            PpoConfig { pref_anchors: Some(vec![]), ..ok.clone() },
        ] {
            assert!(bad.validate().is_err(), "{:?} {:?}", bad.pref_mix, bad.pref_anchors);
        }
    }

    /// pref_cells by hand: each episode goes to the objective its preference weighs most (a
    /// tie to the first), and each cell averages every objective's episode metric.
    #[test]
    fn pref_cells_group_episodes_by_their_largest_weight() {
        let finished = vec![
            (10, vec![100.0, -2.0, -1.0]),
            (20, vec![300.0, -4.0, -2.0]),
            (10, vec![50.0, -1.0, -3.0]),
            (5, vec![10.0, -1.0, -1.0]),
        ];
        let prefs = vec![vec![0.6, 0.3, 0.1], vec![0.5, 0.2, 0.3], vec![0.2, 0.5, 0.3], vec![0.2, 0.4, 0.4]];
        let cells = pref_cells(Robot::shipped("humanoid-standup").unwrap(), &finished, &prefs);
        let get = |c: &str, o: &str| cells[c].objectives[o];
        assert_eq!((cells["standup"].episodes, cells["qctrl"].episodes, cells["qim"].episodes), (2, 2, 0));
        // standup is a sum, the costs are means per step.
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(get("standup", "standup"), 200.0) && close(get("standup", "qctrl"), -0.2));
        assert!(close(get("standup", "qim"), -0.1));
        assert!(close(get("qctrl", "standup"), 30.0) && close(get("qctrl", "qctrl"), -0.15));
        assert!(close(get("qctrl", "qim"), -0.25));
        assert!(cells["qim"].objectives.is_empty());
    }

    #[test]
    fn a_standardised_preference_input_is_folded_into_the_blobs_first_layers() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        (cfg.algo, cfg.pref_input, cfg.pref_alpha) = (Algo::PpoPref, PrefInput::Standardised, 1.0);
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches) = (2, 2, 1);
        // Dirichlet(1) over 3: mean 1/3, variance 2 / (9 * 4), so the scale is 3 * sqrt(2).
        let (shift, scale) = cfg.pref_affine(3);
        assert!((shift - 1.0 / 3.0).abs() < 1e-7 && (scale - 3.0 * 2f32.sqrt()).abs() < 1e-5, "{shift} {scale}");
        assert_eq!(PpoConfig { pref_input: PrefInput::Raw, ..cfg.clone() }.pref_affine(3), (0.0, 1.0));
        let mut state = TrainState::new(cfg).unwrap();
        // A non-trivial normaliser, so that the observation part is exercised too.
        let d = state.obs_dim();
        state.obs_rms.mean.iter_mut().enumerate().for_each(|(i, m)| *m = (i % 7) as f64 * 0.1);
        let snap = state.snapshot();
        let obs: Vec<f32> = (0..d).map(|i| ((i * 13) % 17) as f32 * 0.2 - 1.5).collect();
        for w in [[0.2f32, 0.3, 0.5], [1.0, 0.0, 0.0], [0.0, 0.5, 0.5]] {
            // The trainer's networks on the normalised observation and the standardised weights ...
            let mut x = vec![0.0f32; d + 3];
            state.normalise_obs(&obs.iter().map(|&o| o as f64).collect::<Vec<_>>(), &mut x[..d]);
            write_pref_input(&state.config, &w, &mut x[d..]);
            assert!((x[d] - (w[0] - shift) * scale).abs() < 1e-6);
            let xm = DMatrix::from_column_slice(d + 3, 1, &x);
            let mean = state.actor.forward(&xm).output;
            // ... are the snapshot's (the blob's) on the raw observation and the raw weights
            // (`normalised` appends the uniform preference: replaced by w).
            let input = |w: &[f32]| -> Vec<f32> {
                let mut n = snap.normalised(&obs);
                n.truncate(d);
                n.extend_from_slice(w);
                n
            };
            let got = snap.actor.forward(snap.activation, &input(&w));
            for (k, g) in got.iter().enumerate() {
                let want = mean[(k, 0)];
                assert!((g - want).abs() <= 1e-4 * want.abs().max(1.0), "{w:?} action {k}: {g} vs {want}");
            }
            for (k, c) in state.critics.iter().enumerate() {
                let want = c.forward(&xm).output[(0, 0)];
                let got = snap.critics[k].forward(snap.activation, &input(&w))[0];
                // The critics' blob values are in original units: the scale is folded in too.
                let sd = state.ret_rms[k].std(1e-8)[0] as f32;
                assert!((got - want * sd).abs() <= 1e-4 * (want * sd).abs().max(1.0), "{w:?} critic {k}");
            }
        }
        // The advantage still weighs each sample by its raw preference, recovered from the input.
        let mut buf = RolloutBuffer::new(&state, 2, 2);
        let prefs = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0], [0.2, 0.3, 0.5]];
        for (c, p) in prefs.iter().enumerate() {
            let mut z = [0.0f32; 3];
            write_pref_input(&state.config, p, &mut z);
            for (j, &v) in z.iter().enumerate() {
                buf.obs[(d + j, c)] = v;
            }
        }
        let adv = vec![vec![1.0, 2.0, 3.0, 4.0], vec![4.0, 3.0, 2.0, 1.0], vec![0.0, 0.0, 0.0, 8.0]];
        let want = [1.0, 3.0, 0.5 * 3.0 + 0.5 * 2.0, 0.2 * 4.0 + 0.3 * 1.0 + 0.5 * 8.0];
        for ((c, a), w) in actor_rows(&state, &buf, &adv, &[1.0; 3])[0].iter().zip(want) {
            assert!((a - w).abs() < 1e-5, "sample {c}: {a} vs {w}");
        }
    }

    #[test]
    fn the_mean_row_schedule_gives_every_sample_the_weighted_mean_of_the_standardised_rows() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        cfg.algo = Algo::PpoMw;
        cfg.row_schedule = RowSchedule::Mean;
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches) = (2, 2, 1);
        let mut state = TrainState::new(cfg).unwrap();
        // Standardised over the batch (population std): A0' = (-1.5, -0.5, 0.5, 1.5) / sqrt(1.25)
        // and A1' = -A0' cancel in a uniform mean; A2' = (-2, -2, -2, 6) / sqrt(12).
        let adv = vec![vec![1.0, 2.0, 3.0, 4.0], vec![4.0, 3.0, 2.0, 1.0], vec![0.0, 0.0, 0.0, 8.0]];
        let unit = [1.0; 3];
        let buf = RolloutBuffer::new(&state, 2, 2);
        let got = |state: &TrainState| -> Vec<f32> {
            let rows = actor_rows(state, &buf, &adv, &unit);
            assert_eq!(rows.len(), 1);
            assert_eq!(rows[0].iter().map(|r| r.0).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
            rows[0].iter().map(|r| r.1).collect()
        };
        let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
        let a2 =
            |scale: f32| -> Vec<f32> { [-2.0f32, -2.0, -2.0, 6.0].iter().map(|x| x / 12f32.sqrt() * scale).collect() };
        // W = I, uniform rows: (0 + 0 + A2') / 3.
        state.w = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert!(close(&got(&state), &a2(1.0 / 3.0)), "{:?}", got(&state));
        // A preference (1, 1, 2) over the rows: A2' / 2.
        state.config.row_weights = Some(vec![1.0, 1.0, 2.0]);
        assert!(close(&got(&state), &a2(0.5)), "{:?}", got(&state));
        // Row 2 of W reads objective 0: (A0' + A1' + A0') / 3 = A0' / 3.
        state.config.row_weights = None;
        state.w = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0];
        let a0: Vec<f32> = [-1.5f32, -0.5, 0.5, 1.5].iter().map(|x| x / 1.25f32.sqrt() / 3.0).collect();
        assert!(close(&got(&state), &a0), "{:?} vs {a0:?}", got(&state));
    }

    #[test]
    fn the_aols_window_reaches_ppo_mw_as_a_count_of_visited_weights_and_old_configs_are_unbounded() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        cfg.algo = Algo::PpoMw;
        assert_eq!(TrainState::new(cfg.clone()).unwrap().aols.unwrap().max_visited, 3 * DEFAULT_AOLS_WINDOW);
        cfg.aols_window = 0;
        assert_eq!(TrainState::new(cfg.clone()).unwrap().aols.unwrap().max_visited, 0);
        // PPO_CCS solves no bound: it keeps every visited weight (its corners are never revisited).
        let mut ccs = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
        ccs.algo = Algo::PpoCcs;
        assert_eq!(TrainState::new(ccs).unwrap().aols.unwrap().max_visited, 0);
        // A config.json written before the field resumes as it was trained: unbounded.
        let mut v = serde_json::to_value(&cfg).unwrap();
        v.as_object_mut().unwrap().remove("aols_window");
        assert_eq!(serde_json::from_value::<PpoConfig>(v).unwrap().aols_window, 0);
    }

    #[test]
    fn the_aols_solver_reaches_ppo_mw_and_old_configs_and_checkpoints_keep_clarabel() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
        cfg.algo = Algo::PpoMw;
        let state = TrainState::new(cfg.clone()).unwrap();
        assert_eq!(state.aols.as_ref().unwrap().solver, LpSolver::Simplex);
        cfg.aols_solver = LpSolver::Clarabel;
        assert_eq!(TrainState::new(cfg.clone()).unwrap().aols.unwrap().solver, LpSolver::Clarabel);
        // Files written before the field: the config and the checkpoint's AOLS state.
        let mut v = serde_json::to_value(&cfg).unwrap();
        assert_eq!(v["aols_solver"], "clarabel");
        v.as_object_mut().unwrap().remove("aols_solver");
        assert_eq!(serde_json::from_value::<PpoConfig>(v).unwrap().aols_solver, LpSolver::Clarabel);
        let mut a = serde_json::to_value(state.aols.as_ref().unwrap()).unwrap();
        assert_eq!(a["solver"], "simplex");
        a.as_object_mut().unwrap().remove("solver");
        assert_eq!(serde_json::from_value::<crate::algo::ols::Aols>(a).unwrap().solver, LpSolver::Clarabel);
        // The pinned extremes likewise: on by default, off for configs without the field.
        assert!(state.aols.as_ref().unwrap().pin_extremes);
        let mut v = serde_json::to_value(&cfg).unwrap();
        v.as_object_mut().unwrap().remove("aols_pin_extremes");
        assert!(!serde_json::from_value::<PpoConfig>(v).unwrap().aols_pin_extremes);
    }

    #[test]
    fn the_marginal_rule_reaches_the_aols_state_and_is_validated() {
        for (rule, own) in [(MarginalRule::Delta, false), (MarginalRule::OwnWeight, true)] {
            let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
            (cfg.algo, cfg.marginal_rule) = (Algo::PpoMw, rule);
            assert_eq!(TrainState::new(cfg).unwrap().aols.unwrap().own_weight_rule, own, "{rule}");
        }
        // A rule that is not one of the two does not read (a config.json edited by hand).
        let mut v = serde_json::to_value(PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap())).unwrap();
        v["marginal_rule"] = serde_json::json!("largest");
        let err = serde_json::from_value::<PpoConfig>(v).unwrap_err().to_string();
        assert!(err.contains("unknown variant `largest`") && err.contains("own-weight"), "{err}");
        // The floor reaches the state; outside [0, 1], with own-weight or off PPO_MW it is refused.
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
        (cfg.algo, cfg.marginal_floor) = (Algo::PpoMw, 0.8);
        assert_eq!(TrainState::new(cfg).unwrap().aols.unwrap().own_weight_floor, 0.8);
        for (algo, rule, floor) in [
            (Algo::PpoMw, MarginalRule::Delta, 1.5),
            (Algo::PpoMw, MarginalRule::Delta, -0.1),
            (Algo::PpoMw, MarginalRule::Delta, f64::NAN),
            (Algo::PpoMw, MarginalRule::OwnWeight, 0.5),
            (Algo::PpoCcs, MarginalRule::Delta, 0.5),
        ] {
            let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid-standup").unwrap());
            (cfg.algo, cfg.marginal_rule, cfg.marginal_floor) = (algo, rule, floor);
            assert!(TrainState::new(cfg).is_err(), "{algo} {rule} {floor}");
        }
    }

    #[test]
    fn a_blob_in_original_units_carries_the_scales_in_its_critics() {
        let obs: Vec<f32> = (0..348).map(|i| ((i * 37) % 11) as f32 * 0.3 - 1.5).collect();
        for units in [ValueUnits::Original, ValueUnits::Normalised] {
            let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
            cfg.algo = Algo::PpoMw;
            cfg.value_units = units;
            let mut state = TrainState::new(cfg).unwrap();
            for (k, r) in state.ret_rms.iter_mut().enumerate() {
                r.var[0] = [4.0, 100.0, 0.25, 9.0, 0.01][k];
            }
            let snap = state.snapshot();
            let mut x = vec![0.0f32; 348];
            state.normalise_obs(&obs.iter().map(|&o| o as f64).collect::<Vec<_>>(), &mut x);
            let xm = DMatrix::from_column_slice(348, 1, &x);
            let got = snap.values(&obs);
            for (k, &g) in got.iter().enumerate().take(5) {
                let v = state.critics[k].forward(&xm).output[(0, 0)];
                let sd = state.ret_rms[k].std(1e-8)[0] as f32;
                let (want, scale) = if units == ValueUnits::Original { (v * sd, 1.0) } else { (v, sd) };
                assert!((g - want).abs() <= 1e-5 * want.abs().max(1.0), "{units} {k}: {g} vs {want}");
                assert_eq!(snap.value_scale[k], scale, "{units} {k}");
            }
        }
    }

    #[test]
    fn the_ppo_gradient_matches_finite_differences() {
        ppo_gradient_matches_finite_differences(false);
    }

    /// The same with the clipped value loss (`--clip-vloss`), the old values set so that some
    /// samples' new values are inside the clip range and some beyond it.
    #[test]
    fn the_ppo_gradient_with_the_clipped_value_loss_matches_finite_differences() {
        ppo_gradient_matches_finite_differences(true);
    }

    fn ppo_gradient_matches_finite_differences(clip_vloss: bool) {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
        cfg.clip_vloss = clip_vloss;
        cfg.ent_coef = 0.01;
        cfg.clip_coef = 0.2;
        // tanh keeps the loss smooth in the weights (ReLU kinks would spoil finite differences).
        cfg.activation = mow_core::nn::Activation::Tanh;
        let mut state = TrainState::new(cfg).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for p in state.actor.params.iter_mut().chain(state.critics[0].params.iter_mut()) {
            *p += rng.random_range(-0.05..0.05);
        }
        state.log_std.iter_mut().for_each(|l| *l = rng.random_range(-1.0..0.0));
        let b = 12;
        let obs = DMatrix::<f32>::from_fn(348, b, |_, _| rng.random_range(-2.0..2.0));
        let act = DMatrix::<f32>::from_fn(17, b, |_, _| rng.random_range(-1.0..1.0));
        let ret = vec![(0..b).map(|_| rng.random_range(-1.0..1.0)).collect::<Vec<f32>>()];
        // Old values 0.05 and 0.1 from the new ones (inside clip_coef 0.2, the unclipped error
        // counts), 0.5 and 0.6 (beyond it: the larger of the two errors counts), and 5 (the
        // clipped error is the larger: the loss is flat in the new value; the new value is
        // also less than a fifth of the old, which a ratio in place of the difference would
        // take for inside the clip).
        let v_now = state.critics[0].forward(&obs).output;
        let val = if clip_vloss {
            vec![(0..b).map(|c| v_now[(0, c)] + [0.05, -0.1, 0.5, -0.6, 5.0][c % 5]).collect::<Vec<f32>>()]
        } else {
            vec![vec![0.0f32; b]]
        };
        // Old log-probabilities set so that the ratios are 1.02, 0.97 (inside the clip range),
        // 1.82 and 0.50 (outside it), away from the clip's kinks.
        let mean = state.actor.forward(&obs).output;
        let logp: Vec<f32> = (0..b)
            .map(|c| {
                let mut lp = -state.log_std.iter().sum::<f32>() - 0.5 * 17.0 * LOG_2PI;
                for j in 0..17 {
                    let z = (act[(j, c)] - mean[(j, c)]) / state.log_std[j].exp();
                    lp -= 0.5 * z * z;
                }
                lp - [0.02, -0.03, 0.6, -0.7][c % 4]
            })
            .collect();
        let data = Batch { obs: &obs, act: &act, logp: &logp, ret: &ret, val: &val };
        let chunk: Vec<usize> = (0..b).collect();
        let adv: Vec<f32> = (0..b).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (h0, h1) = chunk.split_at(5);
        let (a0, a1) = adv.split_at(5);
        // Through the stacked first layers, as training computes it.
        let nets: Vec<&Mlp> = std::iter::once(&state.actor).chain(&state.critics).collect();
        let st = crate::algo::nn::stack(&nets);
        assert!(st.is_some(), "the actor and the critic stack");
        let (g0, g1) =
            (shard_grad(&state, st.as_ref(), &data, h0, a0, b), shard_grad(&state, st.as_ref(), &data, h1, a1, b));
        let ga: Vec<f32> = g0.actor.iter().zip(&g1.actor).map(|(x, y)| x + y).collect();
        let gc: Vec<f32> = g0.critics[0].iter().zip(&g1.critics[0]).map(|(x, y)| x + y).collect();
        let n_actor = state.actor.params.len();
        let h = 1e-3f32;
        let mut checked = 0;
        let mut worst = 0.0f64;
        // Actor weights of every layer, all log-stds, critic weights.
        let picks: Vec<usize> = (0..n_actor).step_by(997).chain(n_actor..n_actor + 17).collect();
        for &k in &picks {
            fn get(s: &mut TrainState, k: usize, n_actor: usize) -> &mut f32 {
                if k < n_actor { &mut s.actor.params[k] } else { &mut s.log_std[k - n_actor] }
            }
            let p0 = *get(&mut state, k, n_actor);
            *get(&mut state, k, n_actor) = p0 + h;
            let lp = loss(&state, &data, &chunk, &adv);
            *get(&mut state, k, n_actor) = p0 - h;
            let lm = loss(&state, &data, &chunk, &adv);
            *get(&mut state, k, n_actor) = p0;
            let fd = (lp - lm) / (2.0 * h as f64);
            worst = worst.max((fd - ga[k] as f64).abs() / (1e-2 + fd.abs()));
            checked += 1;
        }
        for k in (0..state.critics[0].params.len()).step_by(811) {
            let p0 = state.critics[0].params[k];
            state.critics[0].params[k] = p0 + h;
            let lp = loss(&state, &data, &chunk, &adv);
            state.critics[0].params[k] = p0 - h;
            let lm = loss(&state, &data, &chunk, &adv);
            state.critics[0].params[k] = p0;
            let fd = (lp - lm) / (2.0 * h as f64);
            worst = worst.max((fd - gc[k] as f64).abs() / (1e-2 + fd.abs()));
            checked += 1;
        }
        assert!(checked > 40);
        assert!(worst < 5e-3, "clip_vloss {clip_vloss}: worst relative error {worst}");
        // The sums reported beside the gradient: the two halves' add up to the whole's.
        let want = loss_parts(&state, &data, &chunk, &adv);
        let got = [(g0.pl + g1.pl) as f64, (g0.vl + g1.vl) as f64, g0.kl + g1.kl, g0.cf + g1.cf];
        for (name, g, w) in [("pl", got[0], want.pl), ("vl", got[1], want.vl), ("kl", got[2], want.kl)] {
            assert!((g - w).abs() <= 1e-4 * w.abs().max(1e-2), "{name}: {g} vs {w}");
        }
        assert_eq!((got[3], want.clipped), (6.0, 6.0), "the ratios 1.82 and 0.50 are clipped");
    }

    /// Phase 6 by hand: every metric of an update from made-up loss sums, timings, values,
    /// returns and two finished episodes, each worked out here from its definition in
    /// docs/TRAINING.md (means over minibatches or samples, the explained variance of the
    /// first critic, the Gaussian's entropy, each objective's episode metric).
    #[test]
    fn update_metrics_reports_each_sum_time_and_episode_by_hand() {
        let mut cfg = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
        (cfg.num_envs, cfg.num_steps, cfg.num_minibatches) = (2, 2, 1);
        let mut state = TrainState::new(cfg).unwrap();
        (state.update, state.global_step, state.elapsed_s) = (7, 4096, 12.5);
        state.log_std.iter_mut().for_each(|l| *l = -0.5);
        let mut buf = RolloutBuffer::new(&state, 2, 2);
        let k = state.objectives.len();
        buf.val[0] = vec![1.0, 2.0, 3.0, 4.0];
        let ret = vec![vec![1.5f32, 2.0, 2.5, 5.0]; k];
        // Objectives in the env's order: MEL, MER, LVel, QCtrl, QIm.
        let rollout = RolloutStats {
            finished: vec![(10, vec![10.0, 50.0, 2.0, -1.0, -0.5]), (20, vec![20.0, 150.0, 6.0, -4.0, -1.0])],
            finished_pref: Vec::new(),
            env_s: 0.3,
        };
        let losses =
            LossSums { policy: 3.0, value: 5.0, kl: 0.2, clipped: 1.0, grad_norm: 6.0, minibatches: 2, samples: 4 };
        let timing = Timing { rollout_s: 0.5, env_s: 0.3, update_s: 0.25, aols_s: 0.05 };
        let m = update_metrics(&state, &buf, &ret, &rollout, &losses, None, timing, 3e-4);
        assert_eq!((m.update, m.global_step, m.time_s, m.episodes), (7, 4096, 12.5, 2));
        assert_eq!((m.rollout_s, m.env_s, m.update_s, m.aols_s), (0.5, 0.3, 0.25, 0.05));
        assert!((m.sps - 4.0 / 0.75).abs() < 1e-9, "4 samples in 0.5 + 0.25 s: {}", m.sps);
        assert_eq!(m.learning_rate, 3e-4);
        let near = |a: f32, b: f64| (a as f64 - b).abs() < 1e-6 * b.abs().max(1.0);
        assert!(near(m.policy_loss, 1.5) && near(m.value_loss, 2.5) && near(m.grad_norm, 3.0), "{m:?}");
        assert!(near(m.approx_kl, 0.05) && near(m.clipfrac, 0.25), "{m:?}");
        let entropy = 17.0 * (-0.5 + 0.5 * ((2.0 * std::f64::consts::PI).ln() + 1.0));
        assert!(near(m.entropy, entropy), "{} vs {entropy}", m.entropy);
        // Residuals 0.5, 0, -0.5, 1: variance 0.3125; returns' variance 1.8125.
        assert!(near(m.explained_variance, 1.0 - 0.3125 / 1.8125), "{}", m.explained_variance);
        assert_eq!((m.episodic_return, m.episodic_length), (Some(100.0), Some(15.0)));
        let want = [("lvel", 0.25), ("mel", 15.0), ("mer", 100.0), ("qctrl", -0.15), ("qim", -0.05)];
        assert_eq!(m.objectives.len(), 5);
        for (name, w) in want {
            assert!((m.objectives[name] - w).abs() < 1e-12, "{name}: {} vs {w}", m.objectives[name]);
        }
        assert!(m.w.is_none() && m.undominated.is_none() && m.pref_cells.is_none());
        // Returns without spread: no explained variance; no episode: no return.
        let flat = vec![vec![2.0f32; 4]; k];
        let none = RolloutStats { finished: Vec::new(), finished_pref: Vec::new(), env_s: 0.0 };
        let timing = Timing { rollout_s: 0.5, env_s: 0.3, update_s: 0.25, aols_s: 0.0 };
        let m = update_metrics(&state, &buf, &flat, &none, &losses, None, timing, 3e-4);
        assert!(m.explained_variance.is_nan());
        assert_eq!((m.episodes, m.episodic_return, m.episodic_length), (0, None, None));
        assert!(m.objectives.is_empty());
    }
}
