// The processor-in-the-loop link over semihosting, shared by both firmware crates (each
// `include!`s this file and defines `semihost(op, arg)`, its core's semihosting trap).
//
// Why semihosting and not a UART: QEMU's STM32 USART model hands the guest one byte per
// main-loop round trip, which measured 220 ms per tick for the 1,392-byte sensor frame (and a
// real 1 Mbaud UART would need 14 ms of the 15 ms period for it); semihosting's SYS_READ moves
// a frame in one host read (about 1 ms per tick here). The link is the test rig's, not the
// firmware's: the tick's instruction count excludes it. A board build puts its UART or RTT
// behind `firmware_sim::pil::Link` instead.

const SYS_OPEN: u32 = 0x01;
const SYS_WRITE: u32 = 0x05;
const SYS_READ: u32 = 0x06;
const SYS_EXIT: u32 = 0x18;

/// `:tt`, semihosting's console: QEMU's stdin and stdout.
struct Semihosting {
    input: u32,
    output: u32,
}

impl Semihosting {
    fn open() -> Self {
        let tt = b":tt\0";
        // Modes 0 ("r") and 4 ("w") of SYS_OPEN; the length excludes the NUL.
        let input = semihost(SYS_OPEN, &[tt.as_ptr() as u32, 0, 3]) as u32;
        let output = semihost(SYS_OPEN, &[tt.as_ptr() as u32, 4, 3]) as u32;
        Semihosting { input, output }
    }
}

impl firmware_sim::pil::Link for Semihosting {
    fn read_exact(&mut self, buf: &mut [u8]) {
        let mut done = 0usize;
        while done < buf.len() {
            let rest = &mut buf[done..];
            // SYS_READ returns the number of bytes it did not read.
            let left = semihost(SYS_READ, &[self.input, rest.as_mut_ptr() as u32, rest.len() as u32]);
            if left < 0 || left as usize > rest.len() {
                exit(1);
            }
            done += rest.len() - left as usize;
            if left as usize == rest.len() {
                // End of input: the host has gone.
                exit(0);
            }
        }
    }
    fn write_all(&mut self, bytes: &[u8]) {
        if !bytes.is_empty() {
            semihost(SYS_WRITE, &[self.output, bytes.as_ptr() as u32, bytes.len() as u32]);
        }
    }
}

/// Ends the emulation (QEMU exits with `code`).
fn exit(code: u32) -> ! {
    // ADP_Stopped_ApplicationExit with the exit code (the 32-bit form of SYS_EXIT takes the
    // reason alone; QEMU maps ApplicationExit to 0, anything else to 1).
    let reason = if code == 0 { 0x20026 } else { 0x20024 };
    semihost(SYS_EXIT, &[reason, code]);
    loop {}
}
