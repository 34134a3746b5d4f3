//! The benchmark beside MORL-Baselines (docs/BENCHMARK.md): every method's front on
//! MO-Gymnasium's suite, per seed, by the field's yardsticks. `mow-train summary --results
//! docs/results/benchmark` runs it (the folder holds `benchmark.json`).
//!
//! Input: a folder with `benchmark.json` (below), `weights.json` (MORL-Baselines' equally spaced
//! weights per objective count: `{"2": {"front", "eum"}, "3": ...}`) and mow's matrix cells
//! `ENV/LABEL/{config,eval,metrics,run}_seedS.*` as `scripts/matrix_run.sh` writes them.
//!
//! `benchmark.json`: `{"envs": {ENV: {"peer_env", "reference", "methods": {NAME: METHOD}}}}`
//! where METHOD is one of
//! - `{"kind": "ols"}`: per seed, the cells `ENV/ols-sS-K/` (scripts/ols_front.sh), one point each;
//! - `{"kind": "pref", "label"}`: per seed, `ENV/LABEL/front_seedS.json` (`eval --preferences`);
//! - `{"kind": "single", "label"}`: per seed, the cell's one evaluated point;
//! - `{"kind": "peer", "dir"}`: per seed, `DIR/seedS/{front,front_discounted,cell}.json`
//!   (bench/morl-baselines/peer.py), `DIR` relative to the folder.
//!
//! Contract, per method and seed (a front is the points that method hands out for that seed):
//! - `hv`: the hypervolume of the discounted points (gamma 0.99) above `reference` (MORL-Baselines'
//!   convention and reference point);
//! - `eum`: the expected utility of the discounted points over the `eum` weights;
//! - `cardinality`: how many of the discounted points no other of them dominates;
//! - `sparsity`: PGMORL's (Xu et al. 2020), on those undominated points: per objective, the sum of
//!   squared gaps between neighbours in sorted order, summed over objectives, over (n - 1); 0 for
//!   one point;
//! - `hv_normalised`: the hypervolume of the undiscounted points mapped to [0, 1] per objective
//!   between the lowest and highest value any method's point has on that env (so 1 is the box of
//!   every method's best values; it moves when a new cell lands);
//! - `steps`: the environment steps of training (mow: the runs' last `global_step`, summed over
//!   a linear front's runs; the peer: the steps its robot counted in training), `wall_s` and
//!   `cpu_s` (mow: run_seedS.json's dates and `cpu_s`; the peer: cell.json's `train_*`).
//!
//! Per method: each metric's IQM and 95% bootstrap interval over seeds (`report::interval`).
//! A method whose seeds are not all present is reported with the seeds it has.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::report::interval::{Bootstrap, iqm};
use crate::report::pareto::{eum, hypervolume, undominated};

#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct BenchmarkError {
    pub path: PathBuf,
    pub message: String,
}

fn bad(path: &Path, message: impl Into<String>) -> BenchmarkError {
    BenchmarkError { path: path.to_path_buf(), message: message.into() }
}

fn read_json(path: &Path) -> Result<serde_json::Value, BenchmarkError> {
    let text = crate::text::read_text(path, crate::text::MAX_BLOB_BYTES)
        .map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    serde_json::from_str(&text).map_err(|e| bad(path, format!("not JSON: {e}")))
}

#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    envs: BTreeMap<String, EnvSpec>,
}

#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvSpec {
    peer_env: String,
    reference: Vec<f64>,
    methods: BTreeMap<String, MethodSpec>,
}

#[derive(Debug, Clone, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum MethodSpec {
    Ols,
    Pref { label: String },
    Single { label: String },
    Peer { dir: String },
}

/// One seed's front of one method.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedFront {
    pub seed: u64,
    pub discounted: Vec<Vec<f64>>,
    pub undiscounted: Vec<Vec<f64>>,
    pub steps: u64,
    pub wall_s: f64,
    pub cpu_s: Option<f64>,
}

/// PGMORL's sparsity of a set of points (module doc); 0 for fewer than two.
pub fn sparsity(points: &[Vec<f64>]) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let k = points[0].len();
    let mut total = 0.0;
    for j in 0..k {
        let mut xs: Vec<f64> = points.iter().map(|p| p[j]).collect();
        xs.sort_by(f64::total_cmp);
        total += xs.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>();
    }
    total / (points.len() - 1) as f64
}

