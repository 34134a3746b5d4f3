//! `mow-train bench-env`: env steps per second beside raw MuJoCo physics, in the same run.
//!
//! Both loops drive the same model through the same trajectories: uniform random actions
//! (one fixed sequence per thread), the same seeded reset noise, resets at the same steps
//! (termination or the 1000-step limit). The raw loop does only what the physics needs
//! (`ctrl = a`, `frame_skip` x `mj_step`, `mj_rnePostConstraint`, the torso-height test and the
//! reset); the env loop is [`Env::step`] with its observation, reward terms and reward vector.
//! So their ratio is the cost of the env layer. Runs are interleaved (env, raw, raw, env, ...)
//! and medians are reported, because this machine's speed drifts.

use std::sync::Arc;
use std::time::Instant;

use mujoco_rs::prelude::{MjData, MjModel};
use rand::{Rng, SeedableRng};

use crate::env::seeding::Pcg64;
use crate::env::{Env, EnvError, Robot, load_model};

/// One row of the benchmark: K threads, each with one env.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    pub env: String,
    pub threads: usize,
    pub steps_per_thread: u64,
    pub reps: usize,
    /// Median over reps of total env steps per second (all threads).
    pub env_steps_per_s: f64,
    /// Median over reps of the raw physics loop's steps per second (all threads).
    pub raw_physics_steps_per_s: f64,
    /// Median over reps of env / raw (1.0 means the env layer costs nothing).
    pub env_over_raw: f64,
    /// `1 - env_over_raw`, in percent.
    pub env_overhead_percent: f64,
    /// Episodes ended per thread in one run (the same in both loops).
    pub episodes_per_thread: u64,
}

const ACTION_CYCLE: usize = 4096;

fn actions_for(thread: usize, model: &MjModel) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x6d6f_7700 + thread as u64);
    let range = model.actuator_ctrlrange();
    (0..ACTION_CYCLE * range.len())
        .map(|k| {
            let r = range[k % range.len()];
            rng.random_range(r[0] as f32..r[1] as f32) as f64
        })
        .collect()
}

fn env_loop(kind: Robot, model: Arc<MjModel>, steps: u64, seed: u64, actions: &[f64]) -> Result<u64, EnvError> {
    let mut env = Env::with_model(kind, model)?;
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(seed), &mut obs)?;
    let mut episodes = 0;
    let nu = kind.nu;
    for t in 0..steps as usize {
        let a = &actions[(t % (actions.len() / nu)) * nu..][..nu];
        let s = env.step(a, &mut obs)?;
        if s.done() {
            episodes += 1;
            env.reset(None, &mut obs)?;
        }
    }
    Ok(episodes)
}

fn raw_loop(kind: Robot, model: Arc<MjModel>, steps: u64, seed: u64, actions: &[f64]) -> u64 {
    let qpos0: Vec<f64> = model.qpos0().to_vec();
    let mut data = MjData::new(model);
    let mut rng = Pcg64::from_seed(seed);
    let nu = kind.nu;
    let reset = |data: &mut MjData<Arc<MjModel>>, rng: &mut Pcg64| {
        data.reset();
        for (q, q0) in data.qpos_mut().iter_mut().zip(&qpos0) {
            *q = q0 + draw(kind.reset_qpos, rng);
        }
        for v in data.qvel_mut().iter_mut() {
            *v = 0.0 + draw(kind.reset_qvel, rng);
        }
        data.forward();
    };
    reset(&mut data, &mut rng);
    let mut elapsed = 0u32;
    let mut episodes = 0;
    for t in 0..steps as usize {
        let a = &actions[(t % (actions.len() / nu)) * nu..][..nu];
        data.ctrl_mut().copy_from_slice(a);
        for _ in 0..kind.frame_skip {
            data.step();
        }
        data.rne_post_constraint();
        elapsed += 1;
        let terminated =
            kind.terminate_when_unhealthy && !crate::env::state_healthy(kind, data.qpos(), data.qvel(), &qpos0);
        if terminated || elapsed >= kind.max_episode_steps {
            episodes += 1;
            elapsed = 0;
            reset(&mut data, &mut rng);
        }
    }
    episodes
}

