//! `mow-train`: the command-line face of the `mow_train` library.
//!
//! Exit codes: 0 success, 1 a check failed (a replay above tolerance) or the run failed,
//! 2 bad command-line input or unreadable input files (clap's own usage errors are 2 as well).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use mow_train::env::vector::VecEnv;
use mow_train::env::{EnvError, EnvKind};
use mow_train::fixture::{self, FixtureError};
use mow_train::policy::PolicySnapshot;
use mow_train::{bench, inspect, rollout};

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`, so a reader
/// never sees half a file.
fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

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

fn parse_env(s: &str) -> Result<EnvKind, String> {
    EnvKind::parse(s).map_err(|e| e.to_string())
}

/// A comma-separated list of thread counts.
#[derive(Clone, Debug)]
struct ThreadList(Vec<usize>);

fn parse_threads(s: &str) -> Result<ThreadList, String> {
    s.split(',')
        .map(|t| match t.trim().parse::<usize>() {
            Ok(0) | Err(_) => Err(format!(
                "'{t}' is not a thread count (a positive integer, or a comma-separated list)"
            )),
            Ok(k) => Ok(k),
        })
        .collect::<Result<Vec<_>, _>>()
        .map(ThreadList)
}

#[derive(Subcommand)]
enum Command {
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
        #[arg(long, default_value = "humanoid", value_parser = parse_env)]
        env: EnvKind,
        /// Thread counts to measure, comma-separated (default: 1 and all cores).
        #[arg(long, value_parser = parse_threads)]
        threads: Option<ThreadList>,
        /// Env steps per thread in one timed run.
        #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Interleaved repetitions (env, raw, env, raw, ...); medians are reported.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        reps: u64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object ({"rows": [...]}) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Print a policy blob's header, dims, objectives, W, provenance and integrity.
    Inspect {
        /// The blob file.
        file: PathBuf,
        /// Print one JSON object instead of the table (also for an invalid blob: "valid": false).
        #[arg(long)]
        json: bool,
    },
    /// Write a blob with random weights (the paper's network sizes, identity W): exercises the
    /// blob path end to end; it is not a trained policy.
    ExportRandom {
        #[arg(long, default_value = "humanoid", value_parser = parse_env)]
        env: EnvKind,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Roll out random actions for whole episodes and report every objective's episode metric.
    Rollout {
        #[arg(long, default_value = "humanoid", value_parser = parse_env)]
        env: EnvKind,
        #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..))]
        episodes: u64,
        /// Number of environments stepped together.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=4096))]
        envs: u64,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        threads: Option<u64>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
}

enum Failure {
    /// A check failed or the run failed (exit 1).
    Run(String),
    /// Bad input (exit 2).
    Input(String),
}

impl From<EnvError> for Failure {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::UnknownEnv(_) => Failure::Input(e.to_string()),
            _ => Failure::Run(e.to_string()),
        }
    }
}

impl From<FixtureError> for Failure {
    fn from(e: FixtureError) -> Self {
        match e {
            FixtureError::Env(inner) => inner.into(),
            other => Failure::Input(other.to_string()),
        }
    }
}

fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Replay {
            fixture: path,
            tolerance,
            json,
        } => {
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
        Command::BenchEnv {
            env,
            threads,
            steps,
            reps,
            seed,
            json,
        } => {
            let mut counts = threads.map(|t| t.0).unwrap_or_else(|| vec![1, cores()]);
            counts.dedup();
            let rows = bench::bench_env(env, &counts, steps, reps as usize, seed)?;
            if json {
                println!("{}", serde_json::json!({ "env": env.name(), "rows": rows }));
            } else {
                println!(
                    "{} with random actions and resets: {steps} steps per thread, median of {reps} interleaved runs",
                    env.gym_id()
                );
                println!(
                    "{:>7} {:>16} {:>22} {:>10} {:>13}",
                    "threads", "env steps/s", "raw physics steps/s", "env/raw", "env overhead"
                );
                for r in &rows {
                    println!(
                        "{:>7} {:>16.0} {:>22.0} {:>10.3} {:>12.1}%",
                        r.threads,
                        r.env_steps_per_s,
                        r.raw_physics_steps_per_s,
                        r.env_over_raw,
                        r.env_overhead_percent
                    );
                }
            }
            Ok(())
        }
        Command::Inspect { file, json } => {
            let bytes = std::fs::read(&file).map_err(|e| {
                Failure::Input(format!(
                    "cannot read blob {}: {e}; check the path",
                    file.display()
                ))
            })?;
            if json {
                let mut report = inspect::report(&bytes);
                report["file"] = serde_json::json!(file.display().to_string());
                println!("{report}");
                if report["valid"] != true {
                    return Err(Failure::Input(format!(
                        "{}: {}",
                        file.display(),
                        report["error"].as_str().unwrap_or("invalid")
                    )));
                }
                return Ok(());
            }
            let table = inspect::table(&bytes)
                .map_err(|e| Failure::Input(format!("{}: {e}", file.display())))?;
            print!("{table}");
            Ok(())
        }
        Command::ExportRandom { env, seed, out } => {
            let blob = PolicySnapshot::random(env, seed)
                .export(env!("CARGO_PKG_VERSION"))
                .map_err(|e| Failure::Run(format!("export failed: {e}")))?;
            write_atomically(&out, &blob)
                .map_err(|e| Failure::Run(format!("cannot write {}: {e}", out.display())))?;
            println!(
                "wrote {} ({} bytes, random weights)",
                out.display(),
                blob.len()
            );
            Ok(())
        }
        Command::Rollout {
            env,
            episodes,
            envs,
            threads,
            seed,
            json,
        } => {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Run(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
        Err(Failure::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}
