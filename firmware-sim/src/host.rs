//! The host side: the plant (real MuJoCo through `mow-train`'s Gymnasium-exact env), the clock,
//! the sensor and actuator I/O with injected faults, and the report.
//!
//! One tick, as firmware runs it at the env's control period (0.015 s):
//! read the sensors (the env's observation, as f32) -> faults on the sensor path (noise,
//! dropout) -> the firmware's [`ControlLoop::tick`], timed on the thread's CPU clock ([`thread_cpu_ns`]) -> a deadline miss holds the previous
//! command for this tick -> faults on the actuator path (one-tick delay, gain, saturation) ->
//! the plant advances one control period. `--realtime` sleeps to the wall clock between ticks.

use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use mow_train::env::rollout::{Returns, RolloutSummary};
use mow_train::env::{Env, EnvError, Robot};

use crate::core::{ControlLoop, LoopStats, MonitorSchedule};

/// The host loop's capacity: any robot's blob up to these sizes boots
/// ([`ControlLoop::boot_within`]); a tick reads and writes the blob's own sizes, the first
/// entries of these frames. A controller build is sized from its blob instead.
pub const OBS: usize = 1024;
pub const ACT: usize = 64;
pub const WIDTH: usize = 64;
pub const OBJ: usize = 8;
pub type HostLoop<'a> = ControlLoop<'a, OBS, ACT, WIDTH, OBJ>;

/// What the firmware talks to: sensors in, actuators out, one control period per step.
pub trait Plant {
    /// Starts an episode and returns the first sensor frame.
    fn reset(&mut self, seed: u64, sensors: &mut [f32; OBS]) -> Result<(), EnvError>;
    /// Applies `actuators` for one control period; writes the next sensor frame; returns the
    /// reward vector and whether the episode ended.
    fn advance(
        &mut self,
        actuators: &[f32; ACT],
        sensors: &mut [f32; OBS],
        reward: &mut Vec<f64>,
    ) -> Result<bool, EnvError>;
    /// The control period in seconds.
    fn period_s(&self) -> f64;
}

/// The MuJoCo plant: the Gymnasium-exact env.
pub struct MujocoPlant {
    env: Env,
    obs: Vec<f64>,
    act: Vec<f64>,
}

impl MujocoPlant {
    pub fn new(kind: Robot) -> Result<Self, EnvError> {
        let env = Env::new(kind)?;
        Ok(MujocoPlant { obs: vec![0.0; env.obs_dim()], act: vec![0.0; env.act_dim()], env })
    }
    pub fn env(&self) -> &Env {
        &self.env
    }
}

/// Any plant, recording every command it received and every sensor frame it returned
/// (`sensors[t]` is what tick `t` of a one-episode run saw): what a check of a run replays.
pub struct Recorded<P: Plant> {
    pub plant: P,
    pub commands: Vec<[f32; ACT]>,
    pub sensors: Vec<[f32; OBS]>,
}

impl<P: Plant> Recorded<P> {
    pub fn new(plant: P) -> Recorded<P> {
        Recorded { plant, commands: Vec::new(), sensors: Vec::new() }
    }
}

impl<P: Plant> Plant for Recorded<P> {
    fn reset(&mut self, seed: u64, sensors: &mut [f32; OBS]) -> Result<(), EnvError> {
        self.plant.reset(seed, sensors)?;
        self.sensors.push(*sensors);
        Ok(())
    }
    fn advance(
        &mut self,
        actuators: &[f32; ACT],
        sensors: &mut [f32; OBS],
        reward: &mut Vec<f64>,
    ) -> Result<bool, EnvError> {
        self.commands.push(*actuators);
        let done = self.plant.advance(actuators, sensors, reward)?;
        self.sensors.push(*sensors);
        Ok(done)
    }
    fn period_s(&self) -> f64 {
        self.plant.period_s()
    }
}

fn to_f32(src: &[f64], dst: &mut [f32; OBS]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s as f32;
    }
}

