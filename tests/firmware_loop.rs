//! Host-side closed-loop tests of the firmware: equivalence with `mow-train eval`, and
//! deterministic fault scenarios whose reports move in the documented direction.

use firmware_sim::core::MonitorSchedule;
use firmware_sim::host::{ACT, Faults, HostLoop, MujocoPlant, OBS, RunConfig, RunReport, run};
use mow_train::deploy::eval::eval_blob;
use mow_train::deploy::policy::{MlpParams, PolicySnapshot};
use mow_train::env::Robot;
use rand::SeedableRng;

fn blob() -> Vec<u8> {
    PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 21).export("test").unwrap()
}

fn go(bytes: &[u8], episodes: usize, ticks: Option<u64>, faults: Faults) -> RunReport {
    let mut fw = HostLoop::boot_within(bytes).unwrap();
    let mut plant = MujocoPlant::new(Robot::shipped("humanoid").unwrap()).unwrap();
    run(
        &mut fw,
        &mut plant,
        Robot::shipped("humanoid").unwrap(),
        &RunConfig {
            episodes,
            seed: 1000,
            ticks,
            realtime: false,
            faults,
            switches: Vec::new(),
            monitor: MonitorSchedule::EveryTick,
        },
    )
    .unwrap()
}

fn metric(r: &RunReport, name: &str) -> f64 {
    r.summary.to_json()["objectives"][name]["mean"].as_f64().unwrap()
}

#[test]
fn nominal_firmware_equals_trainer_evaluation_exactly() {
    let b = blob();
    let fw = go(&b, 4, None, Faults::default());
    let ev = eval_blob(&b, 4, 1000, 2).unwrap();
    for (a, e) in fw.summary.episodes.iter().zip(&ev.episodes) {
        assert_eq!(a.length, e.length);
        assert_eq!(a.sums, e.sums, "bit-identical per-episode sums");
    }
    assert_eq!(fw.summary.to_json()["objectives"], ev.to_json()["objectives"]);
    assert_eq!(fw.timing.deadline_misses, 0);
    assert_eq!(fw.rejected_inputs, 0);
    assert_eq!(fw.held_actions, 0);
    assert!(fw.timing.p50_ns > 0 && fw.timing.p50_ns < fw.timing.budget_ns);
    assert_eq!(fw.timing.budget_ns, 15_000_000);
    // Pinned bounds of this deterministic scenario (random weights fall within ~20 steps).
    let mel = metric(&fw, "mel");
    assert!((5.0..200.0).contains(&mel), "{mel}");
    assert_eq!(fw.monitor.len(), 5);
    // And the same run twice gives the same report.
    let again = go(&b, 4, None, Faults::default());
    assert_eq!(again.summary.to_json()["objectives"], fw.summary.to_json()["objectives"]);
    assert_eq!(again.saturation, fw.saturation);
}

#[test]
fn faults_move_the_report_in_the_documented_direction() {
    let b = blob();
    let nominal = go(&b, 2, None, Faults::default());
    // Sensor noise changes what the policy sees, hence the episodes.
    let noisy = go(&b, 2, None, Faults { sensor_noise: 0.5, ..Faults::default() });
    assert_ne!(noisy.summary.to_json()["objectives"], nominal.summary.to_json()["objectives"]);
    // Dropout: about 20% of all sensor entries are rejected and held.
    let drop = go(&b, 2, None, Faults { dropout: 0.2, ..Faults::default() });
    let entries = drop.ticks as f64 * 348.0;
    let share = drop.rejected_inputs as f64 / entries;
    assert!((0.17..0.23).contains(&share), "{share}");
    // A one-tick actuation delay changes the trajectory too.
    let delayed = go(&b, 2, None, Faults { actuation_delay: true, ..Faults::default() });
    assert_ne!(delayed.summary.to_json()["objectives"], nominal.summary.to_json()["objectives"]);
    // Zero gain: the actuators receive nothing, so the control cost is exactly 0.
    let dead = go(&b, 1, Some(20), Faults { actuator_gain: 0.0, ..Faults::default() });
    assert_eq!(metric(&dead, "qctrl"), 0.0);
    // Saturation at 0.1: the control cost per step is at most 0.1 * 17 * 0.1^2.
    let sat = go(&b, 1, Some(20), Faults { actuator_saturation: 0.1, ..Faults::default() });
    assert!(metric(&sat, "qctrl") >= -0.1 * 17.0 * 0.01 - 1e-12);
    assert!(metric(&nominal, "qctrl") < metric(&sat, "qctrl"));
    // A compute delay above the 15 ms budget misses every deadline.
    let slow = go(&b, 1, Some(3), Faults { compute_delay_us: 15_500, ..Faults::default() });
    assert_eq!(slow.timing.deadline_misses, 3);
    assert!(slow.timing.p50_ns > slow.timing.budget_ns);
    assert!(slow.timing.miss_reaction.contains("held the previous command"));
}

#[test]
fn blobs_the_build_cannot_run_are_refused_at_boot() {
    let good = blob();
    let mut bad = good.clone();
    bad[100] ^= 0x40;
    assert!(HostLoop::boot_within(&bad).is_err(), "corrupt");
    assert!(HostLoop::boot_within(&good[..good.len() / 2]).is_err(), "truncated");
    let mut v5 = good.clone();
    v5[4] = 5;
    assert!(HostLoop::boot_within(&v5).err().unwrap().to_string().contains("version 5"));
    // A v1 payload under a v3 or v4 header is not a set of theirs.
    for v in [3, 4] {
        let mut other = good.clone();
        other[4] = v;
        assert!(HostLoop::boot_within(&other).is_err(), "a v1 payload labelled version {v}");
    }
    // A v1 payload under a v2 header is not a v2 set.
    let mut v2 = good.clone();
    v2[4] = 2;
    assert!(HostLoop::boot_within(&v2).is_err(), "a v1 payload labelled version 2");
    // Wider hidden layers than the build's 64-unit scratch.
    let mut wide = PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 2);
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    wide.actor = MlpParams::random(&[348, 128, 128, 17], &mut rng);
    let e = HostLoop::boot_within(&wide.export("test").unwrap()).err().unwrap();
    assert!(e.to_string().contains("capacity"), "{e}");
}

