//! `firmware-sim run --blob FILE --env humanoid [...]`: the blob in a fixed-timestep closed
//! loop against the MuJoCo plant. Exit codes: 0 done, 1 the run failed, 2 bad input (a blob that
//! is corrupt, truncated, of another version or of other dimensions, or does not fit the
//! target chip; a bad flag), 3 a missing system dependency (`--target`: the cross toolchain or
//! QEMU; `scripts/setup-cross.sh` installs them).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use firmware_sim::host::{Controller, Faults, HostLoop, MujocoPlant, Plant, RunConfig, RunError, run};
use firmware_sim::target::{self, Parity, QemuFirmware, Target};
use mow_train::env::Robot;

#[derive(Parser)]
#[command(name = "firmware-sim", version, about = "A mow policy blob in a fixed-timestep closed loop against MuJoCo")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

fn parse_monitor(s: &str) -> Result<firmware_sim::core::MonitorSchedule, String> {
    firmware_sim::core::MonitorSchedule::parse(s).ok_or_else(|| format!("'{s}': every-tick or round-robin"))
}

fn parse_env(s: &str) -> Result<Robot, String> {
    Robot::resolve(s, &[]).map_err(|e| e.to_string())
}

fn parse_prob(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        _ => Err(format!("'{s}' is not a probability in [0, 1]")),
    }
}

/// The largest fault magnitude a flag takes (sensor noise, gain, saturation): far beyond any
/// physical sensor or actuator, small enough that every product stays finite.
const FAULT_MAX: f32 = 1e6;

fn parse_nonneg(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(x) if (0.0..=FAULT_MAX).contains(&x) => Ok(x),
        _ => Err(format!("'{s}' is not a number in [0, {FAULT_MAX:e}]")),
    }
}

/// One weight per objective (`--preference`).
#[derive(Clone, Debug)]
struct Weights(Vec<f32>);

fn parse_preference(s: &str) -> Result<Weights, String> {
    parse_weights(s).map(Weights)
}

fn parse_weights(s: &str) -> Result<Vec<f32>, String> {
    let w: Result<Vec<f32>, _> = s.split(',').map(|x| x.trim().parse::<f32>()).collect();
    match w {
        Ok(w) if !w.is_empty() && w.iter().all(|x| x.is_finite()) => Ok(w),
        _ => Err(format!("'{s}' is not a comma-separated list of finite weights (e.g. 1,0,0,0,0)")),
    }
}

fn parse_switch(s: &str) -> Result<(u64, Vec<f32>), String> {
    let (tick, w) = s.split_once(':').ok_or_else(|| format!("'{s}' is not TICK:w1,...,wI"))?;
    let tick = tick.trim().parse::<u64>().map_err(|_| format!("'{tick}' in '{s}' is not a tick number"))?;
    Ok((tick, parse_weights(w)?))
}

#[derive(Subcommand)]
enum Command {
    /// Run the blob for whole episodes and print the report.
    Run(RunArgs),
}

