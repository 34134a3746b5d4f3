//! The trainer's configuration: [`PpoConfig`], every hyperparameter of a run, saved as the run
//! folder's `config.json`, and the closed sets of values some of them take, as enums.
//!
//! One place for each value (so a default cannot drift between two copies):
//! - **Defaults**: [`PpoConfig::base`] writes every field once; [`PpoConfig::defaults`] (the
//!   best configuration measured, `--preset default`) and [`PpoConfig::paper`] (`--preset
//!   paper`) change a few of them, and [`PpoConfig::preset`] sets the fields only one algorithm
//!   reads. The CLI flags of `train` (and `bench-train`) have no defaults of their own: a flag
//!   not given leaves the preset's value, so a preset can set any field, and a given flag wins.
//!   `train --print-config` prints the configuration a command would train with.
//! - **What a config.json written before a field existed means**: the `#[serde(default = ..)]`
//!   functions at the end of this file (the `legacy_*` ones). They are not defaults: they keep an
//!   old run reading, and resuming, as it was trained (an old PPO_MW run was trained with
//!   sequential rows in normalised units, whatever today's default is).
//! - **Names**: each enum's serde name is the CLI's value and the string every config.json has
//!   held (`ppo-mw`, `own-weight`, `normalised`, ...), so old files read unchanged.
//!
//! The objective stays a name (`mer`, `standup`, ...): its set is the env's objective metadata
//! (`mow_core::objectives`), checked by [`PpoConfig::validate`], not a fixed list.

use crate::algo::error::TrainError;
use crate::env::Robot;
use mow_core::nn::Activation;

/// `--algo`: which algorithm trains the actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Algo {
    /// Single-objective PPO on `--objective`.
    Ppo,
    /// PPO_MW: W from AOLS's marginal weights (the paper's method).
    PpoMw,
    /// PPO_CCS: W from exact OLS corner weights (the paper's baseline).
    PpoCcs,
    /// One fixed weight vector (`--weights`) over every objective's advantage.
    PpoLinear,
    /// One actor conditioned on a preference drawn per episode (not in the paper).
    PpoPref,
}

impl Algo {
    /// The name on the command line and in config.json.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ppo => "ppo",
            Algo::PpoMw => "ppo-mw",
            Algo::PpoCcs => "ppo-ccs",
            Algo::PpoLinear => "ppo-linear",
            Algo::PpoPref => "ppo-pref",
        }
    }

    /// PPO_MW and PPO_CCS: the algorithms with a learned W and an AOLS state.
    pub fn learns_w(self) -> bool {
        matches!(self, Algo::PpoMw | Algo::PpoCcs)
    }
}

/// `--row-schedule`: how PPO_MW's and PPO_CCS's I rows train the actor ([`PpoConfig::row_schedule`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum RowSchedule {
    /// Every minibatch mixes the rows' sequences, each sample with its own row's advantage.
    Interleaved,
    /// Row after row, Algorithm 2 as written.
    Sequential,
    /// Every sample carries the mean of the rows' standardised advantages.
    Mean,
}

/// `--marginal-rule`: which candidate of a cell of Q becomes the row's marginal weight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum MarginalRule {
    /// The largest maximal improvement Delta (the paper's).
    Delta,
    /// The largest own weight w_i (PPO_CCS's rule on AOLS's queue).
    OwnWeight,
}

/// `--value-units`: the units W and AOLS's value vectors work in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ValueUnits {
    /// Each objective's own units (critic value x its return scale).
    Original,
    /// The critics' normalised units.
    Normalised,
}

/// `--pref-input`: how `ppo-pref`'s networks take the preference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PrefInput {
    /// The weights as they are (each in [0, 1], summing to 1): beside 348 observations of
    /// unit spread, each varies by about 0.16 under Dirichlet(1) over 5 objectives. Configs
    /// without the field (every ppo-pref run before it) read as this.
    Raw,
    /// Each weight minus its mean 1/I over its standard deviation under the sampling
    /// Dirichlet, as the observations are standardised; folded into the first layers at
    /// export, so the blob takes the raw preference. The default: the actor follows the
    /// preference with it (docs/RESULTS.md, "One actor for every trade-off").
    #[default]
    Standardised,
}

