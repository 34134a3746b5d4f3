//! Gymnasium-v5-exact MuJoCo environments with vector rewards.
//!
//! [`Env`] reproduces Gymnasium 1.2.2's `Humanoid-v5` and `HumanoidStandup-v5` (and
//! mo-gymnasium 1.3.2's `mo-humanoid-v5`, which shares Humanoid's dynamics) step for step on
//! MuJoCo 3.17.0: the same XML, `frame_skip` 5, the 348-dim observation, every reward term, the
//! termination rule, the `TimeLimit` truncation at 1000 steps, numpy-identical seeded reset
//! noise ([`seeding`]), and Gymnasium's handling of out-of-range actions (the env does not clip;
//! MuJoCo clamps the control for the physics, the control cost uses the unclamped action).
//! `docs/ENVIRONMENTS.md` lists the formulas; the fixture replay (`mow-train replay`) checks them
//! against trajectories recorded from Gymnasium itself.
//!
//! Each step also yields the reward vector of the env's objectives
//! ([`mow_core::objectives`]): for Humanoid the paper's MEL, MER, LVel, QCtrl, QIm; for
//! HumanoidStandup Standup, QCtrl, QIm; for mo-humanoid mo-gymnasium's two float32 components.
//!
//! Contract: [`Env::step`] and [`Env::reset`] never panic on bad input; a wrong action length, a
//! non-finite action, a wrong buffer length or a step before the first reset is an
//! [`EnvError`]. Nothing here allocates per step.

#[cfg(feature = "trainer")]
pub mod fixture;
pub mod rollout;
pub mod seeding;
pub mod vector;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mow_core::objectives::{self, MAX_OBJECTIVES, Objective};
use mujoco_rs::prelude::{MjData, MjModel};

use seeding::Pcg64;

/// The environments mow knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnvKind {
    /// Gymnasium `Humanoid-v5`, with the paper's five objectives.
    Humanoid,
    /// Gymnasium `HumanoidStandup-v5`, with the paper's three objectives.
    HumanoidStandup,
    /// mo-gymnasium `mo-humanoid-v5`: Humanoid-v5 with its two-objective vector.
    MoHumanoid,
}

impl EnvKind {
    pub const ALL: [EnvKind; 3] = [EnvKind::Humanoid, EnvKind::HumanoidStandup, EnvKind::MoHumanoid];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EnvKind::Humanoid => "humanoid",
            EnvKind::HumanoidStandup => "humanoid-standup",
            EnvKind::MoHumanoid => "mo-humanoid",
        }
    }

    /// The Gymnasium (or mo-gymnasium) id.
    pub fn gym_id(self) -> &'static str {
        match self {
            EnvKind::Humanoid => "Humanoid-v5",
            EnvKind::HumanoidStandup => "HumanoidStandup-v5",
            EnvKind::MoHumanoid => "mo-humanoid-v5",
        }
    }

    /// Accepts the CLI name or the Gymnasium id.
    pub fn parse(s: &str) -> Result<EnvKind, EnvError> {
        EnvKind::ALL
            .into_iter()
            .find(|k| k.name() == s || k.gym_id() == s)
            .ok_or_else(|| EnvError::UnknownEnv(s.to_string()))
    }

    /// The objectives of this env's reward vector, in order.
    pub fn objectives(self) -> &'static [Objective] {
        match self {
            EnvKind::Humanoid => &objectives::HUMANOID,
            EnvKind::HumanoidStandup => &objectives::HUMANOID_STANDUP,
            EnvKind::MoHumanoid => &objectives::MO_HUMANOID,
        }
    }

    /// The Gymnasium asset this env loads.
    pub fn xml_file(self) -> &'static str {
        match self {
            EnvKind::Humanoid | EnvKind::MoHumanoid => "humanoid.xml",
            EnvKind::HumanoidStandup => "humanoidstandup.xml",
        }
    }

    fn is_standup(self) -> bool {
        self == EnvKind::HumanoidStandup
    }
}

