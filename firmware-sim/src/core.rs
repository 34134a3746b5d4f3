//! The control-loop core a controller build compiles unchanged: `no_std`, no heap, the
//! policy and all scratch in one value the firmware can keep in static storage.
//!
//! Each tick: take the sensor frame, hold the last good value of every entry that is not
//! finite (a dropped or broken reading; counted as a rejected input), run the policy
//! (`mow-policy`, the clipped mean action), count saturated actuators, and update the on-board
//! objective monitor `Y = W V`. If the policy refuses (it cannot, once the inputs are
//! sanitised, but the firmware does not rely on that), the last action is held.
//!
//! The monitor runs on one of two schedules ([`MonitorSchedule`]): every critic every tick (the
//! default), or one critic per tick in turn, `Y = W V` from each critic's latest value, so that
//! a tick costs the actor and one critic (on a controller core the critics are most of the
//! work: five Humanoid critics hold four times the actor's multiply-adds). Actions never depend
//! on the monitor.
//!
//! Contract: [`ControlLoop::boot`] refuses a blob that is corrupt, of another version or of
//! other dimensions than the build's compile-time sizes; after a successful boot, [`ControlLoop::tick`]
//! never panics and never allocates.

use mow_policy::{BlobError, EvalError, Policy};

/// Counters and monitor statistics the firmware keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopStats<const ACT: usize, const OBJ: usize> {
    pub ticks: u64,
    /// Sensor entries that were not finite and were replaced by their last good value.
    pub rejected_inputs: u64,
    /// Ticks on which the policy refused and the last action was held.
    pub held_actions: u64,
    /// Per actuator: ticks on which the command sat at a bound.
    pub saturated: [u64; ACT],
    /// Sum, minimum of `Y_i` over ticks (the blob's critic units).
    pub monitor_sum: [f64; OBJ],
    pub monitor_min: [f32; OBJ],
}

/// When the on-board monitor runs its critics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MonitorSchedule {
    /// Every critic on every tick: `Y` of this tick's state.
    EveryTick,
    /// Critic `t mod I` on tick `t` (every critic on the first tick after boot or a change of
    /// schedule): each `V_j` is at most `I - 1` ticks old, and a tick costs one critic.
    RoundRobin,
}

impl MonitorSchedule {
    /// `every-tick` or `round-robin` (the CLI's and the PIL protocol's names).
    pub fn name(self) -> &'static str {
        match self {
            MonitorSchedule::EveryTick => "every-tick",
            MonitorSchedule::RoundRobin => "round-robin",
        }
    }

    /// The schedule of [`MonitorSchedule::name`], or `None`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "every-tick" => Some(MonitorSchedule::EveryTick),
            "round-robin" => Some(MonitorSchedule::RoundRobin),
            _ => None,
        }
    }
}

/// The control loop: the policy, its inputs' last good values and the last action.
pub struct ControlLoop<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize> {
    policy: Policy<'a, OBS, ACT, WIDTH, OBJ>,
    last_obs: [f32; OBS],
    obs: [f32; OBS],
    last_action: [f32; ACT],
    v: [f32; OBJ],
    y: [f32; OBJ],
    schedule: MonitorSchedule,
    /// Round robin: every critic has a value (false until the first full tick).
    filled: bool,
    pub stats: LoopStats<ACT, OBJ>,
}