/// The objective keys of `env` in its order.
fn keys_of(env: &str, path: &Path) -> Result<Vec<String>, BenchmarkError> {
    let robot = crate::env::Robot::resolve(env, &[]).map_err(|e| bad(path, format!("robot '{env}': {e}")))?;
    Ok(robot.objectives().iter().map(|o| o.name.to_string()).collect())
}

/// An eval JSON's (or one `eval --preferences` entry's) mean vectors: (discounted, plain).
fn eval_point(v: &serde_json::Value, keys: &[String], path: &Path) -> Result<(Vec<f64>, Vec<f64>), BenchmarkError> {
    let get = |obj: &serde_json::Value, what: &str| -> Result<Vec<f64>, BenchmarkError> {
        keys.iter()
            .map(|k| {
                obj.get(k)
                    .and_then(|o| o["mean"].as_f64())
                    .ok_or_else(|| bad(path, format!("no {what} mean of objective '{k}'")))
            })
            .collect()
    };
    let plain = get(&v["objectives"], "objectives")?;
    let disc = get(&v["discounted"]["objectives"], "discounted")?;
    Ok((disc, plain))
}

/// A mow cell's training cost: (last global_step, wall seconds, cpu seconds).
fn cell_cost(dir: &Path, seed: u64) -> Result<(u64, f64, Option<f64>), BenchmarkError> {
    let metrics = dir.join(format!("metrics_seed{seed}.jsonl"));
    let text = crate::text::read_text(&metrics, crate::text::MAX_STATE_BYTES)
        .map_err(|e| bad(&metrics, format!("cannot read it: {e}")))?;
    let last = text.lines().rev().find(|l| !l.trim().is_empty()).ok_or_else(|| bad(&metrics, "empty"))?;
    let last: serde_json::Value =
        serde_json::from_str(last).map_err(|e| bad(&metrics, format!("not JSON lines: {e}")))?;
    let steps = last["global_step"].as_u64().ok_or_else(|| bad(&metrics, "no global_step"))?;
    let run_path = dir.join(format!("run_seed{seed}.json"));
    let run = read_json(&run_path)?;
    let date = |k: &str| -> Result<i64, BenchmarkError> {
        let s = run[k].as_str().ok_or_else(|| bad(&run_path, format!("no {k}")))?;
        parse_utc(s).ok_or_else(|| bad(&run_path, format!("{k} is not YYYY-MM-DDTHH:MM:SSZ")))
    };
    let wall = (date("end")? - date("start")?) as f64;
    let cpu = if run["cpu_s_partial"].as_bool() == Some(false) { run["cpu_s"].as_f64() } else { None };
    Ok((steps, wall, cpu))
}

/// Seconds since 1970 of `YYYY-MM-DDTHH:MM:SSZ`.
fn parse_utc(s: &str) -> Option<i64> {
    let b = s.as_bytes();
    if b.len() != 20 || b[4] != b'-' || b[7] != b'-' || b[10] != b'T' || b[13] != b':' || b[16] != b':' || b[19] != b'Z'
    {
        return None;
    }
    let n = |r: std::ops::Range<usize>| s.get(r)?.parse::<i64>().ok();
    let (y, m, d, hh, mm, ss) = (n(0..4)?, n(5..7)?, n(8..10)?, n(11..13)?, n(14..16)?, n(17..19)?);
    // Days from civil (Howard Hinnant's algorithm).
    let y2 = if m <= 2 { y - 1 } else { y };
    let era = y2.div_euclid(400);
    let yoe = y2 - era * 400;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    Some((era * 146_097 + doe - 719_468) * 86_400 + hh * 3600 + mm * 60 + ss)
}

fn seeds_in(dir: &Path, prefix: &str, suffix: &str) -> Vec<u64> {
    let mut seeds: Vec<u64> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            name.strip_prefix(prefix)?.strip_suffix(suffix)?.parse().ok()
        })
        .collect();
    seeds.sort_unstable();
    seeds
}

