//! A cycle estimate from the instructions the emulator executed, by class, for the report of
//! `firmware-sim run --target` (keys `est_cycles_per_tick`, `cycle_model`, `layers`).
//!
//! QEMU counts instructions exactly but charges each one cycle. This module reads a trace of
//! one tick (`qemu -d in_asm,exec,nochain`: every translated block's instructions once, and a
//! `Trace` line for each execution of a block, in order), charges every instruction executed
//! the cycles of its class in a stated model of the core, adds a stated model of the flash
//! wait states of the tick's weight reads, and splits the tick by network layer (each layer is
//! one call of mow-core's per-layer function, so the trace's calls delimit it).
//!
//! The models ([`CoreModel`]):
//! - **Cortex-M4** (Technical Reference Manual, "Instruction set summary" cycle counts): data
//!   processing, multiplies and multiply-accumulates (MUL, SMLAD, SMULL...) 1; a load or store
//!   2, or 1 right after another (the M4 pipelines neighbouring loads and stores); LDRD/STRD 3;
//!   LDM, STM, PUSH, POP, VLDM, VSTM, VPUSH, VPOP 1 + the registers (a POP into pc 3 more); a
//!   branch 3 (taken: the pipeline refilled; one not taken costs 1, so this errs high);
//!   SDIV/UDIV 12 (their worst); VMLA/VMLS/VFMA 3, VDIV/VSQRT 14, VLDR/VSTR 2, other FPU
//!   instructions 1. Flash: the STM32F405 at 168 MHz has 5 wait states; every 16-byte line of
//!   the tick's weights (read once a tick, a stream its ART accelerator's 8-line data cache
//!   cannot hold) costs them, while the hot loops' instruction fetches hit its 64-line
//!   instruction cache.
//! - **SiFive E31** (the FE310's core; its manual's result latencies, charged in full, which
//!   bounds the interlock stalls from above since independent instructions could fill them):
//!   LW 2, LB/LBU/LH/LHU 3, MUL/MULH* 5 (the multiplier blocks until it is done), DIV/REM 33
//!   (their worst), CSR reads 3, everything else 1; branches as correctly predicted (no
//!   penalty; a misprediction costs 3). The `virt` board has no chip: the same core is
//!   assumed, with no flash wait states (its "flash" is RAM).
//!
//! What the models leave out: bus contention and the write buffer, interrupt latency, exact
//! branch costs and interlock stalls, and on the FE310 its SPI flash: the weights are read
//! from it through the XIP controller, uncached, which on silicon costs many cycles a word
//! (the estimate there is a floor).

use std::collections::HashMap;
use std::io::BufRead;

/// The instruction set of a trace, for its disassembly's mnemonics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Armv7em,
    Rv32,
}

/// A core's cycle model and its flash.
#[derive(Clone, Copy, Debug)]
pub struct CoreModel {
    pub isa: Isa,
    /// Wait states per flash line of weights read, and the line's bytes (0: none modelled).
    pub flash_wait_states: u64,
    pub flash_line_bytes: u64,
    /// The model in words, for the report.
    pub description: &'static str,
    pub leaves_out: &'static str,
}

pub const CORTEX_M4_STM32F405: CoreModel = CoreModel {
    isa: Isa::Armv7em,
    flash_wait_states: 5,
    flash_line_bytes: 16,
    description: "Cortex-M4 Technical Reference Manual cycle counts by instruction class (loads 2, or 1 after a load or store; LDRD 3; LDM/STM/PUSH/POP/VLDM 1 + registers; branches 3; SDIV 12; VMLA 3; VDIV 14; else 1), plus the STM32F405's flash at 168 MHz: 5 wait states per 16-byte line of the tick's weights, read once a tick; instruction fetches taken as ART cache hits",
    leaves_out: "bus contention, the write buffer, interrupt latency, exact branch costs (a branch not taken costs 1, charged 3)",
};

