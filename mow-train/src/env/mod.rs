//! Gymnasium-v5-exact MuJoCo environments with vector rewards, every one of them data: a robot
//! file ([`robot`], `docs/ROBOTS.md`) declares the model, the observation, the reset noise, the
//! healthy checks, the reward terms, the objectives and the info dict, and one [`Env`] runs any
//! of them.
//!
//! The shipped robot files reproduce Gymnasium 1.2.2's `Humanoid-v5`, `HumanoidStandup-v5`,
//! `Hopper-v5`, `Walker2d-v5`, `HalfCheetah-v5`, `Ant-v5` and `Swimmer-v5` and MO-Gymnasium
//! 1.3.2's vectors of `mo-humanoid-v5`, `mo-hopper-v5` (and `-2obj`), `mo-walker2d-v5`,
//! `mo-halfcheetah-v5`, `mo-ant-v5` (and `-2obj`) and `mo-swimmer-v5` step for step on MuJoCo
//! 3.17.0: the same XML and `frame_skip`, the observation, every reward term in numpy's order
//! and numeric type, the healthy rule, the `TimeLimit` truncation, numpy-identical seeded reset
//! noise ([`seeding`]), and Gymnasium's handling of out-of-range actions (the env does not
//! clip; MuJoCo clamps the control for the physics, the costs use the unclamped action).
//! The fixture replay (`mow-train replay`) checks them against trajectories recorded from
//! Gymnasium itself.
//!
//! Contract: [`Env::step`] and [`Env::reset`] never panic on bad input; a wrong action length, a
//! non-finite action, a wrong buffer length or a step before the first reset is an
//! [`EnvError`]. Nothing here allocates per step.

#[cfg(feature = "trainer")]
pub mod fixture;
pub mod robot;
pub mod rollout;
pub mod seeding;
pub mod vector;
mod ziggurat;

use std::path::PathBuf;
use std::sync::Arc;

use mow_core::objectives::MAX_OBJECTIVES;
use mujoco_rs::prelude::{MjData, MjModel};

use robot::{Check, InfoItem, Noise, NumType, ObsTerm, PosSource, Raw, RewardSum, Source, TermRef, VecType};
pub use robot::{Robot, RobotError, assets_dir};
use seeding::Pcg64;

/// Everything that can go wrong in the env layer. Each message names the fix.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("MuJoCo could not load {path}: {message}")]
    ModelLoad { path: PathBuf, message: String },
    #[error("the model of {robot} does not have the robot's dimensions: {what}")]
    ModelMismatch { robot: String, what: String },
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

/// Loads and checks the MuJoCo model of `robot`.
pub fn load_model(robot: Robot) -> Result<Arc<MjModel>, EnvError> {
    Ok(robot.load_model()?)
}

/// The outcome of one [`Env::step`]. The observation is written into the caller's buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Gymnasium's scalar reward.
    pub reward: f64,
    /// The reward vector of [`Robot::objectives`]; only the first `n_objectives` are used.
    vector: [f64; MAX_OBJECTIVES],
    n_objectives: usize,
    pub terminated: bool,
    /// Set by the time limit (`elapsed_steps >= max_episode_steps`).
    pub truncated: bool,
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
    pairwise(a)
}

/// The same pairwise sum with float32 accumulators (numpy's `FLOAT_pairwise_sum`).
fn numpy_sum_f32(a: &[f32]) -> f32 {
    pairwise(a)
}

fn pairwise<T: Copy + std::ops::Add<Output = T> + std::ops::AddAssign + Default>(a: &[T]) -> T {
    let n = a.len();
    if n < 8 {
        let mut res = T::default();
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [T::default(); 8];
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
        pairwise(&a[..n2]) + pairwise(&a[n2..])
    }
}

fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    // np.clip: min(max(x, lo), hi)
    let y = if x < lo { lo } else { x };
    if y > hi { hi } else { y }
}

fn clip32(x: f32, lo: f32, hi: f32) -> f32 {
    let y = if x < lo { lo } else { x };
    if y > hi { hi } else { y }
}

