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
//! other dimensions than the build's compile-time sizes (a controller build is sized from its
//! blob); [`ControlLoop::boot_within`] takes any blob that fits them (the host's loop, sized for
//! every robot); after a successful boot, [`ControlLoop::tick`] never panics and never
//! allocates, and reads the first `obs_dim` sensors and writes the first `act_dim` actuators.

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

impl<const ACT: usize, const OBJ: usize> LoopStats<ACT, OBJ> {
    /// Nothing counted yet (each monitor minimum at +infinity).
    pub const fn new() -> Self {
        LoopStats {
            ticks: 0,
            rejected_inputs: 0,
            held_actions: 0,
            saturated: [0; ACT],
            monitor_sum: [0.0; OBJ],
            monitor_min: [f32::INFINITY; OBJ],
        }
    }
}

impl<const ACT: usize, const OBJ: usize> Default for LoopStats<ACT, OBJ> {
    fn default() -> Self {
        Self::new()
    }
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
    /// Each sensor's last finite reading: the observation a tick acts on.
    last_obs: [f32; OBS],
    last_action: [f32; ACT],
    v: [f32; OBJ],
    y: [f32; OBJ],
    schedule: MonitorSchedule,
    /// Round robin: every critic has a value (false until the first full tick).
    filled: bool,
    /// The blob's sizes (the build's sizes after [`ControlLoop::boot`]).
    obs_dim: usize,
    act_dim: usize,
    pub stats: LoopStats<ACT, OBJ>,
}