/// `--preset`: the configuration the flags start from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The best configuration measured (docs/TRAINING.md).
    #[default]
    Default,
    /// Every value as the paper gives it, PPO_MW as Algorithm 2 is written.
    Paper,
}

macro_rules! display_as_name {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                let v = clap::ValueEnum::to_possible_value(self).expect("no variant is skipped");
                f.write_str(v.get_name())
            }
        }
    )*};
}
display_as_name!(Algo, RowSchedule, MarginalRule, ValueUnits, Preset, PrefInput);

/// Every hyperparameter, with its default. All are CLI flags of `mow-train train` and saved
/// in the run folder's `config.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpoConfig {
    /// The robot: a shipped name (`humanoid`, `hopper`, `mo-ant`, ...), a Gymnasium or
    /// MO-Gymnasium id, or a robot file's path, with its `--env-arg` keywords
    /// (docs/ROBOTS.md); config.json holds the name alone for a shipped robot with its defaults.
    pub env: Robot,
    /// `ppo` (single objective), `ppo-mw`, `ppo-ccs`, `ppo-linear` or `ppo-pref`.
    pub algo: Algo,
    /// PPO: the objective whose reward is maximised (`mer` is Gymnasium's own reward). The
    /// multi-objective algorithms train every objective and report this one's return.
    pub objective: String,
    /// Total env steps to train for.
    pub total_steps: u64,
    pub seed: u64,
    /// Worker threads stepping the envs.
    pub threads: usize,
    /// Parallel environments (paper: 8 for Humanoid, 2 for Standup).
    pub num_envs: usize,
    /// Steps per env per update (paper: 2048).
    pub num_steps: usize,
    /// Discount (paper: 0.99).
    pub gamma: f64,
    /// GAE lambda (paper: 0.95).
    pub gae_lambda: f64,
    /// Adam learning rate (paper: 3e-4).
    pub learning_rate: f32,
    /// Anneal the learning rate linearly to 0 over the run.
    pub anneal_lr: bool,
    /// Epochs over each batch.
    pub update_epochs: usize,
    /// Minibatches per epoch (batch / this = minibatch size).
    pub num_minibatches: usize,
    /// Surrogate clipping coefficient (paper: 0.2).
    pub clip_coef: f32,
    /// Clip the value loss around the old values, as PPO2 does.
    pub clip_vloss: bool,
    /// Entropy bonus coefficient.
    pub ent_coef: f32,
    /// Value loss coefficient.
    pub vf_coef: f32,
    /// Global gradient-norm clip.
    pub max_grad_norm: f32,
    /// Standardise advantages per minibatch.
    pub norm_adv: bool,
    /// Clip of normalised observations.
    pub obs_clip: f32,
    /// Clip of normalised rewards.
    pub reward_clip: f32,
    /// Actor hidden sizes (paper: 64, 64).
    pub actor_hidden: Vec<usize>,
    /// Critic hidden sizes (paper: 64).
    pub critic_hidden: Vec<usize>,
    /// `relu` (paper) or `tanh`.
    pub activation: Activation,
    /// Initial log standard deviation of the Gaussian actor.
    pub init_log_std: f32,
    /// Adam epsilon.
    pub adam_eps: f32,
    /// Write a checkpoint every this many updates.
    pub checkpoint_every: usize,
    /// `ppo-linear`: the fixed objective weights (one per objective of the env, summing to 1).
    #[serde(default)]
    pub weights: Option<Vec<f64>>,
    /// `ppo-mw`: AOLS tolerance eps (candidates need Delta > eps; Delta_r below it may stop).
    #[serde(default = "legacy_aols_eps")]
    pub aols_eps: f64,
    /// `ppo-mw`/`ppo-ccs`: W_i <- (1 - beta) W_i + beta m_i (1 is the paper's literal rule;
    /// the default 0.2 lets W settle). Configs written before the default changed read as 1.
    #[serde(default = "legacy_w_beta")]
    pub w_beta: f64,
    /// `ppo-mw`/`ppo-ccs`: most value vectors kept in S (oldest dropped first).
    #[serde(default = "legacy_max_values")]
    pub max_values: usize,
    /// `ppo-mw`/`ppo-ccs`: update every row of W on the whole batch instead of its 1/I chunk.
    #[serde(default)]
    pub whole_batch_rows: bool,
    /// `ppo-mw`/`ppo-ccs`: a preference over the actor's rows: row i's advantages are scaled by
    /// `I * w_i / sum(w)` before the epochs (None: every row weighs the same, the paper's
    /// reading). Not in the paper; docs/TRAINING.md.
    #[serde(default)]
    pub row_weights: Option<Vec<f64>>,
    /// `ppo-mw`: stop once Delta_r stays below `aols_eps` for this many updates (0: never).
    #[serde(default)]
    pub stop_after_converged: usize,
    /// `ppo-mw`/`ppo-ccs`: how the I rows train the actor. `mean` (the default): every sample
    /// of the whole batch carries the mean over the I rows of their advantages
    /// A^i = sum_j w_ij A^j (each standardised over the batch, weighted by `row_weights` when
    /// given): the expectation of what an interleaved sample carries, without the noise of
    /// drawing one row per sample. `interleaved` (the default before `mean` was measured):
    /// every minibatch mixes the rows' sequences, each sample carrying its own row's
    /// advantage (standardised per row), so the actor takes as many steps as PPO and no row
    /// has the last word. `sequential`: Algorithm 2 as written, row 1's sequence first, then
    /// row 2's, and so on. Configs written before this field existed read as `sequential`.
    #[serde(default = "legacy_row_schedule")]
    pub row_schedule: RowSchedule,
    /// `ppo-mw`: which candidate of a cell of Q becomes the row's marginal weight. `delta`
    /// (the paper's, and the default): the largest maximal improvement Delta. `own-weight`:
    /// the largest own weight w_i, PPO_CCS's rule on AOLS's queue (not in the paper; it keeps
    /// W nearer the identity).
    #[serde(default = "legacy_marginal_rule")]
    pub marginal_rule: MarginalRule,
    /// `ppo-mw` with the `delta` rule: only candidates whose own weight w_i is at least this
    /// floor compete on Delta (none in the cell: the largest w_i). 0 (the default) is the
    /// paper's rule; 1 is `own-weight` in effect. Between the two rules; not in the paper.
    #[serde(default)]
    pub marginal_floor: f64,
    /// Objectives reported as a mean per step (LVel, QCtrl, QIm) as rates: when true, a
    /// termination does not end them; their last rate is held (r + gamma V(s_t)). When false
    /// (the default, and the paper-literal reading), a fall ends them like every objective, so
    /// the cost objectives gain from falling; measured, holding them did not help (RESULTS.md).
    #[serde(default)]
    pub rates_continue_at_termination: bool,
    /// `ppo-mw`/`ppo-ccs`: the units W and AOLS work in. `original`: value vectors in each
    /// objective's own units (critic value x its return scale), so that A^i = sum_j w_ij s_j A^j
    /// with s_j the scale. `normalised`: the critics' normalised units, whose scales drift as
    /// the running return std moves. Configs written before this field existed read as
    /// `normalised`.
    #[serde(default = "legacy_value_units")]
    pub value_units: ValueUnits,
    /// Env groups of the rollout (must divide `num_envs`). 1 (the default): every env steps
    /// together (lockstep) and the running statistics take all envs each step. G > 1: G groups,
    /// each on its own worker thread with no barrier between the groups' steps (EnvPool-style),
    /// each normalising with the rollout's starting statistics updated by its own envs and
    /// sampling from its own generator; the shared statistics take every step of all envs in
    /// lockstep order at the rollout's end. Faster on several threads; other numbers (depending
    /// on G, never on the thread count). Not in the paper; docs/TRAINING.md.
    #[serde(default = "legacy_env_groups")]
    pub env_groups: usize,
    /// `ppo-mw`: AOLS keeps the visited weights of the last this many updates (at most
    /// `aols_window x I` of them, the newest; docs/TRAINING.md, "Bounded AOLS"). Each optimistic
    /// bound is an LP with one constraint per visited weight, so unbounded (0: `--preset paper`,
    /// and configs written before this field) an AOLS step costs more with every update and a
    /// run's cost grows with the square of its length. Not in the paper, whose loop stops on a
    /// time-out instead. `ppo-ccs` has no bound to solve and keeps every visited weight.
    #[serde(default)]
    pub aols_window: usize,
    /// `ppo-mw`: the solver of AOLS's optimistic bounds (`--aols-solver`): `simplex`, a dense
    /// simplex on the bound's dual written for these LPs of I rows (about 50 times faster than
    /// clarabel at 100 visited weights, docs/RESULTS.md "Bounded AOLS"; the default), or
    /// `clarabel`, the interior-point solver every run before this field used (`--preset
    /// paper`, and configs without the field, so that they keep their numbers). Not in the
    /// paper, which names no solver.
    #[serde(default = "crate::algo::ols::LpSolver::legacy")]
    pub aols_solver: crate::algo::ols::LpSolver,
    /// `ppo-mw` with `aols_window`: keep the extreme weights e_i (visited at the first update,
    /// W starting as the identity) beyond the window (`--aols-pin-extremes`; the default, and
    /// false for `--preset paper` and configs without the field). Without them most bounds of
    /// a windowed AOLS are infinite and Delta stops ranking the corners (docs/TRAINING.md,
    /// "Bounded AOLS"). Not in the paper, whose AOLS is unbounded.
    #[serde(default)]
    pub aols_pin_extremes: bool,
    /// `ppo-pref`: the concentration of the symmetric Dirichlet each env draws its episode's
    /// preference from (1: uniform over the simplex; larger: nearer the centre; smaller: nearer
    /// the corners). Not in the paper.
    #[serde(default = "legacy_pref_alpha")]
    pub pref_alpha: f64,
    /// `ppo-pref`: the preference as the networks' input (`--pref-input`): `standardised` (the
    /// default) over the sampling Dirichlet (its mean and std per weight; the blob's first
    /// layers absorb the affine map at export, so a controller passes the raw weights), or
    /// `raw`. Every other algorithm records `raw`; configs without the field read as `raw`.
    /// Not in the paper.
    #[serde(default = "legacy_pref_input")]
    pub pref_input: PrefInput,
    /// `ppo-pref`: the share of episodes whose preference is one of `pref_anchors` (chosen
    /// uniformly) instead of a Dirichlet(`pref_alpha`) draw (`--pref-mix`; 0, the default and
    /// the value of configs without the field: every preference from the Dirichlet). The
    /// standardised input keeps the Dirichlet's mean and spread. Not in the paper: preferences
    /// "mixed with the linear front's weights", so the actor is trained where it is judged.
    #[serde(default)]
    pub pref_mix: f64,
    /// `ppo-pref` with `pref_mix` above 0: the preferences episodes are anchored at, each one
    /// weight per objective summing to 1 (`--pref-anchors`, e.g. the linear front's weights).
    #[serde(default)]
    pub pref_anchors: Option<Vec<Vec<f64>>>,
}

