//! `mow-train`: the command-line face of the `mow_train` library.
//!
//! Exit codes: 0 success, 1 a check failed (a replay above tolerance) or the run failed,
//! 2 bad command-line input or unreadable input files (clap's own usage errors are 2 as well).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use mow_core::nn::Activation;
use mow_train::algo::config::{Algo, MarginalRule, PrefInput, Preset, RowSchedule, ValueUnits};
use mow_train::algo::ols::LpSolver;
use mow_train::algo::ppo::{PpoConfig, TrainError};
use mow_train::bench;
use mow_train::deploy::policy::PolicySnapshot;
use mow_train::deploy::{eval, export, inspect, keys};
use mow_train::env::fixture::{self, FixtureError};
use mow_train::env::rollout;
use mow_train::env::rollout::{EVAL_EPISODES, EVAL_SEED};
use mow_train::env::vector::VecEnv;
use mow_train::env::{EnvError, Robot};
use mow_train::run as runs;
use mow_train::run::progress::Progress;
use mow_train::run::scheduler::{self, SweepArgs};
use mow_train::run::sweep::SweepError;

#[derive(Parser)]
#[command(
    name = "mow-train",
    version,
    about = "Explainable multi-objective RL on MuJoCo: environments, training, export"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--env` with its `--env-arg`s; a bad robot is bad input (exit 2).
fn robot_of(env: &str, args: &[(String, String)]) -> Result<Robot, Failure> {
    Robot::resolve(env, args).map_err(|e| Failure::Input(e.to_string()))
}

/// `--env-arg key=value`: one constructor keyword of the robot (docs/ROBOTS.md).
fn parse_env_arg(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(format!("'{s}' is not key=value (e.g. --env-arg ctrl_cost_weight=0.02)")),
    }
}

/// A comma-separated list of thread counts.
#[derive(Clone, Debug)]
struct ThreadList(Vec<usize>);

fn parse_threads(s: &str) -> Result<ThreadList, String> {
    s.split(',')
        .map(|t| match t.trim().parse::<usize>() {
            Ok(0) | Err(_) => {
                Err(format!("'{t}' is not a thread count (a positive integer, or a comma-separated list)"))
            }
            Ok(k) => Ok(k),
        })
        .collect::<Result<Vec<_>, _>>()
        .map(ThreadList)
}

/// The hyperparameter flags of `train` and `bench-train`, one per field of PpoConfig. None has
/// a default of its own: a flag not given leaves the value of `--preset` (PpoConfig::preset,
/// the one place each default is written), so a preset can set any field and a given flag
/// wins. `--help` shows each flag's default, read from the presets ([`help_with_defaults`]).
#[derive(clap::Args, Debug)]
struct ConfigFlags {
    /// The values every flag not given takes: default (the best configuration measured) or
    /// paper (every value as the paper gives it, PPO_MW as Algorithm 2 is written;
    /// docs/TRAINING.md).
    #[arg(long, value_enum, default_value_t = Preset::Default)]
    preset: Preset,
    /// The robot: a shipped one (humanoid, humanoid-standup, mo-humanoid, hopper, mo-hopper,
    /// walker2d, mo-walker2d, halfcheetah, mo-halfcheetah, ant, mo-ant, swimmer, mo-swimmer), a
    /// Gymnasium or MO-Gymnasium id (Hopper-v5, mo-hopper-2obj-v5, ...) or a robot file's path.
    #[arg(long, default_value = "humanoid")]
    env: String,
    /// A constructor keyword of the robot, key=value (repeatable), as Gymnasium's gym.make
    /// takes it: --env-arg ctrl_cost_weight=0.02 --env-arg healthy_z_range=[0.8,2.0].
    #[arg(long = "env-arg", value_parser = parse_env_arg)]
    env_arg: Vec<(String, String)>,
    /// ppo (one objective), ppo-mw (W from AOLS marginal weights), ppo-ccs (W from exact OLS
    /// corner weights), ppo-linear (fixed --weights), ppo-pref (one actor conditioned on a
    /// preference, drawn per episode: every trade-off at once).
    #[arg(long, value_enum, default_value_t = Algo::Ppo)]
    algo: Algo,
    /// ppo-pref: concentration of the symmetric Dirichlet each episode's preference is drawn
    /// from (1: uniform over the simplex).
    #[arg(long)]
    pref_alpha: Option<f64>,
    /// ppo-pref: the preference as the networks' input: raw (the weights) or standardised
    /// (each weight minus its mean over its std under the sampling Dirichlet, as observations
    /// are; folded into the blob's first layers, so controllers pass the raw weights).
    #[arg(long, value_enum)]
    pref_input: Option<PrefInput>,
    /// ppo-pref: the share of episodes (0 to 1) whose preference is one of --pref-anchors
    /// instead of a Dirichlet draw (default 0: every preference from the Dirichlet).
    #[arg(long)]
    pref_mix: Option<f64>,
    /// ppo-pref with --pref-mix: the preferences to mix in, each one weight per objective
    /// (comma-separated, summing to 1), separated by ';', e.g. the linear front's weights.
    #[arg(long, value_parser = parse_anchors)]
    pref_anchors: Option<Anchors>,
    /// ppo-linear: one weight per objective of the env, comma-separated, summing to 1.
    #[arg(long, value_parser = parse_weights)]
    weights: Option<Weights>,
    /// ppo-mw: AOLS tolerance eps.
    #[arg(long)]
    aols_eps: Option<f64>,
    /// ppo-mw / ppo-ccs: W_i <- (1 - beta) W_i + beta m_i (0.2 lets W settle; 1 is the
    /// paper's rule).
    #[arg(long)]
    w_beta: Option<f64>,
    /// ppo-mw / ppo-ccs: most value vectors kept in the undominated set S.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    max_values: Option<u64>,
    /// ppo-mw / ppo-ccs: train every row of W on the whole batch instead of its 1/I chunk.
    #[arg(long)]
    whole_batch_rows: bool,
    /// ppo-mw / ppo-ccs: a preference over the actor's rows, one non-negative weight per
    /// objective: row i's advantages are scaled by I w_i / sum(w) (default: all rows alike, the paper).
    #[arg(long, value_parser = parse_weights)]
    row_weights: Option<Weights>,
    /// ppo-mw: stop once Delta_r has stayed below --aols-eps for this many updates (0: never).
    #[arg(long)]
    stop_after_converged: Option<u64>,
    /// ppo-mw / ppo-ccs: interleaved (every minibatch mixes the rows' sequences), sequential
    /// (row after row, Algorithm 2 as written) or mean (every sample carries the mean of the
    /// rows' standardised advantages, weighted by --row-weights).
    #[arg(long, value_enum)]
    row_schedule: Option<RowSchedule>,
    /// ppo-mw: each row's marginal weight is the candidate of its cell with the largest Delta
    /// (delta, the paper's) or with the largest own weight w_i (own-weight, PPO_CCS's rule).
    #[arg(long, value_enum)]
    marginal_rule: Option<MarginalRule>,
    /// ppo-mw with --marginal-rule delta: only candidates whose own weight w_i is at least this
    /// floor in [0, 1] compete on Delta (none: the largest w_i). 0 is the paper's rule.
    #[arg(long)]
    marginal_floor: Option<f64>,
    /// Hold the rate objectives (reported per step: lvel, qctrl, qim) through a termination
    /// (r + gamma V(s_t)) instead of ending them there, so that a fall does not end the costs.
    #[arg(long)]
    rates_continue_at_termination: bool,
    /// ppo-mw / ppo-ccs: the units of W and AOLS's value vectors: original (each objective's
    /// own units) or normalised (the critics' units).
    #[arg(long, value_enum)]
    value_units: Option<ValueUnits>,
    /// Env groups of the rollout (must divide --num-envs): 1 steps every env together;
    /// G > 1 runs G groups on the worker threads with no barrier between their steps
    /// (faster; other numbers, which depend on G and never on --threads; docs/TRAINING.md).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    env_groups: Option<u64>,
    /// ppo-mw: AOLS keeps the visited weights of the last N updates (the newest N x I), so an
    /// AOLS step's cost stops growing with the run; 0 keeps all (the paper's unbounded AOLS;
    /// docs/TRAINING.md, "Bounded AOLS").
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    aols_window: Option<u64>,
    /// ppo-mw: the solver of AOLS's optimistic bounds: simplex (a dense simplex on the bound's
    /// dual) or clarabel (the interior-point solver of every run before the choice;
    /// docs/TRAINING.md, "Bounded AOLS").
    #[arg(long, value_enum)]
    aols_solver: Option<LpSolver>,
    /// ppo-mw with a window: keep the extreme weights e_i (the first visited) beyond it, so
    /// every optimistic bound stays finite: true or false (every run before the flag;
    /// docs/TRAINING.md, "Bounded AOLS").
    #[arg(long, action = clap::ArgAction::Set)]
    aols_pin_extremes: Option<bool>,
    /// The objective to maximise (humanoid: mel, mer, lvel, qctrl, qim; humanoid-standup:
    /// standup, qctrl, qim; mo-humanoid: velocity, energy; or the label the tables print, e.g.
    /// MER, in any case).
    #[arg(long)]
    objective: Option<String>,
    /// Total env steps.
    #[arg(long = "steps", value_name = "STEPS", value_parser = clap::value_parser!(u64).range(1..))]
    total_steps: Option<u64>,
    /// Seed of everything random in the run: network initialisation, env resets, minibatches.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads stepping the envs (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    threads: Option<u64>,
    /// Parallel envs.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    num_envs: Option<u64>,
    /// Steps per env per update.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    num_steps: Option<u64>,
    /// Discount factor of the returns and of GAE.
    #[arg(long)]
    gamma: Option<f64>,
    /// GAE's lambda (1: Monte Carlo returns, 0: one-step TD).
    #[arg(long)]
    gae_lambda: Option<f64>,
    /// Adam's learning rate at the first update (annealed linearly to 0 unless --no-anneal-lr).
    #[arg(long)]
    learning_rate: Option<f32>,
    /// Keep the learning rate constant instead of annealing it linearly to 0.
    #[arg(long)]
    no_anneal_lr: bool,
    /// Passes over each update's batch.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1000))]
    update_epochs: Option<u64>,
    /// Minibatches each pass splits the batch into.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    num_minibatches: Option<u64>,
    /// PPO's clip range of the probability ratio.
    #[arg(long)]
    clip_coef: Option<f32>,
    /// Clip the value loss around the old values.
    #[arg(long)]
    clip_vloss: bool,
    /// Weight of the entropy bonus in the actor's loss.
    #[arg(long)]
    ent_coef: Option<f32>,
    /// Weight of the value loss.
    #[arg(long)]
    vf_coef: Option<f32>,
    /// Largest global norm of a gradient step (clipped above it).
    #[arg(long)]
    max_grad_norm: Option<f32>,
    /// Do not standardise advantages per minibatch.
    #[arg(long)]
    no_norm_adv: bool,
    /// Normalised observations are clipped to +-this.
    #[arg(long)]
    obs_clip: Option<f32>,
    /// Normalised rewards are clipped to +-this.
    #[arg(long)]
    reward_clip: Option<f32>,
    /// Actor hidden sizes, comma-separated.
    #[arg(long, value_parser = parse_sizes)]
    actor_hidden: Option<Sizes>,
    /// Critic hidden sizes, comma-separated.
    #[arg(long, value_parser = parse_sizes)]
    critic_hidden: Option<Sizes>,
    /// relu (paper) or tanh.
    #[arg(long, value_parser = parse_activation)]
    activation: Option<Activation>,
    /// Initial log std of the Gaussian actor.
    #[arg(long, allow_negative_numbers = true)]
    init_log_std: Option<f32>,
    /// Adam's epsilon.
    #[arg(long)]
    adam_eps: Option<f32>,
    /// Checkpoint every this many updates (and at the end).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    checkpoint_every: Option<u64>,
}

/// Flags of `train`: the hyperparameters, and where the run goes.
#[derive(clap::Args, Debug)]
struct TrainArgs {
    #[command(flatten)]
    config: ConfigFlags,
    /// The run folder to create.
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Print the configuration this command would train with (config.json's JSON) and stop:
    /// nothing is trained or written.
    #[arg(long)]
    print_config: bool,
    /// With --print-config: fail (exit 1, naming each differing field) unless FILE, a
    /// config.json, is of this configuration. Compared as `summary` compares the seeds of one
    /// method (FILE read as the trainer reads it, the thread count and the fields this
    /// algorithm never reads left out), the seed included. The matrix runner's resume check.
    #[arg(long, value_name = "FILE", requires = "print_config")]
    same_as: Vec<PathBuf>,
    /// As --same-as, the seed left out: FILE is another seed of this method (the matrix
    /// runner's check before it trains a new seed of a label).
    #[arg(long, value_name = "FILE", requires = "print_config")]
    same_method_as: Vec<PathBuf>,
    /// Also write every metric of metrics.jsonl as TensorBoard scalars into this folder, as
    /// the run goes (`tensorboard --logdir DIR`; tags in docs/TRAINING.md).
    #[arg(long)]
    tensorboard: Option<PathBuf>,
}

#[derive(Clone, Debug)]
struct Sizes(Vec<usize>);

#[derive(Clone, Debug)]
struct Weights(Vec<f64>);

/// `pick`'s members of a front: a description and, for a preference-conditioned policy, the
/// preference to set.
type PickMembers = Vec<(String, Option<Vec<f64>>)>;

/// `eval --preferences FILE`: `[[w...], ...]` or `{"weights": [[w...], ...]}`, each weight
/// non-negative and finite, at least one preference.
fn read_preferences(file: &Path) -> Result<Vec<Vec<f64>>, Failure> {
    let bad = |m: String| Failure::Input(format!("--preferences {}: {m}", file.display()));
    let text = mow_train::text::read_text(file, mow_train::text::MAX_INPUT_BYTES)
        .map_err(|e| bad(format!("cannot read it: {e}")))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let rows = v.get("weights").unwrap_or(&v);
    let list: Vec<Vec<f64>> = serde_json::from_value(rows.clone())
        .map_err(|_| bad("expected [[w1, ..., wI], ...] or {\"weights\": [[...], ...]}".into()))?;
    if list.is_empty() {
        return Err(bad("no preferences".into()));
    }
    if let Some((i, _)) = list.iter().enumerate().find(|(_, w)| w.iter().any(|x| !x.is_finite() || *x < 0.0)) {
        return Err(bad(format!("preference {i} has a negative or non-finite weight")));
    }
    Ok(list)
}

fn parse_weights(s: &str) -> Result<Weights, String> {
    s.split(',')
        .map(|t| match t.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
            _ => Err(format!("'{t}' is not a non-negative weight")),
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Weights)
}

#[derive(Clone, Debug)]
struct Anchors(Vec<Vec<f64>>);

fn parse_anchors(s: &str) -> Result<Anchors, String> {
    s.split(';')
        .filter(|w| !w.trim().is_empty())
        .map(|w| parse_weights(w).map(|w| w.0))
        .collect::<Result<_, _>>()
        .map(Anchors)
}

fn parse_sizes(s: &str) -> Result<Sizes, String> {
    s.split(',')
        .map(|t| match t.trim().parse::<usize>() {
            Ok(k) if (1..=1024).contains(&k) => Ok(k),
            _ => Err(format!("'{t}' is not a layer size (1..=1024)")),
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Sizes)
}

fn parse_activation(s: &str) -> Result<Activation, String> {
    [Activation::Relu, Activation::Tanh]
        .into_iter()
        .find(|a| a.name() == s)
        .ok_or_else(|| format!("'{s}' is not an activation (relu or tanh)"))
}

impl ConfigFlags {
    /// The preset's configuration for this env and algorithm, with every given flag on it.
    fn config(&self) -> Result<PpoConfig, String> {
        let env = Robot::resolve(&self.env, &self.env_arg).map_err(|e| e.to_string())?;
        PpoConfig::validate_robot_defaults(env).map_err(|e| e.to_string())?;
        let mut c = PpoConfig::preset(self.preset, env, self.algo);
        if let Some(o) = &self.objective {
            // The name or the label the tables print (MER, QCtrl, ...), in any case.
            let known =
                env.objectives().iter().find(|k| k.name.eq_ignore_ascii_case(o) || k.label.eq_ignore_ascii_case(o));
            c.objective = known.map_or_else(|| o.clone(), |k| k.name.to_string());
        }
        // Counts arrive as u64 (clap's ranged parser) and are usize in the configuration.
        let count = |v: u64| v as usize;
        macro_rules! given {
            ($($field:ident),* $(,)?) => {$( if let Some(v) = self.$field { c.$field = v; } )*};
            ($conv:ident: $($field:ident),* $(,)?) => {$( if let Some(v) = self.$field { c.$field = $conv(v); } )*};
        }
        given!(total_steps, seed, gamma, gae_lambda, learning_rate, clip_coef, ent_coef, vf_coef, max_grad_norm);
        given!(obs_clip, reward_clip, activation, init_log_std, adam_eps, aols_eps, w_beta, marginal_rule);
        given!(marginal_floor, row_schedule, value_units, aols_solver, aols_pin_extremes, pref_alpha, pref_input);
        given!(pref_mix);
        given!(count: threads, num_envs, num_steps, update_epochs, num_minibatches, checkpoint_every, max_values);
        given!(count: stop_after_converged, env_groups, aols_window);
        for (flag, field) in [
            (self.whole_batch_rows, &mut c.whole_batch_rows),
            (self.clip_vloss, &mut c.clip_vloss),
            (self.rates_continue_at_termination, &mut c.rates_continue_at_termination),
        ] {
            if flag {
                *field = true;
            }
        }
        if self.no_anneal_lr {
            c.anneal_lr = false;
        }
        if self.no_norm_adv {
            c.norm_adv = false;
        }
        if let Some(h) = &self.actor_hidden {
            c.actor_hidden = h.0.clone();
        }
        if let Some(h) = &self.critic_hidden {
            c.critic_hidden = h.0.clone();
        }
        if let Some(w) = &self.weights {
            c.weights = Some(w.0.clone());
        }
        if let Some(w) = &self.row_weights {
            c.row_weights = Some(w.0.clone());
        }
        if let Some(a) = &self.pref_anchors {
            c.pref_anchors = Some(a.0.clone());
        }
        Ok(c)
    }

    /// The flags that only one algorithm reads, refused for the others (the configuration
    /// would record a value the run ignores).
    fn check_algo(&self, config: &PpoConfig) -> Result<(), Failure> {
        if config.algo != Algo::PpoMw && config.aols_window != 0 {
            return Err(Failure::Input(
                "--aols-window is for --algo ppo-mw (no other algorithm solves an optimistic bound)".into(),
            ));
        }
        if config.algo != Algo::PpoPref
            && (self.pref_alpha.is_some()
                || self.pref_input.is_some()
                || self.pref_mix.is_some()
                || self.pref_anchors.is_some())
        {
            return Err(Failure::Input(
                "--pref-alpha, --pref-input, --pref-mix and --pref-anchors are for --algo ppo-pref (no other algorithm draws preferences)"
                    .into(),
            ));
        }
        if config.algo != Algo::PpoMw && (self.aols_solver.is_some() || self.aols_pin_extremes.is_some()) {
            return Err(Failure::Input(
                "--aols-solver and --aols-pin-extremes are for --algo ppo-mw (no other algorithm solves an optimistic bound)"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// `--help` of `train` and `bench-train` with each hyperparameter's default, read from the
/// presets themselves (PpoConfig::preset), so that help and training cannot disagree: "[default:
/// 512 on humanoid; 2048 on humanoid-standup, mo-humanoid; --preset paper: 2048]".
fn help_with_defaults(cmd: clap::Command) -> clap::Command {
    let shown = |c: &PpoConfig| serde_json::to_value(c).expect("a configuration serialises");
    // PPO_MW's presets: the only algorithm that reads every field (the AOLS bound included).
    // The paper's robots (another robot's file may set its own defaults, `[training]`:
    // `train --env E --print-config` shows them).
    let robots: Vec<Robot> =
        ["humanoid", "humanoid-standup", "mo-humanoid"].iter().filter_map(|n| Robot::shipped(n).ok()).collect();
    if robots.is_empty() {
        return cmd;
    }
    let default: Vec<(Robot, serde_json::Value)> =
        robots.iter().map(|&e| (e, shown(&PpoConfig::preset(Preset::Default, e, Algo::PpoMw)))).collect();
    let paper: Vec<serde_json::Value> =
        robots.iter().map(|&e| shown(&PpoConfig::preset(Preset::Paper, e, Algo::PpoMw))).collect();
    // The `pref_*` flags are ppo-pref's: their defaults are read from its presets.
    let default_pref: Vec<(Robot, serde_json::Value)> =
        robots.iter().map(|&e| (e, shown(&PpoConfig::preset(Preset::Default, e, Algo::PpoPref)))).collect();
    let paper_pref: Vec<serde_json::Value> =
        robots.iter().map(|&e| shown(&PpoConfig::preset(Preset::Paper, e, Algo::PpoPref))).collect();
    // A float field is an f32 widened to f64 in the JSON (3e-4 reads 0.0003000000142492354):
    // shown as the f32 it is, in its shortest form.
    let number = |x: &serde_json::Value| match x.as_f64() {
        Some(f) if x.is_f64() && (f as f32) as f64 == f => format!("{}", f as f32),
        _ => x.to_string(),
    };
    let text = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "none".to_string(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(xs) => xs.iter().map(number).collect::<Vec<_>>().join(","),
        other => number(other),
    };
    let decorate = |sub: clap::Command| {
        let ids: Vec<String> = sub.get_arguments().map(|a| a.get_id().to_string()).collect();
        ids.into_iter().fold(sub, |sub, id| {
            let key = id.as_str();
            let (default, paper) =
                if key.starts_with("pref_") { (&default_pref, &paper_pref) } else { (&default, &paper) };
            // Not a hyperparameter; a choice with clap's own default (env, algo); one whose help
            // says its default (threads: all cores); or one unset by default (weights).
            if matches!(key, "threads" | "env" | "env_arg" | "algo")
                || default[0].1.get(key).is_none_or(|v| v.is_null())
            {
                return sub;
            }
            let mut groups: Vec<(String, Vec<&str>)> = Vec::new();
            for (env, cfg) in default.iter() {
                let v = text(&cfg[key]);
                match groups.iter_mut().find(|g| g.0 == v) {
                    Some(g) => g.1.push(env.name()),
                    None => groups.push((v, vec![env.name()])),
                }
            }
            let mut note = if groups.len() == 1 {
                groups[0].0.clone()
            } else {
                groups.iter().map(|(v, envs)| format!("{v} on {}", envs.join(", "))).collect::<Vec<_>>().join("; ")
            };
            let paper_values: Vec<String> = paper.iter().map(|c| text(&c[key])).collect();
            if paper.iter().zip(default.iter()).any(|(p, d)| p[key] != d.1[key]) {
                let mut uniq = paper_values.clone();
                uniq.dedup();
                note += &format!("; --preset paper: {}", uniq.join(" / "));
            }
            sub.mut_arg(key, |a| {
                let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
                let sep = if help.is_empty() { "" } else { " " };
                a.help(format!("{help}{sep}[default: {note}]"))
            })
        })
    };
    cmd.mut_subcommand("train", decorate).mut_subcommand("bench-train", decorate)
}

// TrainArgs is large (every hyperparameter) and parsed once per process: no Box needed.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Train a policy; writes config.json, metrics.jsonl and checkpoint.json into --out.
    Train(TrainArgs),
    /// Continue a run from its last checkpoint.
    Resume {
        /// The run folder (written by `mow-train train`).
        #[arg(long)]
        run: PathBuf,
        /// As train's --tensorboard: the resumed updates go to a new event file there.
        #[arg(long)]
        tensorboard: Option<PathBuf>,
        /// Train to this many env steps in all instead of the run's own --steps: more extends
        /// a run, a finished one too (the learning rate's annealing then runs to the new end).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        steps: Option<u64>,
    },
    /// TensorBoard event files of a run's metrics.jsonl, afterwards (the scalars
    /// `train --tensorboard` writes as it goes).
    Tensorboard {
        /// The run folder (written by `mow-train train`).
        #[arg(long)]
        run: PathBuf,
        /// The folder for the event file (a new file each time; nothing is replaced).
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate the deterministic policy of a run (its last checkpoint) or of a blob.
    Eval {
        /// The run folder (written by `mow-train train`).
        #[arg(long, conflicts_with = "blob", required_unless_present = "blob")]
        run: Option<PathBuf>,
        /// The policy blob (written by `mow-train export`).
        #[arg(long)]
        blob: Option<PathBuf>,
        /// Evaluation episodes.
        #[arg(long, default_value_t = EVAL_EPISODES, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        episodes: u64,
        /// Episode e is reset with seed + e.
        #[arg(long, default_value_t = EVAL_SEED)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        threads: Option<u64>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// One weight per objective (comma-separated, non-negative, summing to 1): the
        /// preference a preference-conditioned policy (`--algo ppo-pref`) acts on, or the one a
        /// set of policies selects by. A single plain policy refuses it.
        #[arg(long, value_parser = parse_weights)]
        preference: Option<Weights>,
        /// A JSON file of preferences, `[[w1, ..., wI], ...]` or `{"weights": [[...], ...]}`:
        /// a preference-conditioned policy (or a set) evaluated at each on the same episodes,
        /// a front; `--json` prints `{"env", "episodes", "front": [{"preference", ...eval}]}`.
        #[arg(long, conflicts_with = "preference")]
        preferences: Option<PathBuf>,
    },
    /// Write the policy blob of a run's last checkpoint (format v1), or of several runs and/or
    /// int8 networks (format v2, a set the controller selects from at run time).
    Export {
        /// A run folder; repeat for a set of several policies (e.g. a linear front plus PPO_MW).
        #[arg(long, required = true)]
        run: Vec<PathBuf>,
        /// The blob file to write.
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing output file (without it an existing file is refused, exit 2).
        #[arg(long)]
        force: bool,
        /// Sign the blob with this secret key (`mow.key` from `keygen`).
        #[arg(long)]
        sign: Option<PathBuf>,
        /// Store every network as int8 (integer-only hidden layers; ReLU policies only).
        #[arg(long, value_parser = ["int8"])]
        quantize: Option<String>,
        /// Closed-loop steps of the f32 policy that calibrate the int8 scales (reset seeds 2000...).
        #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
        calibration_steps: u64,
        /// Held-out closed-loop steps (reset seeds 3000...) on which int8 and f32 actions are
        /// compared and the largest difference printed; 0 skips the comparison.
        #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(0..=10_000_000))]
        check_steps: u64,
        /// Episodes (reset seeds 1000...) that measure each policy's evaluated objective vector;
        /// default 20 for a set of several policies, 0 for one.
        #[arg(long, value_parser = clap::value_parser!(u64).range(0..=100_000))]
        eval_episodes: Option<u64>,
        /// Worker threads of that evaluation (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        threads: Option<u64>,
        /// Blob format version: 1 (one f32 policy; the default when it can hold the request), 2
        /// (a set; the default for int8 or several runs), 3 (preference-conditioned; their
        /// default) or 4 (any of them, tensors aligned and in the order of the Cortex-M4F
        /// kernels; docs/BLOB_FORMAT.md).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=4))]
        format_version: Option<u16>,
        /// `blob` (for mow-policy) or `onnx` (the actor with its normaliser and action clip, for
        /// onnxruntime, tract and other ONNX tools; one f32 policy).
        #[arg(long, value_enum, default_value_t = ExportFormat::Blob)]
        format: ExportFormat,
    },
    /// Make an Ed25519 key pair for signing blobs: DIR/mow.key (secret, mode 0600) and DIR/mow.pub.
    Keygen {
        /// The folder the key pair is written into (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Replace a key pair already in DIR (its blobs then verify only against the old
        /// mow.pub; without it an existing key is refused, exit 2).
        #[arg(long)]
        force: bool,
    },
    /// Replay a Gymnasium-recorded fixture and report the largest relative deviation per field.
    Replay {
        /// The fixture JSON (format of shared/fixtures, documented in docs/ENVIRONMENTS.md).
        #[arg(long)]
        fixture: PathBuf,
        /// Largest allowed |got - want| / max(1, |want|); above it the command exits 1.
        #[arg(long, default_value_t = fixture::TOLERANCE)]
        tolerance: f64,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Env steps/s with random actions and resets, beside raw mj_step throughput in the same run.
    BenchEnv {
        /// humanoid, humanoid-standup or mo-humanoid.
        /// The robot (as train's --env).
        #[arg(long, default_value = "humanoid")]
        env: String,
        /// A constructor keyword of the robot, key=value (repeatable).
        #[arg(long = "env-arg", value_parser = parse_env_arg)]
        env_arg: Vec<(String, String)>,
        /// Thread counts to measure, comma-separated (default: 1 and all cores).
        #[arg(long, value_parser = parse_threads)]
        threads: Option<ThreadList>,
        /// Env steps per thread in one timed run.
        #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Interleaved repetitions (env, raw, env, raw, ...); medians are reported.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        reps: u64,
        /// Seed of the env resets and the random actions.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object ({"rows": [...]}) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Latency of `act` and of the objective monitor of one or more blobs (e.g. f32 beside int8)
    /// through mow-policy on one core, on real observations of the first blob's closed loop.
    BenchBlob {
        /// A blob; repeat to compare (rounds alternate between them).
        #[arg(long, required = true)]
        blob: Vec<PathBuf>,
        /// Observations per round (reset seeds 1000...).
        #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        observations: u64,
        /// Rounds, alternating between the blobs; the median round of each is reported.
        #[arg(long, default_value_t = 9, value_parser = clap::value_parser!(u64).range(1..=1000))]
        rounds: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Training throughput (rollout + update) beside raw physics on the same cores, one run.
    BenchTrain {
        /// The configuration measured: train's flags, the env's training defaults unless told
        /// otherwise.
        #[command(flatten)]
        config: ConfigFlags,
        /// Measured updates (one more runs first as warm-up).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=1000))]
        updates: u64,
        /// ppo-mw: fill AOLS with the state of N past updates (N x I visited weights on a walk
        /// of W's rows, and S) before timing, as a run N updates long would have it.
        #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=100_000))]
        aols_history: u64,
        /// Continue from this run's last checkpoint (policy, normalisers, optimiser, AOLS, and
        /// its configuration) and measure its next updates beside the raw replay of their own
        /// actions: the regime a long run spends its time in. Only --threads, --updates and
        /// --json apply; the checkpoint is read, never written.
        #[arg(long)]
        from_run: Option<PathBuf>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// PNG figures (learning curves, W heatmaps, W over training, Delta_r, radar) and a markdown
    /// table of the evaluated objectives, for one or more run folders of one env.
    Report {
        /// Run folders written by `train`, each optionally as METHOD=DIR (the name the run is
        /// pooled under in the per-method table and the radar chart; default: its algorithm).
        #[arg(required = true)]
        runs: Vec<String>,
        /// Folder for the figures and table.md.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Replace the figures and table.md of an earlier report in --out (without it a folder
        /// holding .png or .md files is refused, exit 2).
        #[arg(long)]
        force: bool,
        /// Evaluation episodes per run (seeds --seed + e).
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=10_000))]
        episodes: u64,
        /// Evaluation episode e is reset with seed + e.
        #[arg(long, default_value_t = EVAL_SEED)]
        seed: u64,
    },
    /// Linear support of a value set: undominated vectors and every corner weight with V*_S,
    /// V_US and Delta. Input: {"values": [[...]], "visited": [{"w": [...], "u": x}], "eps": e}.
    Ccs {
        /// The JSON input file (its format is in docs/COMMANDS.md).
        #[arg(long)]
        input: PathBuf,
    },
    /// The member of a front with the best utility w . v for your weights: a set blob's policy
    /// (run it with `firmware-sim run --preference w`), the preference to set on a
    /// preference-conditioned policy (a front from `eval --preferences --json`), or a point of a
    /// `pareto` input (docs/BENCHMARK.md, "Picking a policy").
    Pick {
        /// A set blob, an `eval --preferences --json` output, or a `pareto` input.
        #[arg(long)]
        front: PathBuf,
        /// One weight per objective (comma-separated, non-negative).
        #[arg(long, value_parser = parse_weights)]
        weights: Weights,
        /// Judge the eval output's discounted returns (gamma 0.99) instead of the plain sums.
        #[arg(long)]
        discounted: bool,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The Pareto yardstick of a set of objective vectors (every objective maximised): the
    /// undominated points, the exact hypervolume above the reference and the expected utility.
    /// Input: {"points": [[...]], "reference": [...], "utility_weights": [[...]] (optional)}.
    Pareto {
        /// The JSON input file (its format is in docs/COMMANDS.md).
        #[arg(long)]
        input: PathBuf,
        /// Print {"undominated": [...], "hypervolume": x, "eum": x or null}.
        #[arg(long)]
        json: bool,
    },
    /// The Pareto yardstick over the committed experiment matrix (no retraining): writes
    /// summary.json (methods, per-seed evaluations, front, hypervolumes, dominance), and
    /// optionally the markdown tables and the front's 2-D projections.
    Summary {
        /// The matrix folder: reference.json and ENV/LABEL/{config,eval,metrics}_seedS.*.
        #[arg(long, default_value = "docs/results/matrix")]
        results: PathBuf,
        /// The summary JSON file to write.
        #[arg(long, default_value = "docs/results/summary.json")]
        out: PathBuf,
        /// Also write the markdown tables here.
        #[arg(long)]
        markdown: Option<PathBuf>,
        /// Also write the 2-D projections (PNG) into this folder.
        #[arg(long)]
        figures: Option<PathBuf>,
        /// Replace existing output files (summary is a regeneration: the refresh scripts pass
        /// it; without it an existing --out, --markdown or figure is refused, exit 2).
        #[arg(long)]
        force: bool,
    },
    /// An experiment matrix from a plan file (docs/SWEEP.md): every cell trained and evaluated,
    /// N at a time locally or as a Slurm job array; resumable; --status and --collect.
    Sweep {
        /// The plan (JSON); copied to OUT/plan.json on first use. Not needed with --status or
        /// --collect.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// The sweep folder: plan.json, cells/NAME/{run,eval.json}, logs/.
        #[arg(long)]
        out: PathBuf,
        /// local (cells run here, --jobs at a time) or slurm (a job array submitted with sbatch).
        #[arg(long, value_enum, default_value_t = scheduler::Scheduler::Local)]
        scheduler: scheduler::Scheduler,
        /// Cells at a time with the local scheduler (default: cores / the plan's threads).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        jobs: Option<u64>,
        /// Train (or resume) and evaluate this one cell, here (what each Slurm task runs).
        #[arg(long)]
        cell: Option<String>,
        /// slurm: write OUT/sweep.sbatch but do not submit it.
        #[arg(long)]
        dry_run: bool,
        /// slurm: one more `#SBATCH` line (e.g. --partition=short, --time=02:00:00); repeatable.
        #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
        sbatch_arg: Vec<String>,
        /// Print each cell's state: done, running, failed (with the log's last line), not started.
        #[arg(long)]
        status: bool,
        /// Merge every evaluated cell into OUT/results.json.
        #[arg(long)]
        collect: bool,
        /// --status as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print a policy blob's header, dims, objectives, W, provenance and integrity.
    Inspect {
        /// The blob file (or, with --env, none: the robot is described instead).
        #[arg(required_unless_present = "env")]
        file: Option<PathBuf>,
        /// Describe a robot instead of a blob: its keywords, its observation layout by name,
        /// its objectives and its identity (docs/ROBOTS.md).
        #[arg(long, conflicts_with = "file")]
        env: Option<String>,
        /// A constructor keyword of the robot of --env, key=value (repeatable).
        #[arg(long = "env-arg", value_parser = parse_env_arg, requires = "env")]
        env_arg: Vec<(String, String)>,
        /// Print one JSON object instead of the table (also for an invalid blob: "valid": false).
        #[arg(long)]
        json: bool,
        /// Verify the blob's signature against this public key (`mow.pub`); exit 2 if it fails.
        #[arg(long)]
        public_key: Option<PathBuf>,
    },
    /// Write a blob with random weights (the paper's network sizes, identity W): exercises the
    /// blob path end to end; it is not a trained policy.
    ExportRandom {
        /// The robot (as train's --env).
        #[arg(long, default_value = "humanoid")]
        env: String,
        /// A constructor keyword of the robot, key=value (repeatable).
        #[arg(long = "env-arg", value_parser = parse_env_arg)]
        env_arg: Vec<(String, String)>,
        /// Seed of the random weights.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The blob file to write.
        #[arg(long)]
        out: PathBuf,
        /// Sign the blob with this secret key (`mow.key` from `keygen`).
        #[arg(long)]
        sign: Option<PathBuf>,
        /// The shape `--algo ppo-pref` trains: the networks take the observation and then one
        /// preference weight per objective (a format-3 blob).
        #[arg(long)]
        preference_conditioned: bool,
        /// Write format version 4 (tensors aligned, in the Cortex-M4F kernels' order) instead
        /// of 1 (or 3 with --preference-conditioned).
        #[arg(long, value_parser = clap::value_parser!(u16).range(4..=4))]
        format_version: Option<u16>,
        /// Replace an existing output file (without it an existing file is refused, exit 2).
        #[arg(long)]
        force: bool,
    },
    /// Re-encode a blob as another format version: the same policies and numbers (version 4:
    /// every tensor aligned and in the Cortex-M4F kernels' order). A signed blob loses its
    /// signature unless --sign signs the new one.
    Convert {
        /// The blob to read.
        #[arg(long)]
        blob: PathBuf,
        /// The blob file to write.
        #[arg(long)]
        out: PathBuf,
        /// The version to write (4).
        #[arg(long, value_parser = clap::value_parser!(u16).range(4..=4))]
        format_version: u16,
        /// Sign the new blob with this secret key (`mow.key` from `keygen`).
        #[arg(long)]
        sign: Option<PathBuf>,
        /// Replace an existing output file (without it an existing file is refused, exit 2).
        #[arg(long)]
        force: bool,
    },
    /// Roll out random actions for whole episodes and report every objective's episode metric.
    Rollout {
        /// The robot (as train's --env).
        #[arg(long, default_value = "humanoid")]
        env: String,
        /// A constructor keyword of the robot, key=value (repeatable).
        #[arg(long = "env-arg", value_parser = parse_env_arg)]
        env_arg: Vec<(String, String)>,
        /// Episodes of the uniform-random policy.
        #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..))]
        episodes: u64,
        /// Number of environments stepped together.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=4096))]
        envs: u64,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        threads: Option<u64>,
        /// Episode e is reset with seed + e.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// `export --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormat {
    /// A mow policy blob, for mow-policy (docs/BLOB_FORMAT.md).
    Blob,
    /// An ONNX model of the actor with its normaliser and action clip (one f32 policy).
    Onnx,
}

