//! Robots as data: the robot file (TOML, `docs/ROBOTS.md`), its keywords, and its compilation
//! against the MuJoCo model into the [`Robot`] an [`super::Env`] runs.
//!
//! A robot file declares the model (an MJCF file and `frame_skip`), Gymnasium's constructor
//! keywords with their defaults, the observation as an ordered list of terms over named joints,
//! bodies, sites and sensors, the reset noise, the healthy checks and the episode limit, a
//! library of named reward terms, the scalar reward, the objectives (each a sum of terms) and
//! the info dict. `extends` takes another robot file as the base and overrides it key by key.
//!
//! Contract: [`Robot::resolve`] either returns a robot whose every name, index and slice was
//! checked against the compiled model, or a [`RobotError`] whose one line names the file, the
//! key and what is wrong. Nothing is written. A resolved robot is interned for the life of the
//! process (so [`Robot`] is `Copy`); the same file, keywords and MJCF give the same robot.
//!
//! Its identity ([`Robot::identity`]) is the sha256 of the robot file's text (and its bases'),
//! its resolved keywords and the MJCF's bytes: the blob carries it, and firmware-sim and the
//! firmware refuse a blob of another robot.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use mow_core::objectives::{Direction, EpisodeMetric, MAX_OBJECTIVES, Objective};
use mujoco_rs::prelude::MjModel;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use sha2::{Digest, Sha256};

/// The robot files that ship with mow, by name (the file stem).
pub const SHIPPED: &[(&str, &str)] = &[
    ("humanoid", include_str!("../../../robots/humanoid.toml")),
    ("humanoid-standup", include_str!("../../../robots/humanoid-standup.toml")),
    ("mo-humanoid", include_str!("../../../robots/mo-humanoid.toml")),
    ("hopper", include_str!("../../../robots/hopper.toml")),
    ("mo-hopper", include_str!("../../../robots/mo-hopper.toml")),
    ("walker2d", include_str!("../../../robots/walker2d.toml")),
    ("mo-walker2d", include_str!("../../../robots/mo-walker2d.toml")),
    ("halfcheetah", include_str!("../../../robots/halfcheetah.toml")),
    ("mo-halfcheetah", include_str!("../../../robots/mo-halfcheetah.toml")),
    ("ant", include_str!("../../../robots/ant.toml")),
    ("mo-ant", include_str!("../../../robots/mo-ant.toml")),
    ("swimmer", include_str!("../../../robots/swimmer.toml")),
    ("mo-swimmer", include_str!("../../../robots/mo-swimmer.toml")),
];

/// Everything wrong with a robot file, each on one line naming the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(
        "unknown environment '{0}': use a shipped robot ({names}), a Gymnasium or MO-Gymnasium id of one, or the path of a robot file (.toml)",
        names = SHIPPED.iter().map(|s| s.0).collect::<Vec<_>>().join(", ")
    )]
    Unknown(String),
    #[error("cannot read robot file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("robot file {file}: {message}")]
    Syntax { file: String, message: String },
    #[error("robot file {file}: {key}: {what}")]
    Key { file: String, key: String, what: String },
    #[error(
        "robot file {file}: model.mjcf: {path} not found{hint}",
        hint = if *asset { "; run `bash scripts/setup.sh` at the workspace root, or set MOW_ASSETS_DIR to a folder holding it" } else { "" }
    )]
    MjcfMissing { file: String, path: PathBuf, asset: bool },
    #[error("robot file {file}: model.mjcf: MuJoCo could not load {path}: {message}")]
    MjcfLoad { file: String, path: PathBuf, message: String },
    #[error(
        "robot file {file}: model.sha256: {path} has sha256 {found}, the file pins {expected}; re-run `bash scripts/setup.sh` to restore the pinned asset"
    )]
    MjcfHash { file: String, path: PathBuf, expected: String, found: String },
    #[error("--env-arg {arg}: {what}")]
    Arg { arg: String, what: String },
}

fn key_err(file: &str, key: impl Into<String>, what: impl Into<String>) -> RobotError {
    RobotError::Key { file: file.to_string(), key: key.into(), what: what.into() }
}

// ---------------------------------------------------------------------------------------------
// Keywords

/// A constructor keyword's value.
#[derive(Clone, Debug, PartialEq)]
pub enum KwValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    Pair(f64, f64),
    Str(String),
}

impl KwValue {
    fn from_toml(v: &toml::Value) -> Option<KwValue> {
        Some(match v {
            toml::Value::Boolean(b) => KwValue::Bool(*b),
            toml::Value::Integer(i) => KwValue::Int(*i),
            toml::Value::Float(f) => KwValue::Float(*f),
            toml::Value::String(s) => KwValue::Str(s.clone()),
            toml::Value::Array(a) if a.len() == 2 => KwValue::Pair(num_of(&a[0])?, num_of(&a[1])?),
            _ => return None,
        })
    }

    /// As JSON (non-finite numbers as the strings "inf", "-inf", "nan").
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value;
        let f = |x: f64| {
            serde_json::Number::from_f64(x).map(Value::Number).unwrap_or_else(|| {
                Value::String(if x.is_nan() {
                    "nan".into()
                } else if x > 0.0 {
                    "inf".into()
                } else {
                    "-inf".into()
                })
            })
        };
        match self {
            KwValue::Bool(b) => Value::Bool(*b),
            KwValue::Int(i) => Value::from(*i),
            KwValue::Float(x) => f(*x),
            KwValue::Pair(a, b) => Value::Array(vec![f(*a), f(*b)]),
            KwValue::Str(s) => Value::String(s.clone()),
        }
    }

    /// Reads a JSON value (config.json, a fixture's `make_kwargs`) as a value of `like`'s kind.
    pub fn from_json_like(v: &serde_json::Value, like: &KwValue) -> Option<KwValue> {
        use serde_json::Value;
        let num = |v: &Value| match v {
            Value::Number(n) => n.as_f64(),
            Value::String(s) => parse_float(s),
            Value::Bool(b) => Some(*b as u8 as f64),
            _ => None,
        };
        Some(match (like, v) {
            (KwValue::Bool(_), Value::Bool(b)) => KwValue::Bool(*b),
            (KwValue::Int(_), Value::Number(n)) if n.is_i64() => KwValue::Int(n.as_i64()?),
            (KwValue::Int(_), Value::String(s)) => KwValue::Str(s.clone()),
            (KwValue::Float(_), v) => KwValue::Float(num(v)?),
            (KwValue::Pair(..), Value::Array(a)) if a.len() == 2 => KwValue::Pair(num(&a[0])?, num(&a[1])?),
            (KwValue::Str(_), Value::String(s)) => KwValue::Str(s.clone()),
            (KwValue::Str(_), Value::Number(n)) if n.is_i64() => KwValue::Int(n.as_i64()?),
            _ => return None,
        })
    }

    /// Parses the text of `--env-arg key=value` as a value of `like`'s kind: a number (`inf`
    /// and `-inf` too), `true`/`false` (Python's `True`/`False` too), a pair `[a, b]`, `(a, b)`
    /// or `a,b`, or a name.
    pub fn parse_like(text: &str, like: &KwValue) -> Option<KwValue> {
        let t = text.trim();
        Some(match like {
            KwValue::Bool(_) => match t {
                "true" | "True" | "1" => KwValue::Bool(true),
                "false" | "False" | "0" => KwValue::Bool(false),
                _ => return None,
            },
            KwValue::Int(_) => match t.parse::<i64>() {
                Ok(i) => KwValue::Int(i),
                Err(_) if !t.is_empty() && parse_float(t).is_none() => KwValue::Str(t.to_string()),
                Err(_) => return None,
            },
            KwValue::Float(_) => KwValue::Float(parse_float(t)?),
            KwValue::Pair(..) => {
                let inner = t.trim_start_matches(['[', '(']).trim_end_matches([']', ')']);
                let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
                if parts.len() != 2 {
                    return None;
                }
                KwValue::Pair(parse_float(parts[0])?, parse_float(parts[1])?)
            }
            KwValue::Str(_) => match t.parse::<i64>() {
                Ok(i) => KwValue::Int(i),
                Err(_) => KwValue::Str(t.to_string()),
            },
        })
    }

    fn kind(&self) -> &'static str {
        match self {
            KwValue::Bool(_) => "true or false",
            KwValue::Int(_) => "an integer",
            KwValue::Float(_) => "a number",
            KwValue::Pair(..) => "a pair [low, high]",
            KwValue::Str(_) => "a name",
        }
    }
}

impl std::fmt::Display for KwValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KwValue::Bool(b) => write!(f, "{b}"),
            KwValue::Int(i) => write!(f, "{i}"),
            KwValue::Float(x) => write!(f, "{x:?}"),
            KwValue::Pair(a, b) => write!(f, "[{a:?}, {b:?}]"),
            KwValue::Str(s) => write!(f, "{s}"),
        }
    }
}

fn parse_float(s: &str) -> Option<f64> {
    match s.trim() {
        "inf" | "+inf" | "Infinity" | "float('inf')" => Some(f64::INFINITY),
        "-inf" | "-Infinity" | "-float('inf')" => Some(f64::NEG_INFINITY),
        t => t.parse::<f64>().ok().filter(|x| !x.is_nan()),
    }
}

fn num_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::String(s) => parse_float(s),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// The compiled robot

/// Which numeric type Gymnasium's Python holds a term in: it decides how the term enters a
/// float32 objective vector (docs/ROBOTS.md, "Exactness").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumType {
    /// numpy float64 (or any strong float64).
    F64,
    /// numpy float32: the value is a float32 and its arithmetic is float32.
    F32,
    /// A Python float: float64, but cast to float32 first when added to a float32 array.
    Python,
}

/// Where a velocity term reads the position it differentiates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PosSource {
    Qpos(usize),
    /// `xpos` of a body, one axis.
    Body(usize, usize),
    /// The mass centre over `xipos`, one axis.
    MassCenter(usize),
}