/// config.json's `"env"`: the name on the command line (Gymnasium's id is read too).
impl serde::Serialize for EnvKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for EnvKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<EnvKind, D::Error> {
        let name = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        EnvKind::parse(&name).map_err(serde::de::Error::custom)
    }
}

impl std::fmt::Display for EnvKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Constructor arguments of the Gymnasium env (its `__init__` keywords), with Gymnasium's
/// defaults. Fields that only one env reads say so.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    pub frame_skip: u32,
    /// Humanoid: `forward_reward_weight`.
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    /// Humanoid: `contact_cost_weight` (5e-7); Standup: `impact_cost_weight` (0.5e-6).
    pub contact_cost_weight: f64,
    /// Humanoid: `contact_cost_range`; Standup: `impact_cost_range`. Default (-inf, 10).
    pub contact_cost_range: (f64, f64),
    /// Humanoid: `healthy_reward`.
    pub healthy_reward: f64,
    /// Humanoid: `terminate_when_unhealthy`.
    pub terminate_when_unhealthy: bool,
    /// Humanoid: `healthy_z_range`, an open interval on the torso height.
    pub healthy_z_range: (f64, f64),
    /// Standup: `uph_cost_weight`. Stored but, exactly as in Gymnasium 1.2.2, never applied.
    pub uph_cost_weight: f64,
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub include_cinert_in_observation: bool,
    pub include_cvel_in_observation: bool,
    pub include_qfrc_actuator_in_observation: bool,
    pub include_cfrc_ext_in_observation: bool,
    /// The `TimeLimit` of `gym.make` (`max_episode_steps`).
    pub max_episode_steps: u32,
}

impl EnvConfig {
    /// Gymnasium's defaults for `kind` (what `gym.make(id)` uses).
    pub fn default_for(kind: EnvKind) -> EnvConfig {
        let _ = kind; // the three envs share every default (the two cost weights are equal)
        EnvConfig {
            frame_skip: 5,
            forward_reward_weight: 1.25,
            ctrl_cost_weight: 0.1,
            // Humanoid: contact_cost_weight = 5e-7; Standup: impact_cost_weight = 0.5e-6 (the same).
            contact_cost_weight: 5e-7,
            contact_cost_range: (f64::NEG_INFINITY, 10.0),
            healthy_reward: 5.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (1.0, 2.0),
            uph_cost_weight: 1.0,
            reset_noise_scale: 1e-2,
            exclude_current_positions_from_observation: true,
            include_cinert_in_observation: true,
            include_cvel_in_observation: true,
            include_qfrc_actuator_in_observation: true,
            include_cfrc_ext_in_observation: true,
            max_episode_steps: 1000,
        }
    }
}

/// Everything that can go wrong in the env layer. Each message names the fix.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("unknown environment '{0}': use humanoid, humanoid-standup or mo-humanoid")]
    UnknownEnv(String),
    #[error(
        "MuJoCo asset {path} not found: run `bash scripts/setup.sh` at the workspace root, or set MOW_ASSETS_DIR to a folder holding it"
    )]
    AssetMissing { path: PathBuf },
    #[error("MuJoCo could not load {path}: {message}")]
    ModelLoad { path: PathBuf, message: String },
    #[error(
        "{path} is not the expected model: {what}; re-run `bash scripts/setup.sh` to restore the pinned Gymnasium asset"
    )]
    ModelMismatch { path: PathBuf, what: String },
    #[error("action has {got} entries, the env expects {expected}: pass one value per actuator")]
    ActionLength { expected: usize, got: usize },
    #[error(
        "action[{index}] is {value}, not finite: the env refuses NaN and infinite controls; check the policy's output"
    )]
    NonFiniteAction { index: usize, value: f64 },
    #[error("{what} buffer has {got} entries, expected {expected}")]
    BufferLength { what: &'static str, expected: usize, got: usize },
    #[error("step called before the first reset: call reset first")]
    NotReset,
}