fn load_method(root: &Path, env: &str, spec: &MethodSpec, keys: &[String]) -> Result<Vec<SeedFront>, BenchmarkError> {
    let env_dir = root.join(env);
    let mut out = Vec::new();
    match spec {
        MethodSpec::Single { label } => {
            let dir = env_dir.join(label);
            for seed in seeds_in(&dir, "eval_seed", ".json") {
                let path = dir.join(format!("eval_seed{seed}.json"));
                let (d, p) = eval_point(&read_json(&path)?, keys, &path)?;
                let (steps, wall_s, cpu_s) = cell_cost(&dir, seed)?;
                out.push(SeedFront { seed, discounted: vec![d], undiscounted: vec![p], steps, wall_s, cpu_s });
            }
        }
        MethodSpec::Pref { label } => {
            let dir = env_dir.join(label);
            for seed in seeds_in(&dir, "front_seed", ".json") {
                let path = dir.join(format!("front_seed{seed}.json"));
                let v = read_json(&path)?;
                let entries = v["front"].as_array().ok_or_else(|| bad(&path, "no \"front\" list"))?;
                let (mut disc, mut plain) = (Vec::new(), Vec::new());
                for e in entries {
                    let (d, p) = eval_point(e, keys, &path)?;
                    disc.push(d);
                    plain.push(p);
                }
                let (steps, wall_s, cpu_s) = cell_cost(&dir, seed)?;
                out.push(SeedFront { seed, discounted: disc, undiscounted: plain, steps, wall_s, cpu_s });
            }
        }
        MethodSpec::Ols => {
            let mut by_seed: BTreeMap<u64, Vec<PathBuf>> = BTreeMap::new();
            for e in std::fs::read_dir(&env_dir).into_iter().flatten().flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                let Some(rest) = name.strip_prefix("ols-s") else { continue };
                let Some((s, _k)) = rest.split_once('-') else { continue };
                let Ok(seed) = s.parse::<u64>() else { continue };
                if e.path().join(format!("eval_seed{seed}.json")).is_file() {
                    by_seed.entry(seed).or_default().push(e.path());
                }
            }
            for (seed, mut dirs) in by_seed {
                dirs.sort();
                let mut f = SeedFront {
                    seed,
                    discounted: vec![],
                    undiscounted: vec![],
                    steps: 0,
                    wall_s: 0.0,
                    cpu_s: Some(0.0),
                };
                for dir in dirs {
                    let path = dir.join(format!("eval_seed{seed}.json"));
                    let (d, p) = eval_point(&read_json(&path)?, keys, &path)?;
                    f.discounted.push(d);
                    f.undiscounted.push(p);
                    let (steps, wall, cpu) = cell_cost(&dir, seed)?;
                    f.steps += steps;
                    f.wall_s += wall;
                    f.cpu_s = f.cpu_s.zip(cpu).map(|(a, b)| a + b);
                }
                out.push(f);
            }
        }
        MethodSpec::Peer { dir } => {
            let dir = root.join(dir);
            let mut seeds: Vec<u64> = std::fs::read_dir(&dir)
                .into_iter()
                .flatten()
                .flatten()
                .filter_map(|e| e.file_name().to_string_lossy().strip_prefix("seed")?.parse().ok())
                .filter(|s| dir.join(format!("seed{s}/cell.json")).is_file())
                .collect();
            seeds.sort_unstable();
            for seed in seeds {
                let cell_dir = dir.join(format!("seed{seed}"));
                let points = |name: &str| -> Result<Vec<Vec<f64>>, BenchmarkError> {
                    let path = cell_dir.join(name);
                    let inp = crate::report::pareto::ParetoInput::parse(
                        &crate::text::read_text(&path, crate::text::MAX_BLOB_BYTES)
                            .map_err(|e| bad(&path, format!("cannot read it: {e}")))?,
                    )
                    .map_err(|e| bad(&path, e.to_string()))?;
                    if inp.reference.len() != keys.len() {
                        return Err(bad(
                            &path,
                            format!("{} objectives, the robot has {}", inp.reference.len(), keys.len()),
                        ));
                    }
                    Ok(inp.points)
                };
                let cell_path = cell_dir.join("cell.json");
                let cell = read_json(&cell_path)?;
                let num = |k: &str| cell[k].as_f64().ok_or_else(|| bad(&cell_path, format!("no {k}")));
                out.push(SeedFront {
                    seed,
                    discounted: points("front_discounted.json")?,
                    undiscounted: points("front.json")?,
                    steps: cell["env_steps"]["train"].as_u64().ok_or_else(|| bad(&cell_path, "no env_steps.train"))?,
                    wall_s: num("train_wall_s")?,
                    cpu_s: Some(num("train_cpu_s")?),
                });
            }
        }
    }
    Ok(out)
}