/// A quantity of the term library, before its scale (docs/ROBOTS.md lists them).
#[derive(Clone, Debug, PartialEq)]
pub enum Raw {
    Constant(f64),
    Qpos {
        adr: usize,
        minus_initial: bool,
    },
    Qvel {
        adr: usize,
    },
    /// `(after - before) / dt` of a position over one step.
    Velocity(PosSource),
    /// 1 when the healthy checks hold, else 0.
    Healthy,
    /// `sum(action^2)` in float32 over the action as Gymnasium's float32 action space holds it.
    ActionSqSum,
    /// `sum(data.ctrl^2)` in float64.
    CtrlSqSum,
    /// `sum(clip(cfrc_ext, lo, hi)^2)` over every body (the world's row included).
    CfrcExtSqSum {
        clip: Option<(f64, f64)>,
    },
    /// `||qpos[adr..adr+2] - (initial)||_2`, numpy's norm of two entries.
    Norm2 {
        adr: usize,
        minus_initial: bool,
    },
    /// One entry of `sensordata`.
    Sensor {
        adr: usize,
    },
    /// `xpos` of a body, one axis, minus its value at `qpos0` when asked.
    BodyPos {
        body: usize,
        axis: usize,
    },
    /// `site_xpos` of a site, one axis.
    SitePos {
        site: usize,
        axis: usize,
    },
    /// `sum_j max(0, lo_j - q_j) + max(0, q_j - hi_j)` over hinge or slide joints (qpos
    /// address, range).
    JointLimit(Vec<(usize, f64, f64)>),
    /// Gymnasium's scalar reward of this step (for an objective that is the return).
    Reward,
}

/// One named term: `sign * clamp((scale * raw) / divide_by)`, in the term's numeric type.
#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    pub name: String,
    pub raw: Raw,
    pub scale: Option<f64>,
    pub divide_by: Option<f64>,
    pub clamp: Option<(f64, f64)>,
    pub num_type: NumType,
}

/// A reference to a term with a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TermRef {
    pub index: usize,
    pub negate: bool,
}

/// How the scalar reward adds its terms up.
#[derive(Clone, Debug, PartialEq)]
pub enum RewardSum {
    /// `(g1 + g2 + ...) - (c1 + c2 + ...)`, each group left to right (Gymnasium's
    /// `rewards - costs`).
    GainsMinusCosts { gains: Vec<TermRef>, costs: Vec<TermRef> },
    /// `t1 + t2 + ...` left to right, each with its sign.
    InOrder(Vec<TermRef>),
}

/// How an objective's terms are added up: float64, or a float32 vector as MO-Gymnasium builds
/// it (the first term cast to float32, then each further term added and the sum stored back).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VecType {
    F64,
    F32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ObjectiveDef {
    pub meta: Objective,
    /// The long name.
    pub long_name: &'static str,
    pub unit: &'static str,
    pub terms: Vec<TermRef>,
    pub vec_type: VecType,
}

/// The source array an observation term reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    Qpos,
    Qvel,
    Cinert,
    Cvel,
    QfrcActuator,
    CfrcExt,
    Sensordata,
    TenLength,
    TenVelocity,
    Xpos,
    SiteXpos,
    Ctrl,
}

impl Source {
    fn parse(s: &str) -> Option<Source> {
        Some(match s {
            "qpos" => Source::Qpos,
            "qvel" => Source::Qvel,
            "cinert" => Source::Cinert,
            "cvel" => Source::Cvel,
            "qfrc_actuator" => Source::QfrcActuator,
            "cfrc_ext" => Source::CfrcExt,
            "sensor" | "sensordata" => Source::Sensordata,
            "ten_length" => Source::TenLength,
            "ten_velocity" => Source::TenVelocity,
            "xpos" => Source::Xpos,
            "site_xpos" => Source::SiteXpos,
            "ctrl" => Source::Ctrl,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Source::Qpos => "qpos",
            Source::Qvel => "qvel",
            Source::Cinert => "cinert",
            Source::Cvel => "cvel",
            Source::QfrcActuator => "qfrc_actuator",
            Source::CfrcExt => "cfrc_ext",
            Source::Sensordata => "sensor",
            Source::TenLength => "ten_length",
            Source::TenVelocity => "ten_velocity",
            Source::Xpos => "xpos",
            Source::SiteXpos => "site_xpos",
            Source::Ctrl => "ctrl",
        }
    }
}

/// One observation term: ranges of the flattened source array, optionally clipped.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsTerm {
    pub source: Source,
    pub ranges: Vec<std::ops::Range<usize>>,
    pub clip: Option<(f64, f64)>,
    /// One name per entry, for `inspect`.
    pub names: Vec<String>,
}

impl ObsTerm {
    pub fn len(&self) -> usize {
        self.ranges.iter().map(|r| r.len()).sum()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Reset noise added to `qpos0` (qpos) or to zero (qvel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Noise {
    None,
    /// `uniform(-scale, scale, n)`.
    Uniform(f64),
    /// `scale * standard_normal(n)`.
    Normal(f64),
}

/// A healthy check on the state after a step.
#[derive(Clone, Debug, PartialEq)]
pub enum Check {
    /// A scalar term inside a range: open `lo < x < hi` or closed `lo <= x <= hi`.
    Range { term: usize, lo: f64, hi: f64, closed: bool },
    /// Every entry of `concat(qpos, qvel)[from..]` strictly inside the range.
    StateRange { from: usize, lo: f64, hi: f64 },
    /// Every entry of `concat(qpos, qvel)` finite.
    StateFinite,
}

/// An info key's value: a term, or a vector read from the data.
#[derive(Clone, Debug, PartialEq)]
pub enum InfoItem {
    Term(TermRef),
    Vector(ObsTerm),
}

/// Training defaults a robot file may set (docs/ROBOTS.md, `[training]`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainingDefaults {
    /// The objective single-objective PPO maximises.
    pub objective: Option<String>,
    pub num_envs: Option<usize>,
    /// Overrides of `train`'s defaults (not of `--preset paper`), as JSON values by field.
    pub defaults: BTreeMap<String, serde_json::Value>,
}

/// Where a robot came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    Shipped(&'static str),
    File(PathBuf),
}

/// A compiled robot (see the module contract). Everything the env needs, by index.
#[derive(Debug)]
pub struct RobotDef {
    pub name: String,
    /// The Gymnasium id used for this robot (the first of `ids`), or the name.
    pub gym_id: String,
    pub ids: Vec<String>,
    pub description: String,
    pub origin: Origin,
    /// Keywords the user set away from the file's defaults (the `--env-arg`s).
    pub args: BTreeMap<String, KwValue>,
    /// Every keyword, resolved.
    pub keywords: BTreeMap<String, KwValue>,
    pub mjcf: PathBuf,
    pub mjcf_sha256: [u8; 32],
    pub file_sha256: [u8; 32],
    pub identity: [u8; 32],
    pub frame_skip: u32,
    pub max_episode_steps: u32,
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    pub nbody: usize,
    pub timestep: f64,
    /// Each actuator's `ctrlrange` (Gymnasium's action space is its float32 cast).
    pub ctrl_range: Vec<(f64, f64)>,
    pub obs: Vec<ObsTerm>,
    pub obs_dim: usize,
    pub reset_qpos: Noise,
    pub reset_qvel: Noise,
    pub checks: Vec<Check>,
    pub terminate_when_unhealthy: bool,
    pub terms: Vec<Term>,
    pub reward: RewardSum,
    pub objectives: Vec<ObjectiveDef>,
    objective_metas: Vec<Objective>,
    pub info_step: Vec<(String, InfoItem)>,
    pub info_reset: Vec<(String, InfoItem)>,
    pub training: TrainingDefaults,
    /// The MO-Gymnasium robot whose vector a fixture of this one records as `mo_reward`.
    pub mo_twin: Option<String>,
}

/// A resolved robot: a `Copy` handle on an interned [`RobotDef`].
#[derive(Clone, Copy)]
pub struct Robot(&'static RobotDef);

impl PartialEq for Robot {
    fn eq(&self, other: &Robot) -> bool {
        self.0.identity == other.0.identity
    }
}
impl Eq for Robot {}
impl std::hash::Hash for Robot {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.0.identity.hash(h)
    }
}
impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Robot({})", self.spec())
    }
}
impl std::fmt::Display for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.spec())
    }
}

/// config.json's `"env"`: [`Robot::to_json`]'s forms (the name alone for a shipped robot
/// with its defaults, as every older config.json has it).
impl serde::Serialize for Robot {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&self.to_json(), s)
    }
}

impl<'de> serde::Deserialize<'de> for Robot {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Robot, D::Error> {
        let v = <serde_json::Value as serde::Deserialize>::deserialize(d)?;
        Robot::from_json(&v).map_err(serde::de::Error::custom)
    }
}

impl std::ops::Deref for Robot {
    type Target = RobotDef;
    fn deref(&self) -> &RobotDef {
        self.0
    }
}

fn interned() -> &'static Mutex<BTreeMap<[u8; 32], &'static RobotDef>> {
    static CELL: OnceLock<Mutex<BTreeMap<[u8; 32], &'static RobotDef>>> = OnceLock::new();
    CELL.get_or_init(|| Mutex::new(BTreeMap::new()))
}

/// The aliases that name a shipped robot with keywords set (MO-Gymnasium's registered ids).
const ALIASES: &[(&str, &str, &str, bool)] = &[
    ("mo-hopper-2obj-v5", "mo-hopper", "cost_objective", false),
    ("mo-hopper-2obj", "mo-hopper", "cost_objective", false),
    ("mo-ant-2obj-v5", "mo-ant", "cost_objective", false),
    ("mo-ant-2obj", "mo-ant", "cost_objective", false),
];

impl Robot {
    /// A shipped robot by name, with its defaults; panics only if a shipped file is broken
    /// (a test checks every one).
    pub fn shipped(name: &str) -> Result<Robot, RobotError> {
        Robot::resolve(name, &[])
    }

    /// `--env` as given (a shipped name, a Gymnasium or MO-Gymnasium id, or a robot file's
    /// path) with `--env-arg key=value` overrides.
    pub fn resolve(spec: &str, args: &[(String, String)]) -> Result<Robot, RobotError> {
        let (text_args, json_args) = (args.to_vec(), Vec::new());
        Robot::resolve_with(spec, &text_args, &json_args)
    }

    /// As [`Robot::resolve`], with keyword values given as JSON (config.json, fixtures).
    pub fn resolve_json(spec: &str, args: &BTreeMap<String, serde_json::Value>) -> Result<Robot, RobotError> {
        let json: Vec<(String, serde_json::Value)> = args.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        Robot::resolve_with(spec, &[], &json)
    }