fn commands(bytes: &[u8], ticks: u64, faults: Faults) -> (RunReport, Vec<[f32; ACT]>) {
    let mut fw = HostLoop::boot_within(bytes).unwrap();
    let mut plant = mow_tests::recording(Robot::shipped("humanoid").unwrap());
    let cfg = RunConfig {
        episodes: 1,
        seed: 1000,
        ticks: Some(ticks),
        realtime: false,
        faults,
        switches: Vec::new(),
        monitor: MonitorSchedule::EveryTick,
    };
    let r = run(&mut fw, &mut plant, Robot::shipped("humanoid").unwrap(), &cfg).unwrap();
    (r, plant.commands)
}

#[test]
fn a_missed_deadline_holds_the_previous_command() {
    let b = blob();
    let (_, nominal) = commands(&b, 6, Faults::default());
    // Every second tick (ticks 1, 3, 5) overruns the 15 ms budget.
    let (slow, held) =
        commands(&b, 6, Faults { compute_delay_us: 15_500, compute_delay_every: 2, ..Faults::default() });
    assert_eq!(slow.timing.deadline_misses, 3);
    assert_eq!(held.len(), 6);
    // Tick 0 met its deadline: the same command as the nominal run's.
    assert_eq!(held[0], nominal[0]);
    assert!(held[0].iter().any(|&u| u != 0.0), "a policy command, not the boot value");
    for t in [1, 3, 5] {
        assert_eq!(held[t], held[t - 1], "tick {t} missed: the previous command is held");
    }
    for t in [2, 4] {
        // A tick that met its deadline applies its own, fresh command.
        assert_ne!(held[t], held[t - 1], "tick {t}");
    }
    // Tick 1 of the nominal run applied a fresh command, different from the held one.
    assert_ne!(nominal[1], held[1]);
}

/// The round-robin monitor: the same commands as every-tick; on the first tick every critic
/// runs (the same Y), then tick t refreshes critic t mod I only, and Y is W times each critic's
/// latest value, computed here from the policy's own critics on the recorded frames.
#[test]
fn the_round_robin_monitor_refreshes_one_critic_per_tick_and_changes_no_command() {
    let b = PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 5).export("test").unwrap();
    let mut every = HostLoop::boot_within(&b).unwrap();
    let mut rr = HostLoop::boot_within(&b).unwrap();
    rr.set_monitor(MonitorSchedule::RoundRobin);
    assert_eq!(rr.monitor_schedule(), MonitorSchedule::RoundRobin);
    let mut policy = mow_policy::Policy::<348, 17, 64, 8>::from_blob(&b).unwrap();
    let k = policy.num_objectives();
    assert_eq!(k, 5);
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let mut latest = vec![0.0f32; k];
    for t in 0..12u64 {
        let obs: [f32; 348] = std::array::from_fn(|_| rand::Rng::random_range(&mut rng, -1.0f32..1.0));
        // The host loop's frames are its capacity; a tick reads the blob's 348.
        let mut frame = [0.0f32; OBS];
        frame[..348].copy_from_slice(&obs);
        let frame_obs = obs;
        let (mut a1, mut a2) = ([0.0f32; ACT], [0.0f32; ACT]);
        let y_every = every.tick(&frame, &mut a1).to_vec();
        let y_rr = rr.tick(&frame, &mut a2).to_vec();
        let frame = frame_obs;
        assert_eq!(a1, a2, "tick {t}: the monitor changes no command");
        let mut v = vec![0.0f32; k];
        policy.values(&frame, &mut v).unwrap();
        if t == 0 {
            latest.copy_from_slice(&v);
            assert_eq!(y_rr, y_every, "the first tick runs every critic");
        } else {
            let j = (t % k as u64) as usize;
            latest[j] = v[j];
        }
        let mut want = vec![0.0f32; k];
        policy.mix(&latest, &mut want).unwrap();
        assert_eq!(y_rr, want, "tick {t}");
        if t >= 1 {
            assert_ne!(y_rr, y_every, "tick {t}: stale critics give another Y");
        }
    }
    // A policy switch or a new schedule runs every critic again on the next tick.
    rr.set_monitor(MonitorSchedule::RoundRobin);
    let frame = [0.25f32; 348];
    let mut wide = [0.0f32; OBS];
    wide[..348].copy_from_slice(&frame);
    let (mut a1, mut a2) = ([0.0f32; ACT], [0.0f32; ACT]);
    assert_eq!(rr.tick(&wide, &mut a2).to_vec(), every.tick(&wide, &mut a1).to_vec());
    // Typed errors of the two new verbs.
    assert_eq!(policy.value(5, &frame), Err(mow_policy::EvalError::NoSuchObjective { index: 5, count: 5 }));
    let mut y = [0.0f32; 5];
    assert!(policy.mix(&[0.0; 4], &mut y).is_err());
    assert_eq!(policy.mix(&[f32::NAN, 0.0, 0.0, 0.0, 0.0], &mut y), Err(mow_policy::EvalError::NonFiniteOutput));
}