impl<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize>
    ControlLoop<'a, OBS, ACT, WIDTH, OBJ>
{
    /// A loop with no policy yet, for a `static` (a `const fn`): the firmware boots its blob
    /// into it in place with [`ControlLoop::load`], so the loop (about 11 KiB for Humanoid's
    /// sizes) is never built on the stack and moved. Until a load succeeds a tick writes no
    /// actuator and counts a held action.
    pub const fn empty() -> Self {
        ControlLoop {
            policy: Policy::empty(),
            last_obs: [0.0; OBS],
            last_action: [0.0; ACT],
            v: [0.0; OBJ],
            y: [0.0; OBJ],
            schedule: MonitorSchedule::EveryTick,
            filled: false,
            obs_dim: 0,
            act_dim: 0,
            stats: LoopStats::new(),
        }
    }

    /// Boots from a blob (typically `include_bytes!`): the blob must have exactly this build's
    /// observation and action sizes, and fit its hidden-width and objective capacity.
    pub fn boot(blob: &'a [u8]) -> Result<Self, BlobError> {
        let mut fw = Self::empty();
        fw.load(blob)?;
        Ok(fw)
    }

    /// [`ControlLoop::boot`] in place (a controller's boot: the loop stays where it is, in
    /// static RAM). The loop starts afresh (held inputs, action, monitor and statistics
    /// cleared; the monitor schedule kept); after an error it has no policy, as
    /// [`ControlLoop::empty`].
    pub fn load(&mut self, blob: &'a [u8]) -> Result<(), BlobError> {
        let r = self.policy.load_exact(blob);
        self.restart();
        r
    }

    /// Boots from a blob whose sizes are at most the build's (the policy checks the capacity):
    /// the host's loop, one build for every robot. [`ControlLoop::tick`] then reads the first
    /// `obs_dim()` sensors and writes the first `act_dim()` actuators of its frames.
    pub fn boot_within(blob: &'a [u8]) -> Result<Self, BlobError> {
        let mut fw = Self::empty();
        fw.load_within(blob)?;
        Ok(fw)
    }

    /// [`ControlLoop::boot_within`] in place, as [`ControlLoop::load`].
    pub fn load_within(&mut self, blob: &'a [u8]) -> Result<(), BlobError> {
        let r = self.policy.load(blob);
        self.restart();
        r
    }

    /// The loop's state after a load: the policy's sizes, nothing held, statistics cleared.
    fn restart(&mut self) {
        self.obs_dim = self.policy.obs_dim();
        self.act_dim = self.policy.act_dim();
        self.last_obs = [0.0; OBS];
        self.last_action = [0.0; ACT];
        self.v = [0.0; OBJ];
        self.y = [0.0; OBJ];
        self.filled = false;
        self.stats = LoopStats::new();
    }

    /// [`ControlLoop::boot`] of a blob that must carry a valid signature by `public_key`'s
    /// holder (a `const` of the controller build): an unsigned, foreign-signed or altered blob
    /// is refused before anything is decoded.
    pub fn boot_signed(blob: &'a [u8], public_key: &[u8; 32]) -> Result<Self, BlobError> {
        let body = mow_core::signature::verify(blob, public_key)?;
        Self::boot(body)
    }

    /// [`ControlLoop::boot_signed`] in place, as [`ControlLoop::load`].
    pub fn load_signed(&mut self, blob: &'a [u8], public_key: &[u8; 32]) -> Result<(), BlobError> {
        let body = mow_core::signature::verify(blob, public_key)?;
        self.load(body)
    }

    /// [`ControlLoop::boot_within`] of a signed blob, as [`ControlLoop::boot_signed`].
    pub fn boot_signed_within(blob: &'a [u8], public_key: &[u8; 32]) -> Result<Self, BlobError> {
        let body = mow_core::signature::verify(blob, public_key)?;
        Self::boot_within(body)
    }

    /// The sensors a tick reads (the blob's observation size).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The actuators a tick writes (the blob's action size).
    pub fn act_dim(&self) -> usize {
        self.act_dim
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
        let (d, m) = (self.obs_dim, self.act_dim);
        for (i, &s) in sensors[..d].iter().enumerate() {
            if s.is_finite() {
                self.last_obs[i] = s;
            } else {
                self.stats.rejected_inputs += 1;
            }
        }
        // The monitor below runs on the observation `act` normalised (`*_last_obs`).
        match self.policy.act(&self.last_obs[..d], &mut actuators[..m]) {
            Ok(()) => self.last_action[..m].copy_from_slice(&actuators[..m]),
            Err(_) => {
                actuators[..m].copy_from_slice(&self.last_action[..m]);
                self.stats.held_actions += 1;
            }
        }
        let blob = self.policy.view();
        for (j, a) in actuators[..m].iter().enumerate() {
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

#[cfg(test)]
mod tests {
    //! The loop's own behaviour on small blobs (4 sensors, 2 actuators, a hidden layer of 3,
    //! HumanoidStandup's 3 objectives), copies in `firmware-sim/testdata/` of what
    //! `cargo run --release -p mow-train --example fuzz_seeds -- DIR` writes,
    //! checked against the policy run directly: no MuJoCo, so these run under the mutation
    //! tests of the core (docs/results/mutants/README.md).
    use super::*;
    extern crate std;

    const F32: &[u8] = include_bytes!("../testdata/tiny_v1_f32.blob");
    const SET: &[u8] = include_bytes!("../testdata/tiny_v2_set.blob");
    const PREF: &[u8] = include_bytes!("../testdata/tiny_v3_f32.blob");
    type Loop<'a> = ControlLoop<'a, 4, 2, 8, 3>;
    type Direct<'a> = Policy<'a, 4, 2, 8, 3>;

    /// A few sensor frames of different sizes and signs.
    fn frames() -> [[f32; 4]; 5] {
        [[0.1, -0.2, 0.3, 0.05], [1.5, 0.7, -2.0, 0.4], [-0.3, 0.0, 0.9, -1.1], [3.0, -3.0, 0.2, 0.0], [0.0; 4]]
    }

    #[test]
    fn schedule_names_parse_back_and_nothing_else_parses() {
        for s in [MonitorSchedule::EveryTick, MonitorSchedule::RoundRobin] {
            assert_eq!(MonitorSchedule::parse(s.name()), Some(s));
        }
        assert_eq!(MonitorSchedule::EveryTick.name(), "every-tick");
        assert_eq!(MonitorSchedule::RoundRobin.name(), "round-robin");
        assert_eq!(MonitorSchedule::parse("every_tick"), None);
        assert_eq!(MonitorSchedule::parse(""), None);
    }

    #[test]
    fn boot_refuses_other_sensor_or_actuator_counts_and_keeps_the_blobs_dims() {
        match ControlLoop::<5, 2, 8, 3>::boot(F32) {
            Err(BlobError::Shape { expected: 5, found: 4, .. }) => {}
            other => panic!("{:?}", other.err()),
        }
        match ControlLoop::<4, 3, 8, 3>::boot(F32) {
            Err(BlobError::Shape { expected: 3, found: 2, .. }) => {}
            other => panic!("{:?}", other.err()),
        }
        assert!(Loop::boot(&F32[..F32.len() - 1]).is_err());
        let l = Loop::boot(F32).unwrap();
        assert_eq!((l.policy().obs_dim(), l.policy().act_dim(), l.num_objectives()), (4, 2, 3));
        assert_eq!(l.monitor_schedule(), MonitorSchedule::EveryTick);
        // An unsigned blob is refused by the signed boot.
        assert!(Loop::boot_signed(F32, &[7; 32]).is_err());
    }

    #[test]
    fn a_loop_loaded_in_place_acts_as_one_booted_and_a_refused_load_leaves_no_policy() {
        // Empty (a firmware's `static` before its boot): a tick writes nothing, holds.
        let mut l = Loop::empty();
        let mut a = [7.0f32; 2];
        assert!(l.tick(&frames()[0], &mut a).is_empty());
        assert_eq!((a, l.stats.held_actions, l.obs_dim()), ([7.0, 7.0], 1, 0));
        // Loaded in place: every tick as a loop booted by value, the statistics from zero.
        l.load(F32).unwrap();
        let mut booted = Loop::boot(F32).unwrap();
        assert_eq!((l.stats.ticks, l.stats.held_actions), (0, 0));
        for f in frames() {
            let (mut x, mut y) = ([0.0f32; 2], [0.0f32; 2]);
            let (yx, yy) = (l.tick(&f, &mut x).to_vec(), booted.tick(&f, &mut y).to_vec());
            assert_eq!((x, yx), (y, yy));
        }
        // A refused load (a cut blob): no policy runs afterwards, not the old one, not half a new one.
        assert!(l.load(&F32[..F32.len() - 1]).is_err());
        assert_eq!((l.obs_dim(), l.act_dim(), l.num_objectives()), (0, 0, 0));
        assert!(l.tick(&frames()[1], &mut a).is_empty());
        assert_eq!(l.stats.held_actions, 1);
        // And a set loads into the same loop.
        l.load(SET).unwrap();
        assert_eq!(l.policy().policy_count(), Direct::from_blob(SET).unwrap().policy_count());
    }

    #[test]
    fn each_tick_acts_and_monitors_as_the_policy_does_and_counts_its_statistics() {
        let mut l = Loop::boot(F32).unwrap();
        let mut p = Direct::from_blob(F32).unwrap();
        let view = Direct::from_blob(F32).unwrap();
        let lo = [view.view().action_low.get(0).unwrap(), view.view().action_low.get(1).unwrap()];
        let hi = [view.view().action_high.get(0).unwrap(), view.view().action_high.get(1).unwrap()];
        let (mut sum, mut min, mut sat) = ([0.0f64; 3], [f32::INFINITY; 3], [0u64; 2]);
        for (t, f) in frames().iter().enumerate() {
            let mut a = [0.0f32; 2];
            let y = l.tick(f, &mut a).to_vec();
            let (mut want_a, mut v, mut want_y) = ([0.0f32; 2], [0.0f32; 3], [0.0f32; 3]);
            p.act(f, &mut want_a).unwrap();
            p.monitor(f, &mut v, &mut want_y).unwrap();
            assert_eq!(a, want_a, "tick {t}");
            assert_eq!(y, want_y, "tick {t}");
            for i in 0..3 {
                sum[i] += want_y[i] as f64;
                min[i] = min[i].min(want_y[i]);
            }
            for j in 0..2 {
                sat[j] += u64::from(a[j] <= lo[j] || a[j] >= hi[j]);
            }
        }
        assert_eq!(l.stats.ticks, 5);
        assert_eq!((l.stats.rejected_inputs, l.stats.held_actions), (0, 0));
        assert_eq!(l.stats.monitor_sum, sum);
        assert_eq!(l.stats.monitor_min, min);
        assert_eq!(l.stats.saturated, sat);
        // The frames drive some actuator to a bound and leave some inside: both branches count.
        let total: u64 = sat.iter().sum();
        assert!(total > 0 && total < 10, "saturated {sat:?}");
    }

    #[test]
    fn a_non_finite_sensor_holds_its_last_good_value_until_reset_forgets_it() {
        let mut l = Loop::boot(F32).unwrap();
        let mut p = Direct::from_blob(F32).unwrap();
        let good = [1.5, 0.7, -2.0, 0.4];
        let mut a = [0.0f32; 2];
        l.tick(&good, &mut a);
        let broken = [f32::NAN, 0.1, f32::INFINITY, 0.2];
        l.tick(&broken, &mut a);
        let (mut want, mut want_y, mut v) = ([0.0f32; 2], [0.0f32; 3], [0.0f32; 3]);
        let held = [1.5, 0.1, -2.0, 0.2];
        p.act(&held, &mut want).unwrap();
        assert_eq!(a, want);
        assert_eq!(l.stats.rejected_inputs, 2);
        // Still held on the next broken frame (the held value is not overwritten by NaN).
        let y = l.tick(&broken, &mut a).to_vec();
        p.monitor(&held, &mut v, &mut want_y).unwrap();
        assert_eq!((a, y.as_slice()), (want, &want_y[..]));
        assert_eq!(l.stats.rejected_inputs, 4);
        // After reset a missing entry reads as 0.
        l.reset();
        l.tick(&broken, &mut a);
        p.act(&[0.0, 0.1, 0.0, 0.2], &mut want).unwrap();
        assert_eq!(a, want);
        assert_eq!((l.stats.rejected_inputs, l.stats.ticks), (6, 4));
    }

    #[test]
    fn the_round_robin_monitor_refreshes_critic_t_mod_i_and_never_changes_an_action() {
        let mut every = Loop::boot(F32).unwrap();
        let mut rr = Loop::boot(F32).unwrap();
        rr.set_monitor(MonitorSchedule::RoundRobin);
        assert_eq!(rr.monitor_schedule(), MonitorSchedule::RoundRobin);
        let mut p = Direct::from_blob(F32).unwrap();
        let mut v = [0.0f32; 3];
        for (t, f) in frames().iter().cycle().take(8).enumerate() {
            let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
            every.tick(f, &mut a);
            let y = rr.tick(f, &mut b).to_vec();
            assert_eq!(a, b, "tick {t}");
            // The first tick fills every critic; tick t then refreshes critic t mod 3.
            let mut all = [0.0f32; 3];
            p.values(f, &mut all).unwrap();
            if t == 0 {
                v = all;
            } else {
                v[t % 3] = all[t % 3];
            }
            let mut want = [0.0f32; 3];
            p.mix(&v, &mut want).unwrap();
            assert_eq!(y, want, "tick {t}");
        }
        // Changing the schedule refills every critic on the next tick.
        rr.set_monitor(MonitorSchedule::RoundRobin);
        let f = [0.4, -0.4, 0.4, -0.4];
        let mut a = [0.0f32; 2];
        let y = rr.tick(&f, &mut a).to_vec();
        let (mut v, mut want) = ([0.0f32; 3], [0.0f32; 3]);
        p.monitor(&f, &mut v, &mut want).unwrap();
        assert_eq!(y, want);
    }

    #[test]
    fn select_switches_a_sets_policy_or_a_conditioned_preference_and_a_refusal_changes_nothing() {
        let mut l = Loop::boot(SET).unwrap();
        let n = l.policy().policy_count();
        assert!(n >= 2, "the set seed has {n} policies");
        // Each one-hot preference selects the policy whose evaluated vector maximises it.
        let mut seen = [false; 8];
        for i in 0..3 {
            let mut w = [0.0f32; 3];
            w[i] = 1.0;
            let want = (0..n)
                .max_by(|&a, &b| {
                    let (ea, eb) = (l.policy().evaluated(a).unwrap()[i], l.policy().evaluated(b).unwrap()[i]);
                    ea.partial_cmp(&eb).unwrap().then(b.cmp(&a))
                })
                .unwrap();
            assert_eq!(l.select(&w).unwrap(), want);
            assert_eq!(l.policy().selected(), want);
            seen[want] = true;
        }
        assert!(seen.iter().filter(|s| **s).count() >= 2, "the one-hot preferences pick one policy only");
        let before = l.policy().selected();
        assert!(l.select(&[0.5, 0.5]).is_err());
        assert!(l.select(&[f32::NAN, 0.5, 0.5]).is_err());
        assert_eq!(l.policy().selected(), before);

        let mut c = Loop::boot(PREF).unwrap();
        assert!(c.policy().is_conditioned());
        assert_eq!(c.select(&[0.2, 0.3, 0.5]).unwrap(), 0);
        assert_eq!(c.policy().preference().unwrap(), &[0.2, 0.3, 0.5]);
        assert!(c.select(&[0.2, 0.3, 0.6]).is_err());
        assert_eq!(c.policy().preference().unwrap(), &[0.2, 0.3, 0.5]);
        // The next tick runs on the new preference: its action is the direct policy's with it.
        let mut p = Direct::from_blob(PREF).unwrap();
        p.set_preference(&[0.2, 0.3, 0.5]).unwrap();
        let f = [0.1, -0.2, 0.3, 0.05];
        let (mut a, mut want) = ([0.0f32; 2], [0.0f32; 2]);
        c.tick(&f, &mut a);
        p.act(&f, &mut want).unwrap();
        assert_eq!(a, want);
    }
}
