//! Processor-in-the-loop: the blob's firmware built for a real controller core, run in QEMU,
//! closed-loop against this host's MuJoCo plant (`firmware-sim run --target`).
//!
//! - [`Target`]: the three controller builds (`controller-firmware/`), each a core, a board QEMU
//!   emulates, a memory map and a clock.
//! - [`build`]: the firmware for one blob, with the cross toolchain (`scripts/setup-cross.sh`),
//!   cached in `target/controller-firmware/`; a blob that does not fit says which memory and
//!   by how much.
//! - [`QemuFirmware`]: the firmware booted in QEMU, a [`Controller`] over the
//!   [`crate::pil`] protocol; [`Parity`]: the target and this host's `ControlLoop` ticked on the
//!   same frames, compared bit for bit.
//!
//! Instruction counts: QEMU runs with `-icount` (virtual time advances by `2^shift` ns per
//! instruction). The RV32IMAC firmware reads `minstret`, which is then exactly the retired
//! instructions. The Cortex-M4 has no instruction counter QEMU models; the firmware reads
//! SysTick on the 168 MHz core clock, and with `shift=4` (16 ns per instruction) one
//! instruction is 2.688 SysTick counts, so `round(counts / 2.688)` is the exact instruction
//! count (checked on a loop of known length). The time per tick is then an **estimate**:
//! instructions / clock, i.e. one instruction per cycle (no flash wait states, no FPU or
//! multiply latencies beyond one cycle).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

use crate::core::LoopStats;
use crate::host::{ACT, Controller, OBJ, OBS, RunError, Selection, TickCost};
use crate::pil;

/// A controller build `firmware-sim run --target` can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// STM32F405 (Cortex-M4F, hard float) on QEMU's netduinoplus2: f32 and int8 blobs.
    #[value(name = "cortex-m4f")]
    CortexM4f,
    /// RV32IMAC (no FPU) on QEMU's virt board in a stated 4 MiB flash / 64 KiB RAM map: int8
    /// blobs (f32 ones run too, in soft float).
    #[value(name = "rv32imac")]
    Rv32imac,
    /// SiFive FE310-G002 (E31 core, RV32IMAC, no FPU) of the HiFive1 Rev B on QEMU's sifive_e:
    /// the RV32IMAC firmware in 16 KiB of data RAM.
    #[value(name = "fe310")]
    Fe310,
}

/// What a build is: the facts the report prints and the build and QEMU need.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    pub name: &'static str,
    pub core: &'static str,
    pub board: &'static str,
    pub triple: &'static str,
    /// Folder under `controller-firmware/`, cargo package and binary name.
    pub dir: &'static str,
    pub package: &'static str,
    pub qemu: &'static str,
    pub qemu_package: &'static str,
    pub machine_args: &'static [&'static str],
    pub icount_shift: u32,
    pub clock_hz: u64,
    /// Where the clock figure comes from.
    pub clock_note: &'static str,
    pub flash: (u64, u64),
    pub ram: (u64, u64),
    /// Raw counter units per instruction (`Board::counter`), and the counter's width (SysTick
    /// is 24 bits: a difference is taken modulo 2^24).
    pub counts_per_instruction: f64,
    pub counter_mask: u32,
}

impl Target {
    pub fn spec(self) -> Spec {
        match self {
            Target::CortexM4f => Spec {
                name: "cortex-m4f",
                core: "Cortex-M4F (ARMv7E-M, single-precision FPU)",
                board: "netduinoplus2 (STM32F405RG) in QEMU",
                triple: "thumbv7em-none-eabihf",
                dir: "stm32f405-cortex-m4f",
                package: "mow-fw-stm32f405",
                qemu: "qemu-system-arm",
                qemu_package: "qemu-system-arm",
                machine_args: &["-machine", "netduinoplus2"],
                icount_shift: 4,
                clock_hz: 168_000_000,
                clock_note: "the STM32F405's rated maximum, as QEMU clocks the netduinoplus2",
                flash: (0x0800_0000, 1024 * 1024),
                ram: (0x2000_0000, 128 * 1024),
                counts_per_instruction: 168e6 * 16e-9,
                counter_mask: 0x00ff_ffff,
            },
            Target::Rv32imac => Spec {
                name: "rv32imac",
                core: "RV32IMAC (no FPU)",
                board: "QEMU virt, memory map of controller-firmware/riscv-virt-rv32imac/memory.x",
                triple: "riscv32imac-unknown-none-elf",
                dir: "riscv-virt-rv32imac",
                package: "mow-fw-rv32imac",
                qemu: "qemu-system-riscv32",
                qemu_package: "qemu-system-misc",
                machine_args: &["-machine", "virt", "-bios", "none"],
                icount_shift: 0,
                clock_hz: 160_000_000,
                clock_note: "assumed: virt has no CPU clock; 160 MHz is e.g. the ESP32-C6's RV32IMAC core",
                flash: (0x8000_0000, 4 * 1024 * 1024),
                ram: (0x8040_0000, 64 * 1024),
                counts_per_instruction: 1.0,
                counter_mask: u32::MAX,
            },
            Target::Fe310 => Spec {
                name: "fe310",
                core: "SiFive E31 (RV32IMAC, no FPU)",
                board: "HiFive1 Rev B (FE310-G002) as QEMU's sifive_e (revb=true) emulates it",
                triple: "riscv32imac-unknown-none-elf",
                dir: "sifive-fe310",
                package: "mow-fw-fe310",
                qemu: "qemu-system-riscv32",
                qemu_package: "qemu-system-misc",
                machine_args: &["-machine", "sifive_e,revb=true"],
                icount_shift: 0,
                clock_hz: 320_000_000,
                clock_note: "the FE310-G002's rated maximum (its PLL; QEMU's sifive_e has no CPU clock)",
                flash: (0x2001_0000, 4 * 1024 * 1024 - 64 * 1024),
                ram: (0x8000_0000, 16 * 1024),
                counts_per_instruction: 1.0,
                counter_mask: u32::MAX,
            },
        }
    }
}