/// One metric over seeds: the values, their IQM and its 95% interval.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OverSeeds {
    pub per_seed: Vec<f64>,
    pub iqm: f64,
    pub ci95: [f64; 2],
}

fn over_seeds(name: &str, xs: Vec<f64>, boot: &Bootstrap) -> OverSeeds {
    let ci95 = if xs.is_empty() { [f64::NAN; 2] } else { boot.ci95(name, &xs, iqm) };
    OverSeeds { iqm: if xs.is_empty() { f64::NAN } else { iqm(&xs) }, ci95, per_seed: xs }
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct MethodResult {
    pub seeds: Vec<u64>,
    pub hv: OverSeeds,
    pub hv_normalised: OverSeeds,
    pub eum: OverSeeds,
    pub cardinality: OverSeeds,
    pub sparsity: OverSeeds,
    pub steps: OverSeeds,
    pub wall_s: OverSeeds,
    pub cpu_s: Option<OverSeeds>,
    /// Per seed, the discounted points (the front it hands out).
    pub fronts: Vec<Vec<Vec<f64>>>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct EnvResult {
    pub peer_env: String,
    pub objectives: Vec<String>,
    pub reference: Vec<f64>,
    /// Per objective, the [lowest, highest] undiscounted value of any method's point.
    pub normalisation: Vec<[f64; 2]>,
    pub methods: BTreeMap<String, MethodResult>,
}

/// Every env's results (module doc).
pub fn evaluate(root: &Path) -> Result<BTreeMap<String, EnvResult>, BenchmarkError> {
    let spec_path = root.join("benchmark.json");
    let spec: Spec = serde_json::from_value(read_json(&spec_path)?).map_err(|e| bad(&spec_path, e.to_string()))?;
    let weights_path = root.join("weights.json");
    let weights = read_json(&weights_path)?;
    let boot = Bootstrap::default();
    let mut out = BTreeMap::new();
    for (env, es) in &spec.envs {
        let keys = keys_of(env, &spec_path)?;
        if es.reference.len() != keys.len() {
            return Err(bad(
                &spec_path,
                format!("{env}: reference has {} values, the robot {} objectives", es.reference.len(), keys.len()),
            ));
        }
        let eum_w: Vec<Vec<f64>> = serde_json::from_value(weights[keys.len().to_string()]["eum"].clone())
            .map_err(|_| bad(&weights_path, format!("no \"eum\" weights for {} objectives", keys.len())))?;
        let mut loaded = BTreeMap::new();
        for (name, m) in &es.methods {
            loaded.insert(name.clone(), load_method(root, env, m, &keys)?);
        }
        let mut lo = vec![f64::INFINITY; keys.len()];
        let mut hi = vec![f64::NEG_INFINITY; keys.len()];
        for p in loaded.values().flatten().flat_map(|f| &f.undiscounted) {
            for j in 0..keys.len() {
                lo[j] = lo[j].min(p[j]);
                hi[j] = hi[j].max(p[j]);
            }
        }
        let mut methods = BTreeMap::new();
        for (name, fronts) in loaded {
            let tag = |m: &str| format!("{env}/{name}/{m}");
            let metric =
                |m: &str, f: &dyn Fn(&SeedFront) -> f64| over_seeds(&tag(m), fronts.iter().map(f).collect(), &boot);
            let und = |f: &SeedFront| -> Vec<Vec<f64>> {
                undominated(&f.discounted).into_iter().map(|i| f.discounted[i].clone()).collect()
            };
            let normalised = |f: &SeedFront| -> f64 {
                let pts: Vec<Vec<f64>> = f
                    .undiscounted
                    .iter()
                    .map(|p| {
                        (0..p.len())
                            .map(|j| if hi[j] > lo[j] { (p[j] - lo[j]) / (hi[j] - lo[j]) } else { 1.0 })
                            .collect()
                    })
                    .collect();
                hypervolume(&pts, &vec![0.0; keys.len()])
            };
            let cpu = if fronts.iter().all(|f| f.cpu_s.is_some()) && !fronts.is_empty() {
                Some(metric("cpu_s", &|f| f.cpu_s.unwrap_or(f64::NAN)))
            } else {
                None
            };
            let result = MethodResult {
                seeds: fronts.iter().map(|f| f.seed).collect(),
                hv: metric("hv", &|f| hypervolume(&f.discounted, &es.reference)),
                hv_normalised: metric("hv_normalised", &normalised),
                eum: metric("eum", &|f| eum(&f.discounted, &eum_w)),
                cardinality: metric("cardinality", &|f| und(f).len() as f64),
                sparsity: metric("sparsity", &|f| sparsity(&und(f))),
                steps: metric("steps", &|f| f.steps as f64),
                wall_s: metric("wall_s", &|f| f.wall_s),
                cpu_s: cpu,
                fronts: fronts.iter().map(|f| f.discounted.clone()).collect(),
            };
            methods.insert(name, result);
        }
        let normalisation = lo.iter().zip(&hi).map(|(&a, &b)| [a, b]).collect();
        out.insert(
            env.clone(),
            EnvResult {
                peer_env: es.peer_env.clone(),
                objectives: keys,
                reference: es.reference.clone(),
                normalisation,
                methods,
            },
        );
    }
    Ok(out)
}

fn cell(o: &OverSeeds, digits: usize) -> String {
    if o.per_seed.is_empty() {
        return "-".into();
    }
    if o.per_seed.len() == 1 {
        return format!("{:.*}", digits, o.iqm);
    }
    format!("{:.*} [{:.*}, {:.*}]", digits, o.iqm, digits, o.ci95[0], digits, o.ci95[1])
}

/// The markdown tables, one per env.
pub fn markdown(results: &BTreeMap<String, EnvResult>) -> String {
    let mut s = String::new();
    for (env, r) in results {
        s += &format!(
            "### {env} ({}), hypervolume above ({})\n\n",
            r.peer_env,
            r.reference.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ")
        );
        if let Ok(robot) = crate::env::Robot::resolve(env, &[]) {
            s += &format!("{}\n\n", crate::report::objective_legend(robot));
        }
        s += "| method | seeds | HV (discounted) | normalised HV | EUM | non-dominated | sparsity | env steps | wall s | CPU s |\n";
        s += "|---|---|---|---|---|---|---|---|---|---|\n";
        let mut rows: Vec<(&String, &MethodResult)> = r.methods.iter().collect();
        // Best HV first; methods with no seed yet last.
        let key = |m: &MethodResult| if m.hv.iqm.is_nan() { f64::NEG_INFINITY } else { m.hv.iqm };
        rows.sort_by(|a, b| key(b.1).total_cmp(&key(a.1)));
        for (name, m) in rows {
            s += &format!(
                "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                m.seeds.len(),
                cell(&m.hv, 0),
                cell(&m.hv_normalised, 3),
                cell(&m.eum, 1),
                cell(&m.cardinality, 1),
                cell(&m.sparsity, 1),
                cell(&m.steps, 0),
                cell(&m.wall_s, 0),
                m.cpu_s.as_ref().map_or("-".into(), |c| cell(c, 0)),
            );
        }
        s += "\nIQM over seeds [95% bootstrap interval]; HV and EUM of the discounted (gamma 0.99) vector returns, as MORL-Baselines computes them; \
              normalised HV of the undiscounted returns, each objective mapped to [0, 1] between the lowest and highest value any method reached.\n\n";
    }
    s
}

/// A method's name as a file name: lower case, runs of anything but letters and digits as `-`.
fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    s.trim_matches('-').to_string()
}

/// Writes `summary.json` (`out`), the markdown (`md`) and, beside `out`, every front as a
/// `pareto` input: `fronts/ENV/METHOD_seedS.json` (`{"points"` (discounted), `"reference"`,
/// `"utility_weights"}`), so that any hypervolume library can recompute the table.
pub fn write(root: &Path, out: &Path, md: Option<&Path>) -> Result<Vec<PathBuf>, BenchmarkError> {
    let results = evaluate(root)?;
    let weights = read_json(&root.join("weights.json"))?;
    let fronts_dir = out.parent().unwrap_or(Path::new(".")).join("fronts");
    let mut written = Vec::new();
    for (env, r) in &results {
        let eum_w = &weights[r.objectives.len().to_string()]["eum"];
        let dir = fronts_dir.join(env);
        std::fs::create_dir_all(&dir).map_err(|e| bad(&dir, e.to_string()))?;
        for (name, m) in &r.methods {
            for (seed, pts) in m.seeds.iter().zip(&m.fronts) {
                let path = dir.join(format!("{}_seed{seed}.json", slug(name)));
                let body = serde_json::json!({"points": pts, "reference": r.reference, "utility_weights": eum_w});
                crate::run::write_atomically(&path, format!("{body}\n").as_bytes())
                    .map_err(|e| bad(&path, e.to_string()))?;
                written.push(path);
            }
        }
    }
    let json = serde_json::to_string_pretty(&results).map_err(|e| bad(out, e.to_string()))?;
    let put = |path: &Path, body: String| {
        crate::run::refuse_run_file(path).map_err(|e| bad(path, e.to_string()))?;
        crate::run::write_atomically(path, body.as_bytes()).map_err(|e| bad(path, e.to_string()))
    };
    put(out, format!("{json}\n"))?;
    written.push(out.to_path_buf());
    if let Some(md) = md {
        put(
            md,
            format!(
                "<!-- generated by `mow-train summary --results {}`; do not edit -->\n\n{}",
                root.display(),
                markdown(&results)
            ),
        )?;
        written.push(md.to_path_buf());
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparsity_as_pgmorl_defines_it() {
        // Sorted per objective: x gaps 1, 2 -> 1 + 4; y gaps 1, 2 -> 1 + 4; over n - 1 = 2.
        let pts = vec![vec![0.0, 3.0], vec![1.0, 2.0], vec![3.0, 0.0]];
        assert_eq!(sparsity(&pts), 5.0);
        assert_eq!(sparsity(&pts[..1]), 0.0);
    }

    fn put(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    fn eval_json(plain: [f64; 2], disc: [f64; 2]) -> String {
        format!(
            r#"{{"env":"mo-halfcheetah","objectives":{{"velocity":{{"mean":{},"std":0}},"energy":{{"mean":{},"std":0}}}},"discounted":{{"gamma":0.99,"objectives":{{"velocity":{{"mean":{},"std":0}},"energy":{{"mean":{},"std":0}}}}}}}}"#,
            plain[0], plain[1], disc[0], disc[1]
        )
    }

    /// A folder with one mow linear front (two runs) and one peer cell, every number chosen so the
    /// yardsticks can be worked out by hand: 2-D hypervolumes are sums of rectangles.
    #[test]
    fn a_small_benchmark_by_hand() {
        let root = std::env::temp_dir().join(format!("mow-benchmark-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        put(
            &root.join("benchmark.json"),
            r#"{"envs": {"mo-halfcheetah": {"peer_env": "mo-halfcheetah-v5", "reference": [0, -10],
                "methods": {"lin": {"kind": "ols"}, "peer": {"kind": "peer", "dir": "peer"}}}}}"#,
        );
        put(&root.join("weights.json"), r#"{"2": {"front": [[1, 0]], "eum": [[1, 0], [0, 1], [0.5, 0.5]]}}"#);
        let run = r#"{"start":"2026-12-22T05:00:00Z","end":"2026-12-22T05:01:40Z","cpu_s":90.5,"cpu_s_partial":false}"#;
        for (k, plain, disc) in [(1, [10.0, -8.0], [4.0, -6.0]), (2, [2.0, -1.0], [1.0, -2.0])] {
            let d = root.join(format!("mo-halfcheetah/ols-s1-{k}"));
            put(&d.join("eval_seed1.json"), &eval_json(plain, disc));
            put(&d.join("metrics_seed1.jsonl"), "{\"global_step\": 2048}\n{\"global_step\": 65536}\n");
            put(&d.join("run_seed1.json"), run);
        }
        let peer_dir = root.join("peer/seed1");
        put(&peer_dir.join("front.json"), r#"{"points": [[12, -9], [0, 0]], "reference": [0, -10]}"#);
        // The second point is dominated by the first; the third is beyond the reference in no way.
        put(
            &peer_dir.join("front_discounted.json"),
            r#"{"points": [[3, -3], [2, -4], [-1, 5]], "reference": [0, -10]}"#,
        );
        put(
            &peer_dir.join("cell.json"),
            r#"{"env_steps": {"train": 400000}, "train_wall_s": 3600.0, "train_cpu_s": 3500.0}"#,
        );

        let r = evaluate(&root).unwrap();
        let env = &r["mo-halfcheetah"];
        assert_eq!(env.objectives, ["velocity", "energy"]);
        let lin = &env.methods["lin"];
        // (4, -6) and (1, -2) above (0, -10): 4 x 4 + 1 x 8 - 1 x 4 (their overlap) = 20.
        assert_eq!(lin.hv.per_seed, [20.0]);
        // EUM over (1,0), (0,1), (.5,.5): max(4, 1) = 4, max(-6, -2) = -2, max(-1, -0.5) = -0.5.
        assert!((lin.eum.per_seed[0] - (4.0 - 2.0 - 0.5) / 3.0).abs() < 1e-12);
        assert_eq!(lin.cardinality.per_seed, [2.0]);
        // Sorted: velocity 1, 4 -> 9; energy -6, -2 -> 16; over n - 1 = 1.
        assert_eq!(lin.sparsity.per_seed, [25.0]);
        assert_eq!((lin.steps.per_seed[0], lin.wall_s.per_seed[0]), (131072.0, 200.0));
        assert_eq!(lin.cpu_s.as_ref().unwrap().per_seed, [181.0]);
        let peer = &env.methods["peer"];
        // (3, -3) dominates (2, -4); (-1, 5) is below the reference's velocity: 3 x 7 = 21.
        assert_eq!(peer.hv.per_seed, [21.0]);
        assert_eq!(peer.cardinality.per_seed, [2.0]);
        assert_eq!((peer.steps.per_seed[0], peer.cpu_s.as_ref().unwrap().per_seed[0]), (400000.0, 3500.0));
        // Normalisation over every undiscounted point: velocity [0, 12], energy [-9, 0].
        assert_eq!(env.normalisation, vec![[0.0, 12.0], [-9.0, 0.0]]);
        // The peer's (12, -9) -> (1, 0) and (0, 0) -> (0, 1): no box beyond the origin in both.
        assert_eq!(peer.hv_normalised.per_seed, [0.0]);
        // The linear front's (10, -8) -> (5/6, 1/9) and (2, -1) -> (1/6, 8/9).
        let want = 5.0 / 6.0 * (1.0 / 9.0) + 1.0 / 6.0 * (8.0 / 9.0) - 1.0 / 6.0 * (1.0 / 9.0);
        assert!((lin.hv_normalised.per_seed[0] - want).abs() < 1e-12);
        assert_eq!(slug("mow linear (OLS, 6 x 65,536)"), "mow-linear-ols-6-x-65-536");
        let md = markdown(&r);
        assert!(md.contains("| peer | 1 | 21 |") && md.contains("| lin | 1 | 20 |"), "{md}");
        // A peer front of another objective count is refused with the file named.
        put(&peer_dir.join("front.json"), r#"{"points": [[1, 2, 3]], "reference": [0, 0, 0]}"#);
        let e = evaluate(&root).unwrap_err();
        assert!(e.path.ends_with("front.json") && e.message.contains("3 objectives"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn utc_dates() {
        assert_eq!(parse_utc("1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(
            parse_utc("2026-12-22T05:55:05Z").map(|t| t - parse_utc("2026-12-22T04:55:04Z").unwrap()),
            Some(3601)
        );
        assert_eq!(parse_utc("2000-03-01T00:00:00Z"), Some(951_868_800));
        assert_eq!(parse_utc("2026-12-22 05:55:05"), None);
    }
}