/// The accepted `init_log_std` (a policy's initial action noise, as log std): outside it a
/// run either cannot explore (std below 1e-4) or saturates every actuator from the first step.
pub const INIT_LOG_STD_RANGE: (f32, f32) = (-10.0, 2.0);

/// [`PpoConfig::defaults`]' `aols_window`: measured in docs/RESULTS.md, "Bounded AOLS".
pub const DEFAULT_AOLS_WINDOW: usize = 20;

impl PpoConfig {
    /// The configuration a run of `algo` on `env` starts from, before any flag: the preset's
    /// values, with the AOLS fields that only PPO_MW reads (`aols_window`, `aols_solver`,
    /// `aols_pin_extremes`) at their neutral values (0, clarabel, false) for every other
    /// algorithm, so that a config.json records no bound an algorithm does not solve.
    pub fn preset(preset: Preset, env: Robot, algo: Algo) -> PpoConfig {
        let c = match preset {
            Preset::Default => PpoConfig::defaults(env),
            Preset::Paper => PpoConfig::paper(env),
        };
        let base = PpoConfig::base(env);
        let c = match algo {
            Algo::PpoMw => PpoConfig { algo, ..c },
            _ => PpoConfig {
                algo,
                aols_window: base.aols_window,
                aols_solver: base.aols_solver,
                aols_pin_extremes: base.aols_pin_extremes,
                ..c
            },
        };
        // Only ppo-pref feeds a preference to its networks.
        match algo {
            Algo::PpoPref => c,
            _ => PpoConfig { pref_input: PrefInput::Raw, ..c },
        }
    }

