//! Replay of reference fixtures recorded from Gymnasium (the format of `shared/fixtures/`,
//! documented in `docs/ENVIRONMENTS.md`).
//!
//! For every episode: `mj_resetData`, `qpos = init_qpos`, `qvel = init_qvel`, `mj_forward`,
//! compare the reset observation and info; then per step apply the recorded action through
//! [`Env::step`] and compare the observation, the reward, every info key, the reward vectors,
//! `terminated`, `truncated` and the debug fields (`qpos`, `qvel`, `mass_center_xy`). Where an
//! episode records its `reset_seed`, the seeded reset noise is checked against `init_qpos` and
//! `init_qvel` too. Each field's largest relative deviation `|got - want| / max(1, |want|)` is
//! reported; booleans count 0 when equal and 1 when not.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::env::robot::{InfoItem, KwValue, Raw};
use crate::env::{Env, EnvError, Robot, Step, load_model};

/// The tolerance of `mow-train replay`: MuJoCo itself amplifies a 1e-15 perturbation to about
/// 6e-12 relative over 300 steps (docs/ENVIRONMENTS.md), so 1e-9 leaves room for rounding order
/// and none for a wrong formula.
pub const TOLERANCE: f64 = 1e-9;

#[derive(Debug, thiserror::Error)]
pub enum FixtureError {
    #[error("cannot read fixture {path}: {source}; check the path")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("fixture {path} is not valid JSON: {source}")]
    Json { path: PathBuf, source: serde_json::Error },
    #[error("fixture {path}: {what}")]
    Format { path: PathBuf, what: String },
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// The largest deviation seen in one field, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDeviation {
    pub field: String,
    pub max_rel: f64,
    /// How many values were compared.
    pub compared: usize,
    /// (episode, episode step) of the largest deviation; step 0 is the reset.
    pub worst_at: (usize, usize),
}

/// The outcome of a replay.
#[derive(Clone, Debug)]
pub struct ReplayReport {
    pub env_id: String,
    pub episodes: usize,
    pub steps: usize,
    pub fields: Vec<FieldDeviation>,
}

impl ReplayReport {
    pub fn max_deviation(&self) -> f64 {
        self.fields.iter().map(|f| f.max_rel).fold(0.0, f64::max)
    }

    pub fn passed(&self, tolerance: f64) -> bool {
        self.fields.iter().all(|f| f.max_rel <= tolerance)
    }

    pub fn to_json(&self, tolerance: f64) -> Value {
        let fields: serde_json::Map<String, Value> = self
            .fields
            .iter()
            .map(|f| {
                (
                    f.field.clone(),
                    serde_json::json!({
                        "max_rel_deviation": json_f64(f.max_rel),
                        "compared": f.compared,
                        "worst_episode": f.worst_at.0,
                        "worst_episode_step": f.worst_at.1,
                    }),
                )
            })
            .collect();
        serde_json::json!({
            "env": self.env_id,
            "episodes": self.episodes,
            "steps": self.steps,
            "tolerance": tolerance,
            "max_rel_deviation": json_f64(self.max_deviation()),
            "passed": self.passed(tolerance),
            "fields": fields,
        })
    }

    pub fn to_table(&self, tolerance: f64) -> String {
        let mut s = format!(
            "replay of {}: {} episodes, {} steps (tolerance {:e})\n{:<32} {:>14} {:>9}  {}\n",
            self.env_id,
            self.episodes,
            self.steps,
            tolerance,
            "field",
            "max rel dev",
            "values",
            "worst at (episode, step)"
        );
        for f in &self.fields {
            let mark = if f.max_rel <= tolerance { "" } else { "  FAIL" };
            s += &format!(
                "{:<32} {:>14.3e} {:>9}  ({}, {}){}\n",
                f.field, f.max_rel, f.compared, f.worst_at.0, f.worst_at.1, mark
            );
        }
        s += &format!(
            "{}: largest deviation {:.3e}\n",
            if self.passed(tolerance) { "PASS" } else { "FAIL" },
            self.max_deviation()
        );
        s
    }
}

fn json_f64(x: f64) -> Value {
    serde_json::Number::from_f64(x).map(Value::Number).unwrap_or_else(|| Value::String(format!("{x}")))
}