    fn resolve_with(
        spec: &str,
        text_args: &[(String, String)],
        json_args: &[(String, serde_json::Value)],
    ) -> Result<Robot, RobotError> {
        let (origin, alias_kw, used_id) = locate(spec)?;
        let (table, texts, file_label, base_dir) = load_table(&origin)?;
        let mut hasher = Sha256::new();
        for t in &texts {
            hasher.update((t.len() as u64).to_le_bytes());
            hasher.update(t.as_bytes());
        }
        let file_sha256: [u8; 32] = hasher.finalize().into();
        let def =
            compile(&table, &file_label, &base_dir, origin, file_sha256, alias_kw, used_id, text_args, json_args)?;
        let mut map = interned().lock().unwrap_or_else(|e| e.into_inner());
        if let Some(d) = map.get(&def.identity) {
            return Ok(Robot(d));
        }
        let leaked: &'static RobotDef = Box::leak(Box::new(def));
        map.insert(leaked.identity, leaked);
        Ok(Robot(leaked))
    }

    /// The shipped name or the file's path: what `--env` takes to name this robot again.
    pub fn spec(&self) -> String {
        match &self.0.origin {
            Origin::Shipped(n) => n.to_string(),
            Origin::File(p) => p.display().to_string(),
        }
    }

    /// The name shown in reports (`hopper`, or a file robot's `robot.name`).
    pub fn name(&self) -> &str {
        &self.0.name
    }

    pub fn gym_id(&self) -> &str {
        &self.0.gym_id
    }

    /// The objectives of this robot's reward vector, in order.
    pub fn objectives(&self) -> &'static [Objective] {
        &self.0.objective_metas
    }

    /// The sha256 of the robot file(s), the resolved keywords and the MJCF, as hex.
    pub fn identity_hex(&self) -> String {
        hex(&self.0.identity)
    }

    /// The robot as it is recorded in config.json: its spec when it is a shipped robot with
    /// no keyword changed, else `{"robot": spec, "args": {...}, "sha256": identity}`.
    pub fn to_json(&self) -> serde_json::Value {
        if matches!(self.0.origin, Origin::Shipped(_)) && self.0.args.is_empty() {
            return serde_json::Value::String(self.spec());
        }
        let args: serde_json::Map<String, serde_json::Value> =
            self.0.args.iter().map(|(k, v)| (k.clone(), v.to_json())).collect();
        serde_json::json!({"robot": self.spec(), "args": args, "sha256": self.identity_hex()})
    }

    /// Reads [`Robot::to_json`]'s forms back (a plain string is a spec with no keywords); a
    /// recorded sha256 that the robot no longer has is an error naming both.
    pub fn from_json(v: &serde_json::Value) -> Result<Robot, String> {
        match v {
            serde_json::Value::String(s) => Robot::resolve(s, &[]).map_err(|e| e.to_string()),
            serde_json::Value::Object(o) => {
                let spec = o.get("robot").and_then(|s| s.as_str()).ok_or("env: 'robot' missing")?;
                let args: BTreeMap<String, serde_json::Value> = match o.get("args") {
                    Some(serde_json::Value::Object(a)) => a.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
                    None => BTreeMap::new(),
                    _ => return Err("env: 'args' is not an object".into()),
                };
                let r = Robot::resolve_json(spec, &args).map_err(|e| e.to_string())?;
                if let Some(want) = o.get("sha256").and_then(|s| s.as_str())
                    && want != r.identity_hex()
                {
                    return Err(format!(
                        "env: robot {spec} now has identity {} but was recorded as {want}: its robot file, keywords or MJCF changed",
                        r.identity_hex()
                    ));
                }
                Ok(r)
            }
            _ => Err("env: expected a robot name or an object".into()),
        }
    }

    /// How a blob's `provenance.env_id` names this robot: the Gymnasium id for a shipped robot
    /// with its defaults (as every blob before robot files has it), else [`Robot::to_json`]'s
    /// object as compact JSON, which carries the identity hash.
    pub fn blob_id(&self) -> String {
        match self.to_json() {
            serde_json::Value::String(_) => self.0.gym_id.clone(),
            v => v.to_string(),
        }
    }

    /// Reads [`Robot::blob_id`]'s forms (and a plain name or id).
    /// Whether `p` is a policy for this robot, every member of a set too: the same robot and the
    /// same objectives, by name and in order (a blob whose objectives were renamed, doubled or
    /// reordered, or a set with a member of another robot, is refused before it runs; the
    /// message names the member). It selects each member in turn, then selects again the one
    /// that was selected (whose preference it resets to uniform).
    pub fn check_policy<const O: usize, const A: usize, const W: usize, const J: usize>(
        self,
        p: &mut mow_policy::Policy<'_, O, A, W, J>,
    ) -> Result<(), String> {
        let want: Vec<&str> = self.objectives().iter().map(|o| o.name).collect();
        let selected = p.selected();
        for i in 0..p.policy_count() {
            p.select_index(i).map_err(|e| e.to_string())?;
            let id = p.provenance().env_id;
            let member = if p.policy_count() > 1 { format!("policy {i} of the set") } else { "the blob".to_string() };
            if Robot::from_blob_id(id).ok() != Some(self) {
                return Err(format!("{member} is for '{}', not {}", crate::text::named(id), self.gym_id()));
            }
            let have: Vec<&str> = p.objectives().iter().map(|o| o.name).collect();
            if have != want {
                let shown: Vec<String> = have.iter().map(|n| crate::text::named(n)).collect();
                return Err(format!(
                    "{member}'s objectives are [{}] where {} has [{}]",
                    shown.join(", "),
                    self.gym_id(),
                    want.join(", ")
                ));
            }
        }
        p.select_index(selected).map_err(|e| e.to_string())
    }

    pub fn from_blob_id(s: &str) -> Result<Robot, String> {
        if s.trim_start().starts_with('{') {
            let v: serde_json::Value = serde_json::from_str(s).map_err(|e| format!("env id {s}: {e}"))?;
            Robot::from_json(&v)
        } else {
            Robot::resolve(s, &[]).map_err(|e| e.to_string())
        }
    }

    /// Loads the robot's MuJoCo model (checked against the pin and the compiled dimensions).
    pub fn load_model(&self) -> Result<Arc<MjModel>, RobotError> {
        let label = self.spec();
        let m = load_mjcf(&label, &self.0.mjcf, None, false)?;
        let f = m.ffi();
        let dims = (f.nq as usize, f.nv as usize, f.nu as usize, f.nbody as usize);
        if dims != (self.0.nq, self.0.nv, self.0.nu, self.0.nbody) {
            return Err(key_err(
                &label,
                "model.mjcf",
                format!("{} changed since the robot was read", self.0.mjcf.display()),
            ));
        }
        Ok(Arc::new(m))
    }

    /// The observation layout, one line per term: `[start, end) source: names`.
    pub fn layout(&self) -> String {
        let mut s = String::new();
        let mut k = 0;
        for t in &self.0.obs {
            let n = t.len();
            let names = if t.names.len() <= 8 {
                t.names.join(", ")
            } else {
                format!("{}, ..., {}", t.names[..3].join(", "), t.names[n - 2..].join(", "))
            };
            let clip = t.clip.map(|(a, b)| format!(" clipped to [{a}, {b}]")).unwrap_or_default();
            s += &format!("  obs[{k}..{}) {} ({n}){clip}: {names}\n", k + n, t.source.name());
            k += n;
        }
        s
    }

    /// Every entry's name, in observation order.
    pub fn obs_names(&self) -> Vec<String> {
        self.0.obs.iter().flat_map(|t| t.names.iter().cloned()).collect()
    }

    /// A description for `inspect --env`: keywords, observation layout, objectives.
    pub fn describe(&self) -> String {
        let d = self.0;
        let mut s = format!(
            "robot {} ({}){}\n  file sha256 {}\n  mjcf {} (sha256 {})\n  identity {}\n",
            d.name,
            d.gym_id,
            if d.description.is_empty() { String::new() } else { format!(": {}", d.description) },
            hex(&d.file_sha256),
            d.mjcf.display(),
            hex(&d.mjcf_sha256),
            hex(&d.identity)
        );
        s += &format!(
            "  nq {} nv {} nu {} nbody {}; frame_skip {}, dt {} s; episode limit {} steps\n",
            d.nq,
            d.nv,
            d.nu,
            d.nbody,
            d.frame_skip,
            d.timestep * d.frame_skip as f64,
            d.max_episode_steps
        );
        s += "keywords:\n";
        for (k, v) in &d.keywords {
            let mark = if d.args.contains_key(k) { "  (set)" } else { "" };
            s += &format!("  {k} = {v}{mark}\n");
        }
        s += &format!("observation ({} entries):\n", d.obs_dim);
        s += &self.layout();
        s += "objectives:\n";
        for o in &d.objectives {
            let terms: Vec<String> = o
                .terms
                .iter()
                .map(|t| format!("{}{}", if t.negate { "-" } else { "" }, d.terms[t.index].name))
                .collect();
            s += &format!(
                "  {} ({}): {} [{}], {:?} per episode, {} of {}\n",
                o.meta.label,
                o.meta.name,
                o.long_name,
                o.unit,
                o.meta.metric,
                if o.vec_type == VecType::F32 { "float32 sum" } else { "sum" },
                terms.join(" + ")
            );
        }
        s
    }
}

pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// The folder holding fetched MJCF assets: `$MOW_ASSETS_DIR`, else the `.deps/assets` folder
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