pub const E31_FE310: CoreModel = CoreModel {
    isa: Isa::Rv32,
    flash_wait_states: 0,
    flash_line_bytes: 16,
    description: "SiFive E31 (FE310) result latencies charged in full (LW 2, LB/LBU/LH/LHU 3, MUL/MULH 5, DIV/REM 33, CSR reads 3, else 1; branches as predicted)",
    leaves_out: "the SPI flash: the weights are read through the FE310's XIP controller, uncached, many cycles a word on silicon (so this is a floor); misprediction penalties (3 cycles each); stalls that independent instructions would hide (charged in full)",
};

pub const E31_VIRT: CoreModel = CoreModel {
    isa: Isa::Rv32,
    flash_wait_states: 0,
    flash_line_bytes: 16,
    description: "an E31-class core assumed (virt has none): result latencies charged in full (LW 2, LB/LBU/LH/LHU 3, MUL/MULH 5, DIV/REM 33, CSR reads 3, else 1; branches as predicted); no flash wait states",
    leaves_out: "the board (virt has no chip or flash timing), misprediction penalties, stalls that independent instructions would hide",
};

/// One layer of a network as the blob holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerShape {
    /// `actor`, or `critic <objective>`.
    pub network: String,
    pub layer: usize,
    pub inputs: usize,
    pub outputs: usize,
    /// Bytes of its tensors (weights, biases, and an int8 layer's multipliers, shifts and
    /// output scales): what a tick reads of it from flash.
    pub tensor_bytes: u64,
}

/// One layer's cost on the traced tick.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerCost {
    pub shape: LayerShape,
    pub instructions: u64,
    pub est_cycles: u64,
}

/// What the trace of one tick gave.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Instructions and estimated cycles inside the layers (their functions and everything
    /// they call), flash included.
    pub layer_instructions: u64,
    pub layer_cycles: u64,
    /// `layer_cycles / layer_instructions`: what the estimate applies to a whole tick.
    pub cycles_per_instruction: f64,
    /// Per layer, in the order the tick ran them; empty when the trace's calls did not match
    /// the blob's networks (then `note` says why).
    pub layers: Vec<LayerCost>,
    pub note: Option<String>,
}

/// A function of the firmware: its address range and whether it runs one layer, or calls them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Runs one network layer (mow-core's per-layer functions).
    Layer,
    /// Calls the layer functions (the forward passes and mow-policy): a layer's end.
    Caller,
    Other,
}

/// The ELF's functions by address.
pub struct Symbols {
    /// (start, end, role), sorted by start.
    funcs: Vec<(u64, u64, Role)>,
}

/// The role of a Rust symbol (legacy or v0 mangling): which of mow's functions it is.
pub fn role_of(symbol: &str) -> Role {
    // `{:#}`: the path without the hash, generics as `::<...>`, closures as `::{closure#N}`.
    let name = format!("{:#}", rustc_demangle::demangle(symbol));
    let is = |path: &str| name == path || name.strip_prefix(path).is_some_and(|rest| rest.starts_with("::<"));
    let layer = ["mow_core::quant::run_input_major", "mow_core::quant::run_blocked", "mow_core::nn::dense_as"];
    let caller =
        ["mow_core::quant::qmlp_forward_quantized", "mow_core::nn::mlp_forward", "mow_policy::", "<mow_policy::"];
    if layer.iter().any(|p| is(p)) {
        Role::Layer
    } else if caller.iter().any(|p| name.starts_with(p)) {
        Role::Caller
    } else {
        Role::Other
    }
}

impl Symbols {
    /// From `(address, size, mangled name)` of every function symbol (a Thumb address's low
    /// bit is dropped).
    pub fn new(funcs: impl IntoIterator<Item = (u64, u64, String)>) -> Self {
        let mut v: Vec<(u64, u64, Role)> =
            funcs.into_iter().map(|(a, s, n)| (a & !1, (a & !1) + s.max(1), role_of(&n))).collect();
        v.sort_by_key(|f| f.0);
        Symbols { funcs: v }
    }