/// `firmware-sim run`'s flags.
#[derive(clap::Args)]
struct RunArgs {
    /// The policy blob to boot (written by `mow-train export`).
    #[arg(long)]
    blob: PathBuf,
    /// The plant: any robot mow-train knows (a shipped name, a Gymnasium id or a robot
    /// file). Default: the robot the blob was trained on (its provenance); given, it must
    /// be that robot, with the blob's objectives.
    #[arg(long, value_parser = parse_env)]
    env: Option<Robot>,
    /// Episodes to run.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    episodes: u64,
    /// Episode e is reset with seed + e (as `mow-train eval`).
    #[arg(long, default_value_t = mow_train::env::rollout::EVAL_SEED)]
    seed: u64,
    /// Stop each episode after this many ticks.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    ticks: Option<u64>,
    /// Pace ticks to the wall clock (default: as fast as possible on simulated time).
    #[arg(long)]
    realtime: bool,
    /// Print the report as one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Gaussian sensor noise: standard deviation added to every sensor entry.
    #[arg(long, default_value_t = 0.0, value_parser = parse_nonneg)]
    sensor_noise: f32,
    /// Probability that a sensor entry drops out on a tick (the firmware holds its last value).
    #[arg(long, default_value_t = 0.0, value_parser = parse_prob)]
    dropout: f64,
    /// Apply every command one tick late.
    #[arg(long)]
    actuation_delay: bool,
    /// Gain error of the actuators (1 = none).
    #[arg(long, default_value_t = 1.0, value_parser = parse_nonneg)]
    actuator_gain: f32,
    /// Actuator saturation: commands clamped to +-this (default: none).
    #[arg(long, value_parser = parse_nonneg)]
    actuator_saturation: Option<f32>,
    /// Extra compute time inside every tick, in microseconds (forces deadline misses above
    /// the 15,000 us budget); at most 10 s.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=10_000_000))]
    compute_delay_us: u64,
    /// Boot only a blob signed by this public key (`mow.pub`): an unsigned, altered or
    /// foreign-signed blob is refused with exit 2.
    #[arg(long)]
    public_key: Option<PathBuf>,
    /// Spend the compute delay on every N-th tick only (1: every tick).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    compute_delay_every: u64,
    /// For a blob with several policies: boot the one whose evaluated objective vector
    /// maximises w . vector (one weight per objective, in the blob's order).
    #[arg(long, value_parser = parse_preference)]
    preference: Option<Weights>,
    /// Switch policy without reboot before run tick TICK (counted from 0 over the whole run),
    /// by a preference as --preference; repeatable.
    #[arg(long, value_parser = parse_switch)]
    preference_at: Vec<(u64, Vec<f32>)>,
    /// Processor in the loop: build the controller firmware for this blob and run the policy
    /// inside it on an emulated core (QEMU), closed-loop against this host's plant; the
    /// host's own ControlLoop runs beside it on the same frames and every command is
    /// compared bit for bit (report keys `target`, `parity`). Needs the cross toolchain
    /// (`bash scripts/setup-cross.sh`; exit 3 without it).
    #[arg(long, value_enum)]
    target: Option<Target>,
    /// When the on-board monitor runs its critics: every-tick (every critic each tick) or
    /// round-robin (one critic per tick in turn, Y = W V from each critic's latest value: a
    /// tick then costs the actor and one critic; actions are the same).
    #[arg(long, default_value = "every-tick", value_parser = parse_monitor)]
    monitor: firmware_sim::core::MonitorSchedule,
}

/// [`Cli::parse`], with negative numbers read as values: `--sensor-noise -1` is then refused
/// as a bad value of that flag, not as an unknown flag "-1".
fn parse_cli() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let cmd = Cli::command().mut_subcommands(|c| c.allow_negative_numbers(true));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

/// Why the command stops: its exit code (the table in the module doc) and the message after
/// "error: ".
struct Failure {
    code: u8,
    message: String,
}

fn bad(message: String) -> Failure {
    Failure { code: 2, message }
}