enum Failure {
    /// A check failed or the run failed (exit 1).
    Run(String),
    /// Bad input (exit 2).
    Input(String),
    /// A run stopped by a signal after saving itself (exit 128 + the signal: 130 for SIGINT,
    /// 143 for SIGTERM, as a shell reports it).
    Stopped(String, u8),
}

impl From<EnvError> for Failure {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::Robot(_) => Failure::Input(e.to_string()),
            _ => Failure::Run(e.to_string()),
        }
    }
}

impl From<TrainError> for Failure {
    fn from(e: TrainError) -> Self {
        match e {
            TrainError::Config(_) | TrainError::Refused(_) => Failure::Input(e.to_string()),
            TrainError::Env(inner) => inner.into(),
            TrainError::Interrupted { signal, .. } => {
                Failure::Stopped(e.to_string(), if signal == "SIGTERM" { 143 } else { 130 })
            }
            other => Failure::Run(other.to_string()),
        }
    }
}

impl From<SweepError> for Failure {
    fn from(e: SweepError) -> Self {
        match e {
            SweepError::Plan(m) => Failure::Input(m),
            other => Failure::Run(other.to_string()),
        }
    }
}

/// `train`'s parser on `args`, for the plan's checks: the first line of clap's complaint.
fn parse_train(args: &[String]) -> Result<TrainArgs, String> {
    let argv = ["mow-train", "train"].into_iter().map(String::from).chain(args.iter().cloned());
    match Cli::try_parse_from(argv) {
        Ok(Cli { command: Command::Train(t) }) => Ok(t),
        Ok(_) => Err("not a train command".into()),
        Err(e) => {
            let text = e.to_string();
            Err(text.lines().next().unwrap_or("").trim_start_matches("error: ").to_string())
        }
    }
}