/// The robot's healthy checks on a bare state, for loops that step the physics without an
/// [`Env`] (the benchmark's raw loop): checks on `qpos`/`qvel` terms and on the state; a check
/// on any other term counts as healthy there.
pub fn state_healthy(robot: Robot, qpos: &[f64], qvel: &[f64], init_qpos: &[f64]) -> bool {
    robot.checks.iter().all(|c| match *c {
        Check::Range { term, lo, hi, closed } => {
            let x = match robot.terms[term].raw {
                Raw::Qpos { adr, minus_initial } => qpos[adr] - if minus_initial { init_qpos[adr] } else { 0.0 },
                Raw::Qvel { adr } => qvel[adr],
                _ => return true,
            };
            let t = &robot.terms[term];
            let x = t.scale.map_or(x, |s| x * s);
            let x = t.divide_by.map_or(x, |d| x / d);
            if closed { lo <= x && x <= hi } else { lo < x && x < hi }
        }
        Check::StateRange { from, lo, hi } => qpos.iter().chain(qvel).skip(from).all(|&x| lo < x && x < hi),
        Check::StateFinite => qpos.iter().chain(qvel).all(|x| x.is_finite()),
    })
}

/// One Gymnasium-exact environment: one `MjData` over a (possibly shared) model.
pub struct Env {
    robot: Robot,
    data: MjData<Arc<MjModel>>,
    init_qpos: Vec<f64>,
    body_mass: Vec<f64>,
    total_mass: f64,
    dt: f64,
    rng: Option<Pcg64>,
    elapsed: u32,
    was_reset: bool,
    sq_buf: Vec<f64>,
    sq32: Vec<f32>,
    /// Per term: the position before the step (velocity terms), then the term's value.
    before: Vec<f64>,
    vals: Vec<f64>,
    healthy: bool,
    reward: f64,
    qpos_buf: Vec<f64>,
    qvel_buf: Vec<f64>,
}

impl Env {
    /// Loads the model of `robot` and makes an env.
    pub fn new(robot: Robot) -> Result<Env, EnvError> {
        Env::with_model(robot, load_model(robot)?)
    }

    /// Makes an env over an already loaded model (shared between envs with [`Arc`]).
    pub fn with_model(robot: Robot, model: Arc<MjModel>) -> Result<Env, EnvError> {
        let m = model.ffi();
        let dims = (m.nq as usize, m.nv as usize, m.nu as usize, m.nbody as usize);
        if dims != (robot.nq, robot.nv, robot.nu, robot.nbody) {
            return Err(EnvError::ModelMismatch {
                robot: robot.spec(),
                what: format!(
                    "(nq, nv, nu, nbody) = {dims:?}, expected {:?}",
                    (robot.nq, robot.nv, robot.nu, robot.nbody)
                ),
            });
        }
        let init_qpos = model.qpos0().to_vec();
        let body_mass = model.body_mass().to_vec();
        let total_mass = numpy_sum(&body_mass);
        let n_terms = robot.terms.len();
        let data = MjData::new(model);
        Ok(Env {
            robot,
            dt: robot.timestep * robot.frame_skip as f64,
            data,
            init_qpos,
            body_mass,
            total_mass,
            rng: None,
            elapsed: 0,
            was_reset: false,
            sq_buf: vec![0.0; (robot.nbody * 6).max(robot.nu)],
            sq32: vec![0.0; robot.nu],
            before: vec![0.0; n_terms],
            vals: vec![f64::NAN; n_terms],
            healthy: true,
            reward: f64::NAN,
            qpos_buf: vec![0.0; robot.nq],
            qvel_buf: vec![0.0; robot.nv],
        })
    }

    pub fn robot(&self) -> Robot {
        self.robot
    }

    /// The robot's observation size (348 for Humanoid with its defaults).
    pub fn obs_dim(&self) -> usize {
        self.robot.obs_dim
    }

    /// One entry per actuator.
    pub fn act_dim(&self) -> usize {
        self.robot.nu
    }