/// The folder holding the Gymnasium assets: `$MOW_ASSETS_DIR`, else the `.deps/assets` folder
/// that `scripts/setup.sh` fills (its absolute path is recorded at build time).
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("MOW_ASSETS_DIR") {
        return PathBuf::from(dir);
    }
    match option_env!("MOW_DEFAULT_ASSETS_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(".deps/assets"),
    }
}

/// Loads and checks the MuJoCo model of `kind` from [`assets_dir`].
pub fn load_model(kind: EnvKind) -> Result<Arc<MjModel>, EnvError> {
    load_model_from(&assets_dir().join(kind.xml_file()))
}

/// Loads a humanoid model from `path` and checks that it has the shape the env code reads.
pub fn load_model_from(path: &Path) -> Result<Arc<MjModel>, EnvError> {
    if !path.is_file() {
        return Err(EnvError::AssetMissing { path: path.to_path_buf() });
    }
    let model = MjModel::from_xml(path)
        .map_err(|e| EnvError::ModelLoad { path: path.to_path_buf(), message: e.to_string() })?;
    let m = model.ffi();
    let dims = (m.nq, m.nv, m.nu, m.nbody, m.ntendon);
    if dims != (24, 23, 17, 14, 2) {
        return Err(EnvError::ModelMismatch {
            path: path.to_path_buf(),
            what: format!("(nq, nv, nu, nbody, ntendon) = {dims:?}, expected (24, 23, 17, 14, 2)"),
        });
    }
    Ok(Arc::new(model))
}

/// The info dict of one step (or reset), Gymnasium's keys as fields. Keys that one env does not
/// report are `None`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    pub x_position: f64,
    pub y_position: f64,
    /// Humanoid only.
    pub distance_from_origin: Option<f64>,
    /// Standup only.
    pub z_distance_from_origin: Option<f64>,
    pub tendon_length: [f64; 2],
    pub tendon_velocity: [f64; 2],
    /// Humanoid only (step only): velocity of the mass centre from body `xipos`.
    pub x_velocity: Option<f64>,
    pub y_velocity: Option<f64>,
    /// Reward terms with Gymnasium's signs (costs negative), step only. Humanoid:
    /// reward_survive, reward_forward, reward_ctrl, reward_contact. Standup: reward_linup,
    /// reward_quadctrl, reward_impact.
    pub terms: Option<RewardTerms>,
}

/// Gymnasium's reward terms of one step, signed as in its info dict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RewardTerms {
    Humanoid { reward_survive: f64, reward_forward: f64, reward_ctrl: f64, reward_contact: f64 },
    Standup { reward_linup: f64, reward_quadctrl: f64, reward_impact: f64 },
}

impl StepInfo {
    /// The value of Gymnasium's info key `key`, as a flat list (scalars have one entry).
    pub fn get(&self, key: &str) -> Option<Vec<f64>> {
        let one = |v: f64| Some(vec![v]);
        match (key, self.terms) {
            ("x_position", _) => one(self.x_position),
            ("y_position", _) => one(self.y_position),
            ("distance_from_origin", _) => self.distance_from_origin.map(|v| vec![v]),
            ("z_distance_from_origin", _) => self.z_distance_from_origin.map(|v| vec![v]),
            ("tendon_length", _) => Some(self.tendon_length.to_vec()),
            ("tendon_velocity", _) => Some(self.tendon_velocity.to_vec()),
            ("x_velocity", _) => self.x_velocity.map(|v| vec![v]),
            ("y_velocity", _) => self.y_velocity.map(|v| vec![v]),
            ("reward_survive", Some(RewardTerms::Humanoid { reward_survive, .. })) => one(reward_survive),
            ("reward_forward", Some(RewardTerms::Humanoid { reward_forward, .. })) => one(reward_forward),
            ("reward_ctrl", Some(RewardTerms::Humanoid { reward_ctrl, .. })) => one(reward_ctrl),
            ("reward_contact", Some(RewardTerms::Humanoid { reward_contact, .. })) => one(reward_contact),
            ("reward_linup", Some(RewardTerms::Standup { reward_linup, .. })) => one(reward_linup),
            ("reward_quadctrl", Some(RewardTerms::Standup { reward_quadctrl, .. })) => one(reward_quadctrl),
            ("reward_impact", Some(RewardTerms::Standup { reward_impact, .. })) => one(reward_impact),
            _ => None,
        }
    }
}