fn main() -> ExitCode {
    let Command::Run(args) = parse_cli().command;
    match run_command(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// `firmware-sim run`: the blob booted on the host (and on the target first, whose refusal is
/// the one reported), checked against the robot, run, reported.
fn run_command(mut a: RunArgs) -> Result<(), Failure> {
    let (bytes, key) = read_inputs(&a)?;
    let on_target = match a.target {
        Some(t) => Some(start_target(t, &a, &bytes)?),
        None => None,
    };
    let booted = match &key {
        Some(k) => HostLoop::boot_signed_within(&bytes, k),
        None => HostLoop::boot_within(&bytes),
    };
    let mut fw = booted.map_err(|e| bad(format!("{} refused at boot: {e}", a.blob.display())))?;
    let env = robot_of(&a, &fw, &bytes)?;
    let mut plant = MujocoPlant::new(env).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    if fw.num_objectives() != env.objectives().len() {
        return Err(bad(format!(
            "the blob carries {} objectives but {} has {}; pass the --env it was trained on",
            fw.num_objectives(),
            env,
            env.objectives().len()
        )));
    }
    let start_preference = check_preferences(&a, &mut fw, &bytes)?;
    a.preference_at.sort_by_key(|(t, _)| *t);
    let faults = Faults {
        sensor_noise: a.sensor_noise,
        dropout: a.dropout,
        actuation_delay: a.actuation_delay,
        actuator_gain: a.actuator_gain,
        actuator_saturation: a.actuator_saturation.unwrap_or(f32::INFINITY),
        compute_delay_us: a.compute_delay_us,
        compute_delay_every: a.compute_delay_every,
    };
    let cfg = RunConfig {
        episodes: a.episodes as usize,
        seed: a.seed,
        ticks: a.ticks,
        realtime: a.realtime,
        faults,
        switches: std::mem::take(&mut a.preference_at),
        monitor: a.monitor,
    };
    let result = match on_target {
        None => run(&mut fw, &mut plant, env, &cfg),
        Some((t, elf, qemu)) => run_on_target(&a, t, &elf, qemu, fw, &mut plant, env, &cfg, &bytes)?,
    };
    match result {
        Ok(mut report) => {
            report.preference = start_preference;
            print_report(&a, &report)
        }
        Err(RunError::Target(e)) => Err(Failure { code: e.exit_code(), message: e.to_string() }),
        Err(e) => Err(Failure { code: 1, message: e.to_string() }),
    }
}

/// The blob's bytes and the public key of `--public-key`.
fn read_inputs(a: &RunArgs) -> Result<(Vec<u8>, Option<[u8; 32]>), Failure> {
    let bytes = mow_train::text::read_bounded(&a.blob, mow_train::text::MAX_BLOB_BYTES)
        .map_err(|e| bad(format!("cannot read blob {}: {e}; check the path", a.blob.display())))?;
    let key = match &a.public_key {
        None => None,
        Some(p) => Some(
            mow_train::text::read_text(p, mow_train::text::MAX_NOTE_BYTES)
                .ok()
                .and_then(|t| mow_core::signature::parse_hex_key(&t))
                .ok_or_else(|| {
                    bad(format!(
                        "cannot read public key {}: not a file of 64 hex digits (mow-train keygen writes one)",
                        p.display()
                    ))
                })?,
        ),
    };
    Ok((bytes, key))
}

/// The firmware built for the blob and booted in QEMU.
fn start_target(t: Target, a: &RunArgs, bytes: &[u8]) -> Result<(Target, PathBuf, QemuFirmware), Failure> {
    let failed = |e: target::TargetError, on: &str| Failure {
        code: e.exit_code(),
        message: format!("{} {on} --target {}: {e}", a.blob.display(), t.spec().name),
    };
    let elf = target::build(t, &a.blob).map_err(|e| failed(e, "for"))?;
    let names = mow_policy::Policy::<{ firmware_sim::host::OBS }, { firmware_sim::host::ACT }, 64, 8>::from_blob(bytes)
        .map(|p| p.objectives().iter().map(|o| o.name.to_string()).collect())
        .unwrap_or_default();
    let fw = QemuFirmware::start(t, &elf, names).map_err(|e| failed(e, "on"))?;
    Ok((t, elf, fw))
}

/// The robot the blob runs on: `--env`, or the blob's own, which must agree with each other
/// and with every policy of the blob (its objectives, by name).
fn robot_of(a: &RunArgs, fw: &HostLoop, bytes: &[u8]) -> Result<Robot, Failure> {
    let blob_env_raw = fw.policy().provenance().env_id;
    // Shown escaped: no string in a blob may forge a line of what the terminal shows.
    let blob_env = mow_train::text::named(blob_env_raw);
    let env = match (a.env, Robot::from_blob_id(blob_env_raw)) {
        (None, Ok(e)) => e,
        (None, Err(why)) => {
            return Err(bad(format!(
                "{} names its robot '{blob_env}', which this mow cannot resolve ({}); pass --env",
                a.blob.display(),
                mow_train::text::named(&why)
            )));
        }
        (Some(e), Ok(b)) if e == b => e,
        (Some(e), _) => {
            return Err(bad(format!(
                "{} was trained on '{blob_env}' but --env is {}; a policy for another robot is refused",
                a.blob.display(),
                e.gym_id()
            )));
        }
    };
    // Every member of a set, not only the one that boots: `--preference` may select any.
    use firmware_sim::host::{ACT, OBJ, OBS, WIDTH};
    mow_policy::Policy::<OBS, ACT, WIDTH, OBJ>::from_blob(bytes)
        .map_err(|e| e.to_string())
        .and_then(|mut probe| env.check_policy(&mut probe))
        .map_err(|why| bad(format!("{}: {why}; a policy for another robot is refused", a.blob.display())))?;
    Ok(env)
}

/// `--preference` and `--preference-at` checked (and the first applied); returns the
/// preference the run starts on: the one given, or a conditioned blob's own (uniform).
fn check_preferences(a: &RunArgs, fw: &mut HostLoop, bytes: &[u8]) -> Result<Option<Vec<f32>>, Failure> {
    // As `mow-train eval`: a single plain policy has no preference to act on or to select by.
    if (a.preference.is_some() || !a.preference_at.is_empty())
        && fw.policy().policy_count() == 1
        && !fw.policy().is_conditioned()
    {
        return Err(bad(format!(
            "{} holds one plain policy: --preference and --preference-at are for a set (export --run A --run B) \
             or a preference-conditioned blob (--algo ppo-pref)",
            a.blob.display()
        )));
    }
    let k = fw.num_objectives();
    for w in a.preference.iter().map(|w| &w.0).chain(a.preference_at.iter().map(|(_, w)| w)) {
        if w.len() != k {
            return Err(bad(format!("a preference has {} weights but the blob has {k} objectives", w.len())));
        }
    }
    if let Some(w) = &a.preference {
        fw.select(&w.0).map_err(|e| bad(format!("--preference refused: {e}")))?;
    }
    // Every switch is checked before the run, on a copy of the policy: a refused one is bad
    // input (exit 2), not a line of the JSON report of a run that exits 0.
    for (t, w) in &a.preference_at {
        HostLoop::boot_within(bytes)
            .map_err(|e| e.to_string())
            .and_then(|mut probe| probe.select(w).map(|_| ()).map_err(|e| e.to_string()))
            .map_err(|e| bad(format!("--preference-at {t}:{w:?} refused: {e}")))?;
    }
    Ok(match &a.preference {
        Some(w) => Some(w.0.clone()),
        None => fw.policy().preference().map(<[f32]>::to_vec),
    })
}

/// The run with the policy inside the emulated core and the host's loop beside it, then the
/// report's `target` (with the cycle estimate of one traced tick) and `parity`. The outer error
/// is bad input before the run; the inner result is the run's.
#[allow(clippy::too_many_arguments, reason = "the run's parts, each built by run_command")]
fn run_on_target(
    a: &RunArgs,
    t: Target,
    elf: &std::path::Path,
    qemu: QemuFirmware,
    fw: HostLoop,
    plant: &mut MujocoPlant,
    env: Robot,
    cfg: &RunConfig,
    bytes: &[u8],
) -> Result<Result<firmware_sim::host::RunReport, RunError>, Failure> {
    let mut pair = Parity::new(qemu, fw);
    if let Some(w) = &a.preference {
        // The host side already runs the preferred policy; the target follows.
        pair.target
            .select(&w.0)
            .map_err(|e| e.to_string())
            .and_then(|r| match r {
                firmware_sim::host::Selection::Running(_) => Ok(()),
                firmware_sim::host::Selection::Refused(why) => Err(why),
            })
            .map_err(|e| bad(format!("--preference refused on the target: {e}")))?;
    }
    Ok(run(&mut pair, plant, env, cfg).and_then(|mut report| {
        // The cycle estimate: one tick traced in a second boot, unless a tick is too long to
        // trace (then one cycle an instruction, and the report says why).
        let median = report.instructions_per_tick.map_or(0, |(_, m, _)| m);
        let profile = match &pair.target.first_frame {
            None => Err("no tick ran".to_string()),
            Some(_) if median > target::PROFILE_MAX_INSTRUCTIONS => Err(format!(
                "not profiled: {median} instructions a tick is more than the trace's {}",
                target::PROFILE_MAX_INSTRUCTIONS
            )),
            Some(frame) => target::profile_tick(t, elf, pair.target.objective_names(), frame, bytes)
                .map_err(|e| format!("not profiled: {e}")),
        };
        let ipt = report.instructions_per_tick;
        let profile = profile.as_ref().map_err(String::clone);
        let target = target::report(t, elf, bytes, &pair.target, ipt, plant.period_s(), profile)?;
        report.target = Some(target);
        report.parity = Some(pair.to_json());
        Ok(report)
    }))
}

/// The report as JSON or a table; a run on which the firmware held its action is bad input.
fn print_report(a: &RunArgs, report: &firmware_sim::host::RunReport) -> Result<(), Failure> {
    if a.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_table());
        if let (Some(t), Some(p)) = (&report.target, &report.parity) {
            print!("{}", target::table(t, p));
        }
    }
    // The firmware holds its last action when the network's output is not finite (the only
    // refusal left once the inputs are sanitised); the loop ran, but the blob is unusable: bad
    // input, as `mow-train eval` and `bench-blob` say of it.
    if report.held_actions > 0 {
        return Err(bad(format!(
            "{}: {} (on {} of {} ticks the firmware held its last action)",
            a.blob.display(),
            mow_train::text::NON_FINITE_NETWORK,
            report.held_actions,
            report.ticks
        )));
    }
    Ok(())
}