impl Plant for MujocoPlant {
    fn reset(&mut self, seed: u64, sensors: &mut [f32; OBS]) -> Result<(), EnvError> {
        self.env.reset(Some(seed), &mut self.obs)?;
        to_f32(&self.obs, sensors);
        Ok(())
    }
    fn advance(
        &mut self,
        actuators: &[f32; ACT],
        sensors: &mut [f32; OBS],
        reward: &mut Vec<f64>,
    ) -> Result<bool, EnvError> {
        for (a, &u) in self.act.iter_mut().zip(actuators) {
            *a = u as f64;
        }
        let s = self.env.step(&self.act, &mut self.obs)?;
        to_f32(&self.obs, sensors);
        reward.clear();
        reward.extend_from_slice(s.vector());
        Ok(s.done())
    }
    fn period_s(&self) -> f64 {
        self.env.dt()
    }
}

/// Why a run stopped: the plant failed, or the controller on the target did.
#[derive(Debug)]
pub enum RunError {
    Env(EnvError),
    /// The firmware on the emulated core (link, boot, protocol), with its exit code class.
    Target(crate::target::TargetError),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Env(e) => write!(f, "{e}"),
            RunError::Target(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<EnvError> for RunError {
    fn from(e: EnvError) -> Self {
        RunError::Env(e)
    }
}

impl From<crate::target::TargetError> for RunError {
    fn from(e: crate::target::TargetError) -> Self {
        RunError::Target(e)
    }
}

/// What one tick cost the controller.
#[derive(Clone, Copy, Debug)]
pub struct TickCost {
    /// Compute time: measured on the host's clock, or estimated from `instructions` at the
    /// target chip's clock.
    pub ns: u64,
    /// Instructions the tick retired, counted by the emulator (targets only).
    pub instructions: Option<u64>,
}

/// The firmware's answer to a preference between ticks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Selection {
    /// This policy of the set runs now (a conditioned policy: it runs on the new preference).
    Running(usize),
    /// Refused, as the firmware said it (`mow_policy::EvalError`'s message): the policy and its
    /// preference are as they were.
    Refused(String),
}

/// The firmware side of the closed loop: [`ControlLoop`] in this process, or the firmware on an
/// emulated core (`crate::target::QemuFirmware`), or both in lockstep (`crate::target::Parity`).
pub trait Controller {
    fn num_objectives(&self) -> usize;
    fn objective_names(&self) -> Vec<String>;
    fn policy_count(&self) -> usize;
    fn selected(&self) -> usize;
    /// Switches policy by preference: what the firmware answered ([`Selection`]); `Err` only
    /// when the link to it failed.
    fn select(&mut self, preference: &[f32]) -> Result<Selection, RunError>;
    /// A new episode.
    fn reset(&mut self) -> Result<(), RunError>;
    /// When the monitor runs its critics ([`ControlLoop::set_monitor`]).
    fn set_monitor(&mut self, schedule: MonitorSchedule) -> Result<(), RunError>;
    /// The blob's (sensors, actuators): the first entries of a tick's frames that count.
    fn dims(&self) -> (usize, usize);
    /// One control tick: the sensor frame in, the commands out, `Y` into `y` (one per objective).
    fn tick(&mut self, sensors: &[f32; OBS], actuators: &mut [f32; ACT], y: &mut [f32]) -> Result<TickCost, RunError>;
    /// The loop's counters so far.
    fn stats(&mut self) -> Result<LoopStats<ACT, OBJ>, RunError>;
    /// True when `TickCost::ns` is measured on the host ([`thread_cpu_ns`]: an injected
    /// compute delay is then spent for real); else it is an estimate the delay is added to.
    fn wall_clock(&self) -> bool;
}

impl Controller for HostLoop<'_> {
    fn num_objectives(&self) -> usize {
        ControlLoop::num_objectives(self)
    }
    fn dims(&self) -> (usize, usize) {
        (self.obs_dim(), self.act_dim())
    }
    fn objective_names(&self) -> Vec<String> {
        self.policy().objectives().iter().map(|o| o.name.to_string()).collect()
    }
    fn policy_count(&self) -> usize {
        self.policy().policy_count()
    }
    fn selected(&self) -> usize {
        self.policy().selected()
    }
    fn select(&mut self, preference: &[f32]) -> Result<Selection, RunError> {
        Ok(match ControlLoop::select(self, preference) {
            Ok(i) => Selection::Running(i),
            Err(e) => Selection::Refused(e.to_string()),
        })
    }
    fn reset(&mut self) -> Result<(), RunError> {
        ControlLoop::reset(self);
        Ok(())
    }
    fn set_monitor(&mut self, schedule: MonitorSchedule) -> Result<(), RunError> {
        ControlLoop::set_monitor(self, schedule);
        Ok(())
    }
    fn tick(&mut self, sensors: &[f32; OBS], actuators: &mut [f32; ACT], y: &mut [f32]) -> Result<TickCost, RunError> {
        let t0 = thread_cpu_ns();
        let out = ControlLoop::tick(self, sensors, actuators);
        let ns = thread_cpu_ns().saturating_sub(t0);
        for (d, s) in y.iter_mut().zip(out) {
            *d = *s;
        }
        Ok(TickCost { ns, instructions: None })
    }
    fn stats(&mut self) -> Result<LoopStats<ACT, OBJ>, RunError> {
        Ok(self.stats)
    }
    fn wall_clock(&self) -> bool {
        true
    }
}

