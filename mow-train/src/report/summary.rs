//! `mow-train summary`: the Pareto yardstick applied to the committed experiment matrix, with
//! no retraining (docs/RESULTS.md, "The Pareto yardstick").
//!
//! Input: a results folder holding `reference.json` (the hypervolume reference of each env,
//! fixed before the runs) and one folder per method, `ENV/LABEL/`, with each seed's
//! `config_seedS.json` (the run's resolved configuration) and `eval_seedS.json` (what
//! `mow-train eval --json` printed: the deterministic policy through mow-policy) and, for the
//! methods that keep W, `metrics_seedS.jsonl` (whose last line holds the final W).
//!
//! Output (`summary.json`, a contract; objective order of the env):
//! `{ENV: {"objectives", "reference", "methods": {LABEL: {"algo", "objective", "weights",
//! "steps", "seeds", "per_seed", "mean", "std"}}, "front": {"members", "hypervolume"},
//! "hypervolume": {LABEL: f64}, "dominated_by": {LABEL: [LABEL...]}}}`, and the interval
//! estimates (`report::interval`): per method `iqm` (per objective), `ci95` ({objective:
//! [low, high]}, the IQM's 95% bootstrap interval), `per_seed_hv` (each seed's box above the
//! reference), `hv_iqm`, `hv_ci95`, `dominated_with_confidence` (labels); per env
//! `probability_of_improvement` ({"A vs B": {objective or "hv": P(A > B)}}, for the pairs of
//! [`EnvResults::improvement_pairs`]), `probability_of_improvement_ci95` (the same shape, each
//! value's [low, high]) and `bootstrap` (`resamples`, `seed`).
//! - `per_seed`: each seed's evaluated mean per objective; `mean` their mean; `std` the sample
//!   standard deviation over seeds (0 for one seed).
//! - `front`: the `ppo-linear` methods whose mean vectors no other `ppo-linear` mean dominates,
//!   and the hypervolume of those mean vectors.
//! - `hypervolume`: per method, the hypervolume of its per-seed vectors.
//! - `dominated_by`: per method, the methods (any algorithm) whose mean vector dominates its own.
//! - `pref_front` (a `ppo-pref` method whose every seed has a `front_seedS.json`, the run
//!   evaluated at each weight of the linear front by `scripts/pref_front.py --matrix`): one
//!   run per seed read as a front of its own: `labels`, `preferences`, `per_seed` (per seed,
//!   per preference, the vector), `mean`, `hypervolume` (of the mean points, beside `front`'s),
//!   `per_seed_hv`, `hv_iqm`, `hv_ci95`, and `scalarised` ([{`label`, `one_actor`, `linear`,
//!   `ratio`, `relative_gap`}]: per weight w, `w . v` of the mean point and of that weight's
//!   `ppo-linear` method, raw objective units; `relative_gap` is `(one_actor - linear) /
//!   |linear|`, which keeps its sign when the values are negative). The method's own `per_seed` is its `eval_seedS.json`, at the
//!   uniform preference.
//! - `pref_fronts_other_budget` (per env, {LABEL: {"steps", "seeds", "pref_front"}}): the
//!   `ppo-pref` methods of another training budget than the env's methods (one budget per
//!   comparison, the most common `total_steps`), whose every seed has a front. They are in no
//!   table, front or dominance, only beside the linear front, which is the comparison their
//!   budget was chosen for (a 3M-step conditioned run against 11 linear runs of 1M).
//!
//! Every seed of a method must share its configuration apart from the seed and the thread
//! count (which changes no number); a method that mixes configurations is refused.

use std::path::{Path, PathBuf};

use crate::env::Robot;
use crate::report::interval::{self, Bootstrap};
use crate::report::pareto::{dominates, hypervolume, undominated};

#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
}

fn bad(path: &Path, message: impl Into<String>) -> SummaryError {
    SummaryError::Input { path: path.to_path_buf(), message: message.into() }
}

/// One method of the matrix: every seed's evaluation.
#[derive(Debug, Clone)]
pub struct Method {
    pub label: String,
    pub algo: String,
    /// The trained objective (single-objective PPO only).
    pub objective: Option<String>,
    /// `ppo-linear`'s weights.
    pub weights: Option<Vec<f64>>,
    pub steps: u64,
    pub seeds: Vec<u64>,
    pub per_seed: Vec<Vec<f64>>,
    /// Per seed, the final W (rows: objectives) for the methods that keep one.
    pub final_w: Vec<Option<Vec<Vec<f64>>>>,
    /// `ppo-pref`: per seed, the one run evaluated at each weight of the env's linear front
    /// (`front_seedS.json`, written by `scripts/pref_front.py --matrix`); None without the file.
    pub fronts: Vec<Option<PrefFront>>,
}

/// One preference-conditioned run evaluated at a list of preferences: a front of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct PrefFront {
    /// The `ppo-linear` label each preference is the weight vector of.
    pub labels: Vec<String>,
    pub preferences: Vec<Vec<f64>>,
    /// Per preference, the evaluated mean per objective (env order).
    pub points: Vec<Vec<f64>>,
}

/// `front_seedS.json`: `{"points": [{"label", "preference", "objectives": {NAME: {"mean", ..}}}]}`.
fn read_front(path: &Path, names: &[&str]) -> Result<Option<PrefFront>, SummaryError> {
    if !path.is_file() {
        return Ok(None);
    }
    let v = read_json(path)?;
    let points = v["points"].as_array().filter(|p| !p.is_empty()).ok_or_else(|| bad(path, "needs a list of points"))?;
    let mut f = PrefFront { labels: Vec::new(), preferences: Vec::new(), points: Vec::new() };
    for p in points {
        let label = p["label"].as_str().ok_or_else(|| bad(path, "a point without a label"))?;
        let w: Option<Vec<f64>> = p["preference"].as_array().map(|w| w.iter().filter_map(|x| x.as_f64()).collect());
        let row: Option<Vec<f64>> = names.iter().map(|n| p["objectives"][n]["mean"].as_f64()).collect();
        match (w, row) {
            (Some(w), Some(row)) if w.len() == names.len() => {
                check_magnitude(path, &row)?;
                f.labels.push(label.to_string());
                f.preferences.push(w);
                f.points.push(row);
            }
            _ => {
                return Err(bad(
                    path,
                    format!("point {label} needs a preference and objectives {names:?} with a mean each"),
                ));
            }
        }
    }
    Ok(Some(f))
}

impl Method {
    pub fn mean(&self) -> Vec<f64> {
        let n = self.per_seed.len() as f64;
        (0..self.per_seed[0].len()).map(|k| self.per_seed.iter().map(|p| p[k]).sum::<f64>() / n).collect()
    }

