//! `mow-train eval`: the deterministic policy of a blob on fixed evaluation seeds.
//!
//! The blob is run through `mow-policy` itself, as a controller would run it: episode `e` is
//! reset with seed `seed + e`, the observation is cast to f32, `Policy::act` gives the clipped
//! mean action. Every objective's episode metric is reported as mean and std. Episodes are
//! spread over threads; each is independent, so the numbers do not depend on the thread count.

use mow_policy::Policy;

use crate::env::rollout::{EpisodeRecord, Returns, RolloutSummary};
use crate::env::{Env, EnvError, Robot};

/// Host-side capacity: hidden layers up to 1024 units.
pub type HostPolicy<'a> = Policy<'a, 348, 17, 1024, 8>;

#[derive(Debug, thiserror::Error)]
pub enum EvalFailure {
    #[error("the blob is not usable: {0}")]
    Blob(mow_policy::BlobError),
    #[error("the blob's robot: {0}")]
    UnknownEnv(String),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("the policy refused an observation: {0}")]
    Policy(mow_policy::EvalError),
    /// The blob passed every check of the format, but its network's output is not finite
    /// (weights near f32's limit): bad input (exit 2), as firmware-sim and bench-blob say too.
    #[error("{}", crate::text::NON_FINITE_NETWORK)]
    NonFiniteNetwork,
    #[error("the preference was refused: {0}")]
    Preference(mow_policy::EvalError),
}

/// One whole episode with the blob's deterministic policy.
pub fn run_episode(policy: &mut HostPolicy<'_>, env: &mut Env, seed: u64) -> Result<EpisodeRecord, EvalFailure> {
    let mut obs = vec![0.0f64; env.obs_dim()];
    env.reset(Some(seed), &mut obs)?;
    let n_obj = env.robot().objectives().len();
    let mut returns = Returns::new(n_obj);
    let mut obs32 = vec![0.0f32; obs.len()];
    let mut action = vec![0.0f32; env.act_dim()];
    let mut action64 = vec![0.0f64; env.act_dim()];
    loop {
        for (o, &x) in obs32.iter_mut().zip(&obs) {
            *o = x as f32;
        }
        policy.act(&obs32, &mut action).map_err(|e| match e {
            mow_policy::EvalError::NonFiniteOutput => EvalFailure::NonFiniteNetwork,
            e => EvalFailure::Policy(e),
        })?;
        for (a, &b) in action64.iter_mut().zip(&action) {
            *a = b as f64;
        }
        let s = env.step(&action64, &mut obs)?;
        returns.add(s.vector());
        if s.done() {
            return Ok(returns.finish(env.elapsed_steps()));
        }
    }
}

/// The blob is for `robot`, every member of a set too ([`Robot::check_policy`]).
pub fn check_identity(p: &mut HostPolicy<'_>, robot: Robot) -> Result<(), EvalFailure> {
    robot.check_policy(p).map_err(EvalFailure::UnknownEnv)
}

/// Evaluates `blob` for `episodes` episodes on `threads` threads.
pub fn eval_blob(blob: &[u8], episodes: usize, seed: u64, threads: usize) -> Result<RolloutSummary, EvalFailure> {
    eval_blob_at(blob, episodes, seed, threads, None)
}

/// Applies a preference to a loaded policy: a preference-conditioned policy takes it as its
/// input ([`Policy::set_preference`]); a set of several policies runs the one it selects;
/// a single plain policy refuses it ([`mow_policy::EvalError::NotConditioned`]).
pub fn apply_preference(policy: &mut HostPolicy<'_>, preference: &[f32]) -> Result<(), EvalFailure> {
    let r = if policy.is_conditioned() || policy.policy_count() == 1 {
        policy.set_preference(preference)
    } else {
        policy.select(preference).map(drop)
    };
    r.map_err(EvalFailure::Preference)
}

