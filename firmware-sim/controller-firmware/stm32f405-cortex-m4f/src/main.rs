//! mow controller firmware for the STM32F405 (Cortex-M4F, hard float), as QEMU's
//! `netduinoplus2` board emulates it.
//!
//! Boots the policy blob embedded at build time (`MOW_FIRMWARE_BLOB`, in flash through
//! `include_bytes!`) into `firmware_sim::core::ControlLoop` in static RAM, then serves the
//! processor-in-the-loop protocol (`firmware_sim::pil`) over semihosting (QEMU's stdin and
//! stdout through the core's `bkpt 0xAB` trap): each tick the host sends the sensor frame, the
//! firmware runs `tick` and answers with the actuator commands, the monitor `Y = W V` and the
//! SysTick count of the tick. On a board, a UART or RTT channel goes behind `pil::Link`
//! (README.md beside this crate).
//!
//! - SysTick on the core clock (168 MHz), free-running down from 2^24 - 1: the tick's count.
//!   Under `qemu -icount shift=4` every instruction advances virtual time by 16 ns, so
//!   instructions = counts x 10^9 / (168 MHz x 16), exact after rounding (docs/FIRMWARE.md).
//! - Stack painting: the free RAM between the end of .bss and the stack pointer is filled with
//!   a pattern at reset; the deepest word overwritten is the stack's high-water mark.
#![no_std]
#![no_main]

use core::ptr::addr_of;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;

unsafe extern "C" {
    static __sheap: u32;
    static _stack_start: u32;
}

include!("../../semihosting_link.rs");
include!("../../stack_paint.rs");
include!("../../firmware_main.rs");

/// The ARM semihosting trap: `bkpt 0xAB` with the operation in r0 and its argument block in r1.
fn semihost(op: u32, args: &[u32]) -> i32 {
    let r: i32;
    // SAFETY: QEMU's semihosting reads `args` (valid for the call) and writes r0.
    unsafe { core::arch::asm!("bkpt 0xAB", inout("r0") op as i32 => r, in("r1") args.as_ptr(), options(nostack)) };
    r
}

struct Stm32f405;

fn sp() -> usize {
    cortex_m::register::msp::read() as usize
}

fn stack_bounds() -> (usize, usize) {
    // Linker symbols of cortex-m-rt's link.x; only their addresses are used.
    (addr_of!(__sheap) as usize, addr_of!(_stack_start) as usize)
}

impl Board for Stm32f405 {
    fn counter(&mut self) -> u32 {
        // SysTick counts down; the reply's wrapping difference must grow with time.
        0x00ff_ffff - cortex_m::peripheral::SYST::get_current()
    }
    fn stack(&self) -> (u32, u32) {
        stack_usage()
    }
}

#[entry]
fn main() -> ! {
    paint_stack();
    let mut core = cortex_m::Peripherals::take().unwrap_or_else(|| loop {});
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(0x00ff_ffff);
    core.SYST.clear_current();
    core.SYST.enable_counter();
    let mut board = Stm32f405;
    boot_and_serve(&mut board)
}

/// Waits for an interrupt (none is enabled: the core idles).
fn idle() {
    cortex_m::asm::wfi();
}
