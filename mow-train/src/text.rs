//! Text and files that come from outside: a blob's strings made safe to show on a terminal,
//! and files read whole only when they are regular and of bounded size.

/// A blob's string as a terminal line may show it: control characters (a newline, an escape
/// sequence) and the bidirectional overrides escaped as `\u{..}`, so that no string in a blob
/// can forge or hide a line of the report.
pub fn shown(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{200e}' | '\u{200f}') {
            out += &format!("\\u{{{:x}}}", c as u32);
        } else {
            out.push(c);
        }
    }
    out
}

/// A blob's string inside a message: [`shown`], cut to 200 characters ([`clipped`]).
pub fn named(text: &str) -> String {
    shown(&clipped(text, 200))
}

/// What every command says of a blob whose network gives a non-finite output (exit 2 in
/// `eval`, `bench-blob` and firmware-sim alike).
pub const NON_FINITE_NETWORK: &str =
    "the blob is unusable: its network gives a non-finite output (weights too large for f32); refused";

/// The largest blob any command reads: 256 MiB, above any policy the format can carry into the
/// host's runtime (1,024-wide layers, a set of eight policies with eight critics each, f32).
pub const MAX_BLOB_BYTES: u64 = 256 << 20;

/// Reads a whole regular file of at most `limit` bytes. A device, a FIFO or a folder is refused
/// before any byte is read (`/dev/zero` would never end), and so is a file larger than `limit`
/// (checked before reading, and again while reading, for a file that grows).
pub fn read_bounded(path: &std::path::Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let refuse = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, m);
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(refuse("not a regular file (a device, a FIFO or a folder)".into()));
    }
    if meta.len() > limit {
        return Err(refuse(format!("{} bytes, above the limit of {limit}", meta.len())));
    }
    let mut out = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?.take(limit + 1).read_to_end(&mut out)?;
    if out.len() as u64 > limit {
        return Err(refuse(format!("it grew past the limit of {limit} bytes while read")));
    }
    Ok(out)
}

/// The largest text input other than a blob or a run's own state: a configuration, a sweep plan,
/// a front, a preference list, an evaluation report, a fixture, a key (64 MiB; the largest
/// committed one, a Gymnasium fixture, is 3 MB).
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// The largest `checkpoint.json` or `metrics.jsonl` a command reads: 1 GiB (a 1,024-wide policy
/// with eight critics and its Adam moments is about 110 MB of checkpoint; a million updates of
/// metrics about 1 GB).
pub const MAX_STATE_BYTES: u64 = 1 << 30;

/// A small file mow writes for itself and reads back (a lock's holder, a cell's `running.json`).
pub const MAX_NOTE_BYTES: u64 = 64 << 10;

/// [`read_bounded`] for text: a file that is not UTF-8 is refused (`InvalidData`).
pub fn read_text(path: &std::path::Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limit)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// A string from outside, cut for an error line: at most `max` characters, the cut said.
/// A 50 MB field name never lands whole on a terminal.
pub fn clipped(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        None => text.to_string(),
        Some((i, _)) => format!("{}... ({} bytes in all)", &text[..i], text.len()),
    }
}

/// An error message as the terminal shows it: each line clipped to 2,000 characters and the
/// whole to 40 lines, so that a name of 50 MB in a file (a plan's key, a fixture's env id)
/// never lands whole on the terminal; what was cut is said.
pub fn error_text(msg: &str) -> String {
    const LINES: usize = 40;
    let total = msg.lines().count();
    let mut out: Vec<String> = msg.lines().take(LINES).map(|l| clipped(l, 2000)).collect();
    if total > LINES {
        out.push(format!("... ({} more lines)", total - LINES));
    }
    out.join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_folders_and_large_files_are_refused_before_reading() {
        let e = read_bounded(std::path::Path::new("/dev/zero"), MAX_BLOB_BYTES).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(read_bounded(std::path::Path::new("/"), MAX_BLOB_BYTES).is_err());
        let dir = std::env::temp_dir().join(format!("mow-read-bounded-{}", std::process::id()));
        std::fs::write(&dir, [7u8; 100]).unwrap();
        assert_eq!(read_bounded(&dir, 100).unwrap().len(), 100);
        assert!(read_bounded(&dir, 99).unwrap_err().to_string().contains("above the limit of 99"));
        std::fs::write(&dir, [0xffu8, 0xfe]).unwrap();
        assert_eq!(read_text(&dir, 100).unwrap_err().kind(), std::io::ErrorKind::InvalidData);
        std::fs::remove_file(&dir).unwrap();
    }

    #[test]
    fn clipped_strings_say_their_length() {
        assert_eq!(clipped("abc", 3), "abc");
        assert_eq!(clipped("abcdef", 3), "abc... (6 bytes in all)");
        assert_eq!(clipped("ééé", 2), "éé... (6 bytes in all)");
        let big = format!("unknown key '{}'", "x".repeat(50 << 20));
        let shown = error_text(&big);
        assert!(shown.len() < 2100 && shown.ends_with(&format!("({} bytes in all)", big.len())), "{}", shown.len());
        let many: String = (0..100).map(|i| format!("line {i}\n")).collect();
        assert!(error_text(&many).ends_with("... (60 more lines)"));
    }
}