/// Accumulates the deviations per field.
#[derive(Default)]
struct Deviations {
    fields: BTreeMap<String, FieldDeviation>,
    /// The first recorded field whose length is not the env's: the fixture is malformed (it was
    /// recorded from another env or edited), not a numeric deviation.
    wrong_length: Option<String>,
}

impl Deviations {
    fn record(&mut self, field: &str, got: &[f64], want: &[f64], at: (usize, usize)) {
        let entry = self.fields.entry(field.to_string()).or_insert_with(|| FieldDeviation {
            field: field.to_string(),
            max_rel: 0.0,
            compared: 0,
            worst_at: at,
        });
        let dev = if got.len() != want.len() {
            if self.wrong_length.is_none() {
                self.wrong_length = Some(format!(
                    "episode {} step {}: {field} has {} values where the env gives {}",
                    at.0,
                    at.1,
                    want.len(),
                    got.len()
                ));
            }
            f64::INFINITY
        } else {
            got.iter().zip(want).map(|(&g, &w)| rel_dev(g, w)).fold(0.0, f64::max)
        };
        entry.compared += want.len().max(1);
        if dev > entry.max_rel || (dev.is_nan() && !entry.max_rel.is_nan()) {
            entry.max_rel = dev;
            entry.worst_at = at;
        }
    }

    fn record_bool(&mut self, field: &str, got: bool, want: bool, at: (usize, usize)) {
        self.record(field, &[got as u8 as f64], &[want as u8 as f64], at);
    }
}

/// `|got - want| / max(1, |want|)`; equal non-finite values deviate by 0.
pub fn rel_dev(got: f64, want: f64) -> f64 {
    if got == want || (got.is_nan() && want.is_nan()) {
        return 0.0;
    }
    let d = (got - want).abs() / want.abs().max(1.0);
    if d.is_nan() { f64::INFINITY } else { d }
}

struct Ctx<'a> {
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, what: impl Into<String>) -> FixtureError {
        FixtureError::Format { path: self.path.to_path_buf(), what: what.into() }
    }

    fn num(&self, v: &Value, what: &str) -> Result<f64, FixtureError> {
        match v {
            Value::Number(n) => n.as_f64().ok_or_else(|| self.err(format!("{what}: not a float"))),
            Value::String(s) => match s.as_str() {
                "inf" | "Infinity" => Ok(f64::INFINITY),
                "-inf" | "-Infinity" => Ok(f64::NEG_INFINITY),
                "nan" | "NaN" => Ok(f64::NAN),
                _ => Err(self.err(format!("{what}: '{s}' is not a number"))),
            },
            Value::Bool(b) => Ok(*b as u8 as f64),
            _ => Err(self.err(format!("{what}: expected a number"))),
        }
    }

    /// A number or a (nested) list of numbers, flattened.
    fn nums(&self, v: &Value, what: &str) -> Result<Vec<f64>, FixtureError> {
        let mut out = Vec::new();
        self.flatten(v, what, &mut out)?;
        Ok(out)
    }

    fn flatten(&self, v: &Value, what: &str, out: &mut Vec<f64>) -> Result<(), FixtureError> {
        match v {
            Value::Array(xs) => {
                for x in xs {
                    self.flatten(x, what, out)?;
                }
                Ok(())
            }
            other => {
                out.push(self.num(other, what)?);
                Ok(())
            }
        }
    }

    fn get<'v>(&self, obj: &'v Value, key: &str, what: &str) -> Result<&'v Value, FixtureError> {
        obj.get(key).ok_or_else(|| self.err(format!("{what} has no '{key}'")))
    }

    fn bool(&self, v: &Value, what: &str) -> Result<bool, FixtureError> {
        v.as_bool().ok_or_else(|| self.err(format!("{what}: expected true or false")))
    }

    fn usize(&self, v: &Value, what: &str) -> Result<usize, FixtureError> {
        v.as_u64().map(|x| x as usize).ok_or_else(|| self.err(format!("{what}: expected a non-negative integer")))
    }
}

/// Keys of `gym.make` and of the env constructor that only concern rendering.
const RENDER_KWARGS: &[&str] = &[
    "render_mode",
    "width",
    "height",
    "camera_id",
    "camera_name",
    "default_camera_config",
    "visual_options",
    "max_geom",
];