/// The outcome of one [`Env::step`]. The observation is written into the caller's buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Gymnasium's scalar reward.
    pub reward: f64,
    /// The reward vector of [`EnvKind::objectives`]; only the first `n_objectives` are used.
    vector: [f64; MAX_OBJECTIVES],
    n_objectives: usize,
    pub terminated: bool,
    /// Set by the time limit (`elapsed_steps >= max_episode_steps`).
    pub truncated: bool,
    pub info: StepInfo,
}

impl Step {
    /// The reward vector, one entry per objective of the env.
    pub fn vector(&self) -> &[f64] {
        &self.vector[..self.n_objectives]
    }

    /// Either end of an episode.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// numpy's `add.reduce` of a contiguous float64 array: a pairwise sum with blocks of eight
/// accumulators (checked against numpy 2.4 on random arrays of 1 to 100 elements).
/// Reproducing it keeps the reward terms bit-identical to Gymnasium's.
fn numpy_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0f64; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        numpy_sum(&a[..n2]) + numpy_sum(&a[n2..])
    }
}

/// mo-gymnasium 1.3.2's `mo-humanoid-v5` vector from a Humanoid step's info:
/// `float32([x_velocity, reward_ctrl / ctrl_cost_weight])`, then `+= healthy_reward` and
/// `+= reward_contact`. Both are float64 scalars, so each sum is formed in float64 and stored
/// back as float32. Zero for a step without Humanoid terms.
pub fn mo_humanoid_vector(info: &StepInfo, cfg: &EnvConfig) -> [f64; 2] {
    let (Some(RewardTerms::Humanoid { reward_survive, reward_ctrl, reward_contact, .. }), Some(vx)) =
        (info.terms, info.x_velocity)
    else {
        return [0.0; 2];
    };
    [vx, reward_ctrl / cfg.ctrl_cost_weight].map(|v| {
        let mut c = v as f32;
        c = (c as f64 + reward_survive) as f32;
        c = (c as f64 + reward_contact) as f32;
        c as f64
    })
}

fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    // np.clip: min(max(x, lo), hi)
    let y = if x < lo { lo } else { x };
    if y > hi { hi } else { y }
}

/// One Gymnasium-exact environment: one `MjData` over a (possibly shared) model.
pub struct Env {
    kind: EnvKind,
    cfg: EnvConfig,
    data: MjData<Arc<MjModel>>,
    init_qpos: [f64; 24],
    init_qvel: [f64; 23],
    body_mass: [f64; 14],
    total_mass: f64,
    dt: f64,
    timestep: f64,
    obs_dim: usize,
    rng: Option<Pcg64>,
    elapsed: u32,
    was_reset: bool,
    sq_buf: [f64; 84],
}

impl Env {
    /// Loads the model of `kind` and makes an env with Gymnasium's default arguments.
    pub fn new(kind: EnvKind) -> Result<Env, EnvError> {
        Env::with_model(kind, EnvConfig::default_for(kind), load_model(kind)?)
    }