fn draw(noise: crate::env::robot::Noise, rng: &mut Pcg64) -> f64 {
    use crate::env::robot::Noise;
    match noise {
        Noise::None => 0.0,
        Noise::Uniform(s) => rng.uniform(-s, s),
        Noise::Normal(s) => s * rng.standard_normal(),
    }
}

/// Runs `threads` copies of `f` at once and returns (total steps/s, episodes of thread 0).
fn timed<F>(threads: usize, steps: u64, f: F) -> Result<(f64, u64), EnvError>
where
    F: Fn(usize) -> Result<u64, EnvError> + Sync,
{
    let start = Instant::now();
    let results: Vec<Result<u64, EnvError>> = std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = (0..threads).map(|i| s.spawn(move || f(i))).collect();
        handles.into_iter().map(|h| h.join().expect("benchmark thread panicked")).collect()
    });
    let secs = start.elapsed().as_secs_f64();
    let mut episodes = 0;
    for (i, r) in results.into_iter().enumerate() {
        let e = r?;
        if i == 0 {
            episodes = e;
        }
    }
    Ok(((threads as u64 * steps) as f64 / secs, episodes))
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(|a, b| a.total_cmp(b));
    let n = xs.len();
    if n % 2 == 1 { xs[n / 2] } else { 0.5 * (xs[n / 2 - 1] + xs[n / 2]) }
}

/// Measures env and raw-physics throughput for each thread count in `thread_counts`.
pub fn bench_env(
    kind: Robot,
    thread_counts: &[usize],
    steps_per_thread: u64,
    reps: usize,
    seed: u64,
) -> Result<Vec<BenchRow>, EnvError> {
    let model = load_model(kind)?;
    let max_threads = thread_counts.iter().copied().max().unwrap_or(1);
    let actions: Vec<Vec<f64>> = (0..max_threads).map(|t| actions_for(t, &model)).collect();
    let reps = reps.max(1);
    let mut env_rates = vec![Vec::new(); thread_counts.len()];
    let mut raw_rates = vec![Vec::new(); thread_counts.len()];
    let mut ratios = vec![Vec::new(); thread_counts.len()];
    let mut episodes = vec![0; thread_counts.len()];
    for rep in 0..reps {
        for (row, &k) in thread_counts.iter().enumerate() {
            let env_run = || {
                timed(k, steps_per_thread, |i| {
                    env_loop(kind, model.clone(), steps_per_thread, seed + i as u64, &actions[i])
                })
            };
            let raw_run = || {
                timed(k, steps_per_thread, |i| {
                    Ok(raw_loop(kind, model.clone(), steps_per_thread, seed + i as u64, &actions[i]))
                })
            };
            // Alternate which loop goes first, so a drift in the machine's speed cancels out.
            let ((env_rate, e1), (raw_rate, e2)) = if rep % 2 == 0 {
                let e = env_run()?;
                (e, raw_run()?)
            } else {
                let r = raw_run()?;
                (env_run()?, r)
            };
            if e1 != e2 {
                return Err(EnvError::ModelMismatch {
                    robot: kind.spec(),
                    what: format!("the env and raw loops diverged ({e1} vs {e2} episodes); the comparison is void"),
                });
            }
            episodes[row] = e1;
            env_rates[row].push(env_rate);
            raw_rates[row].push(raw_rate);
            ratios[row].push(env_rate / raw_rate);
        }
    }
    Ok(thread_counts
        .iter()
        .enumerate()
        .map(|(row, &k)| {
            let ratio = median(&mut ratios[row]);
            BenchRow {
                env: kind.name().to_string(),
                threads: k,
                steps_per_thread,
                reps,
                env_steps_per_s: median(&mut env_rates[row]),
                raw_physics_steps_per_s: median(&mut raw_rates[row]),
                env_over_raw: ratio,
                env_overhead_percent: 100.0 * (1.0 - ratio),
                episodes_per_thread: episodes[row],
            }
        })
        .collect())
}

