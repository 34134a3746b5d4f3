//! Links `mow-policy` the way a controller build does and runs it once: load the embedded
//! blob, refuse a truncated copy, compute the action and the objective monitor for a fixed
//! observation, and write the action's bytes to stdout for the host test to compare with the
//! trainer's evaluation; then one tick of firmware-sim's no_std control-loop core, and the
//! same from a signed copy booted against a baked-in public key (Ed25519 verified with no std
//! and no heap). Then a format-v2 set: its int8 policy's action (no floating point between
//! input and output layer), and a switch by preference to its f32 policy. Exit code 0 on
//! success; 10-25 name the step that failed.
//!
//! Linux x86_64 only (raw syscalls); no bare-metal target can be installed on these machines,
//! so this host binary with no std, no libc and no allocator stands in for one.
#![no_std]
#![no_main]
// The memory routines below must not be turned back into calls to themselves.
#![no_builtins]

use core::panic::PanicInfo;

use mow_policy::Policy;

static BLOB: &[u8] = include_bytes!(env!("MOW_HARNESS_BLOB"));
/// The same blob signed, and the signer's public key as a controller build bakes it in.
static SIGNED_BLOB: &[u8] = include_bytes!(env!("MOW_HARNESS_SIGNED_BLOB"));
const PUBLIC_KEY: [u8; 32] = *include_bytes!(env!("MOW_HARNESS_PUBLIC_KEY"));
/// A format-v2 set: policy 0 int8, policy 1 the f32 policy of `BLOB`.
static SET_BLOB: &[u8] = include_bytes!(env!("MOW_HARNESS_SET_BLOB"));

fn exit(code: i32) -> ! {
    // SAFETY: exit_group(2) takes one integer and does not return.
    unsafe { core::arch::asm!("syscall", in("rax") 231usize, in("rdi") code as isize, options(noreturn, nostack)) }
}

fn write_stdout(bytes: &[u8]) {
    // SAFETY: write(2) reads `len` bytes from a valid buffer.
    unsafe {
        let _ret: isize;
        core::arch::asm!("syscall", inlateout("rax") 1isize => _ret, in("rdi") 1isize, in("rsi") bytes.as_ptr(),
            in("rdx") bytes.len(), lateout("rcx") _, lateout("r11") _, options(nostack));
    }
}

// What a controller's C runtime (newlib, picolibc) supplies: the memory routines the compiler
// calls for copies and fills. Plain byte loops; `no_builtins` keeps them loops.

/// # Safety
/// `dst` and `src` are valid for `n` bytes and do not overlap.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcpy(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    let mut i = 0;
    while i < n {
        unsafe { *dst.add(i) = *src.add(i) };
        i += 1;
    }
    dst
}

/// # Safety
/// `dst` and `src` are valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memmove(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    if (dst as usize) < (src as usize) {
        let mut i = 0;
        while i < n {
            unsafe { *dst.add(i) = *src.add(i) };
            i += 1;
        }
    } else {
        let mut i = n;
        while i > 0 {
            i -= 1;
            unsafe { *dst.add(i) = *src.add(i) };
        }
    }
    dst
}

/// # Safety
/// `dst` is valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memset(dst: *mut u8, c: i32, n: usize) -> *mut u8 {
    let mut i = 0;
    while i < n {
        unsafe { *dst.add(i) = c as u8 };
        i += 1;
    }
    dst
}

/// # Safety
/// `a` and `b` are valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    let mut i = 0;
    while i < n {
        let (x, y) = unsafe { (*a.add(i), *b.add(i)) };
        if x != y {
            return x as i32 - y as i32;
        }
        i += 1;
    }
    0
}

/// # Safety
/// `a` and `b` are valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    unsafe { memcmp(a, b, n) }
}

/// core is built with unwind tables; with panic = "abort" nothing ever unwinds.
#[unsafe(no_mangle)]
pub extern "C" fn rust_eh_personality() {}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    exit(101)
}

