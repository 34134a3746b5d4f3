//! TensorBoard event files of a training run (`train --tensorboard DIR`, `resume
//! --tensorboard DIR`, or afterwards `tensorboard --run RUN --out DIR` from metrics.jsonl).
//!
//! Every number of a metrics.jsonl line becomes one scalar at the update's `global_step`,
//! under a fixed tag: its key (`policy_loss`, `approx_kl`), or for a nested one the key path
//! joined by `/` (`objectives/mer`, `w/0/1` for W's row 0, column 1). Strings and `null` are
//! skipped. docs/TRAINING.md lists the keys.
//!
//! The file format is TensorFlow's: a sequence of TFRecords (`u64` length, masked CRC-32C of
//! the length, the bytes, masked CRC-32C of the bytes; little-endian) whose bytes are `Event`
//! protobufs; the first event carries `file_version = "brain.Event:2"`. The messages are the
//! few fields of `event.proto` and `summary.proto` a scalar needs, encoded with prost (field
//! numbers as in TensorFlow's files). `scripts/tensorboard_check.py` reads the files back with
//! the `tensorboard` package and compares every scalar with metrics.jsonl.

use std::io::Write;
use std::path::{Path, PathBuf};

use prost::Message;

#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    /// One of `event.proto`'s `what`: the version string of the first event.
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    /// The other `what` used here: the scalars of one step.
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

const CRC32C: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI);

/// TFRecord's masked CRC-32C.
fn masked_crc(bytes: &[u8]) -> u32 {
    let c = CRC32C.checksum(bytes);
    (c.rotate_right(15)).wrapping_add(0xa282_ead8)
}

/// One TFRecord around `data`.
fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc(data).to_le_bytes());
    out
}

/// The scalars of one metrics line, `(tag, value)`.
pub fn scalars(line: &serde_json::Value) -> Vec<(String, f64)> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
        let join = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}/{k}") };
        match v {
            serde_json::Value::Number(n) => {
                if let Some(x) = n.as_f64() {
                    out.push((prefix.to_string(), x));
                }
            }
            serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| walk(&join(k), x, out)),
            serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| walk(&join(&i.to_string()), x, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", line, &mut out);
    out
}

/// An event file being written: one per process (a resumed run starts another; TensorBoard
/// reads every file of the folder).
pub struct EventWriter {
    file: std::fs::File,
    path: PathBuf,
}

impl EventWriter {
    /// Creates `dir/events.out.tfevents.SECONDS.HOST.PID.mow` with its version event.
    pub fn create(dir: &Path) -> std::io::Result<EventWriter> {
        std::fs::create_dir_all(dir)?;
        let now = now_s();
        let name =
            format!("events.out.tfevents.{}.{}.{}.mow", now as u64, crate::run::sweep::hostname(), std::process::id());
        let path = dir.join(name);
        let file = std::fs::OpenOptions::new().create_new(true).write(true).open(&path)?;
        let mut w = EventWriter { file, path };
        let first = Event { wall_time: now, step: 0, file_version: Some("brain.Event:2".into()), summary: None };
        w.write(&first)?;
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, e: &Event) -> std::io::Result<()> {
        self.file.write_all(&record(&e.encode_to_vec()))?;
        self.file.flush()
    }

    /// Every scalar of `line` (a metrics.jsonl object) at its `global_step`, with `wall_time`
    /// in seconds since the epoch.
    pub fn add_line(&mut self, line: &serde_json::Value, wall_time: f64) -> std::io::Result<()> {
        let step = line["global_step"].as_i64().unwrap_or(0);
        let value =
            scalars(line).into_iter().map(|(tag, x)| SummaryValue { tag, simple_value: Some(x as f32) }).collect();
        self.write(&Event { wall_time, step, file_version: None, summary: Some(Summary { value }) })
    }
}

/// Seconds since the epoch, now.
pub fn now_s() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// `tensorboard --run RUN --out DIR`: one event file of every line of RUN/metrics.jsonl (a torn
/// last line is skipped). Returns the file and the number of updates written.
pub fn convert(run: &Path, out: &Path) -> Result<(PathBuf, usize), String> {
    let path = run.join(crate::run::METRICS);
    let text = crate::text::read_text(&path, crate::text::MAX_STATE_BYTES)
        .map_err(|e| format!("{}: {e}; is this a run folder written by `mow-train train`?", path.display()))?;
    let mut w = EventWriter::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut n = 0;
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<serde_json::Value>(l) {
            Ok(v) => {
                let t = v["elapsed_s"].as_f64().unwrap_or(0.0);
                w.add_line(&v, t).map_err(|e| format!("{}: {e}", w.path().display()))?;
                n += 1;
            }
            Err(_) if i + 1 == lines.len() => break,
            Err(e) => return Err(format!("{} line {}: not a metrics line ({e})", path.display(), i + 1)),
        }
    }
    Ok((w.path().to_path_buf(), n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CRC-32C's check value and TFRecord's masking, from their definitions (RFC 3720's
    /// CRC-32C of "123456789" is 0xE3069283; TensorFlow's `masked_crc32c` rotates right 15
    /// and adds 0xa282ead8).
    #[test]
    fn the_record_framing_is_tensorflow_s() {
        assert_eq!(CRC32C.checksum(b"123456789"), 0xE306_9283);
        assert_eq!(masked_crc(b"123456789"), 0xE306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8));
        let r = record(b"abc");
        assert_eq!(r.len(), 8 + 4 + 3 + 4);
        assert_eq!(u64::from_le_bytes(r[..8].try_into().unwrap()), 3);
        assert_eq!(&r[12..15], b"abc");
    }

    #[test]
    fn every_number_of_a_line_gets_a_fixed_tag() {
        let line = serde_json::json!({"update": 3, "global_step": 12288, "objectives": {"mer": 1.5, "mel": null},
                                      "w": [[0.9, 0.1], [0.2, 0.8]], "algo": "ppo-mw"});
        let got = scalars(&line);
        let mut tags: Vec<&str> = got.iter().map(|(t, _)| t.as_str()).collect();
        tags.sort();
        assert_eq!(tags, ["global_step", "objectives/mer", "update", "w/0/0", "w/0/1", "w/1/0", "w/1/1"]);
        assert_eq!(got.iter().find(|(t, _)| t == "w/0/1").map(|(_, x)| *x), Some(0.1));
    }
}