/// Where a spec points: the robot, a keyword an alias sets, and the id the user named it by.
type Located = (Origin, Option<(&'static str, bool)>, Option<String>);

fn locate(spec: &str) -> Result<Located, RobotError> {
    if let Some(&(_, name, kw, v)) = ALIASES.iter().find(|a| a.0 == spec) {
        let n = SHIPPED.iter().find(|s| s.0 == name).map(|s| s.0).expect("alias of a shipped robot");
        return Ok((Origin::Shipped(n), Some((kw, v)), Some(spec.to_string())));
    }
    if let Some(&(n, _)) = SHIPPED.iter().find(|s| s.0 == spec) {
        return Ok((Origin::Shipped(n), None, None));
    }
    // A Gymnasium id of a shipped robot.
    for &(n, text) in SHIPPED {
        if let Ok(t) = text.parse::<toml::Table>()
            && let Some(ids) = t.get("robot").and_then(|r| r.get("ids")).and_then(|i| i.as_array())
            && ids.iter().any(|i| i.as_str() == Some(spec))
        {
            return Ok((Origin::Shipped(n), None, Some(spec.to_string())));
        }
    }
    let p = Path::new(spec);
    if spec.ends_with(".toml") || p.is_file() {
        let abs = std::fs::canonicalize(p).map_err(|source| RobotError::Io { path: p.to_path_buf(), source })?;
        return Ok((Origin::File(abs), None, None));
    }
    Err(RobotError::Unknown(spec.to_string()))
}

/// The robot's table with its `extends` chain merged, the texts hashed, a label for messages
/// and the folder relative paths are read from.
fn load_table(origin: &Origin) -> Result<(toml::Table, Vec<String>, String, Option<PathBuf>), RobotError> {
    let (text, label, dir) = match origin {
        Origin::Shipped(n) => {
            let t = SHIPPED.iter().find(|s| s.0 == *n).map(|s| s.1).unwrap_or_default();
            (t.to_string(), format!("robots/{n}.toml"), None)
        }
        Origin::File(p) => (read_robot_file(p)?, p.display().to_string(), p.parent().map(Path::to_path_buf)),
    };
    let mut table: toml::Table =
        text.parse().map_err(|e: toml::de::Error| RobotError::Syntax { file: label.clone(), message: one_line(&e) })?;
    let mut texts = vec![text];
    let mut depth = 0;
    let mut cur_dir = dir.clone();
    let mut cur_label = label.clone();
    while let Some(base) = table.remove("extends") {
        depth += 1;
        let base = base.as_str().ok_or_else(|| key_err(&cur_label, "extends", "expected a robot name or a path"))?;
        if depth > 8 {
            return Err(key_err(&label, "extends", "more than 8 levels of extends (a cycle?)"));
        }
        let (btext, blabel, bdir) = if let Some(&(n, t)) = SHIPPED.iter().find(|s| s.0 == base) {
            (t.to_string(), format!("robots/{n}.toml"), None)
        } else {
            let p = match &cur_dir {
                Some(d) => d.join(base),
                None => PathBuf::from(base),
            };
            if !p.is_file() {
                return Err(key_err(&cur_label, "extends", format!("{} is neither a shipped robot nor a file", base)));
            }
            (read_robot_file(&p)?, p.display().to_string(), p.parent().map(Path::to_path_buf))
        };
        let btable: toml::Table = btext
            .parse()
            .map_err(|e: toml::de::Error| RobotError::Syntax { file: blabel.clone(), message: one_line(&e) })?;
        let mut merged = btable;
        merge(&mut merged, table);
        table = merged;
        texts.push(btext);
        // A relative mjcf in the base is read from the base's folder unless the child sets it.
        cur_dir = bdir.or(cur_dir);
        cur_label = blabel;
    }
    let _ = cur_dir;
    Ok((table, texts, label, dir))
}

/// The largest robot file read (they are a few kilobytes).
pub const MAX_ROBOT_FILE_BYTES: u64 = 1 << 20;

fn read_robot_file(p: &Path) -> Result<String, RobotError> {
    let meta = std::fs::metadata(p).map_err(|source| RobotError::Io { path: p.to_path_buf(), source })?;
    if !meta.is_file() {
        return Err(RobotError::Syntax { file: p.display().to_string(), message: "not a regular file".into() });
    }
    if meta.len() > MAX_ROBOT_FILE_BYTES {
        return Err(RobotError::Syntax {
            file: p.display().to_string(),
            message: format!("{} bytes, more than the {MAX_ROBOT_FILE_BYTES} a robot file may have", meta.len()),
        });
    }
    std::fs::read_to_string(p).map_err(|source| RobotError::Io { path: p.to_path_buf(), source })
}

fn one_line(e: &toml::de::Error) -> String {
    let msg = e.message().to_string();
    match e.span() {
        Some(s) => format!("TOML syntax at byte {}: {msg}", s.start),
        None => format!("TOML syntax: {msg}"),
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn load_mjcf(label: &str, path: &Path, pin: Option<&str>, asset: bool) -> Result<MjModel, RobotError> {
    if !path.is_file() {
        return Err(RobotError::MjcfMissing { file: label.to_string(), path: path.to_path_buf(), asset });
    }
    if let Some(pin) = pin {
        let found = sha256_file(path).map_err(|source| RobotError::Io { path: path.to_path_buf(), source })?;
        if !found.eq_ignore_ascii_case(pin) {
            return Err(RobotError::MjcfHash {
                file: label.to_string(),
                path: path.to_path_buf(),
                expected: pin.to_string(),
                found,
            });
        }
    }
    MjModel::from_xml(path).map_err(|e| RobotError::MjcfLoad {
        file: label.to_string(),
        path: path.to_path_buf(),
        message: e.to_string().lines().next().unwrap_or_default().to_string(),
    })
}

fn sha256_file(p: &Path) -> Result<String, std::io::Error> {
    Ok(hex(&Sha256::digest(crate::text::read_bounded(p, crate::text::MAX_INPUT_BYTES)?)))
}

// ---------------------------------------------------------------------------------------------
// Compilation

/// Reads values of the robot file: numbers, pairs, booleans, either written in place or as the
/// name of a keyword (or `dt`, `timestep`).
struct Ctx<'a> {
    file: &'a str,
    kw: &'a BTreeMap<String, KwValue>,
    dt: f64,
    timestep: f64,
}

impl Ctx<'_> {
    fn err(&self, key: &str, what: impl Into<String>) -> RobotError {
        key_err(self.file, key, what)
    }

    fn keyword(&self, key: &str, name: &str) -> Result<&KwValue, RobotError> {
        self.kw.get(name).ok_or_else(|| self.err(key, format!("'{name}' is not a keyword of [keywords]")))
    }

    fn num(&self, key: &str, v: &toml::Value) -> Result<f64, RobotError> {
        match v {
            toml::Value::Float(f) => Ok(*f),
            toml::Value::Integer(i) => Ok(*i as f64),
            toml::Value::String(s) => match s.as_str() {
                "dt" => Ok(self.dt),
                "timestep" => Ok(self.timestep),
                name => match self.keyword(key, name)? {
                    KwValue::Float(f) => Ok(*f),
                    KwValue::Int(i) => Ok(*i as f64),
                    other => Err(self.err(key, format!("keyword {name} is {other}, expected a number"))),
                },
            },
            _ => Err(self.err(key, "expected a number or a keyword's name")),
        }
    }

    fn pair(&self, key: &str, v: &toml::Value) -> Result<(f64, f64), RobotError> {
        let p = match v {
            toml::Value::Array(a) if a.len() == 2 => (self.num(key, &a[0])?, self.num(key, &a[1])?),
            toml::Value::String(name) => match self.keyword(key, name)? {
                KwValue::Pair(a, b) => (*a, *b),
                other => return Err(self.err(key, format!("keyword {name} is {other}, expected a pair [low, high]"))),
            },
            _ => return Err(self.err(key, "expected a pair [low, high] or a keyword's name")),
        };
        if p.0.is_nan() || p.1.is_nan() || p.0 > p.1 {
            return Err(self.err(key, format!("[{}, {}] is not a range (low <= high)", p.0, p.1)));
        }
        Ok(p)
    }

    fn boolean(&self, key: &str, v: &toml::Value) -> Result<bool, RobotError> {
        match v {
            toml::Value::Boolean(b) => Ok(*b),
            toml::Value::String(s) => {
                let (neg, name) = match s.strip_prefix('!') {
                    Some(n) => (true, n),
                    None => (false, s.as_str()),
                };
                match self.keyword(key, name)? {
                    KwValue::Bool(b) => Ok(*b != neg),
                    other => Err(self.err(key, format!("keyword {name} is {other}, expected true or false"))),
                }
            }
            _ => Err(self.err(key, "expected true, false or a keyword's name (!name negates)")),
        }
    }

    fn uint(&self, key: &str, v: &toml::Value) -> Result<usize, RobotError> {
        let x = match v {
            toml::Value::Integer(i) => *i,
            toml::Value::String(name) => match self.keyword(key, name)? {
                KwValue::Int(i) => *i,
                other => return Err(self.err(key, format!("keyword {name} is {other}, expected an integer"))),
            },
            _ => return Err(self.err(key, "expected an integer or a keyword's name")),
        };
        usize::try_from(x).map_err(|_| self.err(key, format!("{x} is negative")))
    }

    /// `when = "kw"` / `"!kw"` / a bool: true when absent.
    fn when(&self, key: &str, t: &toml::Table) -> Result<bool, RobotError> {
        match t.get("when") {
            None => Ok(true),
            Some(v) => self.boolean(&format!("{key}.when"), v),
        }
    }
}

fn table<'a>(file: &str, key: &str, v: &'a toml::Value) -> Result<&'a toml::Table, RobotError> {
    v.as_table().ok_or_else(|| key_err(file, key, "expected a table { ... }"))
}

fn check_keys(file: &str, key: &str, t: &toml::Table, allowed: &[&str]) -> Result<(), RobotError> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(key_err(
                file,
                format!("{key}.{k}"),
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}

fn string<'a>(file: &str, key: &str, v: Option<&'a toml::Value>) -> Result<Option<&'a str>, RobotError> {
    match v {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s)),
        Some(_) => Err(key_err(file, key, "expected a string")),
    }
}

struct Model<'a> {
    m: &'a MjModel,
}