    /// The function holding `pc`: its start and role.
    fn at(&self, pc: u64) -> Option<(u64, Role)> {
        let i = self.funcs.partition_point(|f| f.0 <= pc).checked_sub(1)?;
        let (start, end, role) = self.funcs[i];
        (pc < end).then_some((start, role))
    }
}

/// The model's cycles of one Arm instruction, and whether it loads or stores (`prev_mem`: the
/// one before did).
fn arm_cycles(mnemonic: &str, operands: &str, prev_mem: bool) -> (u64, bool) {
    let base = mnemonic.split('.').next().unwrap_or(mnemonic);
    const CONDS: [&str; 16] =
        ["eq", "ne", "hs", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "cs", "cc"];
    // A conditional branch is `b` and a condition (`bics` is not one: data processing).
    let branch = matches!(base, "b" | "bl" | "bx" | "blx" | "cbz" | "cbnz" | "tbb" | "tbh")
        || (base.len() == 3 && base.starts_with('b') && CONDS.contains(&&base[1..]));
    let regs = match (operands.find('{'), operands.find('}')) {
        (Some(a), Some(b)) if a < b => operands[a + 1..b]
            .split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| match p.split_once('-') {
                Some((x, y)) => {
                    let num = |r: &str| r.trim().trim_start_matches(['r', 's', 'd']).parse::<u64>().unwrap_or(0);
                    num(y).saturating_sub(num(x)) + 1
                }
                None => 1,
            })
            .sum(),
        _ => 0,
    };
    match base {
        "ldm" | "ldmia" | "stm" | "stmia" | "stmdb" | "push" | "vldm" | "vldmia" | "vstm" | "vstmia" | "vpush"
        | "vpop" => (1 + regs, false),
        "pop" => (1 + regs + if operands.contains("pc") { 3 } else { 0 }, false),
        "ldrd" | "strd" => (3, true),
        b if b.starts_with("ldr") || b.starts_with("str") => (if prev_mem { 1 } else { 2 }, true),
        "vldr" | "vstr" => (2, true),
        "sdiv" | "udiv" => (12, false),
        "vdiv" | "vsqrt" => (14, false),
        "vmla" | "vmls" | "vnmla" | "vnmls" | "vfma" | "vfms" | "vfnma" | "vfnms" => (3, false),
        _ if branch => (3, false),
        _ => (1, false),
    }
}

/// The model's cycles of one RV32 instruction.
fn rv32_cycles(mnemonic: &str) -> u64 {
    let m = mnemonic.strip_prefix("c.").unwrap_or(mnemonic);
    match m {
        "lw" | "lwsp" => 2,
        "lb" | "lbu" | "lh" | "lhu" => 3,
        "mul" | "mulh" | "mulhu" | "mulhsu" => 5,
        "div" | "divu" | "rem" | "remu" => 33,
        c if c.starts_with("csrr") => 3,
        _ => 1,
    }
}

/// A translated block: its instructions and the model's cycles for one execution.
#[derive(Clone, Copy, Default)]
struct Block {
    instructions: u64,
    cycles: u64,
}