    /// `mow-train train`'s defaults: the best configuration measured on each env
    /// (docs/RESULTS.md, "Defaults"), shared by every algorithm. On Humanoid they differ from
    /// [`PpoConfig::paper`]'s PPO values in shorter updates (`num_steps` 512 instead of 2048:
    /// four times as many updates per million steps) and a smaller initial action noise
    /// (`init_log_std` -0.5, std 0.61 instead of 1 for actions bounded by +-0.4). On
    /// HumanoidStandup those two values were measured worse (2 envs x 512 steps is a batch of
    /// 1,024), so it keeps the paper's; mo-humanoid keeps them too (only they were measured).
    ///
    /// On every env, PPO_MW's and PPO_CCS's rows train the actor with `row_schedule` `mean`
    /// (every sample carries the mean of the rows' standardised advantages), measured better
    /// than the interleaved rows of the base on both envs, three seeds each (docs/RESULTS.md,
    /// "The Pareto yardstick"); PPO_MW's AOLS is bounded (docs/TRAINING.md, "Bounded AOLS").
    pub fn defaults(env: Robot) -> PpoConfig {
        let base = PpoConfig {
            row_schedule: RowSchedule::Mean,
            aols_window: DEFAULT_AOLS_WINDOW,
            aols_solver: crate::algo::ols::LpSolver::Simplex,
            aols_pin_extremes: true,
            ..PpoConfig::base(env)
        };
        // The robot file's `[training.defaults]` (Humanoid's num_steps and init_log_std, the
        // suite's CleanRL network), laid over by field name; a robot file's bad value is
        // reported by `validate_robot_defaults`, and ignored here.
        if env.training.defaults.is_empty() {
            return base;
        }
        let Ok(serde_json::Value::Object(mut v)) = serde_json::to_value(&base) else { return base };
        for (k, x) in &env.training.defaults {
            v.insert(k.clone(), x.clone());
        }
        serde_json::from_value(serde_json::Value::Object(v)).unwrap_or(base)
    }

