//! The processor-in-the-loop (PIL) link: the byte protocol between `firmware-sim run --target`
//! on the host and the controller firmware running [`ControlLoop`] on an emulated core, and the
//! firmware's side of it ([`serve`]). `no_std`, no heap, no `unsafe`: the firmware crates in
//! `firmware-sim/controller-firmware/` supply only a [`Link`] (semihosting) and a [`Board`] (an
//! instruction counter and the stack's high-water mark).
//!
//! The link is a byte stream (semihosting's console in the shipped builds: one host read per
//! frame; a board can put a UART behind [`Link`] instead). Every multi-byte value is
//! little-endian; floats travel as their IEEE-754 bits, so nothing is rounded on the way.
//!
//! Firmware to host, once after reset:
//! `SYNC "MOWP"`, `b'B'`, [`VERSION`], status (0 booted, 1 refused), then
//! - refused: the [`BlobError`] variant's name and its `Display` text, each as `u16 len, bytes`;
//! - booted: `u16 obs, u16 act, u8 objectives, u8 policy_count, u8 selected, u32 boot_count`.
//!
//! Host to firmware, then, one command at a time, each answered before the next:
//!
//! | command | bytes | reply |
//! |---|---|---|
//! | tick | `b'T'`, OBS x f32 sensors | `b't'`, ACT x f32 actuators, u8 k, k x f32 `Y`, u32 count |
//! | reset | `b'R'` | `b'r'` |
//! | select | `b'P'`, u8 k, k x f32 preference | `b'p'`, u8 ok, u8 index, u32 count, u16 len, error text |
//! | monitor | `b'M'`, u8 schedule (0 every tick, 1 round robin) | `b'm'`, u8 ok |
//! | stats | `b'S'` | `b's'`, u64 ticks, u64 rejected, u64 held, u8 act, act x u64 saturated, u8 k, k x f64 monitor sum, k x f32 monitor min, u32 stack size, u32 stack peak |
//!
//! `count` is the board's raw instruction counter over the call alone ([`Board::counter`]; the
//! host turns it into instructions, see `host::target`). An unknown command byte is answered
//! with `b'?'` and the byte. A firmware panic (none is expected: `tick` never panics) sends
//! `b'!'` and stops.

use core::fmt::{self, Write};

use mow_policy::BlobError;

use crate::core::{ControlLoop, MonitorSchedule};

/// The schedules in the order of their byte in [`CMD_MONITOR`] (0, 1).
const MONITOR_CODES: [MonitorSchedule; 2] = [MonitorSchedule::EveryTick, MonitorSchedule::RoundRobin];

/// The schedule's byte in [`CMD_MONITOR`].
pub fn monitor_code(s: MonitorSchedule) -> u8 {
    MONITOR_CODES.iter().position(|&c| c == s).unwrap_or(0) as u8
}

/// The first bytes the firmware sends after reset.
pub const SYNC: [u8; 4] = *b"MOWP";
/// The protocol version in the boot message.
pub const VERSION: u8 = 1;

pub const CMD_TICK: u8 = b'T';
pub const CMD_RESET: u8 = b'R';
pub const CMD_SELECT: u8 = b'P';
pub const CMD_STATS: u8 = b'S';
pub const CMD_MONITOR: u8 = b'M';
pub const REPLY_MONITOR: u8 = b'm';
pub const REPLY_BOOT: u8 = b'B';
pub const REPLY_TICK: u8 = b't';
pub const REPLY_RESET: u8 = b'r';
pub const REPLY_SELECT: u8 = b'p';
pub const REPLY_STATS: u8 = b's';
pub const REPLY_UNKNOWN: u8 = b'?';
pub const REPLY_PANIC: u8 = b'!';

/// The firmware's link to the host: blocking byte-stream I/O.
pub trait Link {
    /// Fills `buf` completely.
    fn read_exact(&mut self, buf: &mut [u8]);
    /// Sends all of `bytes`.
    fn write_all(&mut self, bytes: &[u8]);
}

/// What the board tells about its core.
pub trait Board {
    /// A free-running counter read before and after each measured call; the reply carries the
    /// wrapping difference (the host converts it to instructions for this board).
    fn counter(&mut self) -> u32;
    /// The stack's size in bytes and its high-water mark so far (stack painting).
    fn stack(&self) -> (u32, u32);
}