fn run() -> i32 {
    if Policy::<348, 17, 64, 8>::from_blob(&BLOB[..BLOB.len() - 1]).is_ok() {
        return 10;
    }
    let mut policy = match Policy::<348, 17, 64, 8>::from_blob(BLOB) {
        Ok(p) => p,
        Err(_) => return 11,
    };
    let mut obs = [0.0f32; 348];
    for (i, o) in obs.iter_mut().enumerate() {
        *o = (i % 7) as f32 * 0.25 - 0.75;
    }
    let mut action = [0.0f32; 17];
    if policy.act(&obs, &mut action).is_err() {
        return 12;
    }
    if !action.iter().all(|a| a.is_finite() && a.abs() <= 0.4) {
        return 13;
    }
    let k = policy.num_objectives();
    let (mut v, mut y) = ([0.0f32; 8], [0.0f32; 8]);
    if policy.monitor(&obs, &mut v[..k], &mut y[..k]).is_err() {
        return 14;
    }
    obs[3] = f32::NAN;
    if policy.act(&obs, &mut action).is_ok() {
        return 15;
    }
    obs[3] = 0.0;
    let _ = policy.act(&obs, &mut action);
    // The firmware's control-loop core, as a controller build compiles it: one tick on the
    // same observation gives the same command.
    let mut fw = match firmware_sim::core::ControlLoop::<348, 17, 64, 8>::boot(BLOB) {
        Ok(f) => f,
        Err(_) => return 16,
    };
    let mut command = [0.0f32; 17];
    fw.tick(&obs, &mut command);
    if command.iter().zip(&action).any(|(a, b)| a.to_bits() != b.to_bits()) {
        return 17;
    }
    // Signed boot: the signed copy verifies and gives the same command; the unsigned blob and
    // another key are refused.
    let mut signed = match firmware_sim::core::ControlLoop::<348, 17, 64, 8>::boot_signed(SIGNED_BLOB, &PUBLIC_KEY) {
        Ok(f) => f,
        Err(_) => return 18,
    };
    let mut signed_command = [0.0f32; 17];
    signed.tick(&obs, &mut signed_command);
    if signed_command.iter().zip(&action).any(|(a, b)| a.to_bits() != b.to_bits()) {
        return 19;
    }
    if !matches!(Policy::<348, 17, 64, 8>::from_signed_blob(BLOB, &PUBLIC_KEY), Err(mow_policy::BlobError::Unsigned)) {
        return 20;
    }
    let mut other = PUBLIC_KEY;
    other[0] ^= 1;
    if !matches!(
        Policy::<348, 17, 64, 8>::from_signed_blob(SIGNED_BLOB, &other),
        Err(mow_policy::BlobError::OtherSigner { .. })
    ) {
        return 21;
    }
    // The v2 set: the int8 policy runs first (integer-only hidden layers); a preference
    // selects the f32 policy, which then acts exactly as the v1 blob did.
    let mut set = match Policy::<348, 17, 64, 8>::from_blob(SET_BLOB) {
        Ok(p) => p,
        Err(_) => return 22,
    };
    let mut int8_action = [0.0f32; 17];
    if set.act(&obs, &mut int8_action).is_err() || !int8_action.iter().all(|a| a.is_finite() && a.abs() <= 0.4) {
        return 23;
    }
    if set.select(&[0.0, 1.0, 0.0, 0.0, 0.0]) != Ok(1) {
        return 24;
    }
    let mut f32_action = [0.0f32; 17];
    if set.act(&obs, &mut f32_action).is_err() || f32_action.iter().zip(&action).any(|(a, b)| a.to_bits() != b.to_bits())
    {
        return 25;
    }
    let mut out = [0u8; 17 * 4 + 8 * 4 + 17 * 4];
    for (i, a) in action.iter().enumerate() {
        out[4 * i..4 * i + 4].copy_from_slice(&a.to_le_bytes());
    }
    for (i, x) in y.iter().take(k).enumerate() {
        out[68 + 4 * i..72 + 4 * i].copy_from_slice(&x.to_le_bytes());
    }
    let at = 68 + 4 * k;
    for (i, a) in int8_action.iter().enumerate() {
        out[at + 4 * i..at + 4 * i + 4].copy_from_slice(&a.to_le_bytes());
    }
    write_stdout(&out[..at + 68]);
    0
}

extern "C" fn harness_main() -> ! {
    exit(run())
}

/// The process entry point: align the stack as a call would, then run.
#[unsafe(naked)]
#[unsafe(no_mangle)]
pub extern "C" fn _start() -> ! {
    core::arch::naked_asm!("and rsp, -16", "call {main}", "ud2", main = sym harness_main)
}
