//! The controller builds (`firmware-sim/controller-firmware/`) in QEMU, closed-loop against
//! MuJoCo (`firmware_sim::target`): a trained policy's episode on each core equals the host's
//! bit for bit (a preference-conditioned blob too, its preference turned between ticks; a suite
//! robot's blob, the firmware sized from it); the firmware on the target refuses a corrupted
//! blob (CRC) and one wider than its scratch with its typed error; a blob too big for the
//! chip's flash does not fit.
//!
//! They need the cross toolchain and QEMU (`bash scripts/setup-cross.sh`). Without them they
//! say so and pass, unless `MOW_TARGET_TESTS=1` (CI's `.ci/run` installs the tools and sets it),
//! when they fail.

use std::path::{Path, PathBuf};

use firmware_sim::core::MonitorSchedule;
use firmware_sim::host::{Controller, HostLoop, MujocoPlant, RunConfig, run};
use firmware_sim::target::{self, Parity, QemuFirmware, Target, TargetError};
use mow_train::env::Robot;

fn tools(t: Target) -> bool {
    let missing = match (target::toolchain(), target::qemu(&t.spec())) {
        (Ok(_), Ok(_)) => return true,
        (Err(e), _) | (_, Err(e)) => e,
    };
    if std::env::var("MOW_TARGET_TESTS").as_deref() == Ok("1") {
        panic!("MOW_TARGET_TESTS=1 but {missing}");
    }
    eprintln!("skipped ({} target): {missing}", t.spec().name);
    false
}