impl Model<'_> {
    fn id(&self, kind: MjtObjBase, name: &str) -> Option<usize> {
        if name.contains('\0') {
            return None;
        }
        self.m.name_to_id(kind, name)
    }
    fn name(&self, kind: MjtObjBase, id: usize) -> String {
        self.m.id_to_name(kind, id).map(str::to_string).unwrap_or_else(|| format!("#{id}"))
    }
    fn body(&self, ctx: &Ctx, key: &str, v: &toml::Value) -> Result<usize, RobotError> {
        let nbody = self.m.ffi().nbody as usize;
        let r = match v {
            toml::Value::Integer(i) => usize::try_from(*i).ok().filter(|&b| b < nbody),
            toml::Value::String(s) => match ctx.kw.get(s.as_str()) {
                Some(KwValue::Int(i)) => usize::try_from(*i).ok().filter(|&b| b < nbody),
                Some(KwValue::Str(n)) => self.id(MjtObjBase::mjOBJ_BODY, n),
                _ => self.id(MjtObjBase::mjOBJ_BODY, s),
            },
            _ => None,
        };
        r.ok_or_else(|| ctx.err(key, format!("{} is not a body of the model (it has {nbody})", show(v))))
    }
    fn joint(&self, ctx: &Ctx, key: &str, name: &str) -> Result<usize, RobotError> {
        self.named(ctx, key, MjtObjBase::mjOBJ_JOINT, "joint", name)
    }
    /// The id of the `what` called `name`, or the error naming the key.
    fn named(&self, ctx: &Ctx, key: &str, kind: MjtObjBase, what: &str, name: &str) -> Result<usize, RobotError> {
        self.id(kind, name).ok_or_else(|| ctx.err(key, format!("'{name}' is not a {what} of the model")))
    }
    fn qpos_names(&self) -> Vec<String> {
        let m = self.m.ffi();
        let mut names = vec![String::new(); m.nq as usize];
        for j in 0..m.njnt as usize {
            let adr = self.m.jnt_qposadr()[j] as usize;
            let jn = self.name(MjtObjBase::mjOBJ_JOINT, j);
            let comps: &[&str] = match self.m.jnt_type()[j] as i32 {
                0 => &["x", "y", "z", "qw", "qx", "qy", "qz"],
                1 => &["qw", "qx", "qy", "qz"],
                _ => &[""],
            };
            for (c, s) in comps.iter().enumerate() {
                names[adr + c] = if s.is_empty() { jn.clone() } else { format!("{jn}.{s}") };
            }
        }
        names
    }
    fn qvel_names(&self) -> Vec<String> {
        let m = self.m.ffi();
        let mut names = vec![String::new(); m.nv as usize];
        for j in 0..m.njnt as usize {
            let adr = self.m.jnt_dofadr()[j] as usize;
            let jn = self.name(MjtObjBase::mjOBJ_JOINT, j);
            let comps: &[&str] = match self.m.jnt_type()[j] as i32 {
                0 => &["vx", "vy", "vz", "wx", "wy", "wz"],
                1 => &["wx", "wy", "wz"],
                _ => &[""],
            };
            for (c, s) in comps.iter().enumerate() {
                names[adr + c] = if s.is_empty() { jn.clone() } else { format!("{jn}.{s}") };
            }
        }
        names
    }
    /// A qpos address: `index = k` or `joint = name` (+ `component = c`).
    fn qpos_adr(&self, ctx: &Ctx, key: &str, t: &toml::Table, vel: bool) -> Result<usize, RobotError> {
        let n = if vel { self.m.ffi().nv } else { self.m.ffi().nq } as usize;
        let adr = if let Some(i) = t.get("index") {
            ctx.uint(&format!("{key}.index"), i)?
        } else if let Some(j) = t.get("joint") {
            let name = j.as_str().ok_or_else(|| ctx.err(&format!("{key}.joint"), "expected a joint's name"))?;
            let id = self.joint(ctx, &format!("{key}.joint"), name)?;
            let base = if vel { self.m.jnt_dofadr()[id] } else { self.m.jnt_qposadr()[id] } as usize;
            let c = match t.get("component") {
                Some(c) => ctx.uint(&format!("{key}.component"), c)?,
                None => 0,
            };
            base + c
        } else {
            return Err(ctx.err(key, "needs index = k or joint = \"name\""));
        };
        if adr >= n {
            return Err(
                ctx.err(key, format!("address {adr} is outside {} (size {n})", if vel { "qvel" } else { "qpos" }))
            );
        }
        Ok(adr)
    }
}

fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("'{s}'"),
        other => other.to_string(),
    }
}

fn axis(ctx: &Ctx, key: &str, t: &toml::Table) -> Result<usize, RobotError> {
    match t.get("axis").map(|v| v.as_str()) {
        None => Ok(0),
        Some(Some("x")) => Ok(0),
        Some(Some("y")) => Ok(1),
        Some(Some("z")) => Ok(2),
        _ => Err(ctx.err(&format!("{key}.axis"), "expected \"x\", \"y\" or \"z\"")),
    }
}

const TERM_KEYS: &[&str] = &[
    "fn",
    "value",
    "index",
    "joint",
    "joints",
    "component",
    "of",
    "body",
    "site",
    "sensor",
    "axis",
    "clip_each",
    "minus_initial",
    "scale",
    "divide_by",
    "clamp",
    "dtype",
];

fn compile_term(ctx: &Ctx, model: &Model, name: &str, t: &toml::Table) -> Result<Term, RobotError> {
    let key = format!("terms.{name}");
    check_keys(ctx.file, &key, t, TERM_KEYS)?;
    let f = string(ctx.file, &format!("{key}.fn"), t.get("fn"))?
        .ok_or_else(|| ctx.err(&key, "needs fn = \"...\" (docs/ROBOTS.md lists the term library)"))?;
    let minus_initial = match t.get("minus_initial") {
        Some(v) => ctx.boolean(&format!("{key}.minus_initial"), v)?,
        None => false,
    };
    let mut num_type = NumType::F64;
    let raw = match f {
        "constant" => Raw::Constant(
            ctx.num(&format!("{key}.value"), t.get("value").ok_or_else(|| ctx.err(&key, "constant needs value"))?)?,
        ),
        "qpos" => Raw::Qpos { adr: model.qpos_adr(ctx, &key, t, false)?, minus_initial },
        "qvel" => Raw::Qvel { adr: model.qpos_adr(ctx, &key, t, true)? },
        "velocity" => {
            let of = string(ctx.file, &format!("{key}.of"), t.get("of"))?.unwrap_or("qpos");
            Raw::Velocity(match of {
                "qpos" => PosSource::Qpos(model.qpos_adr(ctx, &key, t, false)?),
                "body" => PosSource::Body(
                    model.body(
                        ctx,
                        &format!("{key}.body"),
                        t.get("body").ok_or_else(|| ctx.err(&key, "needs body"))?,
                    )?,
                    axis(ctx, &key, t)?,
                ),
                "mass_center" => PosSource::MassCenter(axis(ctx, &key, t)?),
                other => {
                    return Err(ctx.err(
                        &format!("{key}.of"),
                        format!("'{other}': expected \"qpos\", \"body\" or \"mass_center\""),
                    ));
                }
            })
        }
        "healthy" => Raw::Healthy,
        "ctrl_cost" => match string(ctx.file, &format!("{key}.of"), t.get("of"))?.unwrap_or("action") {
            "action" => {
                num_type = NumType::F32;
                Raw::ActionSqSum
            }
            "ctrl" => Raw::CtrlSqSum,
            other => return Err(ctx.err(&format!("{key}.of"), format!("'{other}': expected \"action\" or \"ctrl\""))),
        },
        "contact_cost" => Raw::CfrcExtSqSum {
            clip: match t.get("clip_each") {
                Some(v) => Some(ctx.pair(&format!("{key}.clip_each"), v)?),
                None => None,
            },
        },
        "distance_from_origin" => Raw::Norm2 { adr: model.qpos_adr(ctx, &key, t, false)?, minus_initial },
        "sensor" => {
            let s = string(ctx.file, &format!("{key}.sensor"), t.get("sensor"))?
                .ok_or_else(|| ctx.err(&key, "needs sensor = \"name\""))?;
            let id = model.named(ctx, &format!("{key}.sensor"), MjtObjBase::mjOBJ_SENSOR, "sensor", s)?;
            let c = match t.get("component") {
                Some(c) => ctx.uint(&format!("{key}.component"), c)?,
                None => 0,
            };
            let dim = model.m.sensor_dim()[id] as usize;
            if c >= dim {
                return Err(
                    ctx.err(&format!("{key}.component"), format!("sensor '{s}' has {dim} entries, not {}", c + 1))
                );
            }
            Raw::Sensor { adr: model.m.sensor_adr()[id] as usize + c }
        }
        "body_pos" => Raw::BodyPos {
            body: model.body(ctx, &format!("{key}.body"), t.get("body").ok_or_else(|| ctx.err(&key, "needs body"))?)?,
            axis: axis(ctx, &key, t)?,
        },
        "site_pos" => {
            let s = string(ctx.file, &format!("{key}.site"), t.get("site"))?
                .ok_or_else(|| ctx.err(&key, "needs site = \"name\""))?;
            let id = model.named(ctx, &format!("{key}.site"), MjtObjBase::mjOBJ_SITE, "site", s)?;
            Raw::SitePos { site: id, axis: axis(ctx, &key, t)? }
        }
        "joint_limit" => {
            let names = t
                .get("joints")
                .and_then(|j| j.as_array())
                .ok_or_else(|| ctx.err(&key, "joint_limit needs joints = [\"name\", ...]"))?;
            let mut js = Vec::new();
            for (i, n) in names.iter().enumerate() {
                let k = format!("{key}.joints[{i}]");
                let n = n.as_str().ok_or_else(|| ctx.err(&k, "expected a joint's name"))?;
                let id = model.joint(ctx, &k, n)?;
                let ty = model.m.jnt_type()[id] as i32;
                if ty != 2 && ty != 3 {
                    return Err(ctx.err(&k, format!("joint '{n}' is not a hinge or slide joint")));
                }
                let r = model.m.jnt_range()[id];
                if !model.m.jnt_limited()[id] {
                    return Err(ctx.err(&k, format!("joint '{n}' has no range (limited=\"false\")")));
                }
                js.push((model.m.jnt_qposadr()[id] as usize, r[0], r[1]));
            }
            Raw::JointLimit(js)
        }
        "reward" => Raw::Reward,
        other => {
            return Err(ctx.err(
                &format!("{key}.fn"),
                format!(
                    "unknown term '{other}' (the library: constant, qpos, qvel, velocity, healthy, ctrl_cost, contact_cost, distance_from_origin, sensor, body_pos, site_pos, joint_limit, reward)"
                ),
            ));
        }
    };
    if let Some(d) = t.get("dtype") {
        num_type = match d.as_str() {
            Some("float64") => NumType::F64,
            Some("float32") => NumType::F32,
            Some("python") => NumType::Python,
            _ => return Err(ctx.err(&format!("{key}.dtype"), "expected \"float64\", \"float32\" or \"python\"")),
        };
    }
    let opt_num = |k: &str| -> Result<Option<f64>, RobotError> {
        t.get(k).map(|v| ctx.num(&format!("{key}.{k}"), v)).transpose()
    };
    let divide_by = opt_num("divide_by")?;
    if divide_by == Some(0.0) {
        return Err(ctx.err(&format!("{key}.divide_by"), "is 0"));
    }
    Ok(Term {
        name: name.to_string(),
        raw,
        scale: opt_num("scale")?,
        divide_by,
        clamp: t.get("clamp").map(|v| ctx.pair(&format!("{key}.clamp"), v)).transpose()?,
        num_type,
    })
}