    /// A robot file's `[training.defaults]` that does not read as a configuration, named.
    pub fn validate_robot_defaults(env: Robot) -> Result<(), TrainError> {
        let base = PpoConfig::base(env);
        let serde_json::Value::Object(mut v) =
            serde_json::to_value(&base).map_err(|e| TrainError::Config(e.to_string()))?
        else {
            return Ok(());
        };
        for (k, x) in &env.training.defaults {
            if !v.contains_key(k) {
                return Err(TrainError::Config(format!(
                    "robot {}: training.defaults.{k} is not a training setting (see `train --print-config`)",
                    env.spec()
                )));
            }
            v.insert(k.clone(), x.clone());
        }
        serde_json::from_value::<PpoConfig>(serde_json::Value::Object(v))
            .map(|_| ())
            .map_err(|e| TrainError::Config(format!("robot {}: training.defaults: {e}", env.spec())))
    }

    /// The paper's values (`--preset paper`): PPO's hyperparameters as the paper gives them
    /// (8 envs, 2 for Standup, x 2048 steps, initial log-std 0) and PPO_MW as Algorithm 2 is
    /// written (W_i replaced by the marginal weight, beta 1; rows trained one after the other;
    /// W in the critics' normalised units; AOLS unbounded). docs/TRAINING.md lists each value.
    pub fn paper(env: Robot) -> PpoConfig {
        PpoConfig {
            w_beta: 1.0,
            row_schedule: RowSchedule::Sequential,
            value_units: ValueUnits::Normalised,
            ..PpoConfig::base(env)
        }
    }