    /// Makes an env over an already loaded model (shared between envs with [`Arc`]).
    pub fn with_model(kind: EnvKind, cfg: EnvConfig, model: Arc<MjModel>) -> Result<Env, EnvError> {
        let m = model.ffi();
        if (m.nq, m.nv, m.nu, m.nbody, m.ntendon) != (24, 23, 17, 14, 2) {
            return Err(EnvError::ModelMismatch {
                path: PathBuf::from(kind.xml_file()),
                what: "the model does not have the humanoid's dimensions".into(),
            });
        }
        let timestep = m.opt.timestep;
        let mut init_qpos = [0.0; 24];
        init_qpos.copy_from_slice(model.qpos0());
        let mut body_mass = [0.0; 14];
        body_mass.copy_from_slice(model.body_mass());
        let total_mass = numpy_sum(&body_mass);
        let obs_dim = (if cfg.exclude_current_positions_from_observation { 22 } else { 24 })
            + 23
            + if cfg.include_cinert_in_observation { 130 } else { 0 }
            + if cfg.include_cvel_in_observation { 78 } else { 0 }
            + if cfg.include_qfrc_actuator_in_observation { 17 } else { 0 }
            + if cfg.include_cfrc_ext_in_observation { 78 } else { 0 };
        let data = MjData::new(model);
        Ok(Env {
            kind,
            dt: timestep * cfg.frame_skip as f64,
            cfg,
            data,
            init_qpos,
            init_qvel: [0.0; 23],
            body_mass,
            total_mass,
            timestep,
            obs_dim,
            rng: None,
            elapsed: 0,
            was_reset: false,
            sq_buf: [0.0; 84],
        })
    }

    pub fn kind(&self) -> EnvKind {
        self.kind
    }

    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// 348 with the default arguments.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// 17 actuators.
    pub fn act_dim(&self) -> usize {
        17
    }

    /// `dt = opt.timestep * frame_skip` (0.015 s for both envs).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Gymnasium's action space bounds: the float32 actuator control range.
    pub fn action_bounds(&self) -> ([f32; 17], [f32; 17]) {
        let range = self.data.model().actuator_ctrlrange();
        let mut lo = [0.0f32; 17];
        let mut hi = [0.0f32; 17];
        for i in 0..17 {
            lo[i] = range[i][0] as f32;
            hi[i] = range[i][1] as f32;
        }
        (lo, hi)
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> u32 {
        self.elapsed
    }

    /// The MuJoCo state, for inspection.
    pub fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    /// Gymnasium's `reset(seed=...)`: re-seeds the noise generator when `seed` is given (else
    /// continues it; an env never seeded draws a seed from the OS, as numpy does), draws
    /// uniform noise of `reset_noise_scale` on all 24 qpos then all 23 qvel entries, and writes
    /// the observation.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<StepInfo, EnvError> {
        self.check_obs(obs)?;
        if let Some(s) = seed {
            self.rng = Some(Pcg64::from_seed(s));
        }
        let rng = self.rng.get_or_insert_with(|| Pcg64::from_seed(rand::random::<u64>()));
        let s = self.cfg.reset_noise_scale;
        let mut qpos = self.init_qpos;
        for q in qpos.iter_mut() {
            *q += rng.uniform(-s, s);
        }
        let mut qvel = self.init_qvel;
        for v in qvel.iter_mut() {
            *v += rng.uniform(-s, s);
        }
        self.reset_to_state(&qpos, &qvel, obs)
    }

    /// Resets to a given (qpos, qvel) exactly as Gymnasium's `set_state` after `mj_resetData`,
    /// for replaying recorded episodes.
    pub fn reset_to_state(&mut self, qpos: &[f64], qvel: &[f64], obs: &mut [f64]) -> Result<StepInfo, EnvError> {
        self.check_obs(obs)?;
        if qpos.len() != 24 {
            return Err(EnvError::BufferLength { what: "qpos", expected: 24, got: qpos.len() });
        }
        if qvel.len() != 23 {
            return Err(EnvError::BufferLength { what: "qvel", expected: 23, got: qvel.len() });
        }
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
        self.elapsed = 0;
        self.was_reset = true;
        self.write_obs(obs);
        Ok(self.base_info())
    }