/// Injected faults; the defaults inject none.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Faults {
    /// Standard deviation of Gaussian noise added to every sensor entry (in the sensor's units).
    pub sensor_noise: f32,
    /// Probability that a sensor entry drops out on a tick (read as NaN; the firmware holds
    /// its last good value).
    pub dropout: f64,
    /// Apply each command one tick late.
    pub actuation_delay: bool,
    /// Multiply every command by this gain before the actuator.
    pub actuator_gain: f32,
    /// Clamp every command to +-this at the actuator (infinite: no clamp).
    pub actuator_saturation: f32,
    /// Extra compute time spent inside every tick, in microseconds (forces deadline misses when
    /// above the tick budget).
    pub compute_delay_us: u64,
    /// Spend `compute_delay_us` on every this-many-th tick of the run only (ticks N-1, 2N-1,
    /// ...; 1: every tick), so that missed and met deadlines alternate.
    pub compute_delay_every: u64,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            sensor_noise: 0.0,
            dropout: 0.0,
            actuation_delay: false,
            actuator_gain: 1.0,
            actuator_saturation: f32::INFINITY,
            compute_delay_us: 0,
            compute_delay_every: 1,
        }
    }
}

/// How the run is driven.
#[derive(Clone, Debug)]
pub struct RunConfig {
    pub episodes: usize,
    pub seed: u64,
    /// Stop an episode after this many ticks (None: run to the env's end).
    pub ticks: Option<u64>,
    pub realtime: bool,
    pub faults: Faults,
    /// Policy switches without reboot: before run tick `t` (counted over the whole run from 0),
    /// select by the preference ([`ControlLoop::select`]). Sorted by tick.
    pub switches: Vec<(u64, Vec<f32>)>,
    /// When the firmware's monitor runs its critics (set before the first tick).
    pub monitor: MonitorSchedule,
}

/// One policy switch during the run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Switch {
    pub tick: u64,
    pub preference: Vec<f32>,
    /// The selected policy's index, or why the preference was refused (the policy kept running).
    pub policy: Option<usize>,
    pub error: Option<String>,
    /// Time the switch took (decoding the chosen policy from the blob).
    pub ns: u64,
}

/// Per-tick compute time of the firmware side against the budget.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Timing {
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub max_ns: u64,
    pub budget_ns: u64,
    pub deadline_misses: u64,
    /// What the firmware did on each miss.
    pub miss_reaction: &'static str,
}

/// The objective monitor Y = W V over the run, per objective (in the blob's critic units).
#[derive(Clone, Debug, serde::Serialize)]
pub struct MonitorStat {
    pub mean: f64,
    pub min: f64,
    /// Least-squares slope of Y against the tick index within an episode, pooled over episodes
    /// (per tick).
    pub trend_per_tick: f64,
}