/// `bench-env`'s table (what the CLI prints without `--json`).
pub fn env_table(env: Robot, steps: u64, reps: u64, rows: &[BenchRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();

    writeln!(
        s,
        "{} with random actions and resets: {steps} steps per thread, median of {reps} interleaved runs",
        env.gym_id()
    )
    .unwrap();
    writeln!(
        s,
        "{:>7} {:>16} {:>22} {:>10} {:>13}",
        "threads", "env steps/s", "raw physics steps/s", "env/raw", "env overhead"
    )
    .unwrap();
    for r in rows {
        writeln!(
            s,
            "{:>7} {:>16.0} {:>22.0} {:>10.3} {:>12.1}%",
            r.threads, r.env_steps_per_s, r.raw_physics_steps_per_s, r.env_over_raw, r.env_overhead_percent
        )
        .unwrap();
    }
    s
}

impl TrainBench {
    /// `bench-train`'s report (what the CLI prints without `--json`).
    pub fn table(&self, env: Robot) -> String {
        use std::fmt::Write;
        let mut s = String::new();

        writeln!(
            s,
            "{}: {} envs on {} threads, {} measured updates ({} env steps in all)",
            env.gym_id(),
            self.num_envs,
            self.threads,
            self.updates,
            self.env_steps
        )
        .unwrap();
        writeln!(
        s,
                "training ({}): {:.0} env steps/s (rollout {:.0}% of the time, of which inside env.step {:.0}%; AOLS {:.2}%)",
                self.algo,
                self.train_steps_per_s,
                100.0 * self.rollout_share,
                100.0 * self.env_share,
                100.0 * self.aols_share
            ).unwrap();
        if let Some(run) = &self.from_run {
            writeln!(s, "continued from {run}'s checkpoint at update {}", self.from_update).unwrap();
        }
        if self.aols_history > 0 || self.aols_visited > 0 {
            writeln!(
                s,
                "AOLS: {} past updates filled in, window {}, solver {:?}, extremes pinned {}, {} visited weights at the end, median step {:.4} s",
                self.aols_history,
                if self.aols_window == 0 { "unbounded".to_string() } else { format!("{} updates", self.aols_window) },
                self.aols_solver,
                self.aols_pin_extremes,
                self.aols_visited,
                self.aols_s_median
            )
            .unwrap();
        }
        writeln!(
            s,
            "raw physics (uniform random actions), same threads, same run: {:.0} steps/s; training / raw = {:.2}",
            self.raw_physics_steps_per_s, self.train_over_raw
        )
        .unwrap();
        writeln!(
        s,
                "raw physics replaying the training's own trajectories: {:.0} steps/s; training (all {} updates, {:.0} steps/s) / replay = {:.2}",
                self.raw_replay_steps_per_s,
                self.updates + 1,
                self.train_total_steps_per_s,
                self.train_over_replay
            ).unwrap();
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_and_raw_loops_visit_the_same_states() {
        for name in ["humanoid", "humanoid-standup", "hopper", "ant"] {
            let kind = Robot::shipped(name).unwrap();
            let model = load_model(kind).unwrap();
            let actions = actions_for(0, &model);
            let steps = if name == "humanoid-standup" { 1100 } else { 600 };
            let e = env_loop(kind, model.clone(), steps, 7, &actions).unwrap();
            let r = raw_loop(kind, model, steps, 7, &actions);
            assert!(e >= 1, "{kind}: episodes ended");
            assert_eq!(e, r, "{kind}");
        }
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}

/// `mow-train bench-train`: training throughput beside raw physics, in one process.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TrainBench {
    pub env: String,
    pub threads: usize,
    pub num_envs: usize,
    /// `--env-groups` of the training run.
    pub env_groups: usize,
    pub updates: usize,
    pub env_steps: u64,
    /// Env steps per second of training (rollout + update), median over the measured updates.
    pub train_steps_per_s: f64,
    pub algo: String,
    /// Share of training time in the rollout, inside the vector env's step, and in AOLS.
    pub rollout_share: f64,
    pub env_share: f64,
    pub aols_share: f64,
    /// The raw physics loop of `bench-env` (uniform random actions) on the same thread count,
    /// measured right after.
    pub raw_physics_steps_per_s: f64,
    pub train_over_raw: f64,
    /// Env steps/s of the whole training run, warm-up update included (total steps / total time).
    pub train_total_steps_per_s: f64,
    /// The raw physics loop replaying the very actions and resets of the whole training run
    /// (every env's trajectory, envs spread over the same threads), measured right after.
    pub raw_replay_steps_per_s: f64,
    /// `train_total_steps_per_s / raw_replay_steps_per_s`: the share of training that is physics.
    pub train_over_replay: f64,
    /// `--aols-history`: past updates whose AOLS state (visited weights and S, from
    /// `ols::synthetic_history`) filled PPO_MW's AOLS before the first update (0: none).
    pub aols_history: usize,
    /// The run's `aols_window` (updates; 0: unbounded) and the visited weights AOLS held after
    /// the last update (the rows of each optimistic bound's LP).
    pub aols_window: usize,
    /// The run's `aols_solver` (`simplex` or `clarabel`) and `aols_pin_extremes`.
    pub aols_solver: crate::algo::ols::LpSolver,
    pub aols_pin_extremes: bool,
    pub aols_visited: usize,
    /// Median seconds of the AOLS step over the measured updates.
    pub aols_s_median: f64,
    /// `--from-run`: the run folder whose checkpoint the measured updates continued from, and
    /// the update it was at (null and 0 for a fresh run).
    pub from_run: Option<String>,
    pub from_update: usize,
}

/// Trains `updates` updates (the first is warm-up and not counted) with `config`, then runs
/// the raw physics loop on the same cores for as many steps per thread.
///
/// With `aols_history` N > 0 (PPO_MW), AOLS first holds the state of N past updates: N x I
/// visited weights on a walk of W's rows and 12 undominated value vectors in S
/// (`ols::synthetic_history`), as a run N updates long would have them, so that the AOLS step
/// is timed where it costs most, not in a run's first updates.
pub fn bench_train(
    mut config: crate::algo::ppo::PpoConfig,
    updates: usize,
    aols_history: usize,
) -> Result<TrainBench, crate::algo::ppo::TrainError> {
    config.total_steps = (config.batch_size() * (updates + 1)) as u64;
    let state = crate::algo::ppo::TrainState::new(config)?;
    bench_state(state, aols_history, None)
}

/// `bench-train --from-run DIR`: [`bench_train`] continuing from a run's checkpoint (its
/// policy, normalisers, optimiser and AOLS state, its configuration) for `updates` more updates
/// (plus the warm-up), on `threads` threads when given: the regime a long run spends its time
/// in, with episodes as long as the trained policy makes them. The checkpoint is read, never
/// written; the learning rate anneals as if the run were that much longer.
pub fn bench_train_from_run(
    dir: &std::path::Path,
    updates: usize,
    threads: Option<usize>,
) -> Result<TrainBench, crate::algo::ppo::TrainError> {
    let mut state = crate::run::load_checkpoint(dir)?;
    if let Some(t) = threads {
        state.config.threads = t;
    }
    state.config.total_steps = state.global_step + (state.config.batch_size() * (updates + 1)) as u64;
    bench_state(state, 0, Some(dir.display().to_string()))
}

fn bench_state(
    mut state: crate::algo::ppo::TrainState,
    aols_history: usize,
    from_run: Option<String>,
) -> Result<TrainBench, crate::algo::ppo::TrainError> {
    let config = state.config.clone();
    let kind = config.kind()?;
    let (from_update, from_step) = (state.update, state.global_step);
    if aols_history > 0 {
        let Some(aols) = state.aols.as_mut().filter(|a| !a.exact) else {
            return Err(crate::algo::ppo::TrainError::Config("--aols-history is for --algo ppo-mw".into()));
        };
        let (visited, values) =
            crate::algo::ols::synthetic_history(aols.objectives, aols_history, config.w_beta, 12, 100.0, config.seed);
        (aols.visited, aols.values) = (visited, values);
    }
    let mut log = Vec::with_capacity((config.total_steps - from_step) as usize * kind.nu);
    let mut rows: Vec<(f64, f64, f64, f64, f64)> = Vec::new();
    let mut episodes = 0u64;
    let on_update = |_: &crate::algo::ppo::TrainState, m: &crate::algo::ppo::UpdateMetrics| {
        rows.push((m.sps, m.rollout_s, m.env_s, m.rollout_s + m.update_s, m.aols_s));
        episodes += m.episodes as u64;
        Ok(())
    };
    crate::algo::ppo::train_logging_actions(&mut state, on_update, &mut log)?;
    let all_time: f64 = rows.iter().map(|r| r.3).sum();
    let measured = &rows[1..];
    let mut sps: Vec<f64> = measured.iter().map(|r| r.0).collect();
    let total: f64 = measured.iter().map(|r| r.3).sum();
    let rollout: f64 = measured.iter().map(|r| r.1).sum();
    let env: f64 = measured.iter().map(|r| r.2).sum();
    let aols: f64 = measured.iter().map(|r| r.4).sum();
    let mut aols_each: Vec<f64> = measured.iter().map(|r| r.4).collect();
    let threads = config.threads.min(config.num_envs).max(1);
    let steps_per_thread = (config.batch_size() / threads) as u64;
    let raw = bench_env(kind, &[threads], steps_per_thread, 1, config.seed)?;
    let (replay_sps, replay_episodes) = replay(&config, from_update, &log, threads)?;
    if replay_episodes != episodes {
        return Err(EnvError::ModelMismatch {
            robot: kind.spec(),
            what: format!("the raw replay diverged from training ({replay_episodes} vs {episodes} episodes)"),
        }
        .into());
    }
    let train_total = (state.global_step - from_step) as f64 / all_time;
    let train_sps = median(&mut sps);
    Ok(TrainBench {
        env: kind.name().into(),
        algo: config.algo.name().into(),
        threads,
        num_envs: config.num_envs,
        env_groups: config.env_groups,
        updates: measured.len(),
        env_steps: state.global_step - from_step,
        train_steps_per_s: train_sps,
        rollout_share: rollout / total,
        env_share: env / total,
        aols_share: aols / total,
        raw_physics_steps_per_s: raw[0].raw_physics_steps_per_s,
        train_over_raw: train_sps / raw[0].raw_physics_steps_per_s,
        train_total_steps_per_s: train_total,
        raw_replay_steps_per_s: replay_sps,
        train_over_replay: train_total / replay_sps,
        aols_history,
        aols_window: config.aols_window,
        aols_solver: config.aols_solver,
        aols_pin_extremes: config.aols_pin_extremes,
        aols_visited: state.aols.as_ref().map_or(0, |a| a.visited.len()),
        aols_s_median: median(&mut aols_each),
        from_run,
        from_update,
    })
}

/// Replays a training run's env actions (`steps x envs x act_dim`) through the raw physics loop,
/// env i from the training's reset seed + i, env i on thread i mod `threads`. Returns the
/// steps/s over all envs and the episodes ended. `from_update`: the update the training
/// started (or resumed) at, whose reset seed its envs took.
fn replay(
    config: &crate::algo::ppo::PpoConfig,
    from_update: usize,
    log: &[f64],
    threads: usize,
) -> Result<(f64, u64), EnvError> {
    let kind = config.env;
    let model = load_model(kind)?;
    let n = config.num_envs;
    let nu = kind.nu;
    let steps = log.len() / (nu * n);
    let per_env: Vec<Vec<f64>> =
        (0..n).map(|i| (0..steps).flat_map(|t| log[(t * n + i) * nu..][..nu].iter().copied()).collect()).collect();
    let seed = crate::algo::ppo::env_seed(config, from_update);
    let start = Instant::now();
    let episodes: u64 = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let (model, per_env) = (&model, &per_env);
                s.spawn(move || {
                    (k..n)
                        .step_by(threads)
                        .map(|i| raw_loop(kind, model.clone(), steps as u64, seed.wrapping_add(i as u64), &per_env[i]))
                        .sum::<u64>()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("replay thread panicked")).sum()
    });
    Ok(((steps * n) as f64 / start.elapsed().as_secs_f64(), episodes))
}

/// One blob's latency in `bench-blob`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BlobLatency {
    pub file: String,
    pub bytes: usize,
    pub weights: String,
    /// Median over the rounds of the mean time of one call, on the same real observations.
    pub act_ns: f64,
    pub monitor_ns: f64,
}

