// The part both firmware crates share (each `include!`s this file after `semihosting_link.rs`,
// and defines its `Board` and `idle()`, the core's wait-for-interrupt): the blob's sizes, the
// blob in flash, the loop booted in place in static RAM, the serve loop and the panic handler.

use core::ptr::addr_of_mut;

use firmware_sim::core::ControlLoop;
use firmware_sim::pil::{self, Board};

/// The build's compile-time sizes: the blob's sensors and actuators (`dims.rs`, written by
/// build.rs from MOW_FIRMWARE_OBS / MOW_FIRMWARE_ACT), hidden width up to 64, up to 8 objectives.
mod dims {
    include!(concat!(env!("OUT_DIR"), "/dims.rs"));
}
use dims::{ACT, OBS};
type Loop = ControlLoop<'static, OBS, ACT, 64, 8>;

/// The blob's bytes at a 4-byte aligned address: format version 4 lays every tensor 4-byte
/// aligned from the blob's first byte, so the kernels load weights a word (or several) at a time.
#[repr(C, align(4))]
struct Aligned<T: ?Sized>(T);
static ALIGNED: &Aligned<[u8]> = &Aligned(*include_bytes!(concat!(env!("OUT_DIR"), "/policy.blob")));
static BLOB: &[u8] = &ALIGNED.0;

/// The loop, in static RAM from reset on; `boot_and_serve` loads the blob into it in place
/// (nothing of the loop's size is ever on the stack).
static mut FW: Loop = Loop::empty();
static mut SENSORS: [f32; OBS] = [0.0; OBS];

/// Boots the embedded blob and serves the host over semihosting for ever; a refused blob is
/// reported to the host with its typed error, then the core idles.
fn boot_and_serve<B: Board>(board: &mut B) -> ! {
    let mut link = Semihosting::open();
    // SAFETY: called once, from `main`; FW and SENSORS are used by nothing else.
    let (fw, sensors) = unsafe { (&mut *addr_of_mut!(FW), &mut *addr_of_mut!(SENSORS)) };
    let c0 = board.counter();
    // black_box: the compiler must not evaluate the boot of a blob it can see at build time (a
    // flashing tool may replace the blob's bytes in the image).
    let booted = fw.load(core::hint::black_box(BLOB));
    let boot = board.counter().wrapping_sub(c0);
    match booted {
        Ok(()) => pil::serve(&mut link, board, fw, sensors, boot),
        Err(e) => {
            pil::refuse(&mut link, &e);
            loop {
                idle();
            }
        }
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    pil::report_panic(&mut Semihosting::open(), info);
    loop {
        idle();
    }
}