pub struct RunReport {
    pub summary: RolloutSummary,
    pub timing: Timing,
    pub monitor: Vec<(String, MonitorStat)>,
    pub saturation: Vec<u64>,
    pub rejected_inputs: u64,
    pub held_actions: u64,
    pub ticks: u64,
    pub faults: Faults,
    pub policy_count: usize,
    /// The policy running when the run started.
    pub first_policy: usize,
    /// The preference the run started on (`--preference`, or a conditioned blob's own).
    pub preference: Option<Vec<f32>>,
    pub switches: Vec<Switch>,
    /// Where `timing` comes from: the host's clock, or the target's instruction counts.
    pub timing_source: String,
    /// The monitor's schedule (`every-tick` or `round-robin`).
    pub monitor_schedule: &'static str,
    /// Instructions per tick (min, median, max), when the controller counted them.
    pub instructions_per_tick: Option<(u64, u64, u64)>,
    /// Filled by `firmware-sim run --target`: the controller build and its bit-for-bit check
    /// against this host's `ControlLoop` on the same frames.
    pub target: Option<serde_json::Value>,
    pub parity: Option<serde_json::Value>,
}

impl RunReport {
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = self.summary.to_json();
        v["timing"] = serde_json::json!(self.timing);
        v["monitor"] = self
            .monitor
            .iter()
            .map(|(n, m)| (n.clone(), serde_json::json!(m)))
            .collect::<serde_json::Map<_, _>>()
            .into();
        v["saturation_counts"] = serde_json::json!(self.saturation);
        v["rejected_inputs"] = serde_json::json!(self.rejected_inputs);
        v["held_actions"] = serde_json::json!(self.held_actions);
        v["monitor_zero"] = self
            .monitor
            .iter()
            .filter(|(_, m)| m.min == 0.0 && m.mean == 0.0)
            .map(|(n, _)| serde_json::json!(n))
            .collect::<Vec<_>>()
            .into();
        v["ticks"] = serde_json::json!(self.ticks);
        v["faults"] = serde_json::json!(self.faults);
        v["policy_count"] = serde_json::json!(self.policy_count);
        v["policy"] = serde_json::json!(self.first_policy);
        if let Some(p) = &self.preference {
            v["preference"] = serde_json::json!(p);
        }
        v["policy_switches"] = serde_json::json!(self.switches);
        v["timing"]["source"] = serde_json::json!(self.timing_source);
        v["monitor_schedule"] = serde_json::json!(self.monitor_schedule);
        if let Some(t) = &self.target {
            v["target"] = t.clone();
        }
        if let Some(p) = &self.parity {
            v["parity"] = p.clone();
        }
        v
    }

    pub fn to_table(&self) -> String {
        let t = &self.timing;
        let mut s = self.summary.to_table();
        s += &format!(
            "timing per tick (firmware side, {}): p50 {} ns, p99 {} ns, max {} ns; budget {} ns; {} deadline misses ({})\n",
            self.timing_source, t.p50_ns, t.p99_ns, t.max_ns, t.budget_ns, t.deadline_misses, t.miss_reaction
        );
        s += "objective monitor Y = W V (critic units): ";
        // An objective whose Y is 0 on every tick (its minimum and its mean 0) has a critic that
        // gives 0: shown apart, with the reason, not as a row of zeros.
        let (zero, live): (Vec<_>, Vec<_>) = self.monitor.iter().partition(|(_, m)| m.min == 0.0 && m.mean == 0.0);
        s += &live
            .iter()
            .map(|(n, m)| format!("{n} mean {:.3} min {:.3} trend {:+.2e}/tick", m.mean, m.min, m.trend_per_tick))
            .collect::<Vec<_>>()
            .join("; ");
        if !zero.is_empty() {
            let names: Vec<&str> = zero.iter().map(|(n, _)| n.as_str()).collect();
            s += &format!(
                "{}{} read 0 on every tick: their critics give 0 (untrained; a single-objective ppo blob trains only its objective's critic)",
                if live.is_empty() { "" } else { "; " },
                names.join(", ")
            );
        }
        s += &format!(
            "\nticks {}, rejected non-finite inputs {}, held actions {}, saturated actuator-ticks {}\n",
            self.ticks,
            self.rejected_inputs,
            self.held_actions,
            self.saturation.iter().sum::<u64>()
        );
        if let Some(p) = &self.preference {
            let names: Vec<&str> = self.summary.env.objectives().iter().map(|o| o.name).collect();
            s += &format!("preference at the start: {p:?} ({})\n", names.join(", "));
        }
        if self.policy_count > 1 {
            s += &format!("policy {} of {} at the start", self.first_policy, self.policy_count);
            for w in &self.switches {
                match (w.policy, &w.error) {
                    (Some(i), _) => s += &format!("; tick {}: policy {i} ({} ns)", w.tick, w.ns),
                    (None, e) => s += &format!("; tick {}: refused ({})", w.tick, e.as_deref().unwrap_or("")),
                }
            }
            s += "\n";
        }
        s
    }
}