fn blob_of_run(run: &std::path::Path) -> Result<Vec<u8>, Failure> {
    runs::export_blob(run).map_err(|e| Failure::Input(e.to_string()))
}

impl From<FixtureError> for Failure {
    fn from(e: FixtureError) -> Self {
        match e {
            FixtureError::Env(inner) => inner.into(),
            other => Failure::Input(other.to_string()),
        }
    }
}

use mow_train::run::cores;

use mow_train::report::{summary, tensorboard};

/// `--tensorboard DIR` of train and resume: every update's metrics as scalars. A write that
/// fails (disk full) is said once on stderr and the training goes on: metrics.jsonl has them.
struct TbSink(Option<tensorboard::EventWriter>);

impl TbSink {
    fn open(dir: Option<&std::path::Path>) -> Result<TbSink, Failure> {
        match dir {
            None => Ok(TbSink(None)),
            Some(d) => tensorboard::EventWriter::create(d)
                .map(|w| TbSink(Some(w)))
                .map_err(|e| Failure::Input(format!("--tensorboard {}: {e}", d.display()))),
        }
    }

    fn add(&mut self, m: &mow_train::algo::ppo::UpdateMetrics) {
        let Some(w) = &mut self.0 else { return };
        let line = serde_json::to_value(m).unwrap_or_default();
        if let Err(e) = w.add_line(&line, tensorboard::now_s()) {
            eprintln!("warning: {}: {e}; no more TensorBoard events (metrics.jsonl has them)", w.path().display());
            self.0 = None;
        }
    }
}