    pub fn std(&self) -> Vec<f64> {
        let mean = self.mean();
        let n = self.per_seed.len();
        (0..mean.len())
            .map(|k| {
                if n < 2 {
                    0.0
                } else {
                    (self.per_seed.iter().map(|p| (p[k] - mean[k]).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
                }
            })
            .collect()
    }
}

/// One env's methods and reference.
#[derive(Debug, Clone)]
pub struct EnvResults {
    pub env: Robot,
    pub reference: Vec<f64>,
    pub methods: Vec<Method>,
    /// `ppo-pref` methods of another training budget than `methods` (the 3M-step runs beside
    /// the 1M-step matrix) whose every seed has a front: they stay out of the tables, the front
    /// and the dominance, and appear only where one conditioned run is set beside the linear
    /// front (the `pref_front` table and figures, summary.json's `pref_fronts_other_budget`),
    /// which compares a run's own budget with the linear front's runs by design.
    pub pref_other_budget: Vec<Method>,
}

/// The largest magnitude an evaluated objective may have: 1e15, far above any episode's return
/// (Humanoid's are below 1e6), and low enough that no hypervolume, mean or interval over it can
/// overflow to infinity and drop a seed out of the tables.
pub const MAX_OBJECTIVE_MAGNITUDE: f64 = 1e15;

fn check_magnitude(path: &Path, row: &[f64]) -> Result<(), SummaryError> {
    match row.iter().find(|v| !v.is_finite() || v.abs() > MAX_OBJECTIVE_MAGNITUDE) {
        Some(v) => Err(bad(
            path,
            format!("an objective of {v:e}, above the {MAX_OBJECTIVE_MAGNITUDE:e} an evaluation can hold"),
        )),
        None => Ok(()),
    }
}

fn read_json(path: &Path) -> Result<serde_json::Value, SummaryError> {
    let text = crate::text::read_text(path, crate::text::MAX_BLOB_BYTES).map_err(|e| bad(path, e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| bad(path, e.to_string()))
}

/// Configuration fields that only PPO_MW and PPO_CCS read (ppo.rs: the W step, AOLS, the
/// actor's rows).
const W_ONLY_KEYS: [&str; 9] = [
    "row_schedule",
    "marginal_rule",
    "marginal_floor",
    "w_beta",
    "aols_eps",
    "max_values",
    "whole_batch_rows",
    "row_weights",
    "stop_after_converged",
];

/// A configuration as the seeds of one method are compared: `cfg` (a config.json's JSON) read
/// through [`PpoConfig`], so that a field a later build added reads as its documented value for
/// configs without it, without the thread count (which changes no number) and without the
/// fields that `cfg`'s algorithm never reads. The seed stays. Two runs whose `method_config`s
/// are equal trained the same configuration; `train --same-as` and the matrix runner use it too.
pub fn method_config(mut cfg: serde_json::Value) -> serde_json::Value {
    if let Ok(c) = serde_json::from_value::<crate::algo::ppo::PpoConfig>(cfg.clone()) {
        cfg = serde_json::to_value(c).expect("a config serialises");
    }
    let Some(o) = cfg.as_object_mut() else { return cfg };
    o.remove("threads");
    // Fields only PPO_MW and PPO_CCS read (their W, AOLS and rows; for single-objective
    // PPO also the units of W) change no number of the other algorithms: a default that
    // moved between two seeds of PPO does not split them.
    let algo = o.get("algo").and_then(|a| a.as_str()).unwrap_or("ppo").to_string();
    if !matches!(algo.as_str(), "ppo-mw" | "ppo-ccs") {
        // `value_units` is read by PPO-linear's export too, by single-objective PPO never.
        let units: &[&str] = if algo == "ppo" { &["value_units"] } else { &[] };
        for k in W_ONLY_KEYS.iter().chain(units) {
            o.remove(*k);
        }
    }
    // The AOLS window and solver concern PPO_MW's optimistic bounds only: PPO_CCS solves none.
    if algo != "ppo-mw" {
        for k in ["aols_window", "aols_solver", "aols_pin_extremes"] {
            o.remove(k);
        }
    }
    cfg
}

/// `key: a vs b` for each differing field, as the refusals print them.
pub fn differing(diff: &[(String, String, String)]) -> String {
    diff.iter().map(|(k, a, b)| format!("{k}: {a} vs {b}")).collect::<Vec<_>>().join(", ")
}

/// The fields in which two configurations differ after [`method_config`] (and without the
/// seed unless `with_seed`), with each side's value: empty when they are the same configuration.
pub fn config_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    with_seed: bool,
) -> Vec<(String, String, String)> {
    let (mut a, mut b) = (method_config(a.clone()), method_config(b.clone()));
    if !with_seed {
        for c in [&mut a, &mut b] {
            c.as_object_mut().map(|o| o.remove("seed"));
        }
    }
    let empty = serde_json::Map::new();
    let (ao, bo) = (a.as_object().unwrap_or(&empty), b.as_object().unwrap_or(&empty));
    let mut keys: Vec<&String> = ao.keys().chain(bo.keys()).collect();
    keys.sort();
    keys.dedup();
    let show = |v: Option<&serde_json::Value>| v.map_or("missing".to_string(), |v| v.to_string());
    keys.into_iter()
        .filter(|k| ao.get(*k) != bo.get(*k))
        .map(|k| (k.clone(), show(ao.get(k)), show(bo.get(k))))
        .collect()
}

/// One seed's files: its configuration, its evaluation and its metrics.
struct SeedFiles {
    seed: u64,
    config: PathBuf,
    eval: PathBuf,
    metrics: PathBuf,
}

fn load_method(dir: &Path, env: Robot) -> Result<Option<Method>, SummaryError> {
    let label = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    // Every `eval_seed*` file is one seed, named as mow names it (`eval_seed12.json`): a stray
    // one (`eval_seed1.json.bak`, `eval_seedX.json`) or a second spelling of a seed
    // (`eval_seed01.json` beside `eval_seed1.json`) is refused, never skipped or counted twice.
    let mut seeds: Vec<u64> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| bad(dir, e.to_string()))? {
        let name = e.map_err(|e| bad(dir, e.to_string()))?.file_name().to_string_lossy().to_string();
        let Some(rest) = name.strip_prefix("eval_seed") else { continue };
        let seed = rest.strip_suffix(".json").and_then(|s| s.parse::<u64>().ok().filter(|n| n.to_string() == s));
        match seed {
            Some(s) => seeds.push(s),
            None => {
                return Err(bad(
                    &dir.join(&name),
                    "not a seed's evaluation (eval_seedN.json, N a seed as written in its config); move it away",
                ));
            }
        }
    }
    seeds.sort_unstable();
    let files = seeds
        .iter()
        .map(|&s| SeedFiles {
            seed: s,
            config: dir.join(format!("config_seed{s}.json")),
            eval: dir.join(format!("eval_seed{s}.json")),
            metrics: dir.join(format!("metrics_seed{s}.jsonl")),
        })
        .collect();
    method_of(label, env, files)
}

fn method_of(label: String, env: Robot, files: Vec<SeedFiles>) -> Result<Option<Method>, SummaryError> {
    if files.is_empty() {
        return Ok(None);
    }
    let seeds: Vec<u64> = files.iter().map(|f| f.seed).collect();
    let names: Vec<&str> = env.objectives().iter().map(|o| o.name).collect();
    let (mut per_seed, mut final_w, mut shared) = (Vec::new(), Vec::new(), None::<serde_json::Value>);
    let mut fronts = Vec::new();
    for f in &files {
        let s = f.seed;
        let cfg_path = f.config.clone();
        let cfg = read_json(&cfg_path)?;
        if cfg["env"].as_str() != Some(env.name()) {
            return Err(bad(&cfg_path, format!("a run of {} in the folder of {}", cfg["env"], env.name())));
        }
        if cfg["seed"].as_u64() != Some(s) {
            return Err(bad(&cfg_path, format!("seed {} in the file of seed {s}", cfg["seed"])));
        }
        let mut cfg = method_config(cfg);
        cfg.as_object_mut().map(|o| o.remove("seed"));
        match &shared {
            None => shared = Some(cfg),
            Some(first) if *first != cfg => {
                return Err(bad(
                    &cfg_path,
                    format!(
                        "seed {s} of {label} was trained with another configuration than seed {} ({})",
                        seeds[0],
                        differing(&config_difference(first, &cfg, false))
                    ),
                ));
            }
            Some(_) => {}
        }
        let ev_path = f.eval.clone();
        let ev = read_json(&ev_path)?;
        let row: Option<Vec<f64>> = names.iter().map(|n| ev["objectives"][n]["mean"].as_f64()).collect();
        let row = row.ok_or_else(|| bad(&ev_path, format!("needs objectives {names:?} with a mean each")))?;
        check_magnitude(&ev_path, &row)?;
        per_seed.push(row);
        let metrics = f.metrics.clone();
        let w = crate::text::read_text(&metrics, crate::text::MAX_STATE_BYTES).ok().and_then(|t| {
            let last: serde_json::Value = serde_json::from_str(t.lines().rev().find(|l| !l.trim().is_empty())?).ok()?;
            serde_json::from_value::<Vec<Vec<f64>>>(last.get("w")?.clone()).ok()
        });
        final_w.push(w);
        let front = f.eval.with_file_name(format!("front_seed{s}.json"));
        fronts.push(read_front(&front, &names)?);
    }
    let cfg = shared.expect("at least one seed");
    let algo = cfg["algo"].as_str().unwrap_or("ppo").to_string();
    Ok(Some(Method {
        label,
        objective: (algo == "ppo").then(|| cfg["objective"].as_str().unwrap_or("").to_string()),
        weights: if algo == "ppo-linear" { serde_json::from_value(cfg["weights"].clone()).ok() } else { None },
        algo,
        steps: cfg["total_steps"].as_u64().unwrap_or(0),
        seeds,
        per_seed,
        final_w,
        fronts,
    }))
}

/// Reads the matrix under `results` (module doc): every env folder with a reference. A
/// `mow-train sweep` folder (it holds `plan.json`) is read as one env's matrix: a method per
/// cell name without its `seed=...` part, each cell a seed; the reference comes from
/// `reference.json` in that folder.
pub fn load(results: &Path) -> Result<Vec<EnvResults>, SummaryError> {
    let ref_path = results.join("reference.json");
    let refs = read_json(&ref_path)?;
    if results.join("plan.json").is_file() {
        return load_sweep(results, &refs, &ref_path);
    }
    let mut out = Vec::new();
    // One folder per robot, named by the shipped robot (the paper's two first, in its order).
    let mut names: Vec<String> = std::fs::read_dir(results)
        .map_err(|e| bad(results, e.to_string()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| crate::env::robot::SHIPPED.iter().any(|s| s.0 == n))
        .collect();
    names.sort_by_key(|n| (n != "humanoid", n != "humanoid-standup", n.clone()));
    for name in names {
        let env = Robot::shipped(&name).map_err(|e| bad(results, e.to_string()))?;
        let dir = results.join(&name);
        let reference = reference_of(&refs, &ref_path, env)?;
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| bad(&dir, e.to_string()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
        let mut methods = Vec::new();
        for d in dirs {
            if let Some(m) = load_method(&d, env)? {
                methods.push(m);
            }
        }
        // One training budget per comparison: the env's most common `total_steps` (the smaller
        // on a tie). A method trained longer or shorter (the 3M-step AOLS run beside the 1M-step
        // matrix) would otherwise sit on the front as if it had the same budget.
        let mut counts: std::collections::BTreeMap<u64, usize> = std::collections::BTreeMap::new();
        for m in &methods {
            *counts.entry(m.steps).or_default() += 1;
        }
        let mut pref_other_budget = Vec::new();
        if let Some(budget) = counts.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))).map(|(s, _)| *s) {
            let (kept, other): (Vec<Method>, Vec<Method>) = methods.into_iter().partition(|m| m.steps == budget);
            methods = kept;
            pref_other_budget =
                other.into_iter().filter(|m| m.algo == "ppo-pref" && m.fronts.iter().all(Option::is_some)).collect();
        }
        out.push(EnvResults { env, reference, methods, pref_other_budget });
    }
    if out.iter().all(|e| e.methods.is_empty()) {
        return Err(bad(
            results,
            "no evaluated method in it (expected ROBOT/METHOD/eval_seedS.json beside reference.json, or a sweep folder)",
        ));
    }
    Ok(out)
}

