//! TensorBoard event files, written while a run trains so that `tensorboard --logdir DIR` shows it
//! live: the scalars the original code logged (`charts/episodic_length`, `losses/value_loss`, …).
//!
//! The format is TFRecord framing over `Event` protocol buffers, written by hand (a dependency on
//! a protobuf and a TensorBoard crate for five fields would be larger than this file):
//! each record is `u64 length (LE)`, `u32 masked CRC-32C of the length`, the bytes, `u32 masked
//! CRC-32C of the bytes`; an `Event` is `wall_time` (field 1, double), `step` (2, int64) and either
//! `file_version` (3, string, first record) or `summary` (5) holding `value` (1) = `tag` (1,
//! string), `simple_value` (2, float). Checked by tests/python/read_tensorboard.py with the
//! `tensorboard` package's own reader.

use std::io::Write;
use std::path::{Path, PathBuf};

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), bitwise: event files are small.
pub fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0x82F6_3B78 & mask);
        }
    }
    !crc
}

/// TFRecord's masked CRC.
fn masked(crc: u32) -> u32 {
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn bytes_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    varint(out, (field << 3) | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// One `Event` message.
fn event(wall_time: f64, step: i64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut e = Vec::new();
    varint(&mut e, (1 << 3) | 1);
    e.extend_from_slice(&wall_time.to_le_bytes());
    varint(&mut e, 2 << 3);
    varint(&mut e, step as u64);
    body(&mut e);
    e
}

/// Appends scalars to one event file.
pub struct EventWriter {
    file: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl EventWriter {
    /// A new event file in `dir` (created if missing), named as TensorBoard expects.
    pub fn create(dir: &Path) -> std::io::Result<EventWriter> {
        std::fs::create_dir_all(dir)?;
        let now = crate::fsutil::now_unix();
        let path = dir.join(format!(
            "events.out.tfevents.{}.mwm-pipe.{}",
            now as u64,
            std::process::id()
        ));
        let mut w = EventWriter {
            file: std::io::BufWriter::new(std::fs::File::create(&path)?),
            path,
        };
        let first = event(now, 0, |e| bytes_field(e, 3, b"brain.Event:2"));
        w.record(&first)?;
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn record(&mut self, data: &[u8]) -> std::io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        self.file.write_all(&len)?;
        self.file.write_all(&masked(crc32c(&len)).to_le_bytes())?;
        self.file.write_all(data)?;
        self.file.write_all(&masked(crc32c(data)).to_le_bytes())
    }

    /// One scalar at `step`.
    pub fn scalar(&mut self, tag: &str, step: u64, value: f64) -> std::io::Result<()> {
        let e = event(crate::fsutil::now_unix(), step as i64, |e| {
            let mut v = Vec::new();
            bytes_field(&mut v, 1, tag.as_bytes());
            varint(&mut v, (2 << 3) | 5);
            v.extend_from_slice(&(value as f32).to_le_bytes());
            let mut summary = Vec::new();
            bytes_field(&mut summary, 1, &v);
            bytes_field(e, 5, &summary);
        });
        self.record(&e)
    }

    /// Makes what was written visible to a reader (TensorBoard polls the file).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_has_its_check_value() {
        // The CRC catalogue's check value for CRC-32C over "123456789".
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn records_frame_their_length_and_bytes_with_masked_crcs() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path()).unwrap();
        w.scalar("charts/episodic_length", 1600, 202.0).unwrap();
        w.flush().unwrap();
        let b = std::fs::read(w.path()).unwrap();
        let mut at = 0;
        let mut records = 0;
        while at < b.len() {
            let len = u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
            let crc_len = u32::from_le_bytes(b[at + 8..at + 12].try_into().unwrap());
            assert_eq!(crc_len, masked(crc32c(&b[at..at + 8])));
            let data = &b[at + 12..at + 12 + len];
            let crc = u32::from_le_bytes(b[at + 12 + len..at + 16 + len].try_into().unwrap());
            assert_eq!(crc, masked(crc32c(data)));
            at += 16 + len;
            records += 1;
        }
        assert_eq!(records, 2);
        // The scalar's tag and value are in the second record.
        let tag = b"charts/episodic_length";
        assert!(b.windows(tag.len()).any(|x| x == tag));
        assert!(b.windows(4).any(|x| x == 202f32.to_le_bytes()));
    }
}