    /// Gymnasium's `step(action)`: `ctrl = action` (no clipping), `frame_skip` `mj_step`s, one
    /// `mj_rnePostConstraint`, then the observation (into `obs`), reward, reward vector,
    /// termination and the time limit's truncation.
    pub fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step, EnvError> {
        if action.len() != 17 {
            return Err(EnvError::ActionLength { expected: 17, got: action.len() });
        }
        if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(EnvError::NonFiniteAction { index, value });
        }
        self.check_obs(obs)?;
        if !self.was_reset {
            return Err(EnvError::NotReset);
        }

        let before = if self.kind.is_standup() { [0.0; 2] } else { self.mass_center_xy() };
        self.data.ctrl_mut().copy_from_slice(action);
        for _ in 0..self.cfg.frame_skip {
            self.data.step();
        }
        self.data.rne_post_constraint();
        self.elapsed += 1;
        self.write_obs(obs);

        let ctrl_sq_sum = {
            for (b, a) in self.sq_buf.iter_mut().zip(self.data.ctrl()) {
                *b = a * a;
            }
            numpy_sum(&self.sq_buf[..17])
        };
        let cfrc_sq_sum = {
            for (b, f) in self.sq_buf.iter_mut().zip(self.data.cfrc_ext().iter().flatten()) {
                *b = f * f;
            }
            numpy_sum(&self.sq_buf[..84])
        };
        let ctrl_cost = self.cfg.ctrl_cost_weight * ctrl_sq_sum;
        let (lo, hi) = self.cfg.contact_cost_range;
        let contact_cost = clip(self.cfg.contact_cost_weight * cfrc_sq_sum, lo, hi);
        let z = self.data.qpos()[2];