    /// Every field, written once: the paper's PPO hyperparameters with mow's PPO_MW reading
    /// (beta 0.2, interleaved rows, W in original units; docs/TRAINING.md), the defaults before
    /// the first measured defaults, kept as the base both presets are built from.
    fn base(env: Robot) -> PpoConfig {
        PpoConfig {
            env,
            algo: Algo::Ppo,
            objective: env.training.objective.clone().unwrap_or_else(|| env.objectives()[0].name.to_string()),
            total_steps: 1_000_000,
            seed: 1,
            threads: crate::env::cores(),
            num_envs: env.training.num_envs.unwrap_or(8),
            num_steps: 2048,
            gamma: 0.99,
            gae_lambda: 0.95,
            learning_rate: 3e-4,
            anneal_lr: true,
            update_epochs: 10,
            num_minibatches: 32,
            clip_coef: 0.2,
            clip_vloss: false,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            norm_adv: true,
            obs_clip: 10.0,
            reward_clip: 10.0,
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64],
            activation: Activation::Relu,
            init_log_std: 0.0,
            adam_eps: 1e-5,
            checkpoint_every: 5,
            weights: None,
            aols_eps: 1e-3,
            w_beta: 0.2,
            max_values: 32,
            whole_batch_rows: false,
            row_weights: None,
            stop_after_converged: 0,
            row_schedule: RowSchedule::Interleaved,
            marginal_rule: MarginalRule::Delta,
            marginal_floor: 0.0,
            rates_continue_at_termination: false,
            value_units: ValueUnits::Original,
            env_groups: 1,
            aols_window: 0,
            aols_solver: crate::algo::ols::LpSolver::Clarabel,
            aols_pin_extremes: false,
            pref_alpha: 1.0,
            pref_input: PrefInput::Standardised,
            pref_mix: 0.0,
            pref_anchors: None,
        }
    }

    /// The algorithms that keep W (one critic per objective).
    pub fn multi_objective(&self) -> bool {
        self.algo != Algo::Ppo
    }

    /// `ppo-pref`: the actor and the critics take a preference over the objectives (one
    /// weight each) after the normalised observation.
    pub fn preference_conditioned(&self) -> bool {
        self.algo == Algo::PpoPref
    }

    /// `ppo-pref` over `k` objectives: the preference's input is `(w - shift) * scale` per
    /// weight: (0, 1) raw; standardised, the Dirichlet(alpha)'s mean 1/k and the inverse of its
    /// standard deviation `sqrt((k - 1) / (k^2 (k alpha + 1)))`.
    pub fn pref_affine(&self, k: usize) -> (f32, f32) {
        match self.pref_input {
            PrefInput::Raw => (0.0, 1.0),
            PrefInput::Standardised => {
                let kf = k as f64;
                let var = (kf - 1.0) / (kf * kf * (kf * self.pref_alpha + 1.0));
                ((1.0 / kf) as f32, (1.0 / var.sqrt()) as f32)
            }
        }
    }

    pub fn kind(&self) -> Result<Robot, TrainError> {
        Ok(self.env)
    }

    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }

    pub fn num_updates(&self) -> usize {
        (self.total_steps as usize).div_ceil(self.batch_size()).max(1)
    }

    /// Checks every value; the message names the flag.
    pub fn validate(&self) -> Result<(), TrainError> {
        let kind = self.env;
        let bad = |s: String| Err(TrainError::Config(s));
        if mow_core::objectives::index_of(kind.objectives(), &self.objective).is_none() {
            let names: Vec<&str> = kind.objectives().iter().map(|o| o.name).collect();
            return bad(format!(
                "--objective {} is not an objective of {}; choose one of {}",
                self.objective,
                kind,
                names.join(", ")
            ));
        }
        match self.algo {
            Algo::Ppo | Algo::PpoMw | Algo::PpoCcs => {}
            Algo::PpoPref => {
                if !(self.pref_alpha.is_finite() && self.pref_alpha > 0.0 && self.pref_alpha <= 1e3) {
                    return bad(format!("--pref-alpha must be a positive number up to 1000, got {}", self.pref_alpha));
                }
                if !(self.pref_mix.is_finite() && (0.0..=1.0).contains(&self.pref_mix)) {
                    return bad(format!("--pref-mix must be a share between 0 and 1, got {}", self.pref_mix));
                }
                let n = kind.objectives().len();
                match (&self.pref_anchors, self.pref_mix > 0.0) {
                    (None, false) => {}
                    (None, true) => {
                        return bad("--pref-mix above 0 needs --pref-anchors (the preferences to mix in)".into());
                    }
                    (Some(_), false) => {
                        return bad("--pref-anchors needs --pref-mix above 0 (with 0 no episode is anchored)".into());
                    }
                    (Some(a), true) => {
                        if a.is_empty() || !a.iter().all(|w| on_simplex(w, n)) {
                            return bad(format!(
                                "--pref-anchors needs one or more preferences of {n} non-negative numbers summing to 1, separated by ';'"
                            ));
                        }
                    }
                }
            }
            Algo::PpoLinear => {
                let n = kind.objectives().len();
                match &self.weights {
                    Some(w) if on_simplex(w, n) => {}
                    _ => {
                        return bad(format!(
                            "--algo ppo-linear needs --weights with {n} non-negative numbers summing to 1"
                        ));
                    }
                }
            }
        }
        if self.weights.is_some() && self.algo != Algo::PpoLinear {
            return bad(format!(
                "--weights is for --algo ppo-linear (--algo {} would ignore it; PPO_MW and PPO_CCS take a preference as --row-weights)",
                self.algo
            ));
        }
        if !(self.init_log_std.is_finite()
            && (INIT_LOG_STD_RANGE.0..=INIT_LOG_STD_RANGE.1).contains(&self.init_log_std))
        {
            return bad(format!(
                "--init-log-std must lie in [{}, {}] (an action std from 4.5e-5 to 7.4), got {}",
                INIT_LOG_STD_RANGE.0, INIT_LOG_STD_RANGE.1, self.init_log_std
            ));
        }
        if let Some(w) = &self.row_weights {
            let n = kind.objectives().len();
            let ok = w.len() == n && w.iter().all(|&x| x.is_finite() && x >= 0.0) && w.iter().sum::<f64>() > 0.0;
            if !ok || !self.algo.learns_w() {
                return bad(format!("--row-weights is for ppo-mw and ppo-ccs: {n} non-negative numbers, not all zero"));
            }
        }
        let beta_ok = self.w_beta > 0.0 && self.w_beta <= 1.0;
        let eps_ok = self.aols_eps.is_finite() && self.aols_eps >= 0.0;
        if !beta_ok || !eps_ok || self.max_values == 0 {
            return bad("--w-beta must lie in (0, 1], --aols-eps must be >= 0 and --max-values positive".into());
        }
        let floor_ok = self.marginal_floor == 0.0
            || (self.marginal_floor > 0.0
                && self.marginal_floor <= 1.0
                && self.algo == Algo::PpoMw
                && self.marginal_rule == MarginalRule::Delta);
        if !floor_ok {
            return bad(format!(
                "--marginal-floor {} must lie in [0, 1] and is for --algo ppo-mw with --marginal-rule delta",
                self.marginal_floor
            ));
        }
        if self.num_envs == 0 || self.num_steps == 0 || self.update_epochs == 0 || self.num_minibatches == 0 {
            return bad("--num-envs, --num-steps, --update-epochs and --num-minibatches must be positive".into());
        }
        if !self.batch_size().is_multiple_of(self.num_minibatches) {
            return bad(format!(
                "--num-minibatches {} must divide the batch of {} steps",
                self.num_minibatches,
                self.batch_size()
            ));
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("--gamma and --gae-lambda must lie in [0, 1]".into());
        }
        for (name, v) in [
            ("--learning-rate", self.learning_rate),
            ("--clip-coef", self.clip_coef),
            ("--max-grad-norm", self.max_grad_norm),
            ("--obs-clip", self.obs_clip),
            ("--reward-clip", self.reward_clip),
            ("--adam-eps", self.adam_eps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be a positive number, got {v}"));
            }
        }
        if !(self.ent_coef.is_finite() && self.ent_coef >= 0.0 && self.vf_coef.is_finite() && self.vf_coef >= 0.0) {
            return bad("--ent-coef and --vf-coef must be non-negative".into());
        }
        if self.actor_hidden.is_empty()
            || self.actor_hidden.len() > 4
            || self.critic_hidden.len() > 4
            || self.actor_hidden.iter().chain(&self.critic_hidden).any(|&h| h == 0 || h > 1024)
        {
            return bad("hidden sizes must be 1..=4 layers of 1..=1024 units".into());
        }
        if self.env_groups == 0 || !self.num_envs.is_multiple_of(self.env_groups) {
            return bad(format!(
                "--env-groups {} must be positive and divide --num-envs {}",
                self.env_groups, self.num_envs
            ));
        }
        if self.threads == 0 {
            return bad("--threads must be positive".into());
        }
        Ok(())
    }
}