fn reference_of(refs: &serde_json::Value, ref_path: &Path, env: Robot) -> Result<Vec<f64>, SummaryError> {
    let names: Vec<&str> = env.objectives().iter().map(|o| o.name).collect();
    let r = &refs[env.name()];
    let listed: Option<Vec<&str>> = r["objectives"].as_array().map(|a| a.iter().filter_map(|v| v.as_str()).collect());
    if listed.as_deref() != Some(&names[..]) {
        return Err(bad(ref_path, format!("{}.objectives must be {names:?}", env.name())));
    }
    serde_json::from_value(r["reference"].clone())
        .ok()
        .filter(|v: &Vec<f64>| v.len() == names.len())
        .ok_or_else(|| bad(ref_path, format!("{}.reference needs {} numbers", env.name(), names.len())))
}

fn load_sweep(dir: &Path, refs: &serde_json::Value, ref_path: &Path) -> Result<Vec<EnvResults>, SummaryError> {
    let sweep = crate::run::sweep::SweepDir(dir.to_path_buf());
    let plan = sweep.held_plan().map_err(|e| bad(dir, e.to_string()))?;
    let env = Robot::resolve(&plan.env, &[]).map_err(|e| bad(&sweep.plan(), e.to_string()))?;
    let reference = reference_of(refs, ref_path, env)?;
    let mut groups: std::collections::BTreeMap<String, Vec<SeedFiles>> = std::collections::BTreeMap::new();
    for c in plan.cells() {
        if !sweep.finished(&c.name) {
            continue;
        }
        let run = sweep.run(&c.name);
        let cfg = read_json(&run.join(crate::run::CONFIG))?;
        let label = c.name.split(',').filter(|p| !p.starts_with("seed=")).collect::<Vec<_>>().join(",");
        let label = if label.is_empty() { cfg["algo"].as_str().unwrap_or("ppo").to_string() } else { label };
        groups.entry(label).or_default().push(SeedFiles {
            seed: cfg["seed"].as_u64().unwrap_or(0),
            config: run.join(crate::run::CONFIG),
            eval: sweep.eval(&c.name),
            metrics: run.join(crate::run::METRICS),
        });
    }
    let mut methods = Vec::new();
    for (label, mut files) in groups {
        files.sort_by_key(|f| f.seed);
        if let Some(w) = files.windows(2).find(|w| w[0].seed == w[1].seed) {
            return Err(bad(
                &w[1].config,
                format!("seed {} of {label} is in two cells; a seed counts once", w[1].seed),
            ));
        }
        if let Some(m) = method_of(label, env, files)? {
            methods.push(m);
        }
    }
    if methods.is_empty() {
        return Err(bad(dir, "no cell of the sweep is evaluated yet (`mow-train sweep --status` says why)"));
    }
    Ok(vec![EnvResults { env, reference, methods, pref_other_budget: Vec::new() }])
}

/// The fewest seeds a method needs to be compared "with 95% confidence" (fewer give intervals
/// of no width: a seed's own numbers).
pub const MIN_SEEDS_FOR_CONFIDENCE: usize = 3;

/// One method's interval estimates (module doc of `report::interval`).
#[derive(Debug, Clone)]
pub struct MethodIntervals {
    pub iqm: Vec<f64>,
    /// Per objective, the IQM's 95% interval.
    pub ci95: Vec<[f64; 2]>,
    /// Per seed, the box of its vector above the reference.
    pub per_seed_hv: Vec<f64>,
    pub hv_iqm: f64,
    pub hv_ci95: [f64; 2],
    /// The methods (with at least [`MIN_SEEDS_FOR_CONFIDENCE`] seeds, as this one) that
    /// dominate it with 95% confidence: every objective's interval of their IQM minus its IQM
    /// at or above 0, one above.
    pub dominated_with_confidence: Vec<String>,
    /// `ppo-pref` with a front for every seed: that front beside the linear one.
    pub pref_front: Option<PrefFrontSummary>,
}

/// A `ppo-pref` method's fronts (one per seed, each one run evaluated at the linear front's
/// weights) summarised beside the separately trained linear policies.
#[derive(Debug, Clone)]
pub struct PrefFrontSummary {
    pub labels: Vec<String>,
    pub preferences: Vec<Vec<f64>>,
    /// Per seed, per preference, the evaluated vector.
    pub per_seed: Vec<Vec<Vec<f64>>>,
    /// Per preference, the mean over seeds.
    pub mean: Vec<Vec<f64>>,
    /// Hypervolume of the mean points: comparable with the linear front's (of its means).
    pub hypervolume: f64,
    /// Per seed, the hypervolume of that seed's points; their IQM and its 95% interval.
    pub per_seed_hv: Vec<f64>,
    pub hv_iqm: f64,
    pub hv_ci95: [f64; 2],
    /// Per preference w, `w . v` of the mean point and of the `ppo-linear` method of that label
    /// (its mean; None when the matrix has no such method), in raw objective units.
    pub wv_one_actor: Vec<f64>,
    pub wv_linear: Vec<Option<f64>>,
}

impl PrefFrontSummary {
    /// summary.json's `pref_front` object (module doc).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "labels": self.labels, "preferences": self.preferences, "per_seed": self.per_seed, "mean": self.mean,
            "hypervolume": self.hypervolume, "per_seed_hv": self.per_seed_hv, "hv_iqm": self.hv_iqm,
            "hv_ci95": self.hv_ci95,
            "scalarised": self.labels.iter().enumerate().map(|(j, l)| serde_json::json!({
                "label": l, "one_actor": self.wv_one_actor[j], "linear": self.wv_linear[j],
                "ratio": self.wv_linear[j].map(|lin| self.wv_one_actor[j] / lin),
                "relative_gap": self.wv_linear[j].map(|lin| (self.wv_one_actor[j] - lin) / lin.abs().max(1e-300)),
            })).collect::<Vec<_>>(),
        })
    }
}

/// A comparison of two methods: per objective and on per-seed HV, `P(A > B)` and its interval.
#[derive(Debug, Clone)]
pub struct Improvement {
    pub a: String,
    pub b: String,
    /// Per objective, then the per-seed HV last.
    pub probability: Vec<f64>,
    pub ci95: Vec<[f64; 2]>,
}

/// Every interval estimate of one env.
#[derive(Debug, Clone)]
pub struct Intervals {
    pub bootstrap: Bootstrap,
    pub methods: Vec<MethodIntervals>,
    pub improvements: Vec<Improvement>,
    /// [`EnvResults::pref_other_budget`]'s fronts, in its order (None where its seeds' fronts
    /// are not at the same preferences).
    pub pref_other_budget: Vec<Option<PrefFrontSummary>>,
}

impl EnvResults {
    /// The pairs compared by probability of improvement: each PPO_MW method (`ppo-mw`, the
    /// unbounded cells, `ppo-mw-bounded`, and `ppo-mw-pinned`, today's default) against PPO_CCS and against the env's
    /// single-objective PPO (the paper's first column), and PPO_CCS against that PPO; those
    /// present.
    pub fn improvement_pairs(&self) -> Vec<(String, String)> {
        let has = |l: &str| self.methods.iter().any(|m| m.label == l);
        let single = paper_labels(self.env).first().map(|(l, _)| *l).unwrap_or("ppo");
        let mut pairs = Vec::new();
        for a in ["ppo-mw", "ppo-mw-bounded", "ppo-mw-pinned"] {
            for b in ["ppo-ccs", single] {
                if has(a) && has(b) {
                    pairs.push((a.to_string(), b.to_string()));
                }
            }
        }
        if has("ppo-ccs") && has(single) {
            pairs.push(("ppo-ccs".into(), single.into()));
        }
        pairs
    }