fn term_ref(file: &str, key: &str, names: &[String], s: &str) -> Result<TermRef, RobotError> {
    let (negate, name) = match s.strip_prefix('-') {
        Some(n) => (true, n.trim()),
        None => (false, s.trim()),
    };
    let index = names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| key_err(file, key, format!("'{name}' is not a term of [terms]")))?;
    Ok(TermRef { index, negate })
}

/// A list of term references: strings, or `{ term = "...", when = ... }`.
fn term_list(ctx: &Ctx, key: &str, names: &[String], v: &toml::Value) -> Result<Vec<TermRef>, RobotError> {
    let a = v.as_array().ok_or_else(|| ctx.err(key, "expected a list of term names"))?;
    let mut out = Vec::new();
    for (i, x) in a.iter().enumerate() {
        let k = format!("{key}[{i}]");
        match x {
            toml::Value::String(s) => out.push(term_ref(ctx.file, &k, names, s)?),
            toml::Value::Table(t) => {
                check_keys(ctx.file, &k, t, &["term", "when"])?;
                if ctx.when(&k, t)? {
                    let s = string(ctx.file, &format!("{k}.term"), t.get("term"))?
                        .ok_or_else(|| ctx.err(&k, "needs term = \"name\""))?;
                    out.push(term_ref(ctx.file, &k, names, s)?);
                }
            }
            _ => return Err(ctx.err(&k, "expected a term's name or { term = ..., when = ... }")),
        }
    }
    Ok(out)
}

/// An observation (or info vector) term over a source.
fn compile_obs(ctx: &Ctx, model: &Model, key: &str, t: &toml::Table) -> Result<ObsTerm, RobotError> {
    check_keys(ctx.file, key, t, &["source", "skip", "joints", "bodies", "sites", "sensors", "clip", "when"])?;
    let src_name = string(ctx.file, &format!("{key}.source"), t.get("source"))?
        .ok_or_else(|| ctx.err(key, "needs source = \"qpos\" (or qvel, cinert, cvel, qfrc_actuator, cfrc_ext, sensor, ten_length, ten_velocity, xpos, site_xpos, ctrl)"))?;
    let source = Source::parse(src_name)
        .ok_or_else(|| ctx.err(&format!("{key}.source"), format!("unknown source '{src_name}'")))?;
    let m = model.m.ffi();
    // (rows, row width, row names, entry names within a row)
    let (rows, width, row_names, col_names): (usize, usize, Vec<String>, Vec<&str>) = match source {
        Source::Qpos => (m.nq as usize, 1, model.qpos_names(), vec![""]),
        Source::Qvel => (m.nv as usize, 1, model.qvel_names(), vec![""]),
        Source::QfrcActuator => (m.nv as usize, 1, model.qvel_names(), vec![""]),
        Source::Cinert => (
            m.nbody as usize,
            10,
            (0..m.nbody as usize).map(|b| model.name(MjtObjBase::mjOBJ_BODY, b)).collect(),
            vec!["Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz", "mdx", "mdy", "mdz", "m"],
        ),
        Source::Cvel | Source::CfrcExt => (
            m.nbody as usize,
            6,
            (0..m.nbody as usize).map(|b| model.name(MjtObjBase::mjOBJ_BODY, b)).collect(),
            if source == Source::Cvel {
                vec!["wx", "wy", "wz", "vx", "vy", "vz"]
            } else {
                vec!["tx", "ty", "tz", "fx", "fy", "fz"]
            },
        ),
        Source::Xpos => (
            m.nbody as usize,
            3,
            (0..m.nbody as usize).map(|b| model.name(MjtObjBase::mjOBJ_BODY, b)).collect(),
            vec!["x", "y", "z"],
        ),
        Source::SiteXpos => (
            m.nsite as usize,
            3,
            (0..m.nsite as usize).map(|b| model.name(MjtObjBase::mjOBJ_SITE, b)).collect(),
            vec!["x", "y", "z"],
        ),
        Source::TenLength | Source::TenVelocity => (
            m.ntendon as usize,
            1,
            (0..m.ntendon as usize).map(|b| model.name(MjtObjBase::mjOBJ_TENDON, b)).collect(),
            vec![""],
        ),
        Source::Ctrl => (
            m.nu as usize,
            1,
            (0..m.nu as usize).map(|b| model.name(MjtObjBase::mjOBJ_ACTUATOR, b)).collect(),
            vec![""],
        ),
        Source::Sensordata => (m.nsensordata as usize, 1, vec![String::new(); m.nsensordata as usize], vec![""]),
    };
    let mut ranges: Vec<std::ops::Range<usize>> = Vec::new();
    let mut names = Vec::new();
    let push_row = |r: usize, ranges: &mut Vec<std::ops::Range<usize>>, names: &mut Vec<String>| {
        let (a, b) = (r * width, (r + 1) * width);
        match ranges.last_mut() {
            Some(last) if last.end == a => last.end = b,
            _ => ranges.push(a..b),
        }
        for c in &col_names {
            names.push(if c.is_empty() {
                format!("{}[{}]", source.name(), row_names[r])
            } else {
                format!("{}[{}].{c}", source.name(), row_names[r])
            });
        }
    };
    let selectors = ["joints", "bodies", "sites", "sensors"].iter().filter(|k| t.contains_key(**k)).count();
    if selectors + t.contains_key("skip") as usize > 1 {
        return Err(ctx.err(key, "give at most one of skip, joints, bodies, sites, sensors"));
    }
    let list = |k: &str| -> Result<Vec<String>, RobotError> {
        let a = t[k].as_array().ok_or_else(|| ctx.err(&format!("{key}.{k}"), "expected a list of names"))?;
        a.iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_str().map(str::to_string).ok_or_else(|| ctx.err(&format!("{key}.{k}[{i}]"), "expected a name"))
            })
            .collect()
    };
    if t.contains_key("joints") {
        if !matches!(source, Source::Qpos | Source::Qvel | Source::QfrcActuator) {
            return Err(ctx.err(
                &format!("{key}.joints"),
                format!("joints select entries of qpos, qvel or qfrc_actuator, not {}", source.name()),
            ));
        }
        for (i, n) in list("joints")?.iter().enumerate() {
            let id = model.joint(ctx, &format!("{key}.joints[{i}]"), n)?;
            let vel = source != Source::Qpos;
            let adr = if vel { model.m.jnt_dofadr()[id] } else { model.m.jnt_qposadr()[id] } as usize;
            let count = match (model.m.jnt_type()[id] as i32, vel) {
                (0, false) => 7,
                (0, true) => 6,
                (1, false) => 4,
                (1, true) => 3,
                _ => 1,
            };
            for r in adr..adr + count {
                push_row(r, &mut ranges, &mut names);
            }
        }
    } else if t.contains_key("bodies") {
        if !matches!(source, Source::Cinert | Source::Cvel | Source::CfrcExt | Source::Xpos) {
            return Err(ctx.err(
                &format!("{key}.bodies"),
                format!("bodies select rows of cinert, cvel, cfrc_ext or xpos, not {}", source.name()),
            ));
        }
        for (i, n) in list("bodies")?.iter().enumerate() {
            let b = model.body(ctx, &format!("{key}.bodies[{i}]"), &toml::Value::String(n.clone()))?;
            push_row(b, &mut ranges, &mut names);
        }
    } else if t.contains_key("sites") {
        if source != Source::SiteXpos {
            return Err(ctx.err(&format!("{key}.sites"), "sites select rows of site_xpos"));
        }
        for (i, n) in list("sites")?.iter().enumerate() {
            let s = model.named(ctx, &format!("{key}.sites[{i}]"), MjtObjBase::mjOBJ_SITE, "site", n)?;
            push_row(s, &mut ranges, &mut names);
        }
    } else if t.contains_key("sensors") {
        if source != Source::Sensordata {
            return Err(ctx.err(&format!("{key}.sensors"), "sensors select entries of sensor"));
        }
        for (i, n) in list("sensors")?.iter().enumerate() {
            let s = model.named(ctx, &format!("{key}.sensors[{i}]"), MjtObjBase::mjOBJ_SENSOR, "sensor", n)?;
            let (adr, dim) = (model.m.sensor_adr()[s] as usize, model.m.sensor_dim()[s] as usize);
            match ranges.last_mut() {
                Some(last) if last.end == adr => last.end = adr + dim,
                _ => ranges.push(adr..adr + dim),
            }
            for c in 0..dim {
                names.push(if dim == 1 { format!("sensor[{n}]") } else { format!("sensor[{n}][{c}]") });
            }
        }
    } else {
        let skip = match t.get("skip") {
            Some(v) => ctx.uint(&format!("{key}.skip"), v)?,
            None => 0,
        };
        if skip > rows {
            return Err(
                ctx.err(&format!("{key}.skip"), format!("skips {skip} rows of {}, which has {rows}", source.name()))
            );
        }
        if source == Source::Sensordata {
            if skip < rows {
                ranges.push(skip..rows);
            }
            names.extend((skip..rows).map(|i| format!("sensordata[{i}]")));
        } else {
            for r in skip..rows {
                push_row(r, &mut ranges, &mut names);
            }
        }
    }
    let clip = t.get("clip").map(|v| ctx.pair(&format!("{key}.clip"), v)).transpose()?;
    Ok(ObsTerm { source, ranges, clip, names })
}