/// Why a target run could not start or went wrong.
#[derive(Debug)]
pub enum TargetError {
    /// A tool of the cross build or QEMU is missing (exit 3, like `setup.sh`).
    MissingTool { what: String, install: String },
    /// The firmware does not fit the chip: which memory, by how much (exit 2).
    DoesNotFit { memory: String, over_by: u64, blob_bytes: u64 },
    /// The cross build failed otherwise (exit 1).
    Build(String),
    /// The loop the blob's sizes need leaves less than 4 KiB of the chip's RAM for the stack
    /// (the link's check in `memory.x`; exit 2).
    NoStackRoom { memory: String },
    /// The firmware refused the blob at boot, with its typed error (exit 2).
    Refused { error: String, message: String },
    /// QEMU or the link failed: it exited, timed out or spoke out of protocol (exit 1).
    Link(String),
}

impl TargetError {
    pub fn exit_code(&self) -> u8 {
        match self {
            TargetError::MissingTool { .. } => 3,
            TargetError::DoesNotFit { .. } | TargetError::NoStackRoom { .. } | TargetError::Refused { .. } => 2,
            TargetError::Build(_) | TargetError::Link(_) => 1,
        }
    }
}

impl std::fmt::Display for TargetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TargetError::MissingTool { what, install } => write!(f, "{what} is missing; install it: {install}"),
            TargetError::DoesNotFit { memory, over_by, blob_bytes } => write!(
                f,
                "the firmware does not fit: {memory} overflowed by {over_by} bytes (the blob is {blob_bytes} bytes)"
            ),
            TargetError::NoStackRoom { memory } => write!(
                f,
                "the firmware does not fit: its static state leaves less than 4 KiB of {memory} for the stack, which boot and ticks need; a blob with fewer sensors, or a chip with more RAM"
            ),
            TargetError::Build(e) => write!(f, "the firmware build failed: {e}"),
            TargetError::Refused { error, message } => {
                write!(f, "the firmware refused the blob at boot: {message} (BlobError::{error})")
            }
            TargetError::Link(e) => write!(f, "the emulated controller: {e}"),
        }
    }
}

impl std::error::Error for TargetError {}

const SETUP: &str = "bash scripts/setup-cross.sh (as root; Debian packages rustc-web cargo-web rust-web-src qemu-system-arm qemu-system-misc)";

/// `controller-firmware/` beside this crate's sources.
pub fn firmware_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("controller-firmware")
}

/// The cache of builds: `$MOW_FIRMWARE_CACHE`, else `target/controller-firmware/` of the
/// project (git-ignored).
pub fn cache_dir() -> PathBuf {
    std::env::var_os("MOW_FIRMWARE_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/controller-firmware"))
}

fn on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(program)).find(|p| p.is_file())
}

/// The cross toolchain: Debian's cargo and rustc with the library source, and a `rust-lld`.
pub struct Toolchain {
    pub cargo: PathBuf,
    pub rustc: PathBuf,
    pub lld: PathBuf,
}

fn missing(what: &str) -> TargetError {
    TargetError::MissingTool { what: what.to_string(), install: SETUP.to_string() }
}

/// Finds the cross toolchain (`MOW_CROSS_CARGO`, `MOW_CROSS_RUSTC` override Debian's paths).
pub fn toolchain() -> Result<Toolchain, TargetError> {
    let cargo = std::env::var_os("MOW_CROSS_CARGO").map(PathBuf::from).unwrap_or_else(|| "/usr/bin/cargo".into());
    let rustc = std::env::var_os("MOW_CROSS_RUSTC").map(PathBuf::from).unwrap_or_else(|| "/usr/bin/rustc".into());
    if !cargo.is_file() {
        return Err(missing(&format!("the cross build's cargo ({}, Debian package cargo-web)", cargo.display())));
    }
    if !rustc.is_file() {
        return Err(missing(&format!("the cross build's rustc ({}, Debian package rustc-web)", rustc.display())));
    }
    let sysroot = Command::new(&rustc)
        .args(["--print", "sysroot"])
        .output()
        .ok()
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    let src_ok = sysroot.as_ref().is_some_and(|s| s.join("lib/rustlib/src/rust/library/core/Cargo.toml").is_file());
    if !src_ok {
        return Err(missing("the Rust library source for -Zbuild-std (Debian package rust-web-src)"));
    }
    // rust-lld: the rustup toolchain's (beside the rustc on PATH), else one on PATH.
    let host_sysroot = Command::new("rustc")
        .args(["--print", "sysroot"])
        .output()
        .ok()
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    let lld = host_sysroot
        .map(|s| s.join("lib/rustlib/x86_64-unknown-linux-gnu/bin/rust-lld"))
        .filter(|p| p.is_file())
        .or_else(|| on_path("rust-lld"))
        .or_else(|| on_path("ld.lld"))
        .ok_or_else(|| {
            missing("a linker for the controller targets (rust-lld of the Rust toolchain, or Debian package lld)")
        })?;
    Ok(Toolchain { cargo, rustc, lld })
}

/// QEMU for this target.
pub fn qemu(spec: &Spec) -> Result<PathBuf, TargetError> {
    on_path(spec.qemu).ok_or_else(|| TargetError::MissingTool {
        what: format!("{} (Debian package {})", spec.qemu, spec.qemu_package),
        install: SETUP.to_string(),
    })
}

fn crc64(bytes: &[u8]) -> u64 {
    crc::Crc::<u64>::new(&crc::CRC_64_ECMA_182).checksum(bytes)
}

/// The message of the stack check every build's `memory.x` makes at link time.
const STACK_ROOM: &str = "mow: less than 4 KiB of RAM is left for the stack";

/// Reads a linker's "region 'X' overflowed by N bytes" into the memory's name and N.
fn overflow(stderr: &str) -> Option<(String, u64)> {
    for line in stderr.lines() {
        if let Some(i) = line.find("overflowed by ") {
            let n: u64 = line[i + 14..].split_whitespace().next()?.parse().ok()?;
            let region =
                line.split("region '").nth(1).and_then(|r| r.split('\'').next()).unwrap_or("memory").to_string();
            return Some((region, n));
        }
    }
    None
}