/// The robot of `meta.env_id` with `meta.make_kwargs` applied (and `meta.max_episode_steps`);
/// then every key of `meta.env_kwargs_resolved` that the robot has must agree with it.
fn robot_from_meta(ctx: &Ctx, env_id: &str, meta: &Value) -> Result<Robot, FixtureError> {
    let mut args: BTreeMap<String, Value> = BTreeMap::new();
    if let Some(kw) = meta.get("make_kwargs") {
        let kw = kw.as_object().ok_or_else(|| ctx.err("meta.make_kwargs is not an object"))?;
        for (k, v) in kw {
            if !RENDER_KWARGS.contains(&k.as_str()) {
                args.insert(k.clone(), v.clone());
            }
        }
    }
    if let Some(m) = meta.get("max_episode_steps") {
        ctx.usize(m, "meta.max_episode_steps")?;
        args.entry("max_episode_steps".into()).or_insert_with(|| m.clone());
    }
    let robot = Robot::resolve_json(env_id, &args)
        .map_err(|e| ctx.err(format!("meta.env_id '{env_id}' with meta.make_kwargs: {e}")))?;
    if let Some(res) = meta.get("env_kwargs_resolved") {
        let res = res.as_object().ok_or_else(|| ctx.err("meta.env_kwargs_resolved is not an object"))?;
        for (k, v) in res {
            if RENDER_KWARGS.contains(&k.as_str()) || k == "xml_file" {
                continue;
            }
            let Some(have) = robot.keywords.get(k) else {
                return Err(ctx.err(format!(
                    "meta.env_kwargs_resolved.{k}: Gymnasium's env has this keyword and the robot file {} does not",
                    robot.spec()
                )));
            };
            let want = KwValue::from_json_like(v, have)
                .ok_or_else(|| ctx.err(format!("meta.env_kwargs_resolved.{k}: {v} is not {have}'s kind")))?;
            if &want != have {
                return Err(ctx.err(format!(
                    "meta.env_kwargs_resolved.{k} is {want}, the robot resolves it to {have}: the robot file's default disagrees with Gymnasium's"
                )));
            }
        }
    }
    Ok(robot)
}

/// The reward vector computed from the step's recorded info (and reward), where every term of
/// every objective is recorded: each term is read from the info key the robot file maps it to.
fn vector_from_record(ctx: &Ctx, robot: Robot, step: &Value) -> Result<Option<Vec<f64>>, FixtureError> {
    let info = ctx.get(step, "info", "step")?;
    let reward = ctx.num(ctx.get(step, "reward", "step")?, "reward")?;
    let mut recorded = vec![None; robot.terms.len()];
    for (i, t) in robot.terms.iter().enumerate() {
        recorded[i] = match &t.raw {
            Raw::Reward => Some(reward),
            Raw::Constant(c) if t.scale.is_none() && t.divide_by.is_none() && t.clamp.is_none() => Some(*c),
            _ => None,
        };
    }
    for (k, item) in &robot.info_step {
        if let (InfoItem::Term(r), Some(v)) = (item, info.get(k)) {
            let v = ctx.num(v, k)?;
            recorded[r.index] = Some(if r.negate { -v } else { v });
        }
    }
    let mut out = Vec::new();
    for o in 0..robot.objectives.len() {
        match Env::objective_from_terms(robot, o, &|i| recorded[i]) {
            Some(v) => out.push(v),
            None => return Ok(None),
        }
    }
    Ok(Some(out))
}

fn compare_info(
    ctx: &Ctx,
    dev: &mut Deviations,
    prefix: &str,
    got: &[(String, Vec<f64>)],
    want: &Value,
    at: (usize, usize),
) -> Result<(), FixtureError> {
    let want = want.as_object().ok_or_else(|| ctx.err(format!("{prefix} is not an object")))?;
    for (k, v) in want {
        let field = format!("{prefix}.{k}");
        let w = ctx.nums(v, &field)?;
        match got.iter().find(|(g, _)| g == k) {
            Some((_, g)) => dev.record(&field, g, &w, at),
            None => return Err(ctx.err(format!("{field}: the robot's [info] does not produce this key"))),
        }
    }
    Ok(())
}