/// `--sign KEY` of `export` and `export-random`: the blob with its signature trailer appended.
fn signed(blob: Vec<u8>, key: Option<&std::path::Path>) -> Result<Vec<u8>, Failure> {
    match key {
        None => Ok(blob),
        Some(k) => keys::sign(&blob, &keys::read_secret(k).map_err(Failure::Input)?).map_err(Failure::Input),
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Replay { fixture: path, tolerance, json } => {
            if !(tolerance.is_finite() && tolerance >= 0.0) {
                return Err(Failure::Input(format!(
                    "--tolerance {tolerance}: a tolerance is a finite number >= 0 (the largest relative deviation allowed)"
                )));
            }
            let report = fixture::replay(&path)?;
            if json {
                println!("{}", report.to_json(tolerance));
            } else {
                print!("{}", report.to_table(tolerance));
            }
            if !report.passed(tolerance) {
                return Err(Failure::Run(format!(
                    "replay of {} deviates by {:.3e}, above the tolerance {tolerance:e}",
                    path.display(),
                    report.max_deviation()
                )));
            }
            Ok(())
        }
        Command::BenchEnv { env, env_arg, threads, steps, reps, seed, json } => {
            let env = robot_of(&env, &env_arg)?;
            let mut counts = threads.map(|t| t.0).unwrap_or_else(|| vec![1, cores()]);
            counts.dedup();
            let rows = bench::bench_env(env, &counts, steps, reps as usize, seed)?;
            if json {
                println!("{}", serde_json::json!({ "env": env.name(), "rows": rows }));
            } else {
                print!("{}", bench::env_table(env, steps, reps, &rows));
            }
            Ok(())
        }
        Command::BenchBlob { blob, observations, rounds, json } => {
            let mut blobs = Vec::new();
            for b in &blob {
                let bytes = mow_train::text::read_bounded(b, mow_train::text::MAX_BLOB_BYTES)
                    .map_err(|e| Failure::Input(format!("cannot read blob {}: {e}; check the path", b.display())))?;
                blobs.push((b.display().to_string(), bytes));
            }
            let rows = bench::bench_blobs(&blobs, observations as usize, rounds as usize).map_err(Failure::Input)?;
            if json {
                println!("{}", serde_json::json!({ "observations": observations, "rounds": rounds, "blobs": rows }));
            } else {
                println!("{observations} observations x {rounds} alternating rounds, one core, medians");
                println!("{:<48} {:>9} {:>6} {:>10} {:>12}", "blob", "bytes", "type", "act ns", "monitor ns");
                for r in &rows {
                    println!(
                        "{:<48} {:>9} {:>6} {:>10.0} {:>12.0}",
                        r.file, r.bytes, r.weights, r.act_ns, r.monitor_ns
                    );
                }
            }
            Ok(())
        }
        Command::BenchTrain { config: flags, updates, aols_history, from_run, json } => {
            if flags.total_steps.is_some() || flags.checkpoint_every.is_some() {
                return Err(Failure::Input(
                    "bench-train trains --updates (plus one warm-up) and writes no checkpoint: --steps and --checkpoint-every are train's".into(),
                ));
            }
            let c = flags.config().map_err(Failure::Input)?;
            flags.check_algo(&c)?;
            let r = if let Some(dir) = &from_run {
                // Every other flag would be silently ignored: the run's configuration is measured.
                let mut plain = PpoConfig::preset(Preset::Default, c.env, Algo::Ppo);
                plain.threads = c.threads;
                if c != plain || aols_history > 0 {
                    return Err(Failure::Input(
                        "--from-run measures the run's own configuration: only --threads, --updates and --json apply"
                            .into(),
                    ));
                }
                bench::bench_train_from_run(dir, updates as usize, flags.threads.map(|t| t as usize))?
            } else {
                c.validate()?;
                bench::bench_train(c, updates as usize, aols_history as usize)?
            };
            if json {
                println!("{}", serde_json::json!(r));
            } else {
                print!("{}", r.table(Robot::from_blob_id(&r.env).map_err(Failure::Run)?));
            }
            Ok(())
        }
        Command::Report { runs, out, episodes, seed, force } => {
            runs::check_output_dir(&out, &["png", "md"], force)?;
            let mut data = Vec::new();
            for r in &runs {
                // METHOD=DIR, unless the whole argument is an existing folder.
                let (method, dir) = match r.split_once('=') {
                    Some((m, d)) if !m.is_empty() && !std::path::Path::new(r).is_dir() => (Some(m), d),
                    _ => (None, r.as_str()),
                };
                let mut run = mow_train::report::load_run(std::path::Path::new(dir), episodes as usize, seed, cores())
                    .map_err(|e| Failure::Input(e.to_string()))?;
                if let Some(m) = method {
                    run.method = m.to_string();
                }
                data.push(run);
            }
            let files = mow_train::report::render(&out, &data).map_err(|e| match e {
                mow_train::report::ReportError::Input(m) => Failure::Input(m),
                other => Failure::Run(other.to_string()),
            })?;
            for f in files {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
        Command::Pick { front, weights, discounted, json } => {
            let bytes = mow_train::text::read_bounded(&front, mow_train::text::MAX_BLOB_BYTES)
                .map_err(|e| Failure::Input(format!("cannot read {}: {e}; check the path", front.display())))?;
            let bad = |m: String| Failure::Input(format!("{}: {m}", front.display()));
            // (points, per member: a description and the preference to set, if any)
            let (points, members): (Vec<Vec<f64>>, PickMembers) =
                match serde_json::from_slice::<serde_json::Value>(&bytes) {
                    Ok(v) if v.get("front").is_some() => {
                        let entries = v["front"].as_array().ok_or_else(|| bad("\"front\" is not a list".into()))?;
                        let env = v["env"].as_str().ok_or_else(|| bad("no \"env\"".into()))?;
                        let robot = mow_train::env::Robot::resolve(env, &[]).map_err(|e| bad(e.to_string()))?;
                        let keys: Vec<&str> = robot.objectives().iter().map(|o| o.name).collect();
                        let section = if discounted { "discounted" } else { "objectives" };
                        let mut pts = Vec::new();
                        let mut mem = Vec::new();
                        for (i, e) in entries.iter().enumerate() {
                            let obj = if discounted { &e["discounted"]["objectives"] } else { &e["objectives"] };
                            let p: Option<Vec<f64>> = keys.iter().map(|k| obj[*k]["mean"].as_f64()).collect();
                            pts.push(p.ok_or_else(|| bad(format!("entry {i} has no {section} means")))?);
                            let pref: Option<Vec<f64>> = serde_json::from_value(e["preference"].clone()).ok();
                            mem.push((format!("preference {i}"), pref));
                        }
                        (pts, mem)
                    }
                    Ok(v) => {
                        let pts: Vec<Vec<f64>> = serde_json::from_value(v["points"].clone()).map_err(|_| {
                            bad("expected {\"points\": [[...]], ...}, an eval --preferences output or a blob".into())
                        })?;
                        let names: Vec<String> = serde_json::from_value(v["members"].clone()).unwrap_or_default();
                        let mem = (0..pts.len())
                            .map(|i| (names.get(i).cloned().unwrap_or_else(|| format!("point {i}")), None))
                            .collect();
                        (pts, mem)
                    }
                    Err(_) => {
                        if discounted {
                            return Err(bad("--discounted needs an eval output; a blob carries its plain sums".into()));
                        }
                        let policy = eval::HostPolicy::from_blob(&bytes)
                            .map_err(|e| bad(format!("not JSON, and not a blob: {e}")))?;
                        let n = policy.policy_count();
                        let pts: Option<Vec<Vec<f64>>> = (0..n)
                            .map(|i| policy.evaluated(i).map(|e| e.iter().map(|&x| x as f64).collect()))
                            .collect();
                        let pts = pts.ok_or_else(|| {
                            bad("the blob carries no evaluated vectors (a single or preference-conditioned policy): \
                                 pick over `eval --preferences FILE --json` of it"
                                .into())
                        })?;
                        let w: Vec<String> = weights.0.iter().map(|x| format!("{x}")).collect();
                        let run = format!(
                            "firmware-sim run --blob {} --preference {} selects it",
                            front.display(),
                            w.join(",")
                        );
                        (pts, (0..n).map(|i| (format!("policy {i} of the set ({run})"), None)).collect())
                    }
                };
            let p = mow_train::report::pick::pick(&points, &weights.0).map_err(|e| bad(e.to_string()))?;
            let (member, preference) = members[p.index].clone();
            if json {
                println!(
                    "{}",
                    serde_json::json!({"index": p.index, "member": member, "preference": preference, "utility": p.utility,
                                       "point": p.point, "margin": p.margin, "members": points.len()})
                );
            } else {
                println!(
                    "{member} of {}: utility {:.6} (ahead of the next by {:.6}), vector {:?}",
                    points.len(),
                    p.utility,
                    p.margin,
                    p.point
                );
                if let Some(w) = preference {
                    let w: Vec<String> = w.iter().map(|x| format!("{x}")).collect();
                    println!("set the preference {} (firmware-sim run --preference {})", w.join(","), w.join(","));
                }
            }
            Ok(())
        }
        Command::Pareto { input, json } => {
            let text = mow_train::text::read_text(&input, mow_train::text::MAX_INPUT_BYTES)
                .map_err(|e| Failure::Input(format!("cannot read {}: {e}; check the path", input.display())))?;
            let inp = mow_train::report::pareto::ParetoInput::parse(&text)
                .map_err(|e| Failure::Input(format!("{}: {e}", input.display())))?;
            let rep = inp.report();
            if json {
                println!("{}", serde_json::to_string(&rep).expect("finite numbers serialise"));
            } else {
                print!("{}", rep.text(&inp));
            }
            Ok(())
        }
        Command::Summary { results, out, markdown, figures, force } => {
            if markdown.as_ref().is_some_and(|m| m == &out) {
                return Err(Failure::Input(format!("--out and --markdown are both {}: give two files", out.display())));
            }
            if out.starts_with(&results)
                && out.extension().is_some_and(|e| e == "json")
                && out
                    .file_name()
                    .is_some_and(|n| n == "benchmark.json" || n == "weights.json" || n == "reference.json")
            {
                return Err(Failure::Input(format!(
                    "--out {} is one of the inputs in {}",
                    out.display(),
                    results.display()
                )));
            }
            for path in std::iter::once(&out).chain(&markdown) {
                runs::check_output(path, force)?;
            }
            if let Some(dir) = &figures {
                runs::check_output_dir(dir, &["png"], force)?;
            }
            // A folder with benchmark.json is the benchmark beside MORL-Baselines (docs/BENCHMARK.md).
            if results.join("benchmark.json").is_file() {
                let written = mow_train::report::benchmark::write(&results, &out, markdown.as_deref())
                    .map_err(|e| Failure::Input(e.to_string()))?;
                for f in written {
                    println!("wrote {}", f.display());
                }
                return Ok(());
            }
            let written = mow_train::report::summary::write(&results, &out, markdown.as_deref(), figures.as_deref())
                .map_err(|e| match e {
                    mow_train::report::summary::WriteError::Input(m) => Failure::Input(m),
                    mow_train::report::summary::WriteError::Output(m) => Failure::Run(m),
                })?;
            for f in written {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
        Command::Sweep { plan, out, scheduler, jobs, cell, dry_run, sbatch_arg, status, collect, json } => {
            let exe =
                std::env::current_exe().map_err(|e| Failure::Run(format!("cannot find mow-train's own path: {e}")))?;
            let parse = |a: &[String]| parse_train(a).and_then(|t| t.config.config());
            let args = SweepArgs { plan, out, scheduler, jobs, cell, dry_run, sbatch_arg, status, collect, json };
            Ok(scheduler::sweep(args, &parse, &exe)?)
        }
        Command::Ccs { input } => {
            let text = mow_train::text::read_text(&input, mow_train::text::MAX_INPUT_BYTES)
                .map_err(|e| Failure::Input(format!("cannot read {}: {e}; check the path", input.display())))?;
            let report = mow_train::algo::ols::support_json(&text)
                .map_err(|e| Failure::Input(format!("{}: {e}", input.display())))?;
            println!("{report}");
            Ok(())
        }
        Command::Train(args) => {
            let config = args.config.config().map_err(Failure::Input)?;
            args.config.check_algo(&config)?;
            if args.print_config {
                config.validate()?;
                let this = serde_json::to_value(&config).expect("a configuration serialises");
                let files =
                    args.same_as.iter().map(|f| (f, true)).chain(args.same_method_as.iter().map(|f| (f, false)));
                for (file, with_seed) in files {
                    let text = mow_train::text::read_text(file, mow_train::text::MAX_INPUT_BYTES)
                        .map_err(|e| Failure::Input(format!("cannot read {}: {e}; check the path", file.display())))?;
                    let other: serde_json::Value = serde_json::from_str(&text)
                        .map_err(|e| Failure::Input(format!("{}: not a configuration: {e}", file.display())))?;
                    let diff = summary::config_difference(&this, &other, with_seed);
                    if !diff.is_empty() {
                        return Err(Failure::Run(format!(
                            "{} is of another configuration ({}; this command's value first)",
                            file.display(),
                            summary::differing(&diff)
                        )));
                    }
                }
                println!("{}", serde_json::to_string_pretty(&config).expect("a configuration serialises"));
                return Ok(());
            }
            let out = args.out.clone().expect("clap requires --out without --print-config");
            config.validate()?;
            runs::refuse_existing_run(&out)?;
            // The steps as trained, said once: whole updates of num_envs x num_steps.
            let steps = (config.num_updates() * config.batch_size()) as u64;
            let rounded = if steps != config.total_steps {
                format!(", --steps {} rounded up to whole updates", config.total_steps)
            } else {
                String::new()
            };
            eprintln!(
                "training {} on {} for {steps} env steps ({} updates of {} envs x {} steps{rounded}), seed {} -> {}",
                config.algo,
                config.env,
                config.num_updates(),
                config.num_envs,
                config.num_steps,
                config.seed,
                out.display()
            );
            let mut progress = Progress::new();
            let mut tb = TbSink::open(args.tensorboard.as_deref())?;
            runs::signals::catch_stop();
            let state = runs::start(&out, config, &mut |s, m| {
                tb.add(m);
                progress.update(s, m)
            })?;
            println!(
                "done: {} updates, {} env steps in {:.1} s; run folder {}",
                state.update,
                state.global_step,
                state.elapsed_s,
                out.display()
            );
            Ok(())
        }
        Command::Resume { run, tensorboard, steps } => {
            runs::signals::catch_stop();
            // Where it restarts, said before the first update (the checkpoint is read again,
            // under the lock, by `resume` itself).
            let at = runs::load_checkpoint(&run)?;
            if let Some(n) = steps.filter(|&n| n < at.global_step) {
                return Err(Failure::Input(format!(
                    "--steps {n}: the run in {} has already trained {} env steps; give more to extend it",
                    run.display(),
                    at.global_step
                )));
            }
            let total = steps.unwrap_or(at.config.total_steps);
            eprintln!(
                "resuming {} on {} from update {} (env step {}) of {}, to {} env steps{}",
                at.config.algo,
                at.config.env,
                at.update,
                at.global_step,
                at.config.num_updates(),
                total,
                if total != at.config.total_steps {
                    format!(" (the run's own --steps was {})", at.config.total_steps)
                } else {
                    String::new()
                }
            );
            if steps.is_none() && at.update >= at.config.num_updates() {
                eprintln!("note: the run is complete; `--steps N` with N above {} extends it", at.global_step);
            }
            let mut progress = Progress::new();
            let mut tb = TbSink::open(tensorboard.as_deref())?;
            let state = runs::resume(&run, steps, &mut |s, m| {
                tb.add(m);
                progress.update(s, m)
            })?;
            println!("done: {} updates, {} env steps; run folder {}", state.update, state.global_step, run.display());
            Ok(())
        }
        Command::Tensorboard { run, out } => {
            let (file, n) = tensorboard::convert(&run, &out).map_err(Failure::Input)?;
            println!("wrote {} ({n} updates)", file.display());
            Ok(())
        }
        Command::Eval { run, blob, episodes, seed, threads, json, preference, preferences } => {
            let bytes = match (&run, &blob) {
                (Some(r), _) => blob_of_run(r)?,
                (None, Some(b)) => mow_train::text::read_bounded(b, mow_train::text::MAX_BLOB_BYTES)
                    .map_err(|e| Failure::Input(format!("cannot read blob {}: {e}; check the path", b.display())))?,
                (None, None) => unreachable!("clap requires --run or --blob"),
            };
            let threads = threads.map(|t| t as usize).unwrap_or_else(cores);
            let eval_failure = |e: eval::EvalFailure| match e {
                eval::EvalFailure::Blob(_)
                | eval::EvalFailure::UnknownEnv(_)
                | eval::EvalFailure::Preference(_)
                | eval::EvalFailure::NonFiniteNetwork => Failure::Input(e.to_string()),
                other => Failure::Run(other.to_string()),
            };
            if let Some(file) = preferences {
                let list = read_preferences(&file)?;
                let mut front = Vec::new();
                let mut text = String::new();
                for w in &list {
                    let w32: Vec<f32> = w.iter().map(|&x| x as f32).collect();
                    let summary = eval::eval_blob_at(&bytes, episodes as usize, seed, threads, Some(&w32))
                        .map_err(eval_failure)?;
                    let mut j = summary.to_json();
                    j["preference"] = serde_json::json!(w);
                    if !json {
                        let means: Vec<String> =
                            summary.objectives().iter().map(|(_, ms)| format!("{:.4}", ms.mean)).collect();
                        text += &format!("{:?}: {}\n", w, means.join(" "));
                    }
                    front.push(j);
                }
                if json {
                    let env = front.first().map(|j| j["env"].clone()).unwrap_or(serde_json::Value::Null);
                    println!("{}", serde_json::json!({"env": env, "episodes": episodes, "seed": seed, "front": front}));
                } else {
                    print!("{text}");
                }
                return Ok(());
            }
            let pref: Option<Vec<f32>> = preference.map(|w| w.0.iter().map(|&x| x as f32).collect());
            let summary =
                eval::eval_blob_at(&bytes, episodes as usize, seed, threads, pref.as_deref()).map_err(eval_failure)?;
            // The preference the policy acted on: the one given, or a conditioned blob's own
            // default (uniform); and for a conditioned blob whether it follows it at all.
            let acted_on: Option<Vec<f32>> = match &pref {
                Some(p) => Some(p.clone()),
                None => eval::HostPolicy::from_blob(&bytes).ok().and_then(|p| p.preference().map(<[f32]>::to_vec)),
            };
            let response = match &acted_on {
                Some(_) => eval::pref_response(&bytes, seed, threads).map_err(eval_failure)?,
                None => None,
            };
            if json {
                let mut j = summary.to_json();
                if let Some(p) = &acted_on {
                    j["preference"] = serde_json::json!(p);
                }
                if let Some(r) = &response {
                    j["pref_response"] = r.to_json();
                }
                println!("{j}");
            } else {
                print!("{}", summary.to_table());
                if let Some(p) = &acted_on {
                    let names: Vec<&str> = summary.env.objectives().iter().map(|o| o.name).collect();
                    println!("preference: {p:?} ({})", names.join(", "));
                }
                if let Some(r) = &response {
                    print!("{}", r.text());
                }
            }
            Ok(())
        }
        Command::Export {
            run,
            out,
            sign,
            quantize,
            calibration_steps,
            check_steps,
            eval_episodes,
            threads,
            format_version,
            format,
            force,
        } => {
            runs::check_output(&out, force)?;
            if format == ExportFormat::Onnx && sign.is_some() {
                return Err(Failure::Input("--sign signs blobs; an ONNX model is not signed".into()));
            }
            let req = export::ExportRequest {
                runs: run,
                int8: quantize.as_deref() == Some("int8"),
                calibration_steps: calibration_steps as usize,
                check_steps: check_steps as usize,
                eval_episodes: eval_episodes.map(|e| e as usize),
                threads: threads.map(|t| t as usize).unwrap_or_else(cores),
                format_version,
                onnx: format == ExportFormat::Onnx,
            };
            let load = |r: &Path| runs::load_checkpoint(r).map(|s| s.snapshot()).map_err(|e| e.to_string());
            let done = export::export(&req, &load, env!("CARGO_PKG_VERSION")).map_err(|e| match e {
                export::ExportError::Input(m) => Failure::Input(m),
                export::ExportError::Failed(m) => Failure::Run(m),
            })?;
            for r in &done.int8 {
                println!(
                    "{}: int8 {} bytes, f32 {} bytes ({:.1}%), calibrated on {} observations",
                    r.run.display(),
                    r.int8_bytes,
                    r.f32_bytes,
                    100.0 * r.int8_bytes as f64 / r.f32_bytes as f64,
                    r.calibration_observations
                );
                if let Some(g) = r.gap {
                    println!(
                        "{}: int8 vs f32 action on {} held-out observations: max |diff| {:.5}, mean |diff| {:.6}",
                        r.run.display(),
                        g.observations,
                        g.max_abs,
                        g.mean_abs
                    );
                }
            }
            for (r, e) in req.runs.iter().zip(&done.evaluated) {
                if let Some(v) = e {
                    let v: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
                    println!("{}: evaluated [{}]", r.display(), v.join(", "));
                }
            }
            let bytes = signed(done.bytes, sign.as_deref())?;
            runs::write_atomically(&out, &bytes)?;
            match mow_core::signature::split(&bytes) {
                Some((_, key, _)) => {
                    println!(
                        "wrote {} ({} bytes, signed by key {})",
                        out.display(),
                        bytes.len(),
                        keys::fingerprint(key)
                    )
                }
                None => println!("wrote {} ({} bytes)", out.display(), bytes.len()),
            }
            Ok(())
        }
        Command::Keygen { out, force } => {
            let (sk, pk) = keys::keygen(&out, force).map_err(|e| match e {
                keys::KeygenError::Refused(_) => Failure::Input(e.to_string()),
                keys::KeygenError::Io { .. } => Failure::Run(e.to_string()),
            })?;
            let public = keys::read_public(&pk).map_err(Failure::Run)?;
            println!(
                "wrote {} (secret, mode 0600) and {}; fingerprint {}",
                sk.display(),
                pk.display(),
                keys::fingerprint(&public)
            );
            Ok(())
        }
        Command::Inspect { file: None, env: Some(env), env_arg, json, .. } => {
            let r = Robot::resolve(&env, &env_arg).map_err(|e| Failure::Input(e.to_string()))?;
            if json {
                let objectives: Vec<serde_json::Value> = r
                    .objectives
                    .iter()
                    .map(|o| {
                        serde_json::json!({"key": o.meta.name, "label": o.meta.label, "name": o.long_name,
                            "unit": o.unit, "metric": format!("{:?}", o.meta.metric)})
                    })
                    .collect();
                let keywords: serde_json::Map<String, serde_json::Value> =
                    r.keywords.iter().map(|(k, v)| (k.clone(), v.to_json())).collect();
                println!(
                    "{}",
                    serde_json::json!({"robot": r.name(), "gym_id": r.gym_id(), "env": r.to_json(),
                        "identity": r.identity_hex(), "obs_dim": r.obs_dim, "act_dim": r.nu,
                        "dt": r.timestep * r.frame_skip as f64, "max_episode_steps": r.max_episode_steps,
                        "keywords": keywords, "observation": r.obs_names(), "objectives": objectives})
                );
            } else {
                print!("{}", r.describe());
            }
            Ok(())
        }
        Command::Inspect { file, json, public_key, .. } => {
            let file = file.ok_or_else(|| Failure::Input("inspect needs a blob file or --env".into()))?;
            let bytes = mow_train::text::read_bounded(&file, mow_train::text::MAX_BLOB_BYTES)
                .map_err(|e| Failure::Input(format!("cannot read blob {}: {e}; check the path", file.display())))?;
            let key = match &public_key {
                Some(p) => Some(keys::read_public(p).map_err(Failure::Input)?),
                None => None,
            };
            if json {
                let mut report = inspect::report(&bytes, key.as_ref());
                report["file"] = serde_json::json!(file.display().to_string());
                println!("{report}");
                if report["valid"] != true {
                    return Err(Failure::Input(format!(
                        "{}: {}",
                        file.display(),
                        report["error"].as_str().unwrap_or("invalid")
                    )));
                }
                if report["signature"]["verified"] == false {
                    return Err(Failure::Input(format!(
                        "{}: {}",
                        file.display(),
                        report["signature"]["error"].as_str().unwrap_or("signature not verified")
                    )));
                }
                return Ok(());
            }
            let table =
                inspect::table(&bytes, key.as_ref()).map_err(|e| Failure::Input(format!("{}: {e}", file.display())))?;
            print!("{table}");
            Ok(())
        }
        Command::ExportRandom { env, env_arg, seed, out, sign, preference_conditioned, format_version, force } => {
            let env = robot_of(&env, &env_arg)?;
            runs::check_output(&out, force)?;
            let blob = PolicySnapshot::random_with(env, seed, preference_conditioned)
                .export(env!("CARGO_PKG_VERSION"))
                .map_err(|e| Failure::Run(format!("export failed: {e}")))?;
            let blob = match format_version {
                Some(_) => {
                    mow_train::deploy::policy::to_v4(&blob).map_err(|e| Failure::Run(format!("export failed: {e}")))?
                }
                None => blob,
            };
            let blob = signed(blob, sign.as_deref())?;
            runs::write_atomically(&out, &blob)?;
            println!("wrote {} ({} bytes, random weights)", out.display(), blob.len());
            Ok(())
        }
        Command::Convert { blob, out, format_version: _, sign, force } => {
            runs::check_output(&out, force)?;
            let bytes = mow_train::text::read_bounded(&blob, mow_train::text::MAX_BLOB_BYTES)
                .map_err(|e| Failure::Input(format!("{}: {e}", blob.display())))?;
            let body = mow_core::signature::split(&bytes).map_or(&bytes[..], |(body, _, _)| body);
            let v4 = mow_train::deploy::policy::to_v4(body)
                .map_err(|e| Failure::Input(format!("{}: {e}", blob.display())))?;
            let v4 = signed(v4, sign.as_deref())?;
            runs::write_atomically(&out, &v4)?;
            println!("wrote {} ({} bytes, format version 4, from {} bytes)", out.display(), v4.len(), bytes.len());
            Ok(())
        }
        Command::Rollout { env, env_arg, episodes, envs, threads, seed, json } => {
            let env = robot_of(&env, &env_arg)?;
            let threads = threads.map(|t| t as usize).unwrap_or_else(cores);
            let mut venv = VecEnv::new(env, envs as usize, threads)?;
            let summary = rollout::random_rollout(&mut venv, episodes as usize, seed)?;
            if json {
                println!("{}", summary.to_json());
            } else {
                print!("{}", summary.to_table());
                println!(
                    "{} env steps in {:.2} s ({:.0} steps/s on {} threads, {} envs)",
                    summary.env_steps,
                    summary.seconds,
                    summary.env_steps as f64 / summary.seconds.max(1e-9),
                    venv.threads(),
                    venv.num_envs()
                );
            }
            Ok(())
        }
    }
}

/// [`Cli::parse`], with negative numbers read as values on every subcommand: `--steps -100`
/// is then refused as a bad value of `--steps`, not as an unknown flag "-1".
fn parse_cli() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let cmd = help_with_defaults(Cli::command().mut_subcommands(|c| c.allow_negative_numbers(true)));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

fn main() -> ExitCode {
    mow_train::run::signals::ignore_file_size_limit();
    let cli = parse_cli();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Run(msg)) => {
            eprintln!("error: {}", mow_train::text::error_text(&msg));
            ExitCode::from(1)
        }
        Err(Failure::Input(msg)) => {
            eprintln!("error: {}", mow_train::text::error_text(&msg));
            ExitCode::from(2)
        }
        Err(Failure::Stopped(msg, code)) => {
            eprintln!("{msg}");
            ExitCode::from(code)
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// Every flag of every subcommand has a help line, and no help text carries a rustdoc
    /// link or an issue number (what a user cannot follow).
    #[test]
    fn every_flag_is_described_in_words_a_user_can_follow() {
        let mut cmd = super::Cli::command();
        cmd.build();
        let mut missing = Vec::new();
        for sub in cmd.get_subcommands() {
            for a in sub.get_arguments() {
                let id = a.get_id().as_str();
                if id == "help" || id == "version" {
                    continue;
                }
                let help = a.get_long_help().or(a.get_help()).map(|h| h.to_string()).unwrap_or_default();
                if help.trim().is_empty() {
                    missing.push(format!("{} --{id}", sub.get_name()));
                }
                let values: Vec<String> = a
                    .get_possible_values()
                    .iter()
                    .filter_map(|v| v.get_help().map(|h| h.to_string()))
                    .chain([help])
                    .collect();
                for h in values {
                    assert!(!h.contains("[`") && !h.contains("issue "), "{} --{id}: {h}", sub.get_name());
                }
            }
        }
        assert!(missing.is_empty(), "flags without help: {missing:?}");
    }
}