/// The firmware ELF for `blob`: built (or, when nothing changed, reused by cargo) and copied to
/// `cache_dir()/elf/<target>-<crc64 of the blob>.elf`, the file that runs.
pub fn build(target: Target, blob: &Path) -> Result<PathBuf, TargetError> {
    let spec = target.spec();
    qemu(&spec)?;
    let tc = toolchain()?;
    let bytes = mow_train::text::read_bounded(blob, mow_train::text::MAX_BLOB_BYTES)
        .map_err(|e| TargetError::Build(format!("cannot read {}: {e}", blob.display())))?;
    let blob = std::fs::canonicalize(blob).map_err(|e| TargetError::Build(format!("{}: {e}", blob.display())))?;
    let cache = cache_dir();
    std::fs::create_dir_all(cache.join("elf")).map_err(|e| TargetError::Build(format!("{}: {e}", cache.display())))?;
    // One build at a time in the shared target folder: the ELF is copied out under the lock.
    let lock = std::fs::File::create(cache.join("build.lock")).map_err(|e| TargetError::Build(e.to_string()))?;
    lock.lock().map_err(|e| TargetError::Build(format!("locking {}: {e}", cache.display())))?;
    let mut cmd = Command::new(&tc.cargo);
    cmd.env_clear();
    for key in ["PATH", "HOME", "CARGO_HOME", "RUSTUP_HOME", "TMPDIR"] {
        if let Some(v) = std::env::var_os(key) {
            cmd.env(key, v);
        }
    }
    let linker_var = format!("CARGO_TARGET_{}_LINKER", spec.triple.to_uppercase().replace('-', "_"));
    // The firmware is sized from its blob: its sensors and actuators are the blob's (a blob
    // that cannot be read keeps Humanoid's 348 and 17, and the firmware refuses it at boot).
    let (obs, act) = blob_dims(&bytes).unwrap_or((348, 17));
    cmd.env("RUSTC", &tc.rustc)
        .env("RUSTC_BOOTSTRAP", "1")
        .env(linker_var, &tc.lld)
        .env("MOW_FIRMWARE_BLOB", &blob)
        .env("MOW_FIRMWARE_OBS", obs.to_string())
        .env("MOW_FIRMWARE_ACT", act.to_string())
        .current_dir(firmware_root())
        .args(["build", "--release", "--locked", "-p", spec.package, "--target", spec.triple, "--target-dir"])
        .arg(&cache);
    // The first build compiles the firmware's crates for the core; later ones reuse them.
    let first = !cache.join(spec.triple).join("release").exists();
    eprintln!(
        "building the {} firmware ({}) for this blob ({obs} sensors, {act} actuators){} ...",
        spec.name,
        spec.core,
        if first { "; the first build compiles the firmware's crates and takes a minute or more" } else { "" }
    );
    let started = std::time::Instant::now();
    let out = cmd.output().map_err(|e| TargetError::Build(format!("cannot run {}: {e}", tc.cargo.display())))?;
    eprintln!("built in {:.1} s", started.elapsed().as_secs_f64());
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        if let Some((memory, over_by)) = overflow(&stderr) {
            return Err(TargetError::DoesNotFit {
                memory: format!(
                    "{memory} ({} bytes on {})",
                    if memory.contains("RAM") { spec.ram.1 } else { spec.flash.1 },
                    spec.board
                ),
                over_by,
                blob_bytes: bytes.len() as u64,
            });
        }
        if stderr.contains(STACK_ROOM) {
            return Err(TargetError::NoStackRoom { memory: format!("RAM ({} bytes on {})", spec.ram.1, spec.board) });
        }
        if let Some(line) = stderr.lines().find(|l| l.contains("does not fit")) {
            let over_by =
                line.rsplit("over by ").next().and_then(|t| t.split_whitespace().next()).and_then(|n| n.parse().ok());
            if let Some(over_by) = over_by {
                return Err(TargetError::DoesNotFit {
                    memory: format!("FLASH ({} bytes on {})", spec.flash.1, spec.board),
                    over_by,
                    blob_bytes: bytes.len() as u64,
                });
            }
        }
        let tail: Vec<&str> = stderr.lines().filter(|l| l.contains("error")).take(5).collect();
        return Err(TargetError::Build(tail.join(" | ")));
    }
    let built = cache.join(spec.triple).join("release").join(spec.package);
    let elf = cache.join("elf").join(format!("{}-{:016x}.elf", spec.name, crc64(&bytes)));
    std::fs::copy(&built, &elf).map_err(|e| TargetError::Build(format!("{}: {e}", built.display())))?;
    Ok(elf)
}

/// A blob's (observation, action) sizes, through its signature trailer if it has one.
pub fn blob_dims(bytes: &[u8]) -> Option<(usize, usize)> {
    let body = match mow_core::signature::split(bytes) {
        Some((body, _, _)) => body,
        None => bytes,
    };
    let opened = mow_core::blob::open(body).ok()?;
    let first = opened.policy(0).ok()?;
    Some((first.obs_dim as usize, first.act_dim as usize))
}

/// Flash and RAM the ELF takes, from its section headers.
#[derive(Clone, Copy, Debug, Default)]
pub struct Footprint {
    /// Everything the chip's flash holds: vector table, .text, .rodata (the blob), the initial
    /// image of .data.
    pub flash_bytes: u64,
    /// .data + .bss + .uninit (the stack region excluded).
    pub ram_static_bytes: u64,
}