/// Replays the fixture at `path`. Structural problems (unreadable file, missing fields, an
/// env or argument mow does not have) are errors; numeric disagreement is in the report.
pub fn replay(path: &Path) -> Result<ReplayReport, FixtureError> {
    let text = crate::text::read_text(path, crate::text::MAX_INPUT_BYTES)
        .map_err(|source| FixtureError::Io { path: path.to_path_buf(), source })?;
    let root: Value =
        serde_json::from_str(&text).map_err(|source| FixtureError::Json { path: path.to_path_buf(), source })?;
    replay_value(path, &root)
}

/// [`replay`] of an already parsed fixture (`path` only names it in messages).
pub fn replay_value(path: &Path, root: &Value) -> Result<ReplayReport, FixtureError> {
    let ctx = Ctx { path };
    let meta = ctx.get(root, "meta", "the fixture")?;
    let env_id = ctx.get(meta, "env_id", "meta")?.as_str().ok_or_else(|| ctx.err("meta.env_id is not a string"))?;
    let kind = robot_from_meta(&ctx, env_id, meta)?;
    let model = load_model(kind)?;
    let mut env = Env::with_model(kind, model.clone())?;
    let mut seeded = Env::with_model(kind, model)?;
    // A fixture of a scalar env may record MO-Gymnasium's vector beside it (`mo_reward`): the
    // robot's twin is stepped in lockstep.
    let mut twin = match (&kind.mo_twin, steps_record_mo_reward(root)) {
        (Some(t), true) => {
            let mut args: BTreeMap<String, Value> = kind.args.iter().map(|(k, v)| (k.clone(), v.to_json())).collect();
            args.retain(|k, _| k != "cost_objective");
            let r = Robot::resolve_json(t, &args).map_err(|e| ctx.err(format!("robot.mo_twin {t}: {e}")))?;
            Some(Env::new(r)?)
        }
        _ => None,
    };
    let mut twin_obs = vec![0.0; twin.as_ref().map_or(0, |t| t.obs_dim())];
    let obs_dim = env.obs_dim();
    let mut obs = vec![0.0; obs_dim];
    let mut seeded_obs = vec![0.0; obs_dim];

    let episodes =
        ctx.get(root, "episodes", "the fixture")?.as_array().ok_or_else(|| ctx.err("'episodes' is not a list"))?;
    let steps = ctx.get(root, "steps", "the fixture")?.as_array().ok_or_else(|| ctx.err("'steps' is not a list"))?;
    let mut by_episode: BTreeMap<usize, Vec<&Value>> = BTreeMap::new();
    for (i, s) in steps.iter().enumerate() {
        let e = ctx.usize(ctx.get(s, "episode", &format!("steps[{i}]"))?, "step.episode")?;
        by_episode.entry(e).or_default().push(s);
    }

    let mut dev = Deviations::default();
    let mut n_steps = 0;
    for (ei, ep) in episodes.iter().enumerate() {
        let what = format!("episodes[{ei}]");
        let id = match ep.get("episode") {
            Some(v) => ctx.usize(v, &format!("{what}.episode"))?,
            None => ei,
        };
        let qpos = ctx.nums(ctx.get(ep, "init_qpos", &what)?, "init_qpos")?;
        let qvel = ctx.nums(ctx.get(ep, "init_qvel", &what)?, "init_qvel")?;
        env.reset_to_state(&qpos, &qvel, &mut obs)?;
        if let Some(t) = twin.as_mut() {
            t.reset_to_state(&qpos, &qvel, &mut twin_obs)?;
        }
        let info = env.info(false);
        if let Some(want) = ep.get("reset_obs") {
            dev.record("reset_obs", &obs, &ctx.nums(want, "reset_obs")?, (id, 0));
        }
        if let Some(want) = ep.get("reset_info") {
            compare_info(&ctx, &mut dev, "reset_info", &info, want, (id, 0))?;
        }
        if let Some(want) = ep.get("reset_mass_center_xy") {
            dev.record(
                "reset_mass_center_xy",
                &mass_center_xy(&env),
                &ctx.nums(want, "reset_mass_center_xy")?,
                (id, 0),
            );
        }
        if let Some(seed) = ep.get("reset_seed").and_then(Value::as_u64) {
            seeded.reset(Some(seed), &mut seeded_obs)?;
            dev.record("init_qpos_from_reset_seed", seeded.data().qpos(), &qpos, (id, 0));
            dev.record("init_qvel_from_reset_seed", seeded.data().qvel(), &qvel, (id, 0));
        }

        let ep_steps = by_episode.remove(&id).unwrap_or_default();
        for (si, s) in ep_steps.iter().enumerate() {
            let what = format!("episode {id} step {}", si + 1);
            let k = match s.get("episode_step") {
                Some(v) => ctx.usize(v, &format!("{what}: episode_step"))?,
                None => si + 1,
            };
            if k != si + 1 {
                return Err(
                    ctx.err(format!("{what}: episode_step is {k}; steps of an episode must be listed in order"))
                );
            }
            let at = (id, k);
            let action = ctx.nums(ctx.get(s, "action", &what)?, "action")?;
            if action.len() != env.act_dim() {
                return Err(ctx.err(format!(
                    "{what}: the action has {} values where {} has {} actuators",
                    action.len(),
                    kind.gym_id(),
                    env.act_dim()
                )));
            }
            let step = env.step(&action, &mut obs)?;
            let twin_step = match twin.as_mut() {
                Some(t) => Some(t.step(&action, &mut twin_obs)?),
                None => None,
            };
            n_steps += 1;
            compare_step(&ctx, &mut dev, kind, &env, &step, twin_step.as_ref(), &obs, s, at)?;
        }
    }
    if let Some((&id, _)) = by_episode.iter().next() {
        return Err(ctx.err(format!("steps refer to episode {id}, which 'episodes' does not list")));
    }
    if let Some(what) = dev.wrong_length {
        return Err(ctx.err(what));
    }
    if n_steps == 0 {
        return Err(ctx.err("no steps: a fixture replays at least one step (nothing was compared past the reset)"));
    }
    Ok(ReplayReport {
        env_id: env_id.to_string(),
        episodes: episodes.len(),
        steps: n_steps,
        fields: dev.fields.into_values().collect(),
    })
}