// What a config.json written before a field existed means (serde's defaults for the fields a
// later build added). Not defaults: each is the value every run before the field was trained
// with, so that an old run reads, resumes and reports as it was trained. Fields added with
// `#[serde(default)]` (false, 0, None) mean the type's default in the same sense. An enum's
// `#[default]` is the trainer's default (`PpoConfig::defaults`), never a legacy reading.

/// `row_schedule`: the rows were trained one after the other (Algorithm 2) before the field.
fn legacy_row_schedule() -> RowSchedule {
    RowSchedule::Sequential
}
/// `marginal_rule`: the paper's rule, the only one before the field.
fn legacy_marginal_rule() -> MarginalRule {
    MarginalRule::Delta
}
/// `value_units`: W worked in the critics' normalised units before the field.
fn legacy_value_units() -> ValueUnits {
    ValueUnits::Normalised
}
/// `aols_eps`: the tolerance every run used before it was a flag.
fn legacy_aols_eps() -> f64 {
    1e-3
}
/// `w_beta`: the paper's literal rule (W_i replaced by the marginal weight).
fn legacy_w_beta() -> f64 {
    1.0
}
/// `max_values`: S's size before it was a flag.
fn legacy_max_values() -> usize {
    32
}
/// `env_groups`: lockstep, the only rollout before the field.
fn legacy_env_groups() -> usize {
    1
}
/// `w` is a weight per objective of `n`: finite, non-negative, summing to 1 (within 1e-6), as
/// `--weights` and each of `--pref-anchors` must be.
fn on_simplex(w: &[f64], n: usize) -> bool {
    w.len() == n && w.iter().all(|&x| x.is_finite() && x >= 0.0) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-6
}