        let mut info = self.base_info();
        let mut vector = [0.0; MAX_OBJECTIVES];
        let n_objectives = self.kind.objectives().len();
        let (reward, terminated);
        if self.kind.is_standup() {
            let uph_cost = (z - 0.0) / self.timestep;
            reward = uph_cost - ctrl_cost - contact_cost + 1.0;
            terminated = false;
            info.terms = Some(RewardTerms::Standup {
                reward_linup: uph_cost,
                reward_quadctrl: -ctrl_cost,
                reward_impact: -contact_cost,
            });
            vector[..3].copy_from_slice(&[uph_cost, -ctrl_cost, -contact_cost]);
        } else {
            let after = self.mass_center_xy();
            let x_velocity = (after[0] - before[0]) / self.dt;
            let y_velocity = (after[1] - before[1]) / self.dt;
            let (zlo, zhi) = self.cfg.healthy_z_range;
            let healthy = zlo < z && z < zhi;
            let healthy_reward = if healthy { self.cfg.healthy_reward } else { 0.0 };
            let forward_reward = self.cfg.forward_reward_weight * x_velocity;
            reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost);
            terminated = !healthy && self.cfg.terminate_when_unhealthy;
            info.x_velocity = Some(x_velocity);
            info.y_velocity = Some(y_velocity);
            info.terms = Some(RewardTerms::Humanoid {
                reward_survive: healthy_reward,
                reward_forward: forward_reward,
                reward_ctrl: -ctrl_cost,
                reward_contact: -contact_cost,
            });
            if self.kind == EnvKind::MoHumanoid {
                vector[..2].copy_from_slice(&mo_humanoid_vector(&info, &self.cfg));
            } else {
                vector[..5].copy_from_slice(&[1.0, reward, x_velocity, -ctrl_cost, -contact_cost]);
            }
        }
        let truncated = self.elapsed >= self.cfg.max_episode_steps;
        Ok(Step { reward, vector, n_objectives, terminated, truncated, info })
    }

    fn check_obs(&self, obs: &[f64]) -> Result<(), EnvError> {
        if obs.len() != self.obs_dim {
            return Err(EnvError::BufferLength { what: "observation", expected: self.obs_dim, got: obs.len() });
        }
        Ok(())
    }

    /// `sum_b body_mass[b] * xipos[b] / sum_b body_mass[b]`, x and y (numpy's order: the axis-0
    /// reduction adds the bodies in turn).
    pub fn mass_center_xy(&self) -> [f64; 2] {
        let xipos = self.data.xipos();
        let mut acc = [0.0f64; 2];
        for (b, p) in xipos.iter().enumerate() {
            let m = self.body_mass[b];
            if b == 0 {
                acc = [m * p[0], m * p[1]];
            } else {
                acc[0] += m * p[0];
                acc[1] += m * p[1];
            }
        }
        [acc[0] / self.total_mass, acc[1] / self.total_mass]
    }

    fn write_obs(&self, obs: &mut [f64]) {
        let d = &self.data;
        let mut k = 0;
        let mut put = |xs: &[f64]| {
            obs[k..k + xs.len()].copy_from_slice(xs);
            k += xs.len();
        };
        let skip = if self.cfg.exclude_current_positions_from_observation { 2 } else { 0 };
        put(&d.qpos()[skip..]);
        put(d.qvel());
        if self.cfg.include_cinert_in_observation {
            put(d.cinert()[1..].as_flattened());
        }
        if self.cfg.include_cvel_in_observation {
            put(d.cvel()[1..].as_flattened());
        }
        if self.cfg.include_qfrc_actuator_in_observation {
            put(&d.qfrc_actuator()[6..]);
        }
        if self.cfg.include_cfrc_ext_in_observation {
            put(d.cfrc_ext()[1..].as_flattened());
        }
    }

    fn base_info(&self) -> StepInfo {
        let q = self.data.qpos();
        let mut tendon_length = [0.0; 2];
        tendon_length.copy_from_slice(self.data.ten_length());
        let mut tendon_velocity = [0.0; 2];
        tendon_velocity.copy_from_slice(self.data.ten_velocity());
        let standup = self.kind.is_standup();
        StepInfo {
            x_position: q[0],
            y_position: q[1],
            // np.linalg.norm(qpos[0:2]) is sqrt(dot(x, x)); numpy's dot of two doubles fuses the
            // second product into the sum (checked bit for bit against the fixtures).
            distance_from_origin: (!standup).then(|| q[1].mul_add(q[1], q[0] * q[0]).sqrt()),
            z_distance_from_origin: standup.then(|| q[2] - self.init_qpos[2]),
            tendon_length,
            tendon_velocity,
            x_velocity: None,
            y_velocity: None,
            terms: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numpy_sum_orders_like_numpy() {
        // For fewer than 9 elements numpy adds left to right.
        let a = [1e16, 1.0, -1e16, 1.0];
        assert_eq!(numpy_sum(&a), (((1e16 + 1.0) + -1e16) + 1.0));
        // 17 elements: eight accumulators over the first 16, the tree, then the 17th.
        let b: Vec<f64> = (0..17).map(|i| 0.1 * i as f64).collect();
        let r: Vec<f64> = (0..8).map(|j| b[j] + b[8 + j]).collect();
        let want = (((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))) + b[16];
        assert_eq!(numpy_sum(&b), want);
        // numpy 2.4: np.sum(np.arange(17) * 0.1)
        assert_eq!(numpy_sum(&b), 13.6);
    }

    #[test]
    fn clip_matches_numpy() {
        assert_eq!(clip(12.0, f64::NEG_INFINITY, 10.0), 10.0);
        assert_eq!(clip(3.0, f64::NEG_INFINITY, 10.0), 3.0);
    }

    #[test]
    fn env_names_parse() {
        for k in EnvKind::ALL {
            assert_eq!(EnvKind::parse(k.name()).unwrap(), k);
            assert_eq!(EnvKind::parse(k.gym_id()).unwrap(), k);
        }
        assert!(matches!(EnvKind::parse("ant"), Err(EnvError::UnknownEnv(_))));
    }
}