fn steps_record_mo_reward(root: &Value) -> bool {
    root.get("steps").and_then(Value::as_array).is_some_and(|s| s.iter().any(|x| x.get("mo_reward").is_some()))
}

#[allow(clippy::too_many_arguments)]
fn compare_step(
    ctx: &Ctx,
    dev: &mut Deviations,
    kind: Robot,
    env: &Env,
    step: &Step,
    twin: Option<&Step>,
    obs: &[f64],
    s: &Value,
    at: (usize, usize),
) -> Result<(), FixtureError> {
    dev.record("obs", obs, &ctx.nums(ctx.get(s, "obs", "step")?, "obs")?, at);
    let reward = ctx.get(s, "reward", "step")?;
    if reward.is_array() {
        // A fixture recorded from mo_gymnasium.make: the reward is the vector itself.
        dev.record("reward_vector", step.vector(), &ctx.nums(reward, "reward")?, at);
    } else {
        dev.record("reward", &[step.reward], &[ctx.num(reward, "reward")?], at);
        if let Some(v) = vector_from_record(ctx, kind, s)? {
            dev.record("reward_vector", step.vector(), &v, at);
        }
    }
    dev.record_bool("terminated", step.terminated, ctx.bool(ctx.get(s, "terminated", "step")?, "terminated")?, at);
    dev.record_bool("truncated", step.truncated, ctx.bool(ctx.get(s, "truncated", "step")?, "truncated")?, at);
    if let Some(info) = s.get("info") {
        compare_info(ctx, dev, "info", &env.info(true), info, at)?;
    }
    if let Some(want) = s.get("mo_reward") {
        let got = match twin {
            Some(t) => t.vector().to_vec(),
            None => return Err(ctx.err("mo_reward is recorded but this robot has no mo_twin")),
        };
        dev.record("mo_reward", &got, &ctx.nums(want, "mo_reward")?, at);
    }
    if let Some(want) = s.get("qpos") {
        dev.record("qpos", env.data().qpos(), &ctx.nums(want, "qpos")?, at);
    }
    if let Some(want) = s.get("qvel") {
        dev.record("qvel", env.data().qvel(), &ctx.nums(want, "qvel")?, at);
    }
    if let Some(want) = s.get("mass_center_xy") {
        dev.record("mass_center_xy", &mass_center_xy(env), &ctx.nums(want, "mass_center_xy")?, at);
    }
    Ok(())
}

fn mass_center_xy(env: &Env) -> Vec<f64> {
    env.mass_center_xy().to_vec()
}