/// `pref_input`: the raw weights, the only input before the field.
fn legacy_pref_input() -> PrefInput {
    PrefInput::Raw
}
/// `pref_alpha`: uniform over the simplex (no ppo-pref run predates the field; kept alike).
fn legacy_pref_alpha() -> f64 {
    1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An enum's `#[default]` is the trainer's default, and a config.json written before a
    /// field existed still reads as the value its run was trained with.
    #[test]
    fn enum_defaults_are_the_trainers_and_old_configs_keep_their_legacy_readings() {
        let robot = Robot::resolve("mo-hopper", &[]).unwrap();
        let d = PpoConfig::defaults(robot);
        assert_eq!(crate::algo::ols::LpSolver::default(), d.aols_solver);
        assert_eq!(PrefInput::default(), PpoConfig::preset(Preset::Default, robot, Algo::PpoPref).pref_input);
        let mut old = serde_json::to_value(&d).unwrap();
        let o = old.as_object_mut().unwrap();
        o.remove("aols_solver");
        o.remove("pref_input");
        let read: PpoConfig = serde_json::from_value(old).unwrap();
        assert_eq!(read.aols_solver, crate::algo::ols::LpSolver::Clarabel);
        assert_eq!(read.pref_input, PrefInput::Raw);
    }
}