fn percentile(sorted: &[u64], p: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// The calling thread's CPU time in nanoseconds: the clock of a host tick. Unlike the wall
/// clock it does not count the time the OS gave the core to other processes, so a tick of
/// 0.1 ms does not "miss" the 15 ms deadline because the machine is busy (that made the
/// closed loop's commands, and so the episode, depend on the machine's load).
pub fn thread_cpu_ns() -> u64 {
    // A thread's clock starts near 0, so u64 nanoseconds last for centuries of CPU time.
    cpu_time::ThreadTime::now().as_duration().as_nanos() as u64
}

/// Spends `us` microseconds of this thread's CPU time (a compute delay, on the tick's clock).
fn spin_for(us: u64) {
    if us == 0 {
        return;
    }
    let t = thread_cpu_ns();
    while thread_cpu_ns() - t < us * 1000 {
        std::hint::spin_loop();
    }
}

/// Runs `cfg.episodes` episodes of the booted firmware against `plant`; episode `e` is reset
/// with seed `cfg.seed + e` (as `mow-train eval`).
pub fn run(
    fw: &mut impl Controller,
    plant: &mut impl Plant,
    kind: Robot,
    cfg: &RunConfig,
) -> Result<RunReport, RunError> {
    let budget_ns = (plant.period_s() * 1e9) as u64;
    let f = &cfg.faults;
    let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed ^ 0xf1a7);
    let noise = Normal::new(0.0f32, f.sensor_noise.max(0.0)).expect("a non-negative std");
    let k = fw.num_objectives();
    let names = fw.objective_names();
    let (obs_dim, act_dim) = fw.dims();
    let mut counts = Vec::new();
    let mut y = [0.0f32; OBJ];
    let mut times = Vec::new();
    let mut misses = 0u64;
    let mut episodes = Vec::new();
    let mut trend = vec![(0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64); k]; // n, sum t, sum y, sum t^2, sum t y
    let (mut sensors, mut frame) = ([0.0f32; OBS], [0.0f32; OBS]);
    let mut reward = Vec::new();
    let start = Instant::now();
    let mut total_ticks = 0u64;
    fw.set_monitor(cfg.monitor)?;
    let first_policy = fw.selected();
    let mut switches = Vec::new();
    let mut pending_switches = cfg.switches.iter().peekable();
    for e in 0..cfg.episodes {
        plant.reset(cfg.seed + e as u64, &mut sensors)?;
        fw.reset()?;
        let mut command = [0.0f32; ACT];
        let mut pending = [0.0f32; ACT];
        let mut returns = Returns::new(kind.objectives().len());
        let mut len = 0u32;
        let mut next_tick = Instant::now();
        loop {
            // Sensor path faults.
            for (fr, &s) in frame[..obs_dim].iter_mut().zip(&sensors[..obs_dim]) {
                let mut x = s;
                if f.sensor_noise > 0.0 {
                    x += noise.sample(&mut rng);
                }
                if f.dropout > 0.0 && rng.random_bool(f.dropout.min(1.0)) {
                    x = f32::NAN;
                }
                *fr = x;
            }
            // Policy switches due at this tick, between two control periods.
            while let Some((_, pref)) = pending_switches.next_if(|(t, _)| *t <= total_ticks) {
                let t = Instant::now();
                let (policy, error) = match fw.select(pref)? {
                    Selection::Running(i) => (Some(i), None),
                    Selection::Refused(why) => (None, Some(why)),
                };
                switches.push(Switch {
                    tick: total_ticks,
                    preference: pref.clone(),
                    policy,
                    error,
                    ns: t.elapsed().as_nanos() as u64,
                });
            }
            // The firmware side, timed (or counted, on a target).
            let mut fresh = [0.0f32; ACT];
            let cost = fw.tick(&frame, &mut fresh, &mut y[..k])?;
            let mut ns = cost.ns;
            if let Some(n) = cost.instructions {
                counts.push(n);
            }
            if (total_ticks + 1).is_multiple_of(f.compute_delay_every.max(1)) && f.compute_delay_us > 0 {
                if fw.wall_clock() {
                    let t0 = thread_cpu_ns();
                    spin_for(f.compute_delay_us);
                    ns += thread_cpu_ns() - t0;
                } else {
                    ns += f.compute_delay_us * 1000;
                }
            }
            for (i, &yi) in y[..k].iter().enumerate() {
                let tt = len as f64;
                let tr = &mut trend[i];
                *tr = (tr.0 + 1.0, tr.1 + tt, tr.2 + yi as f64, tr.3 + tt * tt, tr.4 + tt * yi as f64);
            }
            times.push(ns);
            if ns > budget_ns {
                // Missed the deadline: the actuators keep the previous command for this period;
                // the late result is dropped (the next tick computes a fresh one).
                misses += 1;
            } else {
                command = fresh;
            }
            // Actuator path faults.
            let mut out = if f.actuation_delay { std::mem::replace(&mut pending, command) } else { command };
            for u in out[..act_dim].iter_mut() {
                *u *= f.actuator_gain;
                if f.actuator_saturation.is_finite() {
                    *u = u.clamp(-f.actuator_saturation, f.actuator_saturation);
                }
            }
            let done = plant.advance(&out, &mut sensors, &mut reward)?;
            returns.add(&reward);
            len += 1;
            total_ticks += 1;
            if cfg.realtime {
                next_tick += Duration::from_secs_f64(plant.period_s());
                if let Some(wait) = next_tick.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            if done || cfg.ticks.is_some_and(|n| len as u64 >= n) {
                break;
            }
        }
        episodes.push(returns.finish(len));
    }
    times.sort_unstable();
    counts.sort_unstable();
    let stats = fw.stats()?;
    let monitor = (0..k)
        .map(|i| {
            let (n, st, sy, stt, sty) = trend[i];
            let denom = n * stt - st * st;
            let slope = if denom.abs() > 0.0 { (n * sty - st * sy) / denom } else { 0.0 };
            (
                names[i].clone(),
                MonitorStat {
                    mean: stats.monitor_sum[i] / stats.ticks.max(1) as f64,
                    min: stats.monitor_min[i] as f64,
                    trend_per_tick: slope,
                },
            )
        })
        .collect();
    Ok(RunReport {
        summary: RolloutSummary { env: kind, episodes, env_steps: total_ticks, seconds: start.elapsed().as_secs_f64() },
        timing: Timing {
            p50_ns: percentile(&times, 0.5),
            p99_ns: percentile(&times, 0.99),
            max_ns: times.last().copied().unwrap_or(0),
            budget_ns,
            deadline_misses: misses,
            miss_reaction: "held the previous command for the missed period and dropped the late result",
        },
        monitor,
        saturation: stats.saturated[..act_dim].to_vec(),
        rejected_inputs: stats.rejected_inputs,
        held_actions: stats.held_actions,
        ticks: total_ticks,
        faults: cfg.faults.clone(),
        policy_count: fw.policy_count(),
        first_policy,
        preference: None,
        switches,
        monitor_schedule: cfg.monitor.name(),
        timing_source: if fw.wall_clock() {
            "host thread CPU time".to_string()
        } else {
            "estimate from the emulator's instruction counts".to_string()
        },
        instructions_per_tick: (!counts.is_empty())
            .then(|| (counts[0], percentile(&counts, 0.5), counts[counts.len() - 1])),
        target: None,
        parity: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tick's clock leaves out time the thread does not run (here: asleep, as when the OS
    /// gives the core to another process), and counts time it computes.
    #[test]
    fn the_tick_clock_counts_computing_not_waiting() {
        let t = thread_cpu_ns();
        std::thread::sleep(Duration::from_millis(60));
        let asleep = thread_cpu_ns() - t;
        assert!(asleep < 15_000_000, "{asleep} ns of CPU time while asleep 60 ms");
        let t = thread_cpu_ns();
        spin_for(20_000);
        let spun = thread_cpu_ns() - t;
        assert!(spun >= 20_000_000, "{spun} ns of CPU time in a 20 ms spin");
    }
}