    /// `dt = opt.timestep * frame_skip`.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Gymnasium's action space bounds: the float32 actuator control range.
    pub fn action_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let range = self.data.model().actuator_ctrlrange();
        (range.iter().map(|r| r[0] as f32).collect(), range.iter().map(|r| r[1] as f32).collect())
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
    /// continues it; an env never seeded draws a seed from the OS, as numpy does), draws the
    /// robot's reset noise on all qpos then all qvel entries, and writes the observation.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        self.check_obs(obs)?;
        if let Some(s) = seed {
            self.rng = Some(Pcg64::from_seed(s));
        }
        let rng = self.rng.get_or_insert_with(|| Pcg64::from_seed(rand::random::<u64>()));
        let mut qpos = std::mem::take(&mut self.qpos_buf);
        let mut qvel = std::mem::take(&mut self.qvel_buf);
        qpos.copy_from_slice(&self.init_qpos);
        qvel.fill(0.0);
        for (buf, noise) in [(&mut qpos, self.robot.reset_qpos), (&mut qvel, self.robot.reset_qvel)] {
            match noise {
                Noise::None => {}
                Noise::Uniform(s) => buf.iter_mut().for_each(|q| *q += rng.uniform(-s, s)),
                Noise::Normal(s) => buf.iter_mut().for_each(|q| *q += s * rng.standard_normal()),
            }
        }
        let r = self.reset_to_state(&qpos, &qvel, obs);
        self.qpos_buf = qpos;
        self.qvel_buf = qvel;
        r
    }

    /// Resets to a given (qpos, qvel) exactly as Gymnasium's `set_state` after `mj_resetData`,
    /// for replaying recorded episodes.
    pub fn reset_to_state(&mut self, qpos: &[f64], qvel: &[f64], obs: &mut [f64]) -> Result<(), EnvError> {
        self.check_obs(obs)?;
        if qpos.len() != self.robot.nq {
            return Err(EnvError::BufferLength { what: "qpos", expected: self.robot.nq, got: qpos.len() });
        }
        if qvel.len() != self.robot.nv {
            return Err(EnvError::BufferLength { what: "qvel", expected: self.robot.nv, got: qvel.len() });
        }
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
        self.elapsed = 0;
        self.was_reset = true;
        self.write_obs(obs);
        self.evaluate(None);
        Ok(())
    }

    /// Gymnasium's `step(action)`: `ctrl = action` (no clipping), `frame_skip` `mj_step`s, one
    /// `mj_rnePostConstraint`, then the observation (into `obs`), reward, reward vector,
    /// termination and the time limit's truncation.
    pub fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step, EnvError> {
        let nu = self.robot.nu;
        if action.len() != nu {
            return Err(EnvError::ActionLength { expected: nu, got: action.len() });
        }
        if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(EnvError::NonFiniteAction { index, value });
        }
        self.check_obs(obs)?;
        if !self.was_reset {
            return Err(EnvError::NotReset);
        }
        let robot = self.robot;
        for (i, t) in robot.terms.iter().enumerate() {
            if let Raw::Velocity(src) = t.raw {
                self.before[i] = self.position(src);
            }
        }
        self.data.ctrl_mut().copy_from_slice(action);
        for _ in 0..robot.frame_skip {
            self.data.step();
        }
        self.data.rne_post_constraint();
        self.elapsed += 1;
        self.write_obs(obs);
        self.evaluate(Some(action));

        let mut vector = [0.0; MAX_OBJECTIVES];
        for (v, o) in vector.iter_mut().zip(&robot.objectives) {
            *v = self.sum_objective(&o.terms, o.vec_type);
        }
        let terminated = !self.healthy && robot.terminate_when_unhealthy;
        let truncated = self.elapsed >= robot.max_episode_steps;
        Ok(Step { reward: self.reward, vector, n_objectives: robot.objectives.len(), terminated, truncated })
    }

    fn check_obs(&self, obs: &[f64]) -> Result<(), EnvError> {
        if obs.len() != self.robot.obs_dim {
            return Err(EnvError::BufferLength { what: "observation", expected: self.robot.obs_dim, got: obs.len() });
        }
        Ok(())
    }

    /// `sum_b body_mass[b] * xipos[b] / sum_b body_mass[b]`, one axis (numpy's order: the
    /// axis-0 reduction adds the bodies in turn).
    fn mass_center(&self, axis: usize) -> f64 {
        let xipos = self.data.xipos();
        let mut acc = 0.0;
        for (b, p) in xipos.iter().enumerate() {
            let m = self.body_mass[b];
            if b == 0 {
                acc = m * p[axis];
            } else {
                acc += m * p[axis];
            }
        }
        acc / self.total_mass
    }

    /// The mass centre's x and y (the fixtures record it).
    pub fn mass_center_xy(&self) -> [f64; 2] {
        [self.mass_center(0), self.mass_center(1)]
    }

    fn position(&self, src: PosSource) -> f64 {
        match src {
            PosSource::Qpos(adr) => self.data.qpos()[adr],
            PosSource::Body(b, axis) => self.data.xpos()[b][axis],
            PosSource::MassCenter(axis) => self.mass_center(axis),
        }
    }

    fn source(&self, s: Source) -> &[f64] {
        let d = &self.data;
        match s {
            Source::Qpos => d.qpos(),
            Source::Qvel => d.qvel(),
            Source::Cinert => d.cinert().as_flattened(),
            Source::Cvel => d.cvel().as_flattened(),
            Source::QfrcActuator => d.qfrc_actuator(),
            Source::CfrcExt => d.cfrc_ext().as_flattened(),
            Source::Sensordata => d.sensordata(),
            Source::TenLength => d.ten_length(),
            Source::TenVelocity => d.ten_velocity(),
            Source::Xpos => d.xpos().as_flattened(),
            Source::SiteXpos => d.site_xpos().as_flattened(),
            Source::Ctrl => d.ctrl(),
        }
    }

    fn write_term(&self, t: &ObsTerm, out: &mut [f64]) -> usize {
        let src = self.source(t.source);
        let mut k = 0;
        for r in &t.ranges {
            let xs = &src[r.clone()];
            let o = &mut out[k..k + xs.len()];
            match t.clip {
                None => o.copy_from_slice(xs),
                Some((lo, hi)) => o.iter_mut().zip(xs).for_each(|(o, &x)| *o = clip(x, lo, hi)),
            }
            k += xs.len();
        }
        k
    }

    fn write_obs(&self, obs: &mut [f64]) {
        let mut k = 0;
        for t in &self.robot.obs {
            k += self.write_term(t, &mut obs[k..]);
        }
    }

    /// The raw value of a term (before its scale), NaN where it needs a step and there was none.
    fn raw(&mut self, i: usize, action: Option<&[f64]>) -> f64 {
        let robot = self.robot;
        let d = &self.data;
        match &robot.terms[i].raw {
            Raw::Constant(c) => *c,
            Raw::Qpos { adr, minus_initial } => {
                let q = d.qpos()[*adr];
                if *minus_initial { q - self.init_qpos[*adr] } else { q }
            }
            Raw::Qvel { adr } => d.qvel()[*adr],
            Raw::Velocity(src) => match action {
                Some(_) => (self.position(*src) - self.before[i]) / self.dt,
                None => f64::NAN,
            },
            Raw::ActionSqSum => match action {
                Some(a) => {
                    for (b, &x) in self.sq32.iter_mut().zip(a) {
                        let x = x as f32;
                        *b = x * x;
                    }
                    numpy_sum_f32(&self.sq32) as f64
                }
                None => f64::NAN,
            },
            Raw::CtrlSqSum => {
                for (b, a) in self.sq_buf.iter_mut().zip(d.ctrl()) {
                    *b = a * a;
                }
                numpy_sum(&self.sq_buf[..robot.nu])
            }
            Raw::CfrcExtSqSum { clip: c } => {
                let n = robot.nbody * 6;
                for (b, &f) in self.sq_buf.iter_mut().zip(d.cfrc_ext().as_flattened()) {
                    let f = match c {
                        Some((lo, hi)) => clip(f, *lo, *hi),
                        None => f,
                    };
                    *b = f * f;
                }
                numpy_sum(&self.sq_buf[..n])
            }
            Raw::Norm2 { adr, minus_initial } => {
                let q = d.qpos();
                let (mut x, mut y) = (q[*adr], q[*adr + 1]);
                if *minus_initial {
                    x -= self.init_qpos[*adr];
                    y -= self.init_qpos[*adr + 1];
                }
                // np.linalg.norm of two doubles is sqrt(dot(x, x)); numpy's dot fuses the second
                // product into the sum (checked bit for bit against the fixtures).
                y.mul_add(y, x * x).sqrt()
            }
            Raw::Sensor { adr } => d.sensordata()[*adr],
            Raw::BodyPos { body, axis } => d.xpos()[*body][*axis],
            Raw::SitePos { site, axis } => d.site_xpos()[*site][*axis],
            Raw::JointLimit(js) => {
                let q = d.qpos();
                js.iter().map(|&(adr, lo, hi)| (lo - q[adr]).max(0.0) + (q[adr] - hi).max(0.0)).sum()
            }
            Raw::Healthy => self.healthy as u8 as f64,
            Raw::Reward => self.reward,
        }
    }

    /// `clamp((scale * raw) / divide_by)` in the term's numeric type.
    fn finish(&self, i: usize, v: f64) -> f64 {
        let t = &self.robot.terms[i];
        if t.num_type == NumType::F32 {
            let mut x = v as f32;
            if let Some(s) = t.scale {
                x *= s as f32;
            }
            if let Some(dv) = t.divide_by {
                x /= dv as f32;
            }
            if let Some((lo, hi)) = t.clamp {
                x = clip32(x, lo as f32, hi as f32);
            }
            x as f64
        } else {
            let mut x = v;
            if let Some(s) = t.scale {
                x *= s;
            }
            if let Some(dv) = t.divide_by {
                x /= dv;
            }
            if let Some((lo, hi)) = t.clamp {
                x = clip(x, lo, hi);
            }
            x
        }
    }

    fn value(&self, r: TermRef) -> f64 {
        let v = self.vals[r.index];
        if r.negate { -v } else { v }
    }

    /// Every term's value after a step (or a reset, where step-only terms are NaN), the healthy
    /// flag and the scalar reward, in dependency order: the plain terms, the healthy checks,
    /// the healthy terms, the reward, the terms that are the reward.
    fn evaluate(&mut self, action: Option<&[f64]>) {
        let robot = self.robot;
        for (i, t) in robot.terms.iter().enumerate() {
            if !matches!(t.raw, Raw::Healthy | Raw::Reward) {
                let v = self.raw(i, action);
                self.vals[i] = self.finish(i, v);
            }
        }
        self.healthy = self.check_healthy();
        for (i, t) in robot.terms.iter().enumerate() {
            if t.raw == Raw::Healthy {
                let v = self.raw(i, action);
                self.vals[i] = self.finish(i, v);
            }
        }
        self.reward = if action.is_some() {
            match &robot.reward {
                RewardSum::GainsMinusCosts { gains, costs } => {
                    let g = self.sum_f64(gains);
                    match (gains.is_empty(), costs.is_empty()) {
                        (_, true) => g,
                        (true, false) => -self.sum_f64(costs),
                        _ => g - self.sum_f64(costs),
                    }
                }
                RewardSum::InOrder(ts) => self.sum_f64(ts),
            }
        } else {
            f64::NAN
        };
        for (i, t) in robot.terms.iter().enumerate() {
            if t.raw == Raw::Reward {
                let v = self.raw(i, action);
                self.vals[i] = self.finish(i, v);
            }
        }
    }

    fn sum_f64(&self, ts: &[TermRef]) -> f64 {
        let mut it = ts.iter();
        let Some(&first) = it.next() else { return 0.0 };
        let mut acc = self.value(first);
        for &r in it {
            acc += self.value(r);
        }
        acc
    }

    /// An objective's value: float64 left to right, or as MO-Gymnasium builds a float32 vector
    /// (the first term cast, then each term added and the sum stored back as float32; a term
    /// Python holds as a float is cast to float32 before the addition, numpy's rule for a
    /// Python scalar).
    fn sum_objective(&self, ts: &[TermRef], ty: VecType) -> f64 {
        match ty {
            VecType::F64 => self.sum_f64(ts),
            VecType::F32 => {
                let mut it = ts.iter();
                let Some(&first) = it.next() else { return 0.0 };
                let mut acc = self.value(first) as f32;
                for &r in it {
                    let mut v = self.value(r);
                    if self.robot.terms[r.index].num_type == NumType::Python {
                        v = v as f32 as f64;
                    }
                    acc = (acc as f64 + v) as f32;
                }
                acc as f64
            }
        }
    }

    fn check_healthy(&self) -> bool {
        let q = self.data.qpos();
        let v = self.data.qvel();
        let robot = self.robot;
        robot.checks.iter().all(|c| match *c {
            Check::Range { term, lo, hi, closed } => {
                let x = self.vals[term];
                if closed { lo <= x && x <= hi } else { lo < x && x < hi }
            }
            Check::StateRange { from, lo, hi } => q.iter().chain(v.iter()).skip(from).all(|&x| lo < x && x < hi),
            Check::StateFinite => q.iter().chain(v.iter()).all(|x| x.is_finite()),
        })
    }

    /// The value of the objective `o` computed from given term values (by term index), as
    /// [`Env::step`] computes it: for checking a vector against recorded terms.
    pub fn objective_from_terms(robot: Robot, o: usize, term_value: &dyn Fn(usize) -> Option<f64>) -> Option<f64> {
        let def = &robot.objectives[o];
        let vals: Vec<(f64, NumType)> = def
            .terms
            .iter()
            .map(|r| term_value(r.index).map(|v| (if r.negate { -v } else { v }, robot.terms[r.index].num_type)))
            .collect::<Option<_>>()?;
        Some(match def.vec_type {
            VecType::F64 => vals.iter().skip(1).fold(vals[0].0, |a, (v, _)| a + v),
            VecType::F32 => {
                let mut acc = vals[0].0 as f32;
                for &(v, ty) in &vals[1..] {
                    let v = if ty == NumType::Python { v as f32 as f64 } else { v };
                    acc = (acc as f64 + v) as f32;
                }
                acc as f64
            }
        })
    }

    /// The value of every term after the last step or reset (NaN where a reset has none).
    pub fn term_values(&self) -> &[f64] {
        &self.vals
    }

    /// Gymnasium's info dict of the last step (`step = true`) or reset, by the robot file's
    /// `[info]`: each key with its values (a scalar has one). Allocates; for replays and tests.
    pub fn info(&self, step: bool) -> Vec<(String, Vec<f64>)> {
        let items = if step { &self.robot.info_step } else { &self.robot.info_reset };
        items
            .iter()
            .map(|(k, item)| {
                let v = match item {
                    InfoItem::Term(r) => vec![self.value(*r)],
                    InfoItem::Vector(t) => {
                        let mut out = vec![0.0; t.len()];
                        self.write_term(t, &mut out);
                        out
                    }
                };
                (k.clone(), v)
            })
            .collect()
    }
}