pub fn footprint(elf: &Path, spec: &Spec) -> Result<Footprint, TargetError> {
    use object::{Object, ObjectSection, SectionFlags};
    let data = std::fs::read(elf).map_err(|e| TargetError::Link(format!("{}: {e}", elf.display())))?;
    let file = object::File::parse(&*data).map_err(|e| TargetError::Link(format!("{}: {e}", elf.display())))?;
    let mut fp = Footprint::default();
    let inside = |addr: u64, (origin, len): (u64, u64)| addr >= origin && addr < origin + len;
    for s in file.sections() {
        let alloc = match s.flags() {
            SectionFlags::Elf { sh_flags } => sh_flags & u64::from(object::elf::SHF_ALLOC) != 0,
            _ => false,
        };
        let name = s.name().unwrap_or("");
        if !alloc || s.size() == 0 || name == ".stack" || name == ".heap" {
            continue;
        }
        let loaded = s.file_range().is_some();
        if inside(s.address(), spec.flash) {
            fp.flash_bytes += s.size();
        } else if inside(s.address(), spec.ram) {
            fp.ram_static_bytes += s.size();
            if loaded {
                fp.flash_bytes += s.size();
            }
        }
    }
    Ok(fp)
}

/// The firmware booted in QEMU.
pub struct QemuFirmware {
    spec: Spec,
    child: Child,
    /// `None` once the session is finished (the firmware then reads end of input).
    stdin: Option<ChildStdin>,
    rx: Receiver<Vec<u8>>,
    pending: Vec<u8>,
    pub objectives: usize,
    pub policy_count: usize,
    pub selected: usize,
    /// The firmware's sensors and actuators (its build's sizes, from the boot message).
    pub obs_dim: usize,
    pub act_dim: usize,
    /// Instructions the boot (blob validation and decoding) took.
    pub boot_instructions: u64,
    /// Stack size and high-water mark, from the last stats reply.
    pub stack: (u32, u32),
    names: Vec<String>,
    pub command: String,
    /// The first sensor frame the run sent (the cycle profile replays it).
    pub first_frame: Option<Vec<f32>>,
}

const REPLY_TIMEOUT: Duration = Duration::from_secs(60);

impl QemuFirmware {
    /// Starts QEMU on `elf` and reads the boot message. `names`: the blob's objective names.
    pub fn start(target: Target, elf: &Path, names: Vec<String>) -> Result<Self, TargetError> {
        Self::start_traced(target, elf, names, std::env::var_os("MOW_QEMU_TRACE").map(PathBuf::from).as_deref())
    }

