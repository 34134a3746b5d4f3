// Stack painting, shared by both firmware crates (each `include!`s this file and defines
// `stack_bounds() -> (bottom, top)` from its runtime's linker symbols and `sp()`, its stack
// pointer). At reset the free stack below the current frame is filled with a pattern; the
// deepest word overwritten since is the stack's high-water mark.

const PAINT: u32 = 0x6d6f_7753; // "Swom"

/// Fills the unused stack below the current frame (less a 256-byte margin) with `PAINT`.
#[inline(never)]
fn paint_stack() {
    let (bottom, _) = stack_bounds();
    let sp = sp();
    let mut p = (bottom + 3) & !3;
    while p + 256 < sp {
        // SAFETY: [bottom, sp - 256) is RAM no one uses yet.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// The stack's size and its high-water mark, in bytes.
fn stack_usage() -> (u32, u32) {
    let (bottom, top) = stack_bounds();
    let mut p = (bottom + 3) & !3;
    // SAFETY: reads of RAM inside the stack region.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    ((top - bottom) as u32, (top - p) as u32)
}