fn project(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// One episode (at most `ticks`) of `blob` on `t` and on the host; asserts they agree bit for bit.
fn closed_loop_equals_host(t: Target, blob: &Path, ticks: u64) -> serde_json::Value {
    closed_loop_with(t, blob, ticks, MonitorSchedule::EveryTick).0
}

/// [`closed_loop_with`] with preference switches before the given run ticks.
fn closed_loop_with(t: Target, blob: &Path, ticks: u64, monitor: MonitorSchedule) -> (serde_json::Value, u64) {
    closed_loop_switching(t, blob, ticks, monitor, vec![])
}

/// [`closed_loop_equals_host`] with the monitor on `monitor` and the preference `switches`;
/// also returns the median instructions per tick.
fn closed_loop_switching(
    t: Target,
    blob: &Path,
    ticks: u64,
    monitor: MonitorSchedule,
    switches: Vec<(u64, Vec<f32>)>,
) -> (serde_json::Value, u64) {
    let bytes = std::fs::read(blob).unwrap();
    let elf = target::build(t, blob).unwrap();
    let names = HostLoop::boot_within(&bytes).unwrap().objective_names();
    let cfg = RunConfig {
        episodes: 1,
        seed: 1000,
        ticks: Some(ticks),
        realtime: false,
        faults: Default::default(),
        switches,
        monitor,
    };

    let mut host = HostLoop::boot_within(&bytes).unwrap();
    // The plant is the blob's robot.
    let robot = Robot::from_blob_id(host.policy().provenance().env_id).unwrap();
    let alone = run(&mut host, &mut MujocoPlant::new(robot).unwrap(), robot, &cfg).unwrap();

    let qemu = QemuFirmware::start(t, &elf, names).unwrap();
    assert_eq!((qemu.obs_dim, qemu.act_dim), (robot.obs_dim, robot.nu), "the firmware is sized from its blob");
    let mut pair = Parity::new(qemu, HostLoop::boot_within(&bytes).unwrap());
    let on_target = run(&mut pair, &mut MujocoPlant::new(robot).unwrap(), robot, &cfg).unwrap();
    assert!(pair.first_mismatch.is_none(), "{:?}", pair.first_mismatch);
    // Every preference switch happened, on both sides, without an error.
    assert_eq!(on_target.switches.len(), cfg.switches.len());
    assert!(on_target.switches.iter().all(|s| s.error.is_none()), "{:?}", on_target.switches);
    assert!(pair.ticks >= 10, "{} ticks", pair.ticks);
    assert_eq!(pair.ticks, on_target.ticks);
    // The plant saw the same commands: the episode's every objective sum, bit for bit.
    assert_eq!(alone.summary.episodes.len(), 1);
    let (a, b) = (&alone.summary.episodes[0], &on_target.summary.episodes[0]);
    assert_eq!(a.length, b.length);
    for (x, y) in a.sums.iter().zip(&b.sums) {
        assert_eq!(x.to_bits(), y.to_bits(), "{x} vs {y}");
    }
    // The target's own counters agree with the host's loop.
    assert_eq!(on_target.saturation, alone.saturation);
    let (min, median, max) = on_target.instructions_per_tick.unwrap();
    assert!(0 < min && min <= median && median <= max, "{min} {median} {max}");
    // The cycle profile (one traced tick; as `firmware-sim run --target` does, not for a tick
    // too long to trace).
    let profile = (median <= target::PROFILE_MAX_INSTRUCTIONS).then(|| {
        let frame = pair.target.first_frame.as_ref().unwrap();
        let p = target::profile_tick(t, &elf, names_of(&bytes), frame, &bytes).unwrap();
        check_profile(&p, &bytes, max);
        p
    });
    let ipt = on_target.instructions_per_tick;
    let report =
        target::report(t, &elf, &bytes, &pair.target, ipt, 0.015, profile.as_ref().ok_or("long".into())).unwrap();
    // The cycle estimate: the instructions at the profile's rate; the share of the period
    // follows the cycles.
    // The blob's format, and the faster one for this core when it is not in it.
    let v = report["blob_format_version"].as_u64().unwrap();
    let faster = match (t, v) {
        (Target::CortexM4f, 1..=3) => Some(4),
        (Target::Rv32imac | Target::Fe310, 4) => Some(2),
        _ => None,
    };
    assert_eq!(report["faster_format_version"].as_u64(), faster, "{report}");
    // The per-network sums are the layers' sums.
    let (layers, networks) = (report["layers"].as_array().unwrap(), report["networks"].as_array().unwrap());
    let sum = |v: &[serde_json::Value], k: &str| v.iter().map(|x| x[k].as_u64().unwrap()).sum::<u64>();
    for k in ["macs", "instructions", "est_cycles"] {
        assert_eq!(sum(layers, k), sum(networks, k), "{k}");
    }
    if profile.is_some() {
        assert_eq!(networks.len(), 1 + names_of(&bytes).len(), "{report}");
    }
    let est = report["est_cycles_per_tick"]["median"].as_u64().unwrap();
    let cpi = profile.as_ref().map_or(1.0, |p| p.cycles_per_instruction);
    assert_eq!(est, (median as f64 * cpi).round() as u64);
    let share = est as f64 / report["clock_hz"].as_f64().unwrap() / 0.015;
    assert!((report["est_share_of_period"].as_f64().unwrap() - share).abs() < 1e-9, "{report}");
    let (stack, peak) = pair.target.stack;
    assert!(0 < peak && peak < stack, "stack peak {peak} of {stack}");
    // The loop is booted in place in static RAM and every network decoded where it stays:
    // boot and ticks together need at most 4 KiB of stack.
    assert!(peak <= 4096, "stack peak {peak} bytes");
    assert!(report["flash_bytes"].as_u64().unwrap() > bytes.len() as u64);
    assert!(report["flash_bytes"].as_u64().unwrap() < report["flash_capacity_bytes"].as_u64().unwrap());
    // The loop lives in static RAM: its policy, scratch and frames (9 KB and more for Humanoid's
    // 348 sensors, about 5 KB for Hopper's 11).
    assert!(report["ram_static_bytes"].as_u64().unwrap() > 4000, "{report}");
    (report, median)
}

fn names_of(bytes: &[u8]) -> Vec<String> {
    HostLoop::boot_within(bytes).unwrap().objective_names()
}

/// The cycle profile of one traced tick: one entry per layer of the blob's networks, in the
/// order a tick runs them, together most of the tick's instructions, each charged at least a
/// cycle an instruction (multi-cycle loads, multiplies and, on the M4F, flash wait states).
/// `full`: the instructions of a tick with every critic (the run's `max`: with round robin,
/// its first tick).
fn check_profile(p: &firmware_sim::cycles::Profile, bytes: &[u8], full: u64) {
    let shapes = target::layer_shapes(bytes);
    assert!(p.note.is_none(), "{:?}", p.note);
    assert_eq!(p.layers.len(), shapes.len());
    for (l, s) in p.layers.iter().zip(&shapes) {
        assert_eq!(&l.shape, s);
        assert!(l.instructions >= (s.inputs * s.outputs / 4) as u64, "{l:?}");
        assert!(l.est_cycles > l.instructions, "{l:?}");
    }
    assert_eq!(p.layer_instructions, p.layers.iter().map(|l| l.instructions).sum::<u64>());
    // The layers are most of a tick (the rest: the sanitiser, the normaliser, the monitor).
    assert!(p.layer_instructions * 10 > full * 7 && p.layer_instructions < full, "{} of {full}", p.layer_instructions);
    assert!(p.cycles_per_instruction > 1.0 && p.cycles_per_instruction < 10.0, "{}", p.cycles_per_instruction);
}

#[test]
fn rv32imac_runs_the_shipped_int8_policy_bit_for_bit_as_the_host() {
    if !tools(Target::Rv32imac) {
        return;
    }
    let r = closed_loop_equals_host(Target::Rv32imac, &project("demo/humanoid_ppo_mer_int8.blob"), 300);
    assert_eq!(r["clock_hz"], 160_000_000);
}

#[test]
fn fe310_runs_the_shipped_humanoid_int8_policy_in_16_kib_of_ram_bit_for_bit_as_the_host() {
    if !tools(Target::Fe310) {
        return;
    }
    let r = closed_loop_equals_host(Target::Fe310, &project("demo/humanoid_ppo_mer_int8.blob"), 300);
    assert_eq!((r["clock_hz"].as_u64(), r["ram_capacity_bytes"].as_u64()), (Some(320_000_000), Some(16 * 1024)));
    // Static state and the whole stack region inside the FE310's 16 KiB (the linker holds the
    // static part to it; the stack region is what is left).
    let (ram, stack) = (r["ram_static_bytes"].as_u64().unwrap(), r["stack_bytes"].as_u64().unwrap());
    assert!(ram + stack <= 16 * 1024 && stack >= 4096, "{ram} B static, {stack} B of stack");
}

#[test]
fn cortex_m4f_runs_the_shipped_policy_and_a_trained_ppo_mw_f32_blob_bit_for_bit_as_the_host() {
    if !tools(Target::CortexM4f) {
        return;
    }
    let r = closed_loop_equals_host(Target::CortexM4f, &project("demo/humanoid_ppo_mer_int8.blob"), 300);
    assert_eq!(r["clock_hz"], 168_000_000);
    // The f32 path on the FPU: a trained PPO_MW blob (actor, five critics, a learned W; the
    // matrix's Humanoid seed 4, demo/README.md), the monitor every tick and then round robin:
    // bit for bit as the host both times, and round robin (the actor and one critic a tick)
    // needs well under half the instructions.
    let mw = project("demo/humanoid_ppo_mw_f32.blob");
    let (r, every) = closed_loop_with(Target::CortexM4f, &mw, 150, MonitorSchedule::EveryTick);
    assert!(r["flash_bytes"].as_u64().unwrap() > 560_000, "{r}");
    let (_, rr) = closed_loop_with(Target::CortexM4f, &mw, 150, MonitorSchedule::RoundRobin);
    assert!(rr * 2 < every, "round robin {rr} vs every tick {every} instructions per tick");
    // A preference-conditioned blob (format 3), its preference turned between ticks: the
    // target's commands and monitor equal the host's bit for bit before and after.
    let dir = tempfile::tempdir().unwrap();
    let pref = dir.path().join("pref.blob");
    let snap = mow_train::deploy::policy::PolicySnapshot::random_with(Robot::shipped("humanoid").unwrap(), 4, true);
    std::fs::write(&pref, snap.export("test").unwrap()).unwrap();
    let switches = vec![(5, vec![0.0, 1.0, 0.0, 0.0, 0.0]), (12, vec![0.0, 0.0, 0.0, 0.5, 0.5])];
    closed_loop_switching(Target::CortexM4f, &pref, 20, MonitorSchedule::EveryTick, switches);
}

fn refused(t: Target, bytes: &[u8], name: &str) -> TargetError {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    let elf = target::build(t, &p).unwrap();
    match QemuFirmware::start(t, &elf, vec![]) {
        Ok(_) => panic!("{name}: the firmware booted"),
        Err(e) => e,
    }
}

#[test]
fn the_target_refuses_a_flipped_weight_bit_and_a_blob_of_other_dimensions() {
    if !tools(Target::Rv32imac) {
        return;
    }
    let mut bytes = std::fs::read(project("demo/humanoid_ppo_mer_int8.blob")).unwrap();
    let mid = bytes.len() / 2; // inside the actor's or a critic's weights
    bytes[mid] ^= 0x10;
    match refused(Target::Rv32imac, &bytes, "flipped.blob") {
        TargetError::Refused { error, message } => {
            assert_eq!(error, "CrcMismatch", "{message}");
            assert!(message.contains("CRC-32"), "{message}");
        }
        e => panic!("{e}"),
    }
    // The firmware is sized from its blob's sensors and actuators, not its hidden width: a
    // policy with 128-unit layers does not fit the build's 64-unit scratch.
    let mut snap = mow_train::deploy::policy::PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 7);
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(7);
    snap.actor = mow_train::deploy::policy::MlpParams::random(&[348, 128, 128, 17], &mut rng);
    let other = snap.export("test").unwrap();
    match refused(Target::Rv32imac, &other, "wide.blob") {
        TargetError::Refused { error, message } => {
            assert!(message.contains("capacity"), "{error}: {message}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_suite_robots_blob_runs_on_both_cores_bit_for_bit_as_the_host() {
    if !tools(Target::Rv32imac) || !tools(Target::CortexM4f) {
        return;
    }
    // Hopper-v5 (11 sensors, 3 actuators) and Ant-v5 (105, 8): the firmware is built for each.
    let dir = tempfile::tempdir().unwrap();
    for (name, t) in [("hopper", Target::Rv32imac), ("ant", Target::CortexM4f)] {
        let p = dir.path().join(format!("{name}.blob"));
        let snap = mow_train::deploy::policy::PolicySnapshot::random(Robot::shipped(name).unwrap(), 3);
        std::fs::write(&p, snap.export("test").unwrap()).unwrap();
        closed_loop_equals_host(t, &p, 60);
    }
}

#[test]
fn a_blob_too_big_for_the_chips_flash_does_not_fit() {
    if !tools(Target::CortexM4f) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Fits the STM32F405's 1 MiB alone, not with the firmware's code: the linker says by how much.
    let p = dir.path().join("big.blob");
    std::fs::write(&p, vec![0x5au8; 1_040_000]).unwrap();
    match target::build(Target::CortexM4f, &p) {
        Err(e @ TargetError::DoesNotFit { .. }) => {
            let TargetError::DoesNotFit { memory, over_by, blob_bytes } = &e else { unreachable!() };
            assert!(memory.starts_with("FLASH"), "{e}");
            assert!(*over_by > 0 && *over_by < 200_000, "{e}");
            assert_eq!(*blob_bytes, 1_040_000);
            assert_eq!(e.exit_code(), 2);
        }
        other => panic!("{other:?}"),
    }
    // Larger than the whole flash: refused before compiling.
    std::fs::write(&p, vec![0x5au8; 1_100_000]).unwrap();
    match target::build(Target::CortexM4f, &p) {
        Err(TargetError::DoesNotFit { memory, over_by, .. }) => {
            assert!(memory.starts_with("FLASH"), "{memory}");
            assert_eq!(over_by, 1_100_000 - 1024 * 1024);
        }
        other => panic!("{other:?}"),
    }
}

/// Multiply-adds of every network of a blob's first policy (actor and critics).
fn macs(bytes: &[u8]) -> u64 {
    let p = mow_core::blob::open(bytes).unwrap().policy(0).unwrap();
    (p.actor.macs() + p.critics.iter().map(|c| c.macs()).sum::<usize>()) as u64
}

/// `bytes` re-encoded as format 4 into `dir/name`.
fn as_v4(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, mow_train::deploy::policy::to_v4(bytes).unwrap()).unwrap();
    p
}

/// Format-4 blobs through the Cortex-M4F's kernels (SMLAD int8 tiles, VLDM/VMLA f32 blocks):
/// bit for bit as the host on the shipped int8 policy, a trained PPO_MW f32 blob, a
/// preference-conditioned blob with its preference turned, and a suite robot's int8 policy
/// whose 11 sensors are not a whole number of tiles (the portable remainder beside the
/// kernel); at most 1.6 (int8) and 2.5 (f32) instructions per multiply-add over the whole tick,
/// counted by the emulator. The RV32IMAC runs format 4 through the portable code, also bit for
/// bit.
#[test]
fn format_4_blobs_run_through_the_m4f_kernels_bit_for_bit_as_the_host() {
    if !tools(Target::CortexM4f) || !tools(Target::Rv32imac) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let int8 = std::fs::read(project("demo/humanoid_ppo_mer_int8.blob")).unwrap();
    let p = as_v4(dir.path(), "int8.blob", &int8);
    let (_, median) = closed_loop_with(Target::CortexM4f, &p, 300, MonitorSchedule::EveryTick);
    println!("int8: {median} instructions a tick for {} MACs", macs(&int8));
    assert!(median as f64 <= 1.6 * macs(&int8) as f64, "int8: {median} instructions a tick for {} MACs", macs(&int8));
    closed_loop_equals_host(Target::Rv32imac, &p, 100);
    let mw = std::fs::read(project("demo/humanoid_ppo_mw_f32.blob")).unwrap();
    let p = as_v4(dir.path(), "mw.blob", &mw);
    let (_, median) = closed_loop_with(Target::CortexM4f, &p, 150, MonitorSchedule::EveryTick);
    println!("f32: {median} instructions a tick for {} MACs", macs(&mw));
    assert!(median as f64 <= 2.5 * macs(&mw) as f64, "f32: {median} instructions a tick for {} MACs", macs(&mw));
    let snap = mow_train::deploy::policy::PolicySnapshot::random_with(Robot::shipped("humanoid").unwrap(), 4, true);
    let p = as_v4(dir.path(), "pref.blob", &snap.export("test").unwrap());
    let switches = vec![(5, vec![0.0, 1.0, 0.0, 0.0, 0.0]), (12, vec![0.0, 0.0, 0.0, 0.5, 0.5])];
    closed_loop_switching(Target::CortexM4f, &p, 20, MonitorSchedule::EveryTick, switches);
    // The same conditioned policy in int8 (its preference's 5 inputs after the 348 sensors, a
    // tail of their own through the kernel): at most 1.6 too.
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(4);
    let calib: Vec<Vec<f32>> =
        (0..256).map(|_| (0..353).map(|_| rand::Rng::random_range(&mut rng, -2.0f32..2.0)).collect()).collect();
    let q = mow_train::deploy::quantize::quantize_policy(&snap, &calib).unwrap();
    let entry = mow_train::deploy::policy::ExportEntry { snapshot: &snap, quant: Some(&q), evaluated: None };
    let bytes = mow_train::deploy::policy::export_set(&[entry], "test").unwrap();
    let p = as_v4(dir.path(), "pref8.blob", &bytes);
    let switches = vec![(5, vec![0.0, 1.0, 0.0, 0.0, 0.0]), (12, vec![0.0, 0.0, 0.0, 0.5, 0.5])];
    let (_, median) = closed_loop_switching(Target::CortexM4f, &p, 20, MonitorSchedule::EveryTick, switches);
    println!("conditioned int8: {median} instructions a tick for {} MACs", macs(&bytes));
    assert!(median as f64 <= 1.6 * macs(&bytes) as f64, "conditioned int8: {median} for {} MACs", macs(&bytes));
    // Hopper's int8 policy, quantised on calibration inputs of unit spread.
    let hopper = mow_train::deploy::policy::PolicySnapshot::random(Robot::shipped("hopper").unwrap(), 5);
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(5);
    let calib: Vec<Vec<f32>> =
        (0..256).map(|_| (0..11).map(|_| rand::Rng::random_range(&mut rng, -2.0f32..2.0)).collect()).collect();
    let q = mow_train::deploy::quantize::quantize_policy(&hopper, &calib).unwrap();
    let entry = mow_train::deploy::policy::ExportEntry { snapshot: &hopper, quant: Some(&q), evaluated: None };
    let p = as_v4(dir.path(), "hopper.blob", &mow_train::deploy::policy::export_set(&[entry], "test").unwrap());
    closed_loop_equals_host(Target::CortexM4f, &p, 60);
}

/// A blob whose loop fits the FE310's 16 KiB but leaves less than the 4 KiB of stack a boot and
/// a tick need (here 450 sensors) is refused at the link, naming the memory, before it could
/// run with its stack in its state; the rv32imac's 64 KiB take it.
#[test]
fn a_blob_that_leaves_no_room_for_the_stack_does_not_fit_the_fe310() {
    if !tools(Target::Fe310) {
        return;
    }
    let mut snap = mow_train::deploy::policy::PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 7);
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(7);
    let n = 450;
    snap.obs_mean = vec![0.0; n];
    snap.obs_inv_std = vec![1.0; n];
    snap.actor = mow_train::deploy::policy::MlpParams::random(&[n, 64, 64, 17], &mut rng);
    for c in snap.critics.iter_mut() {
        *c = mow_train::deploy::policy::MlpParams::random(&[n, 64, 1], &mut rng);
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide_obs.blob");
    std::fs::write(&p, snap.export("test").unwrap()).unwrap();
    match target::build(Target::Fe310, &p) {
        Err(e @ TargetError::NoStackRoom { .. }) => {
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains("less than 4 KiB of RAM (16384 bytes"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(target::build(Target::Rv32imac, &p).is_ok());
}