/// `mow-train bench-blob`: `act` and `monitor` of every blob through `mow-policy` (one core), on
/// `n_obs` observations of the first blob's own closed loop; `rounds` rounds alternate between
/// the blobs (A, B, A, B, ...) and the median of each is reported, because this machine's speed
/// drifts. Blobs of one env only.
pub fn bench_blobs(blobs: &[(String, Vec<u8>)], n_obs: usize, rounds: usize) -> Result<Vec<BlobLatency>, String> {
    use crate::deploy::eval::HostPolicy;
    let first = blobs.first().ok_or("bench-blob needs at least one --blob")?;
    let obs: Vec<Vec<f32>> = crate::deploy::quantize::closed_loop_observations(&first.1, n_obs, 1000)
        .map_err(|e| format!("{}: {e}", first.0))?
        .into_iter()
        .map(|(o, _)| o)
        .collect();
    let refused = |name: &str, e: mow_policy::EvalError| match e {
        mow_policy::EvalError::NonFiniteOutput => format!("{name}: {}", crate::text::NON_FINITE_NETWORK),
        e => format!("{name}: {e}"),
    };
    let mut policies: Vec<HostPolicy<'_>> = Vec::new();
    for (name, b) in blobs {
        let p = HostPolicy::from_blob(b).map_err(|e| format!("{name}: {e}"))?;
        if let Some(p0) = policies.first()
            && p.provenance().env_id != p0.provenance().env_id
        {
            return Err(format!(
                "{name} was trained on {}, the first blob on {}: compare blobs of one env",
                p.provenance().env_id,
                p0.provenance().env_id
            ));
        }
        policies.push(p);
    }
    let mut act = vec![Vec::new(); blobs.len()];
    let mut mon = vec![Vec::new(); blobs.len()];
    let (mut a, mut v, mut y) = ([0.0f32; 17], [0.0f32; 8], [0.0f32; 8]);
    for _ in 0..rounds {
        for (k, p) in policies.iter_mut().enumerate() {
            let name = &blobs[k].0;
            let (m, n) = (p.act_dim(), p.num_objectives());
            let t = Instant::now();
            for o in &obs {
                p.act(std::hint::black_box(o), &mut a[..m]).map_err(|e| refused(name, e))?;
            }
            act[k].push(t.elapsed().as_nanos() as f64 / obs.len() as f64);
            let t = Instant::now();
            for o in &obs {
                p.monitor(std::hint::black_box(o), &mut v[..n], &mut y[..n]).map_err(|e| refused(name, e))?;
            }
            mon[k].push(t.elapsed().as_nanos() as f64 / obs.len() as f64);
        }
    }
    let median = |xs: &mut Vec<f64>| {
        xs.sort_by(f64::total_cmp);
        xs[xs.len() / 2]
    };
    Ok(blobs
        .iter()
        .zip(policies.iter())
        .enumerate()
        .map(|(k, ((name, b), p))| BlobLatency {
            file: name.clone(),
            bytes: b.len(),
            weights: p.view().actor.weight_type().to_string(),
            act_ns: median(&mut act[k]),
            monitor_ns: median(&mut mon[k]),
        })
        .collect())
}