/// Replies are assembled here and sent with one `write_all` (one semihosting call).
struct Out {
    buf: [u8; 256],
    len: usize,
}

impl Out {
    fn new() -> Self {
        Out { buf: [0; 256], len: 0 }
    }
    fn put(&mut self, link: &mut impl Link, bytes: &[u8]) {
        for &b in bytes {
            if self.len == self.buf.len() {
                self.flush(link);
            }
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
    }
    fn flush(&mut self, link: &mut impl Link) {
        link.write_all(self.buf.get(..self.len).unwrap_or(&[]));
        self.len = 0;
    }
}

fn read_u8(link: &mut impl Link) -> u8 {
    let mut b = [0u8; 1];
    link.read_exact(&mut b);
    b[0]
}

/// Reads `dst.len()` little-endian f32s, 16 at a time.
fn read_f32s(link: &mut impl Link, dst: &mut [f32]) {
    let mut chunk = [0u8; 64];
    for part in dst.chunks_mut(16) {
        let bytes = chunk.get_mut(..part.len() * 4).unwrap_or(&mut []);
        link.read_exact(bytes);
        for (d, b) in part.iter_mut().zip(bytes.chunks_exact(4)) {
            *d = f32::from_bits(u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        }
    }
}

/// A `core::fmt::Write` into a fixed buffer that keeps what fits.
struct Text {
    buf: [u8; 240],
    len: usize,
}

impl Text {
    fn new() -> Self {
        Text { buf: [0; 240], len: 0 }
    }
    fn bytes(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

impl Write for Text {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
        Ok(())
    }
}

fn put_text(out: &mut Out, link: &mut impl Link, text: &[u8]) {
    out.put(link, &(text.len() as u16).to_le_bytes());
    out.put(link, text);
}

/// The variant's name, so that the host reports the firmware's typed error.
pub fn blob_error_name(e: &BlobError) -> &'static str {
    match e {
        BlobError::TooShort { .. } => "TooShort",
        BlobError::BadMagic => "BadMagic",
        BlobError::UnsupportedVersion { .. } => "UnsupportedVersion",
        BlobError::ReservedNotZero => "ReservedNotZero",
        BlobError::LengthMismatch { .. } => "LengthMismatch",
        BlobError::CrcMismatch { .. } => "CrcMismatch",
        BlobError::Malformed => "Malformed",
        BlobError::TrailingBytes => "TrailingBytes",
        BlobError::Shape { .. } => "Shape",
        BlobError::BadDims { .. } => "BadDims",
        BlobError::NonFinite { .. } => "NonFinite",
        BlobError::BadValue { .. } => "BadValue",
        BlobError::ExceedsCapacity { .. } => "ExceedsCapacity",
        BlobError::BufferTooSmall { .. } => "BufferTooSmall",
        BlobError::Unsigned => "Unsigned",
        BlobError::OtherSigner { .. } => "OtherSigner",
        BlobError::BadSignature => "BadSignature",
    }
}

/// Tells the host that the blob was refused at boot (then the firmware stops).
pub fn refuse(link: &mut impl Link, error: &BlobError) {
    let mut out = Out::new();
    out.put(link, &SYNC);
    out.put(link, &[REPLY_BOOT, VERSION, 1]);
    put_text(&mut out, link, blob_error_name(error).as_bytes());
    let mut t = Text::new();
    let _ = write!(t, "{error}");
    put_text(&mut out, link, t.bytes());
    out.flush(link);
}

/// Reports a panic (message truncated to what fits) and returns; the caller halts.
pub fn report_panic(link: &mut impl Link, info: &core::panic::PanicInfo) {
    let mut t = Text::new();
    let _ = write!(t, "{}", info.message());
    if let Some(l) = info.location() {
        let _ = write!(t, " at {}:{}", l.file(), l.line());
    }
    let mut out = Out::new();
    out.put(link, &[REPLY_PANIC]);
    put_text(&mut out, link, t.bytes());
    out.flush(link);
}

/// The firmware's main loop after a successful boot: announces the boot (with the counter
/// value the boot took, `boot_count`) and answers the host's commands forever.
pub fn serve<L: Link, B: Board, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize>(
    link: &mut L,
    board: &mut B,
    fw: &mut ControlLoop<'_, OBS, ACT, WIDTH, OBJ>,
    sensors: &mut [f32; OBS],
    boot_count: u32,
) -> ! {
    let mut out = Out::new();
    out.put(link, &SYNC);
    out.put(link, &[REPLY_BOOT, VERSION, 0]);
    out.put(link, &(OBS as u16).to_le_bytes());
    out.put(link, &(ACT as u16).to_le_bytes());
    let k = fw.num_objectives().min(OBJ);
    out.put(link, &[k as u8, fw.policy().policy_count() as u8, fw.policy().selected() as u8]);
    out.put(link, &boot_count.to_le_bytes());
    out.flush(link);
    let mut actuators = [0.0f32; ACT];
    let mut y = [0.0f32; OBJ];
    loop {
        match read_u8(link) {
            CMD_TICK => {
                read_f32s(link, sensors);
                let c0 = board.counter();
                let ys = fw.tick(sensors, &mut actuators);
                let c1 = board.counter();
                for (d, s) in y.iter_mut().zip(ys) {
                    *d = *s;
                }
                out.put(link, &[REPLY_TICK]);
                for a in &actuators {
                    out.put(link, &a.to_bits().to_le_bytes());
                }
                out.put(link, &[k as u8]);
                for v in y.iter().take(k) {
                    out.put(link, &v.to_bits().to_le_bytes());
                }
                out.put(link, &c1.wrapping_sub(c0).to_le_bytes());
            }
            CMD_RESET => {
                fw.reset();
                out.put(link, &[REPLY_RESET]);
            }
            CMD_SELECT => {
                let n = read_u8(link) as usize;
                let mut pref = [0.0f32; OBJ];
                let mut extra = [0.0f32; 1];
                for i in 0..n {
                    match pref.get_mut(i) {
                        Some(p) => read_f32s(link, core::slice::from_mut(p)),
                        None => read_f32s(link, &mut extra),
                    }
                }
                let c0 = board.counter();
                // More weights than the build's capacity: refused by length like any mismatch.
                let r = match pref.get(..n) {
                    Some(p) => fw.select(p),
                    None => Err(mow_policy::EvalError::PreferenceLength { expected: k, got: n }),
                };
                let c1 = board.counter();
                let mut t = Text::new();
                let (ok, index) = match r {
                    Ok(i) => (1u8, i as u8),
                    Err(e) => {
                        let _ = write!(t, "{e}");
                        (0u8, 0u8)
                    }
                };
                out.put(link, &[REPLY_SELECT, ok, index]);
                out.put(link, &c1.wrapping_sub(c0).to_le_bytes());
                put_text(&mut out, link, t.bytes());
            }
            CMD_MONITOR => {
                let schedule = MONITOR_CODES.get(read_u8(link) as usize).copied();
                if let Some(s) = schedule {
                    fw.set_monitor(s);
                }
                out.put(link, &[REPLY_MONITOR, schedule.is_some() as u8]);
            }
            CMD_STATS => {
                let s = &fw.stats;
                out.put(link, &[REPLY_STATS]);
                out.put(link, &s.ticks.to_le_bytes());
                out.put(link, &s.rejected_inputs.to_le_bytes());
                out.put(link, &s.held_actions.to_le_bytes());
                out.put(link, &[ACT as u8]);
                for c in &s.saturated {
                    out.put(link, &c.to_le_bytes());
                }
                out.put(link, &[k as u8]);
                for v in s.monitor_sum.iter().take(k) {
                    out.put(link, &v.to_bits().to_le_bytes());
                }
                for v in s.monitor_min.iter().take(k) {
                    out.put(link, &v.to_bits().to_le_bytes());
                }
                let (size, peak) = board.stack();
                out.put(link, &size.to_le_bytes());
                out.put(link, &peak.to_le_bytes());
            }
            other => out.put(link, &[REPLY_UNKNOWN, other]),
        }
        out.flush(link);
    }
}