#[allow(clippy::too_many_arguments)]
fn compile(
    t: &toml::Table,
    file: &str,
    base_dir: &Option<PathBuf>,
    origin: Origin,
    file_sha256: [u8; 32],
    alias_kw: Option<(&'static str, bool)>,
    used_id: Option<String>,
    text_args: &[(String, String)],
    json_args: &[(String, serde_json::Value)],
) -> Result<RobotDef, RobotError> {
    check_keys(
        file,
        "(top level)",
        t,
        &[
            "robot",
            "model",
            "keywords",
            "observation",
            "reset",
            "termination",
            "terms",
            "reward",
            "objectives",
            "info",
            "training",
        ],
    )?;
    let get = |k: &str| t.get(k).ok_or_else(|| key_err(file, k, "missing (docs/ROBOTS.md lists the required tables)"));
    // [robot]
    let robot = table(file, "robot", get("robot")?)?;
    check_keys(file, "robot", robot, &["name", "ids", "description", "mo_twin"])?;
    let name = match string(file, "robot.name", robot.get("name"))? {
        Some(n) => n.to_string(),
        None => match &origin {
            Origin::Shipped(n) => n.to_string(),
            Origin::File(p) => p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        },
    };
    if name.is_empty() || name.len() > 48 || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
    {
        return Err(key_err(file, "robot.name", format!("'{name}': use 1 to 48 letters, digits, '-' or '_'")));
    }
    let ids: Vec<String> = match robot.get("ids") {
        None => Vec::new(),
        Some(toml::Value::Array(a)) => a
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| key_err(file, format!("robot.ids[{i}]"), "expected a string"))
            })
            .collect::<Result<_, _>>()?,
        Some(_) => return Err(key_err(file, "robot.ids", "expected a list of Gymnasium ids")),
    };
    let gym_id = used_id.unwrap_or_else(|| ids.first().cloned().unwrap_or_else(|| name.clone()));
    let description = string(file, "robot.description", robot.get("description"))?.unwrap_or_default().to_string();
    let mo_twin = string(file, "robot.mo_twin", robot.get("mo_twin"))?.filter(|s| !s.is_empty()).map(str::to_string);

    // [keywords] and the user's overrides
    let mut keywords = BTreeMap::new();
    if let Some(k) = t.get("keywords") {
        for (name, v) in table(file, "keywords", k)? {
            let kv = KwValue::from_toml(v).ok_or_else(|| {
                key_err(
                    file,
                    format!("keywords.{name}"),
                    "expected a number, true/false, a pair [low, high] or a string",
                )
            })?;
            keywords.insert(name.clone(), kv);
        }
    }
    keywords.entry("max_episode_steps".to_string()).or_insert(KwValue::Int(1000));
    let defaults = keywords.clone();
    let mut args = BTreeMap::new();
    if let Some((kw, v)) = alias_kw {
        args.insert(kw.to_string(), KwValue::Bool(v));
    }
    let known = |k: &str| -> Result<&KwValue, RobotError> {
        defaults.get(k).ok_or_else(|| RobotError::Arg {
            arg: k.to_string(),
            what: format!(
                "{file} has no keyword '{k}' (its keywords: {})",
                defaults.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        })
    };
    for (k, text) in text_args {
        let like = known(k)?;
        let v = KwValue::parse_like(text, like)
            .ok_or_else(|| RobotError::Arg { arg: format!("{k}={text}"), what: format!("expected {}", like.kind()) })?;
        args.insert(k.clone(), v);
    }
    for (k, json) in json_args {
        let like = known(k)?;
        let v = KwValue::from_json_like(json, like)
            .ok_or_else(|| RobotError::Arg { arg: format!("{k}={json}"), what: format!("expected {}", like.kind()) })?;
        args.insert(k.clone(), v);
    }
    args.retain(|k, v| defaults.get(k) != Some(v));
    for (k, v) in &args {
        keywords.insert(k.clone(), v.clone());
    }
    if let Some(KwValue::Pair(a, b)) = keywords.get("contact_cost_range")
        && a > b
    {
        return Err(RobotError::Arg { arg: "contact_cost_range".into(), what: "low > high".into() });
    }

    // [model]
    let model_t = table(file, "model", get("model")?)?;
    check_keys(file, "model", model_t, &["mjcf", "sha256", "frame_skip"])?;
    let mjcf_s =
        string(file, "model.mjcf", model_t.get("mjcf"))?.ok_or_else(|| key_err(file, "model.mjcf", "missing"))?;
    let pin = string(file, "model.sha256", model_t.get("sha256"))?;
    // Gymnasium's xml_file keyword replaces the model (a path, relative to the working folder).
    let xml_override = match keywords.get("xml_file") {
        Some(KwValue::Str(x)) if args.contains_key("xml_file") => Some(PathBuf::from(x)),
        _ => None,
    };
    let (mjcf, asset, pin) = if let Some(x) = xml_override {
        (std::fs::canonicalize(&x).unwrap_or(x), false, None)
    } else if let Some(a) = mjcf_s.strip_prefix("asset:") {
        (assets_dir().join(a), true, pin)
    } else {
        let p = match base_dir {
            Some(d) => d.join(mjcf_s),
            None => PathBuf::from(mjcf_s),
        };
        (p, false, pin)
    };
    let mjmodel = load_mjcf(file, &mjcf, pin, asset)?;
    let mjcf_sha256: [u8; 32] = Sha256::digest(
        crate::text::read_bounded(&mjcf, crate::text::MAX_INPUT_BYTES)
            .map_err(|source| RobotError::Io { path: mjcf.clone(), source })?,
    )
    .into();
    let fm = mjmodel.ffi();
    let (nq, nv, nu, nbody) = (fm.nq as usize, fm.nv as usize, fm.nu as usize, fm.nbody as usize);
    if nu == 0 {
        return Err(key_err(
            file,
            "model.mjcf",
            format!("{} has no actuators: there is nothing to control", mjcf.display()),
        ));
    }
    let timestep = fm.opt.timestep;
    let pre = Ctx { file, kw: &keywords, dt: f64::NAN, timestep };
    let frame_skip = match model_t.get("frame_skip") {
        Some(v) => pre.uint("model.frame_skip", v)?,
        None => 1,
    };
    if frame_skip == 0 || frame_skip > 1000 {
        return Err(key_err(file, "model.frame_skip", format!("{frame_skip}: expected 1 to 1000")));
    }
    let dt = timestep * frame_skip as f64;
    let ctx = Ctx { file, kw: &keywords, dt, timestep };
    let model = Model { m: &mjmodel };

    // [terms]
    let mut term_names = Vec::new();
    let mut terms = Vec::new();
    if let Some(tt) = t.get("terms") {
        for (n, v) in table(file, "terms", tt)? {
            let tv = table(file, &format!("terms.{n}"), v)?;
            terms.push(compile_term(&ctx, &model, n, tv)?);
            term_names.push(n.clone());
        }
    }
    if !term_names.iter().any(|n| n == "reward") {
        terms.push(Term {
            name: "reward".into(),
            raw: Raw::Reward,
            scale: None,
            divide_by: None,
            clamp: None,
            num_type: NumType::F64,
        });
        term_names.push("reward".into());
    }

    // [observation]
    let obs_t = table(file, "observation", get("observation")?)?;
    check_keys(file, "observation", obs_t, &["terms"])?;
    let list = obs_t
        .get("terms")
        .and_then(|v| v.as_array())
        .ok_or_else(|| key_err(file, "observation.terms", "expected a list of terms"))?;
    let mut obs = Vec::new();
    for (i, v) in list.iter().enumerate() {
        let key = format!("observation.terms[{i}]");
        let tt = table(file, &key, v)?;
        if ctx.when(&key, tt)? {
            obs.push(compile_obs(&ctx, &model, &key, tt)?);
        }
    }
    let obs_dim: usize = obs.iter().map(ObsTerm::len).sum();
    if obs_dim == 0 {
        return Err(key_err(file, "observation.terms", "the observation is empty"));
    }
    if obs_dim > u16::MAX as usize {
        return Err(key_err(
            file,
            "observation.terms",
            format!("{obs_dim} entries, more than the blob's {}", u16::MAX),
        ));
    }

    // [reset]
    let reset_t = table(file, "reset", get("reset")?)?;
    check_keys(file, "reset", reset_t, &["qpos", "qvel"])?;
    let noise = |k: &str| -> Result<Noise, RobotError> {
        let key = format!("reset.{k}");
        let Some(v) = reset_t.get(k) else { return Ok(Noise::None) };
        let nt = table(file, &key, v)?;
        check_keys(file, &key, nt, &["noise", "scale"])?;
        let scale = match nt.get("scale") {
            Some(s) => ctx.num(&format!("{key}.scale"), s)?,
            None => 0.0,
        };
        if !scale.is_finite() || scale < 0.0 {
            return Err(ctx.err(&format!("{key}.scale"), format!("{scale}: expected a finite scale >= 0")));
        }
        Ok(match string(file, &format!("{key}.noise"), nt.get("noise"))?.unwrap_or("uniform") {
            "uniform" => Noise::Uniform(scale),
            "normal" => Noise::Normal(scale),
            "none" => Noise::None,
            other => {
                return Err(ctx.err(&format!("{key}.noise"), format!("'{other}': expected uniform, normal or none")));
            }
        })
    };
    let (reset_qpos, reset_qvel) = (noise("qpos")?, noise("qvel")?);

    // [termination]
    let mut checks = Vec::new();
    let mut terminate_when_unhealthy = false;
    let max_episode_steps = match keywords.get("max_episode_steps") {
        Some(KwValue::Int(i)) if *i > 0 => *i as usize,
        other => {
            return Err(key_err(file, "keywords.max_episode_steps", format!("{other:?}: expected an integer > 0")));
        }
    };
    if let Some(tv) = t.get("termination") {
        let tt = table(file, "termination", tv)?;
        check_keys(file, "termination", tt, &["healthy", "terminate_when_unhealthy"])?;
        if let Some(h) = tt.get("healthy") {
            let a = h.as_array().ok_or_else(|| key_err(file, "termination.healthy", "expected a list of checks"))?;
            for (i, c) in a.iter().enumerate() {
                let key = format!("termination.healthy[{i}]");
                let ct = table(file, &key, c)?;
                check_keys(file, &key, ct, &["of", "from", "range", "bounds", "finite", "when"])?;
                if !ctx.when(&key, ct)? {
                    continue;
                }
                let of = string(file, &format!("{key}.of"), ct.get("of"))?
                    .ok_or_else(|| key_err(file, &key, "needs of = \"state\" or a term's name"))?;
                let finite = match ct.get("finite") {
                    Some(v) => ctx.boolean(&format!("{key}.finite"), v)?,
                    None => false,
                };
                if of == "state" {
                    if finite {
                        checks.push(Check::StateFinite);
                    }
                    if let Some(r) = ct.get("range") {
                        let (lo, hi) = ctx.pair(&format!("{key}.range"), r)?;
                        let from = match ct.get("from") {
                            Some(f) => ctx.uint(&format!("{key}.from"), f)?,
                            None => 0,
                        };
                        if from > nq + nv {
                            return Err(ctx.err(
                                &format!("{key}.from"),
                                format!("{from} is past the state's {} entries", nq + nv),
                            ));
                        }
                        checks.push(Check::StateRange { from, lo, hi });
                    }
                    continue;
                }
                let r = term_ref(file, &format!("{key}.of"), &term_names, of)?;
                if matches!(terms[r.index].raw, Raw::Healthy | Raw::Reward | Raw::Velocity(_)) {
                    return Err(ctx.err(
                        &format!("{key}.of"),
                        format!("'{of}' cannot be checked (it is computed from the check or the step)"),
                    ));
                }
                let (lo, hi) = ctx.pair(
                    &format!("{key}.range"),
                    ct.get("range").ok_or_else(|| key_err(file, &key, "needs range"))?,
                )?;
                let closed = match string(file, &format!("{key}.bounds"), ct.get("bounds"))?.unwrap_or("open") {
                    "open" => false,
                    "closed" => true,
                    other => {
                        return Err(ctx.err(&format!("{key}.bounds"), format!("'{other}': expected open or closed")));
                    }
                };
                checks.push(Check::Range { term: r.index, lo, hi, closed });
            }
        }
        terminate_when_unhealthy = match tt.get("terminate_when_unhealthy") {
            Some(v) => ctx.boolean("termination.terminate_when_unhealthy", v)?,
            None => !checks.is_empty(),
        };
    }
    if max_episode_steps == 0 || max_episode_steps > u32::MAX as usize {
        return Err(key_err(file, "max_episode_steps", format!("{max_episode_steps}: expected 1 to {}", u32::MAX)));
    }

    // [reward]
    let rt = table(file, "reward", get("reward")?)?;
    check_keys(file, "reward", rt, &["gains", "costs", "terms"])?;
    let reward = if let Some(ts) = rt.get("terms") {
        if rt.contains_key("gains") || rt.contains_key("costs") {
            return Err(key_err(file, "reward", "give either terms or gains and costs"));
        }
        RewardSum::InOrder(term_list(&ctx, "reward.terms", &term_names, ts)?)
    } else {
        let g =
            rt.get("gains").map(|v| term_list(&ctx, "reward.gains", &term_names, v)).transpose()?.unwrap_or_default();
        let c =
            rt.get("costs").map(|v| term_list(&ctx, "reward.costs", &term_names, v)).transpose()?.unwrap_or_default();
        if g.is_empty() && c.is_empty() {
            return Err(key_err(file, "reward", "the reward has no terms"));
        }
        RewardSum::GainsMinusCosts { gains: g, costs: c }
    };
    let reward_refs: Vec<TermRef> = match &reward {
        RewardSum::InOrder(t) => t.clone(),
        RewardSum::GainsMinusCosts { gains, costs } => gains.iter().chain(costs).copied().collect(),
    };
    if reward_refs.iter().any(|r| terms[r.index].raw == Raw::Reward) {
        return Err(key_err(file, "reward", "the reward cannot contain the term 'reward'"));
    }

    // [[objectives]]
    let oa =
        get("objectives")?.as_array().ok_or_else(|| key_err(file, "objectives", "expected [[objectives]] tables"))?;
    let mut objectives = Vec::new();
    for (i, o) in oa.iter().enumerate() {
        let key = format!("objectives[{i}]");
        let ot = table(file, &key, o)?;
        check_keys(file, &key, ot, &["key", "label", "name", "unit", "metric", "direction", "dtype", "terms", "when"])?;
        if !ctx.when(&key, ot)? {
            continue;
        }
        let label = string(file, &format!("{key}.label"), ot.get("label"))?
            .ok_or_else(|| key_err(file, &key, "needs label (a short name, e.g. \"Vel\")"))?;
        let okey = match string(file, &format!("{key}.key"), ot.get("key"))? {
            Some(k) => k.to_string(),
            None => label.to_ascii_lowercase(),
        };
        if okey.is_empty()
            || okey.len() > 24
            || !okey.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
        {
            return Err(key_err(
                file,
                format!("{key}.key"),
                format!("'{okey}': use 1 to 24 lower-case letters, digits or '_'"),
            ));
        }
        if label.is_empty() || label.len() > 24 {
            return Err(key_err(file, format!("{key}.label"), "use 1 to 24 bytes"));
        }
        if objectives.iter().any(|x: &ObjectiveDef| x.meta.name == okey) {
            return Err(key_err(file, format!("{key}.key"), format!("'{okey}' names two objectives")));
        }
        let long_name = string(file, &format!("{key}.name"), ot.get("name"))?.unwrap_or(label).to_string();
        let unit = string(file, &format!("{key}.unit"), ot.get("unit"))?.unwrap_or("").to_string();
        let metric = match string(file, &format!("{key}.metric"), ot.get("metric"))?.unwrap_or("sum") {
            "sum" => EpisodeMetric::Sum,
            "mean" | "mean_per_step" => EpisodeMetric::MeanPerStep,
            "length" => EpisodeMetric::Length,
            other => {
                return Err(key_err(file, format!("{key}.metric"), format!("'{other}': expected sum, mean or length")));
            }
        };
        let direction = match string(file, &format!("{key}.direction"), ot.get("direction"))?.unwrap_or("maximize") {
            "maximize" => Direction::Maximize,
            "minimize" => Direction::Minimize,
            other => {
                return Err(key_err(
                    file,
                    format!("{key}.direction"),
                    format!("'{other}': expected maximize or minimize"),
                ));
            }
        };
        let vec_type = match string(file, &format!("{key}.dtype"), ot.get("dtype"))?.unwrap_or("float64") {
            "float64" => VecType::F64,
            "float32" => VecType::F32,
            other => {
                return Err(key_err(file, format!("{key}.dtype"), format!("'{other}': expected float64 or float32")));
            }
        };
        let tl = term_list(
            &ctx,
            &format!("{key}.terms"),
            &term_names,
            ot.get("terms").ok_or_else(|| key_err(file, &key, "an objective needs terms"))?,
        )?;
        if tl.is_empty() {
            return Err(key_err(file, format!("{key}.terms"), "an objective needs at least one term"));
        }
        let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
        let description =
            leak(format!("{long_name}{}", if unit.is_empty() { String::new() } else { format!(" [{unit}]") }));
        objectives.push(ObjectiveDef {
            meta: Objective { name: leak(okey), label: leak(label.to_string()), direction, metric, description },
            long_name: leak(long_name),
            unit: leak(unit),
            terms: tl,
            vec_type,
        });
    }
    if objectives.is_empty() {
        return Err(key_err(file, "objectives", "the robot has no objectives"));
    }
    if objectives.len() > MAX_OBJECTIVES {
        return Err(key_err(
            file,
            "objectives",
            format!("{} objectives, more than the {MAX_OBJECTIVES} a blob carries", objectives.len()),
        ));
    }

    // [info]
    let mut info_step = Vec::new();
    let mut info_reset = Vec::new();
    if let Some(iv) = t.get("info") {
        let it = table(file, "info", iv)?;
        check_keys(file, "info", it, &["step", "reset"])?;
        for (part, out) in [("step", &mut info_step), ("reset", &mut info_reset)] {
            let Some(pv) = it.get(part) else { continue };
            for (k, v) in table(file, &format!("info.{part}"), pv)? {
                let key = format!("info.{part}.{k}");
                let item = match v {
                    toml::Value::String(s) => {
                        let r = term_ref(file, &key, &term_names, s)?;
                        if part == "reset"
                            && matches!(
                                terms[r.index].raw,
                                Raw::Velocity(_) | Raw::Reward | Raw::ActionSqSum | Raw::Healthy
                            )
                        {
                            return Err(ctx.err(&key, format!("'{s}' needs a step; a reset's info cannot have it")));
                        }
                        InfoItem::Term(r)
                    }
                    toml::Value::Table(tt) => InfoItem::Vector(compile_obs(&ctx, &model, &key, tt)?),
                    _ => return Err(ctx.err(&key, "expected a term's name or { source = ... }")),
                };
                out.push((k.clone(), item));
            }
        }
    }

    // [training]
    let mut training = TrainingDefaults::default();
    if let Some(tv) = t.get("training") {
        let tt = table(file, "training", tv)?;
        check_keys(file, "training", tt, &["objective", "num_envs", "defaults"])?;
        if let Some(o) = string(file, "training.objective", tt.get("objective"))? {
            if !objectives.iter().any(|x| x.meta.name == o) {
                return Err(key_err(file, "training.objective", format!("'{o}' is not an objective's key")));
            }
            training.objective = Some(o.to_string());
        }
        if let Some(n) = tt.get("num_envs") {
            training.num_envs = Some(ctx.uint("training.num_envs", n)?.max(1));
        }
        if let Some(d) = tt.get("defaults") {
            for (k, v) in table(file, "training.defaults", d)? {
                let j = serde_json::to_value(v)
                    .map_err(|e| key_err(file, format!("training.defaults.{k}"), e.to_string()))?;
                training.defaults.insert(k.clone(), j);
            }
        }
    }

    // The identity: robot file(s), resolved keywords, MJCF.
    let mut h = Sha256::new();
    h.update(b"mow-robot-1\0");
    h.update(file_sha256);
    for (k, v) in &keywords {
        h.update(k.as_bytes());
        h.update(b"=");
        h.update(v.to_json().to_string().as_bytes());
        h.update(b"\0");
    }
    h.update(mjcf_sha256);
    let identity: [u8; 32] = h.finalize().into();

    let objective_metas = objectives.iter().map(|o| o.meta).collect();
    Ok(RobotDef {
        name,
        gym_id,
        ids,
        description,
        origin,
        args,
        keywords,
        mjcf: std::fs::canonicalize(&mjcf).unwrap_or(mjcf),
        mjcf_sha256,
        file_sha256,
        identity,
        frame_skip: frame_skip as u32,
        max_episode_steps: max_episode_steps as u32,
        nq,
        nv,
        nu,
        nbody,
        timestep,
        ctrl_range: mjmodel.actuator_ctrlrange().iter().map(|r| (r[0], r[1])).collect(),
        obs,
        obs_dim,
        reset_qpos,
        reset_qvel,
        checks,
        terminate_when_unhealthy,
        terms,
        reward,
        objectives,
        objective_metas,
        info_step,
        info_reset,
        training,
        mo_twin,
    })
}