    /// Every method's IQM, intervals and per-seed HV, dominance with confidence, and the
    /// probabilities of improvement of [`EnvResults::improvement_pairs`].
    pub fn intervals(&self, b: &Bootstrap) -> Intervals {
        let hv_of =
            |m: &Method| -> Vec<f64> { m.per_seed.iter().map(|p| interval::box_volume(p, &self.reference)).collect() };
        let enough = |m: &Method| m.per_seed.len() >= MIN_SEEDS_FOR_CONFIDENCE;
        let methods = self
            .methods
            .iter()
            .map(|m| {
                let k = m.per_seed[0].len();
                let per_seed_hv = hv_of(m);
                let dominated_with_confidence = if enough(m) {
                    self.methods
                        .iter()
                        .filter(|o| o.label != m.label && enough(o))
                        .filter(|o| {
                            let d =
                                b.iqm_difference_ci95(&format!("{} vs {}", o.label, m.label), &m.per_seed, &o.per_seed);
                            interval::dominates_with_confidence(&d)
                        })
                        .map(|o| o.label.clone())
                        .collect()
                } else {
                    Vec::new()
                };
                MethodIntervals {
                    pref_front: self.pref_front(m, b),
                    iqm: (0..k).map(|j| interval::iqm(&m.per_seed.iter().map(|p| p[j]).collect::<Vec<_>>())).collect(),
                    ci95: b.iqm_ci95(&m.label, &m.per_seed),
                    hv_iqm: interval::iqm(&per_seed_hv),
                    hv_ci95: b.ci95(&format!("{} hv", m.label), &per_seed_hv, interval::iqm),
                    per_seed_hv,
                    dominated_with_confidence,
                }
            })
            .collect();
        let find = |l: &str| self.methods.iter().find(|m| m.label == l).expect("a pair of present methods");
        let improvements = self
            .improvement_pairs()
            .into_iter()
            .map(|(a, bl)| {
                let (ma, mb) = (find(&a), find(&bl));
                let k = ma.per_seed[0].len();
                let col = |m: &Method, j: usize| m.per_seed.iter().map(|p| p[j]).collect::<Vec<_>>();
                let mut xs: Vec<(Vec<f64>, Vec<f64>)> = (0..k).map(|j| (col(ma, j), col(mb, j))).collect();
                xs.push((hv_of(ma), hv_of(mb)));
                let probability = xs.iter().map(|(x, y)| interval::probability_of_improvement(x, y)).collect();
                let ci95 =
                    xs.iter().enumerate().map(|(j, (x, y))| b.poi_ci95(&format!("{a} vs {bl} {j}"), x, y)).collect();
                Improvement { a, b: bl, probability, ci95 }
            })
            .collect();
        let pref_other_budget = self.pref_other_budget.iter().map(|m| self.pref_front(m, b)).collect();
        Intervals { bootstrap: *b, methods, improvements, pref_other_budget }
    }

    /// A `ppo-pref` method's fronts, when every seed has one at the same preferences.
    fn pref_front(&self, m: &Method, b: &Bootstrap) -> Option<PrefFrontSummary> {
        let fronts: Vec<&PrefFront> = m.fronts.iter().map(|f| f.as_ref()).collect::<Option<_>>()?;
        let first = fronts.first()?;
        if fronts.iter().any(|f| f.labels != first.labels || f.preferences != first.preferences) {
            return None;
        }
        let per_seed: Vec<Vec<Vec<f64>>> = fronts.iter().map(|f| f.points.clone()).collect();
        let n = per_seed.len() as f64;
        let mean: Vec<Vec<f64>> = (0..first.points.len())
            .map(|j| (0..self.reference.len()).map(|k| per_seed.iter().map(|p| p[j][k]).sum::<f64>() / n).collect())
            .collect();
        let per_seed_hv: Vec<f64> = per_seed.iter().map(|p| hypervolume(p, &self.reference)).collect();
        let dot = |w: &[f64], v: &[f64]| w.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        Some(PrefFrontSummary {
            labels: first.labels.clone(),
            preferences: first.preferences.clone(),
            hypervolume: hypervolume(&mean, &self.reference),
            hv_iqm: interval::iqm(&per_seed_hv),
            hv_ci95: b.ci95(&format!("{} front hv", m.label), &per_seed_hv, interval::iqm),
            per_seed_hv,
            wv_one_actor: first.preferences.iter().zip(&mean).map(|(w, v)| dot(w, v)).collect(),
            wv_linear: first
                .labels
                .iter()
                .zip(&first.preferences)
                .map(|(l, w)| {
                    self.methods.iter().find(|o| &o.label == l && o.algo == "ppo-linear").map(|o| dot(w, &o.mean()))
                })
                .collect(),
            mean,
            per_seed,
        })
    }

    /// Labels of the `ppo-linear` methods whose mean no other `ppo-linear` mean dominates.
    pub fn front(&self) -> Vec<&Method> {
        let lin: Vec<&Method> = self.methods.iter().filter(|m| m.algo == "ppo-linear").collect();
        let means: Vec<Vec<f64>> = lin.iter().map(|m| m.mean()).collect();
        undominated(&means).into_iter().map(|i| lin[i]).collect()
    }

    /// The labels whose mean vector dominates `m`'s.
    pub fn dominated_by(&self, m: &Method) -> Vec<String> {
        let mean = m.mean();
        self.methods
            .iter()
            .filter(|o| o.label != m.label && dominates(&o.mean(), &mean))
            .map(|o| o.label.clone())
            .collect()
    }

    /// The summary.json entry of this env (module doc).
    pub fn to_json(&self) -> serde_json::Value {
        self.to_json_with(&self.intervals(&Bootstrap::default()))
    }

    /// [`EnvResults::to_json`] with this env's intervals already computed.
    pub fn to_json_with(&self, iv: &Intervals) -> serde_json::Value {
        let names: Vec<&str> = self.env.objectives().iter().map(|o| o.name).collect();
        let by_objective = |xs: &[[f64; 2]]| -> serde_json::Map<String, serde_json::Value> {
            names.iter().zip(xs).map(|(n, c)| (n.to_string(), serde_json::json!(c))).collect()
        };
        let mut methods = serde_json::Map::new();
        let mut hv = serde_json::Map::new();
        let mut dom = serde_json::Map::new();
        for (m, i) in self.methods.iter().zip(&iv.methods) {
            let mut entry = serde_json::json!({
                "algo": m.algo, "objective": m.objective, "weights": m.weights, "steps": m.steps,
                "seeds": m.seeds, "per_seed": m.per_seed, "mean": m.mean(), "std": m.std(),
                "iqm": i.iqm, "ci95": by_objective(&i.ci95), "per_seed_hv": i.per_seed_hv,
                "hv_iqm": i.hv_iqm, "hv_ci95": i.hv_ci95,
                "dominated_with_confidence": i.dominated_with_confidence,
            });
            if let Some(f) = &i.pref_front {
                entry["pref_front"] = f.to_json();
            }
            methods.insert(m.label.clone(), entry);
            hv.insert(m.label.clone(), serde_json::json!(hypervolume(&m.per_seed, &self.reference)));
            dom.insert(m.label.clone(), serde_json::json!(self.dominated_by(m)));
        }
        let (mut poi, mut poi_ci) = (serde_json::Map::new(), serde_json::Map::new());
        for imp in &iv.improvements {
            let keys = names.iter().map(|n| n.to_string()).chain(["hv".to_string()]);
            let (mut p, mut c) = (serde_json::Map::new(), serde_json::Map::new());
            for ((key, x), ci) in keys.zip(&imp.probability).zip(&imp.ci95) {
                p.insert(key.clone(), serde_json::json!(x));
                c.insert(key, serde_json::json!(ci));
            }
            poi.insert(format!("{} vs {}", imp.a, imp.b), serde_json::Value::Object(p));
            poi_ci.insert(format!("{} vs {}", imp.a, imp.b), serde_json::Value::Object(c));
        }
        let front = self.front();
        let front_means: Vec<Vec<f64>> = front.iter().map(|m| m.mean()).collect();
        let other: serde_json::Map<String, serde_json::Value> = self
            .pref_other_budget
            .iter()
            .zip(&iv.pref_other_budget)
            .filter_map(|(m, f)| {
                let f = f.as_ref()?;
                Some((
                    m.label.clone(),
                    serde_json::json!({"steps": m.steps, "seeds": m.seeds, "pref_front": f.to_json()}),
                ))
            })
            .collect();
        serde_json::json!({
            "objectives": names,
            "reference": self.reference,
            "methods": methods,
            "front": {
                "members": front.iter().map(|m| m.label.clone()).collect::<Vec<_>>(),
                "hypervolume": hypervolume(&front_means, &self.reference),
            },
            "hypervolume": hv,
            "dominated_by": dom,
            "probability_of_improvement": poi,
            "probability_of_improvement_ci95": poi_ci,
            "bootstrap": iv.bootstrap,
            "pref_fronts_other_budget": other,
        })
    }