/// Reads a QEMU `-d in_asm,exec,nochain` log of one tick's run (boot included) and returns the
/// layers' costs: `shapes` are the layers in the order a tick runs them (the actor's, then
/// each critic's).
pub fn profile(
    log: impl BufRead,
    model: &CoreModel,
    syms: &Symbols,
    shapes: &[LayerShape],
) -> std::io::Result<Profile> {
    let mut blocks: HashMap<u64, Block> = HashMap::new();
    let (mut current, mut prev_mem) = (None::<u64>, false);
    // Per layer call: its instructions and cycles.
    let mut segments: Vec<(u64, u64)> = Vec::new();
    let mut open = false;
    for line in log.lines() {
        let line = line?;
        if line.starts_with("IN:") {
            current = None;
            prev_mem = false;
        } else if let Some(rest) = line.strip_prefix("Trace ") {
            // `Trace 0: 0xHOST [flags/PC/...] symbol`
            let Some(pc) = rest.split('[').nth(1).and_then(|f| f.split('/').nth(1)) else { continue };
            let Ok(pc) = u64::from_str_radix(pc, 16) else { continue };
            let b = blocks.get(&pc).copied().unwrap_or_default();
            match syms.at(pc) {
                Some((start, Role::Layer)) if start == pc => {
                    segments.push((0, 0));
                    open = true;
                }
                Some((_, Role::Caller)) => open = false,
                _ => {}
            }
            if open && let Some(s) = segments.last_mut() {
                s.0 += b.instructions;
                s.1 += b.cycles;
            }
        } else if let Some(rest) = line.strip_prefix("0x") {
            let Some((addr, tail)) = rest.split_once(':') else { continue };
            let Ok(addr) = u64::from_str_radix(addr, 16) else { continue };
            // The encoding (hex words of 4 or 8 digits), then the mnemonic and its operands.
            let mut words = tail.split_whitespace().skip_while(|w| {
                matches!(w.len(), 4 | 8) && w.bytes().all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
            });
            let Some(mnemonic) = words.next() else { continue };
            let operands: String = words.collect::<Vec<_>>().join(" ");
            let start = *current.get_or_insert(addr);
            let cycles = match model.isa {
                Isa::Armv7em => {
                    let (c, mem) = arm_cycles(mnemonic, &operands, prev_mem);
                    prev_mem = mem;
                    c
                }
                Isa::Rv32 => rv32_cycles(mnemonic),
            };
            let b = blocks.entry(start).or_default();
            if start == addr {
                // A block translated again starts over.
                *b = Block::default();
            }
            b.instructions += 1;
            b.cycles += cycles;
        }
    }
    let flash = |bytes: u64| {
        if model.flash_wait_states == 0 { 0 } else { model.flash_wait_states * bytes.div_ceil(model.flash_line_bytes) }
    };
    let (mut layers, mut note) = (Vec::new(), None);
    if segments.len() == shapes.len() {
        for (s, &(n, c)) in shapes.iter().zip(&segments) {
            layers.push(LayerCost { shape: s.clone(), instructions: n, est_cycles: c + flash(s.tensor_bytes) });
        }
    } else {
        note = Some(format!(
            "the traced tick called the layer functions {} times, the blob's networks have {} layers: no breakdown",
            segments.len(),
            shapes.len()
        ));
    }
    let layer_instructions: u64 = segments.iter().map(|s| s.0).sum();
    let layer_cycles: u64 =
        segments.iter().map(|s| s.1).sum::<u64>() + shapes.iter().map(|s| flash(s.tensor_bytes)).sum::<u64>();
    Ok(Profile {
        layer_instructions,
        layer_cycles,
        cycles_per_instruction: if layer_instructions == 0 {
            1.0
        } else {
            layer_cycles as f64 / layer_instructions as f64
        },
        layers,
        note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_classes_follow_the_manual() {
        assert_eq!(arm_cycles("smlad", "r0, r1, r2, r0", false), (1, false));
        assert_eq!(arm_cycles("ldr", "r0, [r1]", false), (2, true));
        assert_eq!(arm_cycles("ldr.w", "r0, [r1, #4]", true), (1, true));
        assert_eq!(arm_cycles("ldrd", "r0, r1, [r2]", false), (3, true));
        assert_eq!(arm_cycles("ldm.w", "r0!, {r4, r5, r6, r7}", false), (5, false));
        assert_eq!(arm_cycles("pop", "{r4, r5, r6, r7, pc}", false), (9, false));
        assert_eq!(arm_cycles("vldmia", "r0!, {s0-s7}", false), (9, false));
        assert_eq!(arm_cycles("bne", "#0x8000412", false), (3, false));
        assert_eq!(arm_cycles("bics", "r0, r1", false), (1, false));
        assert_eq!(arm_cycles("vmla.f32", "s0, s1, s2", false), (3, false));
        assert_eq!(arm_cycles("udiv", "r0, r1, r2", false), (12, false));
    }

    #[test]
    fn a_trace_splits_into_layers_at_each_call_of_a_layer_function() {
        // A caller at 0x100, a layer function at 0x200 that calls a kernel at 0x300.
        let syms = Symbols::new([
            (0x100, 0x100, "_ZN10mow_policy7forward17h0123456789abcdefE".to_string()),
            (0x201, 0x100, "_ZN8mow_core5quant11run_blocked17h0123456789abcdefE".to_string()),
            (
                0x2f1,
                0x10,
                "_ZN8mow_core5quant11run_blocked28_$u7b$$u7b$closure$u7d$$u7d$17h0123456789abcdefE".to_string(),
            ),
            (0x300, 0x100, "mow_qlayer_s8".to_string()),
        ]);
        let log = "IN: x\n0x00000100:  b580       push     {r7, lr}\n0x00000102:  f000 f800  bl       #0x200\n\n\
            IN: y\n0x00000200:  4770       ldr      r0, [r1]\n0x00000202:  4770       ldr      r0, [r1]\n\n\
            IN: z\n0x00000300:  fb22 0000  smlad    r0, r1, r2, r0\n0x00000304:  4770       bx       lr\n\n\
            Trace 0: 0x1 [0/0000000000000100/0/0] x\nTrace 0: 0x1 [0/0000000000000200/0/0] y\n\
            Trace 0: 0x1 [0/0000000000000300/0/0] z\nTrace 0: 0x1 [0/0000000000000300/0/0] z\n\
            Trace 0: 0x1 [0/0000000000000100/0/0] x\nTrace 0: 0x1 [0/0000000000000200/0/0] y\n";
        let shape =
            |layer, tensor_bytes| LayerShape { network: "actor".into(), layer, inputs: 4, outputs: 4, tensor_bytes };
        let p = profile(log.as_bytes(), &CORTEX_M4_STM32F405, &syms, &[shape(0, 32), shape(1, 0)]).unwrap();
        // A closure inside a layer function is part of the layer, not a new one.
        assert_eq!(
            role_of("_ZN8mow_core5quant11run_blocked28_$u7b$$u7b$closure$u7d$$u7d$17h0123456789abcdefE"),
            Role::Other
        );
        assert_eq!(role_of("_ZN8mow_core2nn8dense_as17h0123456789abcdefE"), Role::Layer);
        assert_eq!(role_of("_ZN8mow_core2nn16mlp_forward_tail17h0123456789abcdefE"), Role::Caller);
        // The v0 mangling of the firmware builds.
        assert_eq!(role_of("_RNvNtCs7IMwb3VnJM7_8mow_core5quant11run_blocked"), Role::Layer);
        assert_eq!(role_of("_RNCNvNtCs7IMwb3VnJM7_8mow_core5quant11run_blocked0B5_"), Role::Other);
        assert_eq!(
            role_of("_RINvNtCs7IMwb3VnJM7_8mow_core2nn8dense_asNtB2_6LeF32sBD_ECs9Tv2Ts0i0va_10mow_policy"),
            Role::Layer
        );
        // Layer 0: its block (2 loads: 2 + 1 cycles) and the kernel's twice (1 + 3 each), plus
        // 2 flash lines x 5 wait states; layer 1: its block alone.
        assert_eq!((p.layers[0].instructions, p.layers[0].est_cycles), (6, 3 + 8 + 10));
        assert_eq!((p.layers[1].instructions, p.layers[1].est_cycles), (2, 3));
        assert_eq!((p.layer_instructions, p.layer_cycles), (8, 24));
        assert!(p.note.is_none());
        // A blob with another number of layers gets no breakdown, and says why.
        let p = profile(log.as_bytes(), &CORTEX_M4_STM32F405, &syms, &[shape(0, 0)]).unwrap();
        assert!(p.layers.is_empty() && p.note.is_some());
    }
}