    /// [`QemuFirmware::start`] with QEMU logging every translated block and each execution of
    /// one into `trace` (`-d in_asm,exec,nochain`; slow, and about 25 MB a Humanoid tick).
    pub fn start_traced(
        target: Target,
        elf: &Path,
        names: Vec<String>,
        trace: Option<&Path>,
    ) -> Result<Self, TargetError> {
        let spec = target.spec();
        let qemu = qemu(&spec)?;
        let mut cmd = Command::new(&qemu);
        cmd.args(spec.machine_args)
            .args(["-display", "none", "-monitor", "none", "-serial", "none", "-nodefaults"])
            .args(["-semihosting-config", "enable=on,target=native"])
            .arg("-icount")
            .arg(format!("shift={}", spec.icount_shift))
            .arg("-kernel")
            .arg(elf);
        // `MOW_QEMU_TRACE=FILE` (for `scripts/firmware_profile.py`, a few ticks) or the
        // cycle profile's one tick.
        if let Some(trace) = trace {
            cmd.args(["-d", "in_asm,exec,nochain", "-D"]).arg(trace);
        }
        let command =
            format!("{} {}", qemu.display(), cmd.get_args().map(|a| a.to_string_lossy()).collect::<Vec<_>>().join(" "));
        cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped());
        let mut child = cmd.spawn().map_err(|e| TargetError::Link(format!("cannot start {}: {e}", qemu.display())))?;
        let stdin = child.stdin.take().ok_or_else(|| TargetError::Link("no stdin".into()))?;
        let mut stdout = child.stdout.take().ok_or_else(|| TargetError::Link("no stdout".into()))?;
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut buf = vec![0u8; 8192];
            loop {
                match stdout.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => {
                        if tx.send(buf[..n].to_vec()).is_err() {
                            break;
                        }
                    }
                }
            }
        });
        let mut fw = QemuFirmware {
            spec,
            child,
            stdin: Some(stdin),
            rx,
            pending: Vec::new(),
            objectives: 0,
            policy_count: 0,
            obs_dim: 0,
            act_dim: 0,
            selected: 0,
            boot_instructions: 0,
            stack: (0, 0),
            names,
            command,
            first_frame: None,
        };
        fw.boot()?;
        Ok(fw)
    }

    fn gone(&mut self, what: &str) -> TargetError {
        let mut err = String::new();
        if let Ok(Some(status)) = self.child.try_wait() {
            if let Some(mut e) = self.child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            return TargetError::Link(format!("QEMU exited ({status}) {what}: {}", err.trim()));
        }
        TargetError::Link(format!("no reply {what} within {} s", REPLY_TIMEOUT.as_secs()))
    }

    fn read(&mut self, n: usize, what: &str) -> Result<Vec<u8>, TargetError> {
        while self.pending.len() < n {
            match self.rx.recv_timeout(REPLY_TIMEOUT) {
                Ok(chunk) => self.pending.extend_from_slice(&chunk),
                Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => return Err(self.gone(what)),
            }
        }
        Ok(self.pending.drain(..n).collect())
    }

    fn u8(&mut self, what: &str) -> Result<u8, TargetError> {
        Ok(self.read(1, what)?[0])
    }
    fn u16(&mut self, what: &str) -> Result<u16, TargetError> {
        let b = self.read(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self, what: &str) -> Result<u32, TargetError> {
        let b = self.read(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64, TargetError> {
        let b = self.read(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }
    fn f32(&mut self, what: &str) -> Result<f32, TargetError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    fn text(&mut self, what: &str) -> Result<String, TargetError> {
        let n = self.u16(what)? as usize;
        Ok(String::from_utf8_lossy(&self.read(n, what)?).into_owned())
    }

    fn expect(&mut self, tag: u8, what: &str) -> Result<(), TargetError> {
        let got = self.u8(what)?;
        if got == pil::REPLY_PANIC {
            let msg = self.text(what)?;
            return Err(TargetError::Link(format!("the firmware panicked {what}: {msg}")));
        }
        if got != tag {
            return Err(TargetError::Link(format!("expected reply {:?} {what}, got byte {got:#04x}", tag as char)));
        }
        Ok(())
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), TargetError> {
        let sent = match self.stdin.as_mut() {
            Some(stdin) => stdin.write_all(bytes).and_then(|_| stdin.flush()).is_ok(),
            None => false,
        };
        if sent { Ok(()) } else { Err(self.gone("while sending")) }
    }

    fn boot(&mut self) -> Result<(), TargetError> {
        let what = "at boot";
        // Skip anything before the sync word (there is nothing in the shipped builds).
        let mut window = [0u8; 4];
        for _ in 0..4096 {
            window.rotate_left(1);
            window[3] = self.u8(what)?;
            if window == pil::SYNC {
                break;
            }
        }
        if window != pil::SYNC {
            return Err(TargetError::Link("no boot message from the firmware".into()));
        }
        self.expect(pil::REPLY_BOOT, what)?;
        let version = self.u8(what)?;
        if version != pil::VERSION {
            return Err(TargetError::Link(format!("firmware speaks protocol {version}, this host {}", pil::VERSION)));
        }
        if self.u8(what)? != 0 {
            let error = self.text(what)?;
            let message = self.text(what)?;
            return Err(TargetError::Refused { error, message });
        }
        let (obs, act) = (self.u16(what)? as usize, self.u16(what)? as usize);
        if obs > OBS || act > ACT {
            return Err(TargetError::Link(format!(
                "firmware built for {obs} sensors / {act} actuators, more than the host's {OBS} / {ACT}"
            )));
        }
        (self.obs_dim, self.act_dim) = (obs, act);
        self.objectives = self.u8(what)? as usize;
        self.policy_count = self.u8(what)? as usize;
        self.selected = self.u8(what)? as usize;
        let boot = self.u32(what)?;
        self.boot_instructions = self.instructions(boot);
        Ok(())
    }

    /// The counter difference of a reply in instructions.
    fn instructions(&self, counts: u32) -> u64 {
        ((counts & self.spec.counter_mask) as f64 / self.spec.counts_per_instruction).round() as u64
    }

    pub fn est_ns(&self, instructions: u64) -> u64 {
        (instructions as f64 * 1e9 / self.spec.clock_hz as f64).round() as u64
    }
}

impl QemuFirmware {
    /// Ends the session the way a host that has gone does (the firmware reads end of input and
    /// exits through semihosting), so QEMU flushes its log; waits at most a minute.
    fn finish(mut self) -> Result<(), TargetError> {
        drop(self.stdin.take());
        for _ in 0..600 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Err(TargetError::Link("QEMU did not exit after the profiled tick".into()))
    }
}

/// The layers a tick of `blob`'s first policy runs, in order (the actor's, then each
/// critic's), with their tensor bytes.
pub fn layer_shapes(blob: &[u8]) -> Vec<crate::cycles::LayerShape> {
    use mow_core::blob::Net;
    let Ok(view) = mow_core::blob::open(blob).and_then(|o| o.policy(0)) else { return Vec::new() };
    let mut out = Vec::new();
    let names = view.objectives.iter().map(|o| format!("critic {}", o.name));
    for (network, net) in std::iter::once("actor".to_string()).zip([&view.actor]).chain(names.zip(view.critics.iter()))
    {
        let layers: Vec<(usize, usize, u64)> = match net {
            Net::F32(m) => m
                .layers
                .iter()
                .map(|l| {
                    (l.inputs as usize, l.outputs as usize, (l.weight.0.bytes().len() + l.bias.0.bytes().len()) as u64)
                })
                .collect(),
            Net::Int8(m) => m
                .layers
                .iter()
                .map(|l| {
                    let n = l.weight.bytes().len()
                        + l.bias.bytes().len()
                        + l.multiplier.bytes().len()
                        + l.shift.bytes().len()
                        + l.out_scale.0.bytes().len();
                    (l.inputs as usize, l.outputs as usize, n as u64)
                })
                .collect(),
        };
        for (layer, (inputs, outputs, tensor_bytes)) in layers.into_iter().enumerate() {
            out.push(crate::cycles::LayerShape { network: network.clone(), layer, inputs, outputs, tensor_bytes });
        }
    }
    out
}

/// The function symbols of `elf`: the profile's map from addresses to mow's functions.
fn symbols(elf: &Path) -> Result<crate::cycles::Symbols, TargetError> {
    use object::{Object, ObjectSymbol, SymbolKind};
    let data = std::fs::read(elf).map_err(|e| TargetError::Link(format!("{}: {e}", elf.display())))?;
    let file = object::File::parse(&*data).map_err(|e| TargetError::Link(format!("{}: {e}", elf.display())))?;
    Ok(crate::cycles::Symbols::new(
        file.symbols()
            .filter(|s| s.kind() == SymbolKind::Text)
            .map(|s| (s.address(), s.size(), s.name().unwrap_or("").to_string())),
    ))
}

/// The cycle model of a build.
pub fn cycle_model(target: Target) -> crate::cycles::CoreModel {
    match target {
        Target::CortexM4f => crate::cycles::CORTEX_M4_STM32F405,
        Target::Rv32imac => crate::cycles::E31_VIRT,
        Target::Fe310 => crate::cycles::E31_FE310,
    }
}

/// Ticks whose instruction count is above this are not traced (QEMU would log some 30 MB per
/// million instructions): the estimate then falls back to one cycle an instruction.
pub const PROFILE_MAX_INSTRUCTIONS: u64 = 5_000_000;

/// Boots `elf` again with QEMU tracing, runs one tick on `frame` (the run's first sensor frame;
/// every critic, the blob's first policy) and returns its cycle profile.
pub fn profile_tick(
    target: Target,
    elf: &Path,
    names: Vec<String>,
    frame: &[f32],
    blob: &[u8],
) -> Result<crate::cycles::Profile, TargetError> {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let log = std::env::temp_dir().join(format!("mow-cycle-trace-{}-{nanos}.log", std::process::id()));
    let result = (|| {
        let mut fw = QemuFirmware::start_traced(target, elf, names, Some(&log))?;
        let mut sensors = [0.0f32; OBS];
        for (s, &f) in sensors.iter_mut().zip(frame) {
            *s = f;
        }
        let (mut actuators, mut y) = ([0.0f32; ACT], [0.0f32; OBJ]);
        let k = fw.objectives.min(OBJ);
        fw.tick(&sensors, &mut actuators, &mut y[..k]).map_err(|e| TargetError::Link(e.to_string()))?;
        fw.finish()?;
        let file = std::fs::File::open(&log).map_err(|e| TargetError::Link(format!("{}: {e}", log.display())))?;
        crate::cycles::profile(std::io::BufReader::new(file), &cycle_model(target), &symbols(elf)?, &layer_shapes(blob))
            .map_err(|e| TargetError::Link(format!("{}: {e}", log.display())))
    })();
    let _ = std::fs::remove_file(&log);
    result
}

impl Drop for QemuFirmware {
    fn drop(&mut self) {
        // End of input first: the firmware exits through semihosting and QEMU flushes its
        // log (a `MOW_QEMU_TRACE` trace is whole); killed if it has not exited within 2 s.
        drop(self.stdin.take());
        for _ in 0..20 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Controller for QemuFirmware {
    fn num_objectives(&self) -> usize {
        self.objectives
    }
    fn dims(&self) -> (usize, usize) {
        (self.obs_dim, self.act_dim)
    }
    fn objective_names(&self) -> Vec<String> {
        self.names.clone()
    }
    fn policy_count(&self) -> usize {
        self.policy_count
    }
    fn selected(&self) -> usize {
        self.selected
    }
    fn select(&mut self, preference: &[f32]) -> Result<Selection, RunError> {
        let mut msg = vec![pil::CMD_SELECT, preference.len().min(255) as u8];
        for w in preference.iter().take(255) {
            msg.extend_from_slice(&w.to_bits().to_le_bytes());
        }
        self.send(&msg)?;
        let what = "to a policy switch";
        self.expect(pil::REPLY_SELECT, what)?;
        let (ok, index) = (self.u8(what)?, self.u8(what)? as usize);
        let _count = self.u32(what)?;
        let text = self.text(what)?;
        if ok == 1 {
            self.selected = index;
            Ok(Selection::Running(index))
        } else {
            Ok(Selection::Refused(text))
        }
    }
    fn reset(&mut self) -> Result<(), RunError> {
        self.send(&[pil::CMD_RESET])?;
        self.expect(pil::REPLY_RESET, "to a reset")?;
        Ok(())
    }
    fn set_monitor(&mut self, schedule: crate::core::MonitorSchedule) -> Result<(), RunError> {
        self.send(&[pil::CMD_MONITOR, pil::monitor_code(schedule)])?;
        let what = "to a monitor schedule";
        self.expect(pil::REPLY_MONITOR, what)?;
        match self.u8(what)? {
            1 => Ok(()),
            _ => Err(RunError::Target(TargetError::Link(format!(
                "the firmware refused the monitor schedule {}",
                schedule.name()
            )))),
        }
    }
    fn tick(&mut self, sensors: &[f32; OBS], actuators: &mut [f32; ACT], y: &mut [f32]) -> Result<TickCost, RunError> {
        if self.first_frame.is_none() {
            self.first_frame = Some(sensors[..self.obs_dim].to_vec());
        }
        let mut msg = Vec::with_capacity(1 + 4 * self.obs_dim);
        msg.push(pil::CMD_TICK);
        for s in &sensors[..self.obs_dim] {
            msg.extend_from_slice(&s.to_bits().to_le_bytes());
        }
        self.send(&msg)?;
        let what = "to a tick";
        self.expect(pil::REPLY_TICK, what)?;
        for a in actuators[..self.act_dim].iter_mut() {
            *a = self.f32(what)?;
        }
        let k = self.u8(what)? as usize;
        for i in 0..k {
            let v = self.f32(what)?;
            if let Some(d) = y.get_mut(i) {
                *d = v;
            }
        }
        let counts = self.u32(what)?;
        let instructions = self.instructions(counts);
        Ok(TickCost { ns: self.est_ns(instructions), instructions: Some(instructions) })
    }
    fn stats(&mut self) -> Result<LoopStats<ACT, OBJ>, RunError> {
        self.send(&[pil::CMD_STATS])?;
        let what = "to a stats request";
        self.expect(pil::REPLY_STATS, what)?;
        let mut s = LoopStats {
            ticks: self.u64(what)?,
            rejected_inputs: self.u64(what)?,
            held_actions: self.u64(what)?,
            saturated: [0; ACT],
            monitor_sum: [0.0; OBJ],
            monitor_min: [f32::INFINITY; OBJ],
        };
        let act = self.u8(what)? as usize;
        for i in 0..act {
            let c = self.u64(what)?;
            if let Some(d) = s.saturated.get_mut(i) {
                *d = c;
            }
        }
        let k = self.u8(what)? as usize;
        for i in 0..k {
            let v = f64::from_bits(self.u64(what)?);
            if let Some(d) = s.monitor_sum.get_mut(i) {
                *d = v;
            }
        }
        for i in 0..k {
            let v = self.f32(what)?;
            if let Some(d) = s.monitor_min.get_mut(i) {
                *d = v;
            }
        }
        self.stack = (self.u32(what)?, self.u32(what)?);
        Ok(s)
    }
    fn wall_clock(&self) -> bool {
        false
    }
}

/// Where the target and the host first differed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Mismatch {
    /// Run tick (from 0 over the whole run).
    pub tick: u64,
    /// "actuator" or "monitor", and its index.
    pub output: &'static str,
    pub index: usize,
    pub target_bits: u32,
    pub host_bits: u32,
    pub target: f32,
    pub host: f32,
}

/// The target's firmware and this host's `ControlLoop`, ticked on the same frames: the target
/// drives the plant; every command and monitor value is compared by its bits.
pub struct Parity<A: Controller, B: Controller> {
    pub target: A,
    pub host: B,
    pub ticks: u64,
    pub first_mismatch: Option<Mismatch>,
    pub mismatched_ticks: u64,
}

impl<A: Controller, B: Controller> Parity<A, B> {
    pub fn new(target: A, host: B) -> Self {
        Parity { target, host, ticks: 0, first_mismatch: None, mismatched_ticks: 0 }
    }
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "ticks_compared": self.ticks,
            "bit_identical": self.first_mismatch.is_none(),
            "mismatched_ticks": self.mismatched_ticks,
            "first_mismatch": self.first_mismatch,
        })
    }
}

impl<A: Controller, B: Controller> Controller for Parity<A, B> {
    fn num_objectives(&self) -> usize {
        self.target.num_objectives()
    }
    fn dims(&self) -> (usize, usize) {
        self.target.dims()
    }
    fn objective_names(&self) -> Vec<String> {
        self.target.objective_names()
    }
    fn policy_count(&self) -> usize {
        self.target.policy_count()
    }
    fn selected(&self) -> usize {
        self.target.selected()
    }
    fn select(&mut self, preference: &[f32]) -> Result<Selection, RunError> {
        let r = self.target.select(preference)?;
        let _host = self.host.select(preference)?;
        Ok(r)
    }
    fn reset(&mut self) -> Result<(), RunError> {
        self.target.reset()?;
        self.host.reset()
    }
    fn set_monitor(&mut self, schedule: crate::core::MonitorSchedule) -> Result<(), RunError> {
        self.target.set_monitor(schedule)?;
        self.host.set_monitor(schedule)
    }
    fn tick(&mut self, sensors: &[f32; OBS], actuators: &mut [f32; ACT], y: &mut [f32]) -> Result<TickCost, RunError> {
        let cost = self.target.tick(sensors, actuators, y)?;
        let (mut ha, mut hy) = ([0.0f32; ACT], [0.0f32; OBJ]);
        self.host.tick(sensors, &mut ha, &mut hy[..y.len().min(OBJ)])?;
        let m = self.target.dims().1;
        let pairs = actuators[..m]
            .iter()
            .zip(&ha[..m])
            .map(|(t, h)| ("actuator", *t, *h))
            .chain(y.iter().zip(&hy).map(|(t, h)| ("monitor", *t, *h)));
        let mut differs = false;
        for (i, (output, t, h)) in pairs.enumerate() {
            if t.to_bits() != h.to_bits() {
                differs = true;
                if self.first_mismatch.is_none() {
                    let index = if output == "actuator" { i } else { i - m };
                    self.first_mismatch = Some(Mismatch {
                        tick: self.ticks,
                        output,
                        index,
                        target_bits: t.to_bits(),
                        host_bits: h.to_bits(),
                        target: t,
                        host: h,
                    });
                }
            }
        }
        self.mismatched_ticks += differs as u64;
        self.ticks += 1;
        Ok(cost)
    }
    fn stats(&mut self) -> Result<LoopStats<ACT, OBJ>, RunError> {
        self.host.stats()?;
        self.target.stats()
    }
    fn wall_clock(&self) -> bool {
        self.target.wall_clock()
    }
}

/// The report's `target` section. `profile`: the cycle profile of one tick
/// ([`profile_tick`]), or why there is none.
pub fn report(
    target: Target,
    elf: &Path,
    blob: &[u8],
    fw: &QemuFirmware,
    instructions: Option<(u64, u64, u64)>,
    period_s: f64,
    profile: Result<&crate::cycles::Profile, String>,
) -> Result<serde_json::Value, TargetError> {
    let spec = target.spec();
    let fp = footprint(elf, &spec)?;
    let blob_bytes = blob.len() as u64;
    let body = mow_core::signature::split(blob).map_or(blob, |(body, _, _)| body);
    let version = mow_core::blob::read_header(body).map(|h| h.version).ok();
    // The format that runs fastest on this core, when the blob is not in it (`table` says so).
    let faster = match (target, version) {
        (Target::CortexM4f, Some(v)) if v < mow_core::blob::FORMAT_VERSION_4 => Some(4u16),
        (Target::Rv32imac | Target::Fe310, Some(v)) if v == mow_core::blob::FORMAT_VERSION_4 => Some(2),
        _ => None,
    };
    let (min, median, max) = instructions.unwrap_or((0, 0, 0));
    let model = cycle_model(target);
    let cpi = profile.as_ref().map_or(1.0, |p| p.cycles_per_instruction);
    let cycles = |n: u64| (n as f64 * cpi).round() as u64;
    let est_us = |n: u64| cycles(n) as f64 * 1e6 / spec.clock_hz as f64;
    let period_us = period_s * 1e6;
    let cycle_model = match &profile {
        Ok(p) => serde_json::json!({
            "model": model.description,
            "leaves_out": model.leaves_out,
            "profiled": "one tick of the blob's first policy with every critic (the run's first sensor frame), traced by QEMU (-d in_asm,exec,nochain): every instruction inside the layers charged by its class",
            "cycles_per_instruction": p.cycles_per_instruction,
            "applied": "est_cycles_per_tick = instructions_per_tick x cycles_per_instruction (the layers are most of a tick; the rest is taken at their rate)",
            "layer_instructions": p.layer_instructions,
            "layer_cycles": p.layer_cycles,
            "flash_wait_states_per_line": model.flash_wait_states,
            "flash_line_bytes": model.flash_line_bytes,
            "note": p.note,
        }),
        Err(why) => serde_json::json!({
            "model": "one cycle an instruction (not profiled)",
            "leaves_out": "every multi-cycle instruction and wait state",
            "note": why,
        }),
    };
    let layers: Vec<serde_json::Value> = profile.as_ref().map_or(Vec::new(), |p| {
        p.layers
            .iter()
            .map(|l| {
                serde_json::json!({
                    "network": l.shape.network,
                    "layer": l.shape.layer,
                    "inputs": l.shape.inputs,
                    "outputs": l.shape.outputs,
                    "macs": l.shape.inputs * l.shape.outputs,
                    "tensor_bytes": l.shape.tensor_bytes,
                    "instructions": l.instructions,
                    "est_cycles": l.est_cycles,
                })
            })
            .collect()
    });
    // The same split summed per network (the actor, each critic), in the tick's order.
    let mut networks: Vec<serde_json::Value> = Vec::new();
    for l in &layers {
        let same = networks.last().is_some_and(|n| n["network"] == l["network"]);
        if !same {
            networks.push(serde_json::json!({"network": l["network"], "layers": 0, "macs": 0, "instructions": 0, "est_cycles": 0}));
        }
        if let Some(n) = networks.last_mut() {
            for k in ["macs", "instructions", "est_cycles"] {
                n[k] = (n[k].as_u64().unwrap_or(0) + l[k].as_u64().unwrap_or(0)).into();
            }
            n["layers"] = (n["layers"].as_u64().unwrap_or(0) + 1).into();
        }
    }
    Ok(serde_json::json!({
        "core": spec.core,
        "board": spec.board,
        "target": spec.name,
        "elf": elf.display().to_string(),
        "clock_hz": spec.clock_hz,
        "clock_note": spec.clock_note,
        "flash_bytes": fp.flash_bytes,
        "flash_capacity_bytes": spec.flash.1,
        "blob_bytes": blob_bytes,
        "blob_format_version": version,
        "faster_format_version": faster,
        "ram_static_bytes": fp.ram_static_bytes,
        "ram_capacity_bytes": spec.ram.1,
        "stack_bytes": fw.stack.0,
        "stack_peak_bytes": fw.stack.1,
        "boot_instructions": fw.boot_instructions,
        "instructions_per_tick": {"min": min, "median": median, "max": max},
        "est_cycles_per_tick": {"min": cycles(min), "median": cycles(median), "max": cycles(max)},
        "cycle_model": cycle_model,
        "layers": layers,
        "networks": networks,
        "est_us_per_tick": est_us(median),
        "est_us_per_tick_max": est_us(max),
        "period_us": period_us,
        "est_share_of_period": est_us(median) / period_us,
        "estimate": "est_cycles_per_tick (cycle_model: instructions counted by QEMU -icount, charged by class) at clock_hz: an estimate, not a measurement on silicon",
        "link": "semihosting console (QEMU stdin/stdout), outside the counted tick",
        "qemu": fw.command,
    }))
}

/// The table lines of the `target` section.
pub fn table(t: &serde_json::Value, parity: &serde_json::Value) -> String {
    let i = &t["instructions_per_tick"];
    let mut s = format!(
        "target {} ({}; {}): elf {}\n",
        t["target"].as_str().unwrap_or(""),
        t["core"].as_str().unwrap_or(""),
        t["board"].as_str().unwrap_or(""),
        t["elf"].as_str().unwrap_or("")
    );
    s += &format!(
        "  flash {} of {} bytes (blob {}); static RAM {} of {} bytes, stack peak {} of {} bytes\n",
        t["flash_bytes"],
        t["flash_capacity_bytes"],
        t["blob_bytes"],
        t["ram_static_bytes"],
        t["ram_capacity_bytes"],
        t["stack_peak_bytes"],
        t["stack_bytes"]
    );
    let model = &t["cycle_model"];
    let rate = match model["cycles_per_instruction"].as_f64() {
        Some(cpi) => format!("{cpi:.2} cycles an instruction by the cycle model"),
        None => format!("one cycle an instruction; {}", model["note"].as_str().unwrap_or("not profiled")),
    };
    s += &format!(
        "  instructions per tick min {} median {} max {}; estimated {} cycles, {:.0} us per tick at {} MHz ({:.1}% of the {:.0} us period; {rate})\n",
        i["min"],
        i["median"],
        i["max"],
        t["est_cycles_per_tick"]["median"],
        t["est_us_per_tick"].as_f64().unwrap_or(0.0),
        t["clock_hz"].as_u64().unwrap_or(0) / 1_000_000,
        100.0 * t["est_share_of_period"].as_f64().unwrap_or(0.0),
        t["period_us"].as_f64().unwrap_or(0.0)
    );
    // The per-layer split, one line a network: what a firmware engineer tunes.
    let layers = t["layers"].as_array().map_or(&[][..], Vec::as_slice);
    let mut net = "";
    for l in layers {
        let name = l["network"].as_str().unwrap_or("");
        if name != net {
            if !net.is_empty() {
                s += "\n";
            }
            s += &format!("  {name}:");
            net = name;
        }
        s += &format!(
            " {}x{} {} instructions {} cycles;",
            l["inputs"], l["outputs"], l["instructions"], l["est_cycles"]
        );
    }
    if !layers.is_empty() {
        s += "\n";
    }
    match t["faster_format_version"].as_u64() {
        Some(4) => {
            s += "  hint: this core's kernels read format 4 (int8: 1.56 instructions a MAC against 3.6 for format 2 on the Humanoid policy): mow-train convert --blob B --out B4 --format-version 4\n"
        }
        Some(v) => {
            s += &format!(
                "  hint: format {v} runs faster on this core than format 4 (its kernel reads format 2's layout; export writes it by default)\n"
            )
        }
        None => {}
    }
    if parity["bit_identical"].as_bool() == Some(true) {
        s += &format!("  parity with the host's ControlLoop: bit for bit on all {} ticks\n", parity["ticks_compared"]);
    } else {
        let m = &parity["first_mismatch"];
        s += &format!(
            "  parity with the host's ControlLoop: DIFFERS on {} of {} ticks; first at tick {}, {} {} (target {} vs host {})\n",
            parity["mismatched_ticks"],
            parity["ticks_compared"],
            m["tick"],
            m["output"].as_str().unwrap_or(""),
            m["index"],
            m["target"],
            m["host"]
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_linkers_overflow_line() {
        let lld = "rust-lld: error: section '.rodata' will not fit in region 'FLASH': overflowed by 561234 bytes";
        assert_eq!(overflow(lld), Some(("FLASH".to_string(), 561234)));
        assert_eq!(overflow("error: something else"), None);
    }
}