    /// Every one-actor front of this env: the methods' (`pref_front`) and then those of
    /// another budget, each with its method.
    pub fn pref_fronts<'a>(&'a self, iv: &'a Intervals) -> Vec<(&'a Method, &'a PrefFrontSummary)> {
        let own = self.methods.iter().zip(&iv.methods).filter_map(|(m, i)| i.pref_front.as_ref().map(|f| (m, f)));
        let other =
            self.pref_other_budget.iter().zip(&iv.pref_other_budget).filter_map(|(m, f)| Some((m, f.as_ref()?)));
        own.chain(other).collect()
    }

    /// Hypervolume of `points` with each objective mapped to [0, 1] between the reference and
    /// the ideal point (the best value any seed of any method reached): a readable second
    /// number, in the same order as the raw one.
    pub fn normalised_hv(&self, points: &[Vec<f64>]) -> f64 {
        let m = self.reference.len();
        let ideal: Vec<f64> = (0..m)
            .map(|k| {
                self.methods.iter().flat_map(|x| x.per_seed.iter().map(move |p| p[k])).fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let scale = |p: &Vec<f64>| -> Vec<f64> {
            (0..m).map(|k| (p[k] - self.reference[k]) / (ideal[k] - self.reference[k]).max(1e-300)).collect()
        };
        hypervolume(&points.iter().map(scale).collect::<Vec<_>>(), &vec![0.0; m])
    }
}

/// The whole summary.json, each env with its intervals (`ivs[i]` of `envs[i]`).
pub fn summary_json(envs: &[EnvResults], ivs: &[Intervals]) -> serde_json::Value {
    serde_json::Value::Object(
        envs.iter().zip(ivs).map(|(e, iv)| (e.env.name().to_string(), e.to_json_with(iv))).collect(),
    )
}

fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if a >= 1000.0 {
        format!("{x:.0}")
    } else if a >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

/// Spearman's rank correlation (average ranks for ties); None below 3 points or without
/// spread.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    fn ranks(x: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..x.len()).collect();
        idx.sort_by(|&i, &j| x[i].partial_cmp(&x[j]).unwrap_or(std::cmp::Ordering::Equal));
        let mut r = vec![0.0; x.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
                j += 1;
            }
            for &k in &idx[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    if a.len() < 3 {
        return None;
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    (va > 0.0 && vb > 0.0).then(|| cov / (va * vb).sqrt())
}

/// The markdown tables of docs/RESULTS.md for one env: every method's mean +- std (best per
/// objective in bold), hypervolume (raw and normalised), who dominates whom, and W beside the
/// front's trade-offs.
pub fn markdown(e: &EnvResults) -> String {
    markdown_with(e, &e.intervals(&Bootstrap::default()))
}

/// [`markdown`] with the env's intervals already computed.
pub fn markdown_with(e: &EnvResults, iv: &Intervals) -> String {
    let objs = e.env.objectives();
    let mut s = String::new();
    let best: Vec<f64> =
        (0..objs.len()).map(|k| e.methods.iter().map(|m| m.mean()[k]).fold(f64::NEG_INFINITY, f64::max)).collect();
    s += &format!("### {}: every method, deterministic evaluation (20 episodes per seed)\n\n", e.env.name());
    s += &format!(
        "Reference point: {}.\n\n",
        objs.iter()
            .zip(&e.reference)
            .map(|(o, r)| format!("{} {}", o.label, fmt_num(*r)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s += &format!("{}\n\n", crate::report::objective_legend(e.env));
    s += "| method | seeds | ";
    s += &objs.iter().map(|o| o.label).collect::<Vec<_>>().join(" | ");
    s += " | HV | HV (normalised) | dominated by |\n|---|---|";
    s += &"---|".repeat(objs.len() + 3);
    s += "\n";
    for m in &e.methods {
        let (mean, sd) = (m.mean(), m.std());
        let cells: Vec<String> = (0..objs.len())
            .map(|k| {
                let c = format!("{} +- {}", fmt_num(mean[k]), fmt_num(sd[k]));
                if mean[k] == best[k] { format!("**{c}**") } else { c }
            })
            .collect();
        let dom = e.dominated_by(m);
        s += &format!(
            "| {} | {} | {} | {:.4e} | {:.4} | {} |\n",
            m.label,
            m.seeds.len(),
            cells.join(" | "),
            hypervolume(&m.per_seed, &e.reference),
            e.normalised_hv(&m.per_seed),
            if dom.is_empty() { "-".to_string() } else { dom.join(", ") }
        );
    }
    s += &interval_tables(e, iv);
    s += &paper_table(e, iv);
    let front = e.front();
    let fm: Vec<Vec<f64>> = front.iter().map(|m| m.mean()).collect();
    s += &format!(
        "\nLinear-scalarisation front (undominated `ppo-linear` means): {} of {} weight vectors: {}; HV {:.4e}, normalised {:.4}.\n",
        front.len(),
        e.methods.iter().filter(|m| m.algo == "ppo-linear").count(),
        front.iter().map(|m| m.label.as_str()).collect::<Vec<_>>().join(", "),
        hypervolume(&fm, &e.reference),
        e.normalised_hv(&fm)
    );
    s += &pref_front_table(e, iv, hypervolume(&fm, &e.reference));
    // W against the front: off-diagonal mass per pair per seed, beside the rank correlation of
    // the two objectives across the linear sweep's policies.
    let sweep: Vec<Vec<f64>> = e.methods.iter().filter(|m| m.algo == "ppo-linear").map(|m| m.mean()).collect();
    let with_w: Vec<&Method> = e
        .methods
        .iter()
        .filter(|m| matches!(m.algo.as_str(), "ppo-mw" | "ppo-ccs") && m.final_w.iter().all(|w| w.is_some()))
        .collect();
    if !with_w.is_empty() {
        s += "\nW against the front: for each pair of objectives, W_ij + W_ji of the final W per seed, and Spearman's rank \
               correlation of the two objectives across the linear sweep's policies (negative: the front trades them).\n\n";
        s += "| pair | front rank correlation |";
        for m in &with_w {
            s += &format!(" {} W_ij + W_ji (seeds {:?}) |", m.label, m.seeds);
        }
        s += "\n|---|---|";
        s += &"---|".repeat(with_w.len());
        s += "\n";
        for i in 0..objs.len() {
            for j in i + 1..objs.len() {
                let rho = spearman(
                    &sweep.iter().map(|p| p[i]).collect::<Vec<_>>(),
                    &sweep.iter().map(|p| p[j]).collect::<Vec<_>>(),
                );
                s += &format!(
                    "| {}-{} | {} |",
                    objs[i].label,
                    objs[j].label,
                    rho.map_or("-".into(), |r| format!("{r:+.2}"))
                );
                for m in &with_w {
                    let vals: Vec<String> = m
                        .final_w
                        .iter()
                        .map(|w| {
                            let w = w.as_ref().expect("filtered");
                            format!("{:.2}", w[i][j] + w[j][i])
                        })
                        .collect();
                    s += &format!(" {} |", vals.join(", "));
                }
                s += "\n";
            }
        }
        // One number per method: do the pairs W couples most (mean mass over seeds) move
        // together along the front? Spearman over the pairs with a front correlation.
        let pairs: Vec<(usize, usize)> =
            (0..objs.len()).flat_map(|i| (i + 1..objs.len()).map(move |j| (i, j))).collect();
        let rho: Vec<Option<f64>> = pairs
            .iter()
            .map(|&(i, j)| {
                spearman(
                    &sweep.iter().map(|p| p[i]).collect::<Vec<_>>(),
                    &sweep.iter().map(|p| p[j]).collect::<Vec<_>>(),
                )
            })
            .collect();
        for m in &with_w {
            let (mass, fr): (Vec<f64>, Vec<f64>) = pairs
                .iter()
                .zip(&rho)
                .filter_map(|(&(i, j), r)| {
                    let n = m.final_w.len() as f64;
                    let w = m.final_w.iter().map(|w| w.as_ref().map_or(0.0, |w| w[i][j] + w[j][i])).sum::<f64>() / n;
                    r.map(|r| (w, r))
                })
                .unzip();
            if mass.is_empty() {
                continue;
            }
            let agree = spearman(&mass, &fr);
            s += &format!(
                "\n{}: rank correlation, over the {} pairs, of the mean W_ij + W_ji with the front's rank correlation: {}.\n",
                m.label,
                mass.len(),
                agree.map_or("- (too few pairs or no spread)".into(), |r| format!("{r:+.2}"))
            );
        }
    }
    s
}

/// Each `ppo-pref` method's front (one run per seed at the linear front's weights) beside the
/// separately trained linear policies: the HVs, and per weight `w . v` of both.
fn pref_front_table(e: &EnvResults, iv: &Intervals, linear_hv: f64) -> String {
    let mut s = String::new();
    for (m, f) in e.pref_fronts(iv) {
        let linear_runs = f.wv_linear.iter().filter(|x| x.is_some()).count();
        s += &format!(
            "\n{}: one preference-conditioned run per seed ({} steps each), evaluated at the {} weights of the linear front: \
             HV of its mean points {:.4e} (normalised {:.4}) against the linear front's {:.4e} ({} runs of their own); \
             per-seed HV IQM {:.4e}, 95% CI [{:.4e}, {:.4e}] over seeds {:?}.\n\n",
            m.label,
            m.steps,
            f.labels.len(),
            f.hypervolume,
            e.normalised_hv(&f.mean),
            linear_hv,
            linear_runs,
            f.hv_iqm,
            f.hv_ci95[0],
            f.hv_ci95[1],
            m.seeds
        );
        s += "| weight | w . v, one actor (mean of seeds) | w . v, its linear policy | (one - linear) / abs(linear) |\n|---|---|---|---|\n";
        for (j, l) in f.labels.iter().enumerate() {
            let (one, lin) = (f.wv_one_actor[j], f.wv_linear[j]);
            s += &format!(
                "| {l} | {} | {} | {} |\n",
                fmt_num(one),
                lin.map_or("-".into(), fmt_num),
                lin.map_or("-".into(), |x| format!("{:+.3}", (one - x) / x.abs().max(1e-300)))
            );
        }
    }
    s
}

/// The paper's methods, in its table's order, by their labels in the matrix's job file: PPO on
/// one objective, then PPO_CCS and PPO_MW (the current defaults).
fn paper_labels(env: Robot) -> &'static [(&'static str, &'static str)] {
    match env.name() {
        "humanoid" => &[
            ("ppo-mer", "PPO (MER)"),
            ("ppo-mel", "PPO (MEL, alive bonus)"),
            ("ppo-lvel", "PPO (LVel, velocity)"),
            ("ppo-ccs", "PPO_CCS"),
            ("ppo-mw", "PPO_MW"),
        ],
        "humanoid-standup" => &[
            ("ppo-standup", "PPO (Standup)"),
            ("ppo-qctrl", "PPO (QCtrl)"),
            ("ppo-ccs", "PPO_CCS"),
            ("ppo-mw", "PPO_MW"),
        ],
        _ => &[],
    }
}

/// The paper's Table I (Humanoid) or II (HumanoidStandup) in its shape: one row per objective,
/// one column per method of the paper present in the results (mean +- std over seeds), the best
/// of each row among these columns in bold; then each column's seeds, HV and the methods of the
/// whole matrix whose mean dominates it. Empty when none of the paper's methods is present.
fn paper_table(e: &EnvResults, iv: &Intervals) -> String {
    let cols: Vec<(&Method, &str)> = paper_labels(e.env)
        .iter()
        .filter_map(|(label, name)| e.methods.iter().find(|m| m.label == *label).map(|m| (m, *name)))
        .collect();
    if cols.is_empty() {
        return String::new();
    }
    let objs = e.env.objectives();
    let table = if e.env.name() == "humanoid" { "Table I" } else { "Table II" };
    let mut s = format!(
        "\n{table} in the paper's shape ({}): mean +- std over seeds, the best of each row among these columns in bold.\n\n| objective |",
        e.env.name()
    );
    for (_, name) in &cols {
        s += &format!(" {name} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(cols.len());
    s += "\n";
    for (k, o) in objs.iter().enumerate() {
        let best = cols.iter().map(|(m, _)| m.mean()[k]).fold(f64::NEG_INFINITY, f64::max);
        s += &format!("| {} |", o.label);
        for (m, _) in &cols {
            let (mean, sd) = (m.mean()[k], m.std()[k]);
            let c = format!("{} +- {}", fmt_num(mean), fmt_num(sd));
            s += &if mean == best { format!(" **{c}** |") } else { format!(" {c} |") };
        }
        s += "\n";
    }
    s += "| seeds |";
    for (m, _) in &cols {
        s += &format!(" {} |", m.seeds.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "));
    }
    s += "\n| HV |";
    for (m, _) in &cols {
        s += &format!(" {:.4e} |", hypervolume(&m.per_seed, &e.reference));
    }
    s += "\n| dominated by |";
    for (m, _) in &cols {
        let dom = e.dominated_by(m);
        s += &format!(" {} |", if dom.is_empty() { "-".to_string() } else { dom.join(", ") });
    }
    let of = |m: &Method| &iv.methods[e.methods.iter().position(|x| x.label == m.label).expect("a method of e")];
    for (k, o) in objs.iter().enumerate() {
        s += &format!("\n| {} IQM [95% CI] |", o.label);
        for (m, _) in &cols {
            let i = of(m);
            s += &format!(" {} |", fmt_ci(i.iqm[k], i.ci95[k]));
        }
    }
    s += "\n| per-seed HV IQM [95% CI] |";
    for (m, _) in &cols {
        let i = of(m);
        s += &format!(" {:.3e} [{:.3e}, {:.3e}] |", i.hv_iqm, i.hv_ci95[0], i.hv_ci95[1]);
    }
    s += "\n| dominated with 95% confidence |";
    for (m, _) in &cols {
        let i = of(m);
        s += &format!(" {} |", confident(m, i));
    }
    s + "\n"
}

fn fmt_ci(x: f64, ci: [f64; 2]) -> String {
    format!("{} [{}, {}]", fmt_num(x), fmt_num(ci[0]), fmt_num(ci[1]))
}

/// The "dominated with 95% confidence" cell: the labels, `-`, or why there is no test.
fn confident(m: &Method, i: &MethodIntervals) -> String {
    if m.per_seed.len() < MIN_SEEDS_FOR_CONFIDENCE {
        format!("(< {MIN_SEEDS_FOR_CONFIDENCE} seeds)")
    } else if i.dominated_with_confidence.is_empty() {
        "-".into()
    } else {
        i.dominated_with_confidence.join(", ")
    }
}

/// The interval tables: per method (with at least 2 seeds) each objective's IQM with its 95%
/// bootstrap interval, the per-seed HV's, and dominance with confidence; then the probabilities
/// of improvement of the paper's comparisons.
fn interval_tables(e: &EnvResults, iv: &Intervals) -> String {
    let objs = e.env.objectives();
    let mut s = format!(
        "\nInterval estimates ({}): interquartile mean over seeds with its 95% percentile-bootstrap interval ({} resamples of the seeds, seed {}); per-seed HV is the box of each seed's vector above the reference. Methods with one seed are left out; \"dominated with 95% confidence\" compares methods with at least {MIN_SEEDS_FOR_CONFIDENCE} seeds.\n\n| method | seeds | ",
        e.env.name(),
        iv.bootstrap.resamples,
        iv.bootstrap.seed
    );
    s += &objs.iter().map(|o| o.label).collect::<Vec<_>>().join(" | ");
    s += " | per-seed HV | dominated with 95% confidence |\n|---|---|";
    s += &"---|".repeat(objs.len() + 2);
    s += "\n";
    for (m, i) in e.methods.iter().zip(&iv.methods) {
        if m.per_seed.len() < 2 {
            continue;
        }
        let cells: Vec<String> = (0..objs.len()).map(|k| fmt_ci(i.iqm[k], i.ci95[k])).collect();
        s += &format!(
            "| {} | {} | {} | {:.3e} [{:.3e}, {:.3e}] | {} |\n",
            m.label,
            m.seeds.len(),
            cells.join(" | "),
            i.hv_iqm,
            i.hv_ci95[0],
            i.hv_ci95[1],
            confident(m, i)
        );
    }
    if !iv.improvements.is_empty() {
        s += &format!(
            "\nProbability of improvement ({}): P(a seed of A beats a seed of B), ties one half, with its 95% bootstrap interval; 0.5 is a coin toss.\n\n| A vs B | ",
            e.env.name()
        );
        s += &objs.iter().map(|o| o.label).collect::<Vec<_>>().join(" | ");
        s += " | per-seed HV |\n|---|";
        s += &"---|".repeat(objs.len() + 1);
        s += "\n";
        for imp in &iv.improvements {
            let cells: Vec<String> = imp
                .probability
                .iter()
                .zip(&imp.ci95)
                .map(|(p, c)| format!("{p:.2} [{:.2}, {:.2}]", c[0], c[1]))
                .collect();
            s += &format!("| {} vs {} | {} |\n", imp.a, imp.b, cells.join(" | "));
        }
    }
    s
}

/// The projections of docs/RESULTS.md: each pair's PNG with every method's seeds marked and the
/// linear front's means joined (sorted along the x objective).
pub fn figures(envs: &[EnvResults], out: &Path) -> Result<Vec<PathBuf>, crate::report::ReportError> {
    let ivs: Vec<Intervals> = envs.iter().map(|e| e.intervals(&Bootstrap::default())).collect();
    figures_with(envs, &ivs, out)
}

/// [`figures`] with each env's intervals already computed (`ivs[i]` of `envs[i]`).
pub fn figures_with(
    envs: &[EnvResults],
    ivs: &[Intervals],
    out: &Path,
) -> Result<Vec<PathBuf>, crate::report::ReportError> {
    std::fs::create_dir_all(out).map_err(|e| crate::report::ReportError::Input(format!("{}: {e}", out.display())))?;
    let mut written = Vec::new();
    for (e, iv) in envs.iter().zip(ivs) {
        let objs = e.env.objectives();
        let idx = |n: &str| objs.iter().position(|o| o.name == n).expect("objective of the env");
        // The interval figures: the paper's methods (and the bounded PPO_MW) in colour with
        // their IQMs and 95% intervals, the linear front's members, every other method grey.
        let paper: Vec<&str> = paper_labels(e.env)
            .iter()
            .map(|(l, _)| *l)
            .chain(["ppo-mw-bounded", "ppo-mw-pinned", "ppo-mw-3m"])
            .collect();
        let front_labels: Vec<&str> = e.front().iter().map(|m| m.label.as_str()).collect();
        let rows: Vec<crate::report::IntervalRow> = e
            .methods
            .iter()
            .zip(&iv.methods)
            .filter(|(m, _)| m.per_seed.len() >= 2)
            .map(|(m, i)| crate::report::IntervalRow {
                label: format!("{} ({} seeds)", m.label, m.seeds.len()),
                estimate: i.hv_iqm,
                low: i.hv_ci95[0],
                high: i.hv_ci95[1],
                prominent: paper.contains(&m.label.as_str()),
            })
            .collect();
        if !rows.is_empty() {
            let path = out.join(format!("hv_intervals_{}.png", e.env.name()));
            let title = format!("{}: per-seed hypervolume, IQM and 95% bootstrap interval", e.env.name());
            crate::report::interval_rows(&path, &title, "hypervolume of one seed's vector", &rows)?;
            written.push(path);
        }
        // The paper's pairs of objectives where the robot has them, else each pair after the first.
        let names: Vec<&str> = e.env.objectives().iter().map(|o| o.name).collect();
        let paper_pairs: &[(&str, &str)] = match e.env.name() {
            "humanoid-standup" => &[("standup", "qctrl"), ("standup", "qim")],
            "humanoid" => &[("mer", "qctrl"), ("mer", "qim"), ("mel", "lvel")],
            _ => &[],
        };
        let own: Vec<(&str, &str)> = names.iter().skip(1).map(|&b| (names[0], b)).collect();
        let pairs: &[(&str, &str)] = if paper_pairs.is_empty() { &own } else { paper_pairs };
        for &(a, b) in pairs {
            let (i, j) = (idx(a), idx(b));
            // Every `ppo-linear` cell in one group (the table names them), each other method
            // its own, so that the legend stays readable as the sweep grows.
            let linear: Vec<&Method> = e.methods.iter().filter(|m| m.algo == "ppo-linear").collect();
            let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
            if !linear.is_empty() {
                let pts = linear.iter().flat_map(|m| m.per_seed.iter().map(|p| (p[i], p[j]))).collect();
                groups.push((format!("ppo-linear ({} weight vectors)", linear.len()), pts));
            }
            groups.extend(
                e.methods
                    .iter()
                    .filter(|m| m.algo != "ppo-linear")
                    .map(|m| (m.label.clone(), m.per_seed.iter().map(|p| (p[i], p[j])).collect())),
            );
            let mut front: Vec<(f64, f64)> = e.front().iter().map(|m| m.mean()).map(|p| (p[i], p[j])).collect();
            front.sort_by(|p, q| p.0.partial_cmp(&q.0).unwrap_or(std::cmp::Ordering::Equal));
            let path = out.join(format!("front_{}_{a}_{b}.png", e.env.name()));
            let title = format!(
                "{}: {} vs {} (every seed; line: linear front means)",
                e.env.name(),
                objs[i].label,
                objs[j].label
            );
            crate::report::scatter(&path, &title, (objs[i].label, objs[j].label), &groups, &front)?;
            written.push(path);
            let points: Vec<crate::report::IntervalPoint> = e
                .methods
                .iter()
                .zip(&iv.methods)
                .map(|(m, iv)| {
                    let kind = if paper.contains(&m.label.as_str()) {
                        crate::report::PointKind::Method
                    } else if front_labels.contains(&m.label.as_str()) {
                        crate::report::PointKind::Front
                    } else {
                        crate::report::PointKind::Probe
                    };
                    crate::report::IntervalPoint {
                        label: format!("{} ({} seeds)", m.label, m.seeds.len()),
                        x: (iv.iqm[i], iv.ci95[i][0], iv.ci95[i][1]),
                        y: (iv.iqm[j], iv.ci95[j][0], iv.ci95[j][1]),
                        kind,
                    }
                })
                .collect();
            let path = out.join(format!("intervals_{}_{a}_{b}.png", e.env.name()));
            let title =
                format!("{}: {} vs {}, IQM over seeds with 95% intervals", e.env.name(), objs[i].label, objs[j].label);
            crate::report::interval_scatter(&path, &title, (objs[i].label, objs[j].label), &points)?;
            written.push(path);
            // The one-actor fronts (ppo-pref: one run per seed at the linear front's weights,
            // mean over seeds per weight) beside the separately trained linear policies.
            let prefs = e.pref_fronts(iv);
            if !prefs.is_empty() {
                let mut groups: Vec<(String, Vec<(f64, f64)>)> = vec![(
                    format!("ppo-linear: {} runs, one per weight", linear.len()),
                    linear.iter().map(|m| m.mean()).map(|p| (p[i], p[j])).collect(),
                )];
                for (m, f) in &prefs {
                    groups.push((
                        format!(
                            "{}: one actor at each weight ({}M steps, mean of {} seeds)",
                            m.label,
                            m.steps as f64 / 1e6,
                            m.seeds.len()
                        ),
                        f.mean.iter().map(|p| (p[i], p[j])).collect(),
                    ));
                }
                let path = out.join(format!("pref_front_{}_{a}_{b}.png", e.env.name()));
                let title = format!(
                    "{}: {} vs {}, one actor for all weights vs one run each",
                    e.env.name(),
                    objs[i].label,
                    objs[j].label
                );
                crate::report::scatter(&path, &title, (objs[i].label, objs[j].label), &groups, &front)?;
                written.push(path);
            }
        }
    }
    Ok(written)
}

/// Why [`write`] failed: unreadable or inconsistent run data (exit 2) or a file it could not
/// write (exit 1).
#[derive(Debug)]
pub enum WriteError {
    Input(String),
    Output(String),
}

/// `mow-train summary`: reads the run data under `results` and writes summary.json to `out`,
/// the markdown tables to `markdown` and the projections' PNGs into `figures` (when given).
/// Returns the files written, in that order.
pub fn write(
    results: &Path,
    out: &Path,
    markdown: Option<&Path>,
    figures: Option<&Path>,
) -> Result<Vec<PathBuf>, WriteError> {
    let envs = load(results).map_err(|e| WriteError::Input(e.to_string()))?;
    // The bootstrap is most of summary's time: once per env, for the JSON, tables and figures.
    let ivs: Vec<Intervals> = envs.iter().map(|e| e.intervals(&Bootstrap::default())).collect();
    let text = serde_json::to_string_pretty(&summary_json(&envs, &ivs)).expect("finite numbers");
    for path in std::iter::once(out).chain(markdown) {
        crate::run::refuse_run_file(path).map_err(|e| WriteError::Input(e.to_string()))?;
    }
    let put = |path: &Path, body: String| {
        crate::run::write_atomically(path, body.as_bytes()).map_err(|e| WriteError::Output(e.to_string()))
    };
    put(out, format!("{text}\n"))?;
    let mut written = vec![out.to_path_buf()];
    if let Some(md) = markdown {
        let body: String = envs.iter().zip(&ivs).map(|(e, iv)| markdown_with(e, iv)).collect::<Vec<_>>().join("\n");
        put(md, format!("<!-- generated by `mow-train summary --markdown`; do not edit -->\n\n{body}"))?;
        written.push(md.to_path_buf());
    }
    if let Some(dir) = figures {
        written.extend(figures_with(&envs, &ivs, dir).map_err(|e| WriteError::Output(e.to_string()))?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_known_orders() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), Some(1.0));
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(spearman(&[1.0, 1.0, 1.0], &[3.0, 2.0, 1.0]), None);
    }

    fn method(label: &str, algo: &str, per_seed: Vec<Vec<f64>>, w: Option<Vec<Vec<f64>>>) -> Method {
        Method {
            label: label.into(),
            algo: algo.into(),
            objective: None,
            weights: None,
            steps: 1,
            seeds: (1..=per_seed.len() as u64).collect(),
            final_w: per_seed.iter().map(|_| w.clone()).collect(),
            fronts: per_seed.iter().map(|_| None).collect(),
            per_seed,
        }
    }

    #[test]
    fn a_pref_run_evaluated_at_the_linear_weights_is_a_front_beside_the_linear_one() {
        // Standup's three objectives, reference (0, -1, -1). Two linear policies at weights
        // a = (1, 0, 0) and b = (0.5, 0.5, 0); one ppo-pref method with two seeds, each seed's
        // run evaluated at a and at b.
        let lin = |l: &str, p: [f64; 3]| method(l, "ppo-linear", vec![p.to_vec()], None);
        let mut pref = method("ppo-pref", "ppo-pref", vec![vec![1.0, -0.5, -0.5], vec![1.0, -0.5, -0.5]], None);
        let front = |pa: [f64; 3], pb: [f64; 3]| PrefFront {
            labels: vec!["a".into(), "b".into()],
            preferences: vec![vec![1.0, 0.0, 0.0], vec![0.5, 0.5, 0.0]],
            points: vec![pa.to_vec(), pb.to_vec()],
        };
        pref.fronts =
            vec![Some(front([2.0, -0.6, -0.5], [1.0, -0.2, -0.5])), Some(front([4.0, -0.6, -0.5], [1.0, -0.4, -0.5]))];
        let e = EnvResults {
            env: Robot::shipped("humanoid-standup").unwrap(),
            reference: vec![0.0, -1.0, -1.0],
            pref_other_budget: Vec::new(),
            methods: vec![lin("a", [4.0, -0.8, -0.5]), lin("b", [2.0, -0.2, -0.5]), pref],
        };
        let j = e.to_json();
        let f = &j["methods"]["ppo-pref"]["pref_front"];
        // Mean points: a (3, -0.6, -0.5), b (1, -0.3, -0.5). Above the reference they are the
        // boxes 3 x 0.4 x 0.5 and 1 x 0.7 x 0.5, overlapping in 1 x 0.4 x 0.5: HV 0.6 + 0.35 - 0.2.
        let close = |v: &serde_json::Value, x: f64| (v.as_f64().unwrap() - x).abs() < 1e-12;
        assert!(close(&f["hypervolume"], 0.75), "{f}");
        assert!(close(&f["mean"][0][0], 3.0) && close(&f["mean"][1][1], -0.3), "{f}");
        // Per seed: seed 1 (2x0.4x0.5 + 1x0.8x0.5 - 1x0.4x0.5 = 0.6), seed 2 (4x0.4x0.5 +
        // 1x0.6x0.5 - 1x0.4x0.5 = 0.9).
        assert!(close(&f["per_seed_hv"][0], 0.6) && close(&f["per_seed_hv"][1], 0.9), "{f}");
        // w . v: at a, 3 (one actor) against 4 (its linear policy); at b, 0.5 - 0.15 = 0.35
        // against 1 - 0.1 = 0.9.
        let wv = &f["scalarised"];
        assert_eq!(wv[0]["label"], "a");
        assert!(
            close(&wv[0]["one_actor"], 3.0) && close(&wv[0]["linear"], 4.0) && close(&wv[0]["ratio"], 0.75),
            "{wv}"
        );
        assert!(close(&wv[1]["one_actor"], 0.35) && close(&wv[1]["linear"], 0.9), "{wv}");
        let md = markdown(&e);
        assert!(md.contains("ppo-pref: one preference-conditioned run per seed"), "{md}");
        assert!(md.contains("| a | 3.000 | 4.000 | -0.250 |"), "{md}");
        assert!(close(&wv[1]["relative_gap"], (0.35 - 0.9) / 0.9), "{wv}");
        // A seed without a front, or fronts at other weights, give no front.
        let mut partial = e.clone();
        partial.methods[2].fronts[1] = None;
        assert!(partial.to_json()["methods"]["ppo-pref"].get("pref_front").is_none());
        // The linear methods have none.
        assert!(j["methods"]["a"].get("pref_front").is_none());
        // The same method trained on another budget: out of the methods, the front and the
        // dominance, but its front is the same beside the linear one, in the JSON and the table.
        let mut other = e.clone();
        let mut longer = other.methods.pop().unwrap();
        longer.steps = 3;
        other.pref_other_budget = vec![longer];
        let jo = other.to_json();
        assert!(jo["methods"].get("ppo-pref").is_none() && jo["hypervolume"].get("ppo-pref").is_none());
        let fo = &jo["pref_fronts_other_budget"]["ppo-pref"];
        assert_eq!((&fo["steps"], &fo["seeds"]), (&serde_json::json!(3), &serde_json::json!([1, 2])));
        assert_eq!(fo["pref_front"], *f);
        let md = markdown(&other);
        assert!(md.contains("ppo-pref: one preference-conditioned run per seed (3 steps each)"), "{md}");
        assert!(md.contains("| a | 3.000 | 4.000 | -0.250 |"), "{md}");
        assert!(e.to_json()["pref_fronts_other_budget"].as_object().unwrap().is_empty());
    }

    #[test]
    fn the_w_table_sets_each_pairs_mass_beside_the_fronts_rank_correlation() {
        // Three linear policies on Standup's three objectives. Along them more Standup costs
        // more QCtrl (rank correlation -1), costs less QIm (+1), and QCtrl and QIm trade (-1).
        let lin = |l: &str, p: [f64; 3]| method(l, "ppo-linear", vec![p.to_vec()], None);
        // W couples Standup-QCtrl most (0.5), QCtrl-QIm less (0.2), Standup-QIm not at all.
        let w = vec![vec![0.7, 0.3, 0.0], vec![0.2, 0.7, 0.1], vec![0.0, 0.1, 0.9]];
        let e = EnvResults {
            env: Robot::shipped("humanoid-standup").unwrap(),
            reference: vec![0.0, -1.0, -1.0],
            pref_other_budget: Vec::new(),
            methods: vec![
                lin("a", [1.0, -0.1, -0.3]),
                lin("b", [2.0, -0.2, -0.2]),
                lin("c", [3.0, -0.3, -0.1]),
                method("ppo-mw", "ppo-mw", vec![vec![2.0, -0.2, -0.2]], Some(w)),
            ],
        };
        let md = markdown(&e);
        assert!(md.contains("| Standup-QCtrl | -1.00 | 0.50 |"), "{md}");
        assert!(md.contains("| Standup-QIm | +1.00 | 0.00 |"), "{md}");
        assert!(md.contains("| QCtrl-QIm | -1.00 | 0.20 |"), "{md}");
        // Masses (0.5, 0.0, 0.2) against correlations (-1, +1, -1): ranks (2, 0, 1) and
        // (0.5, 2, 0.5), so Spearman = -0.866.
        assert!(md.contains("ppo-mw: rank correlation, over the 3 pairs, of the mean W_ij + W_ji with the front's rank correlation: -0.87."), "{md}");
    }

    #[test]
    fn summary_json_carries_the_interval_estimates_under_their_keys() {
        // Standup's three objectives, reference (0, -1, -1). PPO_CCS beats PPO_MW by 10 on
        // Standup in every one of 5 seeds and equals it on the costs: it dominates it with 95%
        // confidence, and every one of its seeds beats every one of PPO_MW's on Standup.
        let mw: Vec<Vec<f64>> = (0..5).map(|s| vec![10.0 + s as f64, -0.5, -0.5]).collect();
        let ccs: Vec<Vec<f64>> = mw.iter().map(|p| vec![p[0] + 10.0, p[1], p[2]]).collect();
        let e = EnvResults {
            env: Robot::shipped("humanoid-standup").unwrap(),
            reference: vec![0.0, -1.0, -1.0],
            pref_other_budget: Vec::new(),
            methods: vec![
                method("ppo-mw", "ppo-mw", mw.clone(), None),
                method("ppo-ccs", "ppo-ccs", ccs, None),
                method("ppo-standup", "ppo", vec![vec![30.0, -0.9, -0.9]], None),
            ],
        };
        let j = e.to_json();
        let m = &j["methods"]["ppo-mw"];
        // IQM of 10..14: the middle three, 12; per-seed HV: s * 0.5 * 0.5.
        assert_eq!(m["iqm"][0], 12.0);
        let ci = m["ci95"]["standup"].as_array().unwrap();
        assert!(ci[0].as_f64().unwrap() >= 10.0 && ci[1].as_f64().unwrap() <= 14.0, "{ci:?}");
        assert_eq!(m["per_seed_hv"], serde_json::json!([2.5, 2.75, 3.0, 3.25, 3.5]));
        assert_eq!(m["hv_iqm"], 3.0);
        assert_eq!(m["dominated_with_confidence"], serde_json::json!(["ppo-ccs"]));
        // PPO_CCS is dominated by nobody; one seed of PPO is too few to be tested.
        assert_eq!(j["methods"]["ppo-ccs"]["dominated_with_confidence"], serde_json::json!([]));
        assert_eq!(j["methods"]["ppo-standup"]["dominated_with_confidence"], serde_json::json!([]));
        let poi = &j["probability_of_improvement"];
        assert_eq!(poi["ppo-mw vs ppo-ccs"]["standup"], 0.0);
        assert_eq!(poi["ppo-mw vs ppo-ccs"]["qctrl"], 0.5, "ties count one half");
        // HV: PPO_MW's boxes (2.5..3.5) against PPO's 30 * 0.1 * 0.1 = 0.3: all above.
        assert_eq!(poi["ppo-mw vs ppo-standup"]["hv"], 1.0);
        assert_eq!(poi["ppo-ccs vs ppo-standup"]["standup"], 0.0);
        assert!(poi.get("ppo-ccs vs ppo-mw").is_none(), "only the paper's comparisons");
        assert_eq!(j["bootstrap"], serde_json::json!({"resamples": 5000, "seed": 0}));
        // Seeded: a second summary gives the same numbers.
        assert_eq!(e.to_json(), j);
        let md = markdown(&e);
        assert!(md.contains("| ppo-mw vs ppo-ccs | 0.00 [0.00, 0.00] | 0.50 [0.50, 0.50] |"), "{md}");
        assert!(md.contains("| dominated with 95% confidence | (< 3 seeds) | - | ppo-ccs |"), "{md}");
    }

    #[test]
    fn the_papers_table_has_one_row_per_objective_and_marks_each_rows_best() {
        let e = EnvResults {
            env: Robot::shipped("humanoid-standup").unwrap(),
            reference: vec![0.0, -1.0, -1.0],
            pref_other_budget: Vec::new(),
            methods: vec![
                method("linear-x", "ppo-linear", vec![vec![9.0, -0.1, -0.1]], None),
                method("ppo-mw", "ppo-mw", vec![vec![2.0, -0.2, -0.4], vec![4.0, -0.4, -0.2]], None),
                method("ppo-standup", "ppo", vec![vec![5.0, -0.5, -0.5]], None),
            ],
        };
        let md = markdown(&e);
        // Columns in the paper's order, only the methods present; the linear cell is no column.
        assert!(md.contains("| objective | PPO (Standup) | PPO_MW |\n|---|---|---|\n"), "{md}");
        // PPO_MW's mean (3, -0.3, -0.3), sample std (1.41, 0.141, 0.141): best on both costs.
        assert!(md.contains("| Standup | **5.000 +- 0.000** | 3.000 +- 1.414 |"), "{md}");
        assert!(md.contains("| QCtrl | -0.500 +- 0.000 | **-0.300 +- 0.141** |"), "{md}");
        assert!(md.contains("| seeds | 1 | 1, 2 |"), "{md}");
        // HV of PPO_MW's two seeds: 2*0.8*0.6 + 4*0.6*0.8 - 2*0.6*0.6 = 0.96 + 1.92 - 0.72;
        // PPO's 5*0.5*0.5.
        assert!(md.contains("| HV | 1.2500e0 | 2.1600e0 |"), "{md}");
        // Dominance is over the whole matrix: the linear cell dominates both.
        assert!(md.contains("| dominated by | linear-x | linear-x |"), "{md}");
        // No paper method present: no table.
        let none = EnvResults { methods: vec![e.methods[0].clone()], ..e };
        assert!(!markdown(&none).contains("in the paper's shape"));
    }
}