impl<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize>
    ControlLoop<'a, OBS, ACT, WIDTH, OBJ>
{
    /// Boots from a blob (typically `include_bytes!`): the blob must have exactly this build's
    /// observation and action sizes, and fit its hidden-width and objective capacity.
    pub fn boot(blob: &'a [u8]) -> Result<Self, BlobError> {
        let policy = Policy::<OBS, ACT, WIDTH, OBJ>::from_blob(blob)?;
        if policy.obs_dim() != OBS {
            return Err(BlobError::Shape {
                what: "obs_dim (firmware sensors)",
                expected: OBS,
                found: policy.obs_dim(),
            });
        }
        if policy.act_dim() != ACT {
            return Err(BlobError::Shape {
                what: "act_dim (firmware actuators)",
                expected: ACT,
                found: policy.act_dim(),
            });
        }
        Ok(ControlLoop {
            policy,
            last_obs: [0.0; OBS],
            obs: [0.0; OBS],
            last_action: [0.0; ACT],
            v: [0.0; OBJ],
            y: [0.0; OBJ],
            schedule: MonitorSchedule::EveryTick,
            filled: false,
            stats: LoopStats {
                ticks: 0,
                rejected_inputs: 0,
                held_actions: 0,
                saturated: [0; ACT],
                monitor_sum: [0.0; OBJ],
                monitor_min: [f32::INFINITY; OBJ],
            },
        })
    }

    /// [`ControlLoop::boot`] of a blob that must carry a valid signature by `public_key`'s
    /// holder (a `const` of the controller build): an unsigned, foreign-signed or altered blob
    /// is refused before anything is decoded.
    pub fn boot_signed(blob: &'a [u8], public_key: &[u8; 32]) -> Result<Self, BlobError> {
        let body = mow_core::signature::verify(blob, public_key)?;
        Self::boot(body)
    }

    pub fn policy(&self) -> &Policy<'a, OBS, ACT, WIDTH, OBJ> {
        &self.policy
    }

    pub fn num_objectives(&self) -> usize {
        self.policy.num_objectives()
    }

    /// Applies a preference without rebooting. A preference-conditioned policy takes it as its
    /// input from the next tick on ([`Policy::set_preference`]: nothing is decoded) and stays
    /// the running policy; otherwise this switches to the policy of the blob whose evaluated
    /// objective vector maximises `preference` ([`Policy::select`]). Returns the running
    /// policy's index. The held inputs, the last action and the statistics carry over; a
    /// refused preference leaves the running policy and its preference.
    pub fn select(&mut self, preference: &[f32]) -> Result<usize, EvalError> {
        let r = if self.policy.is_conditioned() {
            self.policy.set_preference(preference).map(|()| self.policy.selected())
        } else {
            self.policy.select(preference)
        };
        if r.is_ok() {
            // Another policy's critics, or the same critics on another preference: the next
            // tick runs them all.
            self.filled = false;
        }
        r
    }

    /// Sets when the monitor runs its critics (the next tick runs all of them).
    pub fn set_monitor(&mut self, schedule: MonitorSchedule) {
        self.schedule = schedule;
        self.filled = false;
    }

    pub fn monitor_schedule(&self) -> MonitorSchedule {
        self.schedule
    }

    /// Starts a new episode: forgets the held inputs and action (statistics are kept).
    pub fn reset(&mut self) {
        self.last_obs = [0.0; OBS];
        self.last_action = [0.0; ACT];
    }

    /// One control tick: `sensors` in, `actuators` out; returns the monitor `Y` of this tick.
    pub fn tick(&mut self, sensors: &[f32; OBS], actuators: &mut [f32; ACT]) -> &[f32] {
        for (i, &s) in sensors.iter().enumerate() {
            if s.is_finite() {
                self.obs[i] = s;
                self.last_obs[i] = s;
            } else {
                self.obs[i] = self.last_obs[i];
                self.stats.rejected_inputs += 1;
            }
        }
        // The monitor below runs on the observation `act` normalised (`*_last_obs`).
        match self.policy.act(&self.obs, actuators) {
            Ok(()) => self.last_action = *actuators,
            Err(_) => {
                *actuators = self.last_action;
                self.stats.held_actions += 1;
            }
        }
        let blob = self.policy.view();
        for (j, a) in actuators.iter().enumerate() {
            let (lo, hi) = (blob.action_low.get(j).unwrap_or(f32::MIN), blob.action_high.get(j).unwrap_or(f32::MAX));
            if *a <= lo || *a >= hi {
                self.stats.saturated[j] += 1;
            }
        }
        let k = self.num_objectives();
        let ok = match self.schedule {
            MonitorSchedule::RoundRobin if self.filled => {
                let j = (self.stats.ticks % k.max(1) as u64) as usize;
                match self.policy.value_last_obs(j) {
                    Ok(vj) => {
                        self.v[j] = vj;
                        self.policy.mix(&self.v[..k], &mut self.y[..k]).is_ok()
                    }
                    Err(_) => false,
                }
            }
            _ => {
                let ok = self.policy.monitor_last_obs(&mut self.v[..k], &mut self.y[..k]).is_ok();
                self.filled = ok;
                ok
            }
        };
        if ok {
            for i in 0..k {
                self.stats.monitor_sum[i] += self.y[i] as f64;
                if self.y[i] < self.stats.monitor_min[i] {
                    self.stats.monitor_min[i] = self.y[i];
                }
            }
        }
        self.stats.ticks += 1;
        &self.y[..k]
    }
}