/// Cores this process may use (the default thread count of `train`, `eval` and the sweep).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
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
    fn numpy_sum_f32_orders_like_numpy() {
        // numpy 2.4, float32: np.sum of these 3, 8 and 9 squares (pairwise, float32 accumulators).
        let a: Vec<f32> = [0.3f32, -0.7, 0.11].iter().map(|x| x * x).collect();
        assert_eq!(numpy_sum_f32(&a), ((0.0f32 + a[0]) + a[1]) + a[2]);
        let b: Vec<f32> = (0..9).map(|i| (0.1f32 * i as f32 - 0.37) * (0.1f32 * i as f32 - 0.37)).collect();
        let r = &b[..8];
        let tree = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        assert_eq!(numpy_sum_f32(&b[..8]), tree);
        assert_eq!(numpy_sum_f32(&b), tree + b[8]);
    }

    #[test]
    fn every_shipped_robot_resolves_with_its_ids() {
        if !assets_dir().join("hopper.xml").is_file() {
            eprintln!("skipped: run scripts/setup.sh for the suite's assets");
            return;
        }
        for (name, _) in robot::SHIPPED {
            let r = Robot::shipped(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(r.spec(), *name);
            for id in &r.ids {
                assert_eq!(Robot::shipped(id).unwrap(), r, "{id}");
            }
            assert!(r.obs_dim > 0 && !r.objectives().is_empty());
        }
        let two = Robot::shipped("mo-hopper-2obj-v5").unwrap();
        assert_eq!(two.objectives().len(), 2);
        assert_eq!(Robot::shipped("mo-hopper").unwrap().objectives().len(), 3);
        assert!(matches!(Robot::shipped("no-such-robot"), Err(RobotError::Unknown(_))));
    }
}