/// [`eval_blob`] at `preference` ([`apply_preference`]) when given.
pub fn eval_blob_at(
    blob: &[u8],
    episodes: usize,
    seed: u64,
    threads: usize,
    preference: Option<&[f32]>,
) -> Result<RolloutSummary, EvalFailure> {
    let mut probe = HostPolicy::from_blob(blob).map_err(EvalFailure::Blob)?;
    if let Some(p) = preference {
        apply_preference(&mut probe, p)?;
    }
    let env_id = probe.provenance().env_id;
    let kind = Robot::from_blob_id(env_id).map_err(EvalFailure::UnknownEnv)?;
    check_identity(&mut probe, kind)?;
    let model = crate::env::load_model(kind)?;
    let start = std::time::Instant::now();
    let threads = threads.clamp(1, episodes.max(1));
    let results: Vec<Result<Vec<(usize, EpisodeRecord)>, EvalFailure>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let model = model.clone();
                s.spawn(move || {
                    let mut policy = HostPolicy::from_blob(blob).map_err(EvalFailure::Blob)?;
                    if let Some(p) = preference {
                        apply_preference(&mut policy, p)?;
                    }
                    let mut env = Env::with_model(kind, model)?;
                    let mut out = Vec::new();
                    for e in (t..episodes).step_by(threads) {
                        out.push((e, run_episode(&mut policy, &mut env, seed + e as u64)?));
                    }
                    Ok(out)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("evaluation thread panicked")).collect()
    });
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(e, _)| *e);
    let env_steps = all.iter().map(|(_, r)| r.length as u64).sum();
    Ok(RolloutSummary {
        env: kind,
        episodes: all.into_iter().map(|(_, r)| r).collect(),
        env_steps,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Whether a preference-conditioned policy follows its preference: evaluated at each one-hot
/// preference (objective i alone), is objective i better there than at the other one-hot
/// preferences? `own[i]` is objective i's mean at its own corner, `others[i]` its best mean at
/// any other corner; objective i is followed when `own[i]` beats `others[i]` by
/// [`PREF_MARGIN`]. A run stopped early
/// acts alike at every preference and follows none, or only by chance.
#[derive(Clone, Debug, PartialEq)]
pub struct PrefResponse {
    pub objectives: Vec<&'static str>,
    pub own: Vec<f64>,
    pub others: Vec<f64>,
    /// Episodes per corner (seeds `seed..seed + episodes`).
    pub episodes: usize,
}

/// Episodes per one-hot preference [`pref_response`] runs.
pub const PREF_RESPONSE_EPISODES: usize = 3;

/// How much better than at any other corner an objective must be at its own to count as
/// followed: 5% (above the episode-to-episode noise of three episodes). Measured on mo-hopper
/// (docs/TRAINING.md, "Does the policy follow its preference?"): runs of 2,048 to 65,536 steps
/// follow one objective of three, 400,000 steps two.
pub const PREF_MARGIN: f64 = 0.05;

impl PrefResponse {
    pub fn followed(&self) -> Vec<bool> {
        self.own.iter().zip(&self.others).map(|(o, x)| *o > x + PREF_MARGIN * x.abs()).collect()
    }

    /// Followed on a majority of the objectives.
    pub fn follows(&self) -> bool {
        2 * self.followed().iter().filter(|f| **f).count() > self.own.len()
    }

    pub fn to_json(&self) -> serde_json::Value {
        let per: serde_json::Map<String, serde_json::Value> = self
            .objectives
            .iter()
            .enumerate()
            .map(|(i, n)| {
                (
                    n.to_string(),
                    serde_json::json!({"own_corner": self.own[i], "best_other_corner": self.others[i],
                    "followed": self.followed()[i]}),
                )
            })
            .collect();
        serde_json::json!({"objectives": per, "follows": self.follows(), "episodes_per_corner": self.episodes})
    }

    /// The report's line.
    pub fn text(&self) -> String {
        let f = self.followed();
        let names: Vec<String> =
            self.objectives.iter().zip(&f).map(|(n, ok)| format!("{n} {}", if *ok { "yes" } else { "no" })).collect();
        let verdict = if self.follows() {
            "it follows its preference"
        } else {
            "it does not yet follow its preference (train longer)"
        };
        format!(
            "preference response: each objective best at its own one-hot preference? {} ({} episodes a corner): {verdict}\n",
            names.join(", "),
            self.episodes
        )
    }
}

/// [`PrefResponse`] of a conditioned blob (`None` for any other).
pub fn pref_response(blob: &[u8], seed: u64, threads: usize) -> Result<Option<PrefResponse>, EvalFailure> {
    let policy = HostPolicy::from_blob(blob).map_err(EvalFailure::Blob)?;
    if !policy.is_conditioned() {
        return Ok(None);
    }
    let k = policy.num_objectives();
    let mut means: Vec<Vec<f64>> = Vec::new();
    let mut names = Vec::new();
    for i in 0..k {
        let corner: Vec<f32> = (0..k).map(|j| f32::from(i == j)).collect();
        let s = eval_blob_at(blob, PREF_RESPONSE_EPISODES, seed, threads, Some(&corner))?;
        let obj = s.objectives();
        names = obj.iter().map(|(n, _)| *n).collect();
        means.push(obj.iter().map(|(_, ms)| ms.mean).collect());
    }
    let own = (0..k).map(|i| means[i][i]).collect();
    let others =
        (0..k).map(|i| (0..k).filter(|&j| j != i).map(|j| means[j][i]).fold(f64::NEG_INFINITY, f64::max)).collect();
    Ok(Some(PrefResponse { objectives: names, own, others, episodes: PREF_RESPONSE_EPISODES }))
}

#[cfg(test)]
mod identity_tests {
    use super::*;

    fn edited(edit: impl Fn(&mut mow_core::blob::PolicyBlob)) -> Vec<u8> {
        let robot = Robot::resolve("hopper", &[]).unwrap();
        let bytes = crate::deploy::policy::PolicySnapshot::random(robot, 1).export("0.1.0").unwrap();
        let mut blob = mow_core::blob::decode(&bytes).unwrap();
        edit(&mut blob);
        let mut out = vec![0u8; bytes.len() + 256];
        let n = mow_core::blob::encode(&blob, &mut out).unwrap();
        out.truncate(n);
        out
    }

    #[test]
    fn a_blob_is_run_only_on_its_own_robot_with_its_own_objectives() {
        assert!(eval_blob(&edited(|_| {}), 1, 1000, 1).is_ok());
        // A blob relabelled for another robot brings that robot's objectives with it.
        let e = eval_blob(&edited(|b| b.provenance.env_id = "mo-hopper-v5"), 1, 1000, 1).unwrap_err().to_string();
        assert!(e.contains("[return]") && e.contains("[velocity, height, energy]"), "{e}");
        let e = eval_blob(&edited(|b| b.objectives[0].name = "speed"), 1, 1000, 1).unwrap_err().to_string();
        assert!(e.contains("[speed]") && e.contains("[return]"), "{e}");
    }
}
