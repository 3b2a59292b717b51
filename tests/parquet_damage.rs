//! Damaged Parquet files (issue 21): a copy of a fixture with one byte altered at each of many
//! offsets is read back. Every read returns the original table or an error naming the file, never
//! a panic; and in a file whose pages carry CRC-32 checksums, a byte of page data that differs is
//! always an error, never silently different numbers.

use mwm_pipe::table::Table;
use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(rel)
}

/// How the reads of one fixture's damaged copies ended.
#[derive(Debug, Default)]
struct Tally {
    reads: usize,
    /// The table read back equal to the undamaged one (a flip in a byte nothing reads).
    same: usize,
    /// An error naming the file.
    errors: usize,
    /// Of the errors, those that were a decoder panic caught and turned into an error.
    caught_panics: usize,
    /// Offsets whose read gave a table that differs from the original without an error.
    different: Vec<usize>,
    /// Offsets whose read panicked through `Table::read_parquet`.
    escaped_panics: Vec<usize>,
}

/// Reads a copy of `original` with `damage` applied at each offset.
fn tally(original: &Path, offsets: &[usize], damage: impl Fn(&mut [u8], usize)) -> Tally {
    let bytes = std::fs::read(original).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.parquet");
    // Read from the same path as the damaged copies: a table without a recorded name is named by
    // its path.
    std::fs::write(&path, &bytes).unwrap();
    let reference = Table::read_parquet(&path).unwrap();
    let name = path.display().to_string();
    let mut t = Tally::default();
    for &off in offsets {
        let mut b = bytes.clone();
        damage(&mut b, off);
        std::fs::write(&path, &b).unwrap();
        t.reads += 1;
        match std::panic::catch_unwind(|| Table::read_parquet(&path)) {
            Err(_) => t.escaped_panics.push(off),
            Ok(Ok(table)) if table == reference => t.same += 1,
            Ok(Ok(_)) => t.different.push(off),
            Ok(Err(e)) => {
                let e = e.to_string();
                assert!(
                    e.contains(&name),
                    "offset {off}: the error names the file: {e}"
                );
                t.errors += 1;
                if e.contains("decoder failed on damaged data") {
                    t.caught_panics += 1;
                }
            }
        }
    }
    t
}

/// Flips bit `off % 8` of byte `off`: every bit position is exercised across offsets.
fn flip(b: &mut [u8], off: usize) {
    b[off] ^= 1 << (off % 8);
}

/// A Thrift compact-protocol reader just capable enough to measure a page header: the header's
/// length in bytes, its `compressed_page_size` (field 3) and whether it has a `crc` (field 4).
struct Compact<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Compact<'_> {
    fn byte(&mut self) -> u8 {
        self.pos += 1;
        self.b[self.pos - 1]
    }

    fn varint(&mut self) -> u64 {
        let (mut v, mut shift) = (0u64, 0);
        loop {
            let b = self.byte();
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return v;
            }
            shift += 7;
        }
    }

    fn zigzag(&mut self) -> i64 {
        let v = self.varint();
        (v >> 1) as i64 ^ -((v & 1) as i64)
    }

    fn skip(&mut self, ty: u8) {
        match ty {
            1 | 2 => {}
            3 => self.pos += 1,
            4..=6 => {
                self.varint();
            }
            7 => self.pos += 8,
            8 => {
                let n = self.varint() as usize;
                self.pos += n;
            }
            9 | 10 => {
                let h = self.byte();
                let n = match h >> 4 {
                    15 => self.varint() as usize,
                    n => n as usize,
                };
                for _ in 0..n {
                    self.skip(h & 0x0f);
                }
            }
            11 => {
                let n = self.varint() as usize;
                if n > 0 {
                    let kv = self.byte();
                    for _ in 0..n {
                        self.skip(kv >> 4);
                        self.skip(kv & 0x0f);
                    }
                }
            }
            12 => {
                self.fields(|_, _, _| false);
            }
            other => panic!("thrift type {other} at {}", self.pos),
        }
    }

    /// Reads a struct's fields; `take(id, type, self)` reads a field itself or returns false to
    /// have it skipped.
    fn fields(&mut self, mut take: impl FnMut(i16, u8, &mut Self) -> bool) {
        let mut id = 0i16;
        loop {
            let h = self.byte();
            if h == 0 {
                return;
            }
            id = match h >> 4 {
                0 => self.zigzag() as i16,
                delta => id + i16::from(delta),
            };
            if !take(id, h & 0x0f, self) {
                self.skip(h & 0x0f);
            }
        }
    }
}

/// The byte ranges that page CRCs cover: the data after each page header that has a `crc`. Each
/// column chunk's pages follow one another from its first page, a header then
/// `compressed_page_size` bytes.
fn crc_covered(path: &Path) -> Vec<std::ops::Range<usize>> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let bytes = std::fs::read(path).unwrap();
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut out = Vec::new();
    for rg in reader.metadata().row_groups() {
        for col in rg.columns() {
            let (start, len) = col.byte_range();
            let (mut pos, end) = (start as usize, (start + len) as usize);
            while pos < end {
                let mut r = Compact { b: &bytes, pos };
                let (mut size, mut crc) = (0usize, false);
                r.fields(|id, _, r| match id {
                    3 => {
                        size = r.zigzag() as usize;
                        true
                    }
                    4 => {
                        crc = true;
                        r.zigzag();
                        true
                    }
                    _ => false,
                });
                if crc {
                    out.push(r.pos..r.pos + size);
                }
                pos = r.pos + size;
            }
        }
    }
    out
}

#[test]
fn no_damaged_byte_makes_a_read_panic() {
    for rel in [
        "labels-small/episodes.parquet",
        "representation/expected.parquet",
        "parquet-crc/episodes.parquet",
    ] {
        let path = fixture(rel);
        let len = std::fs::metadata(&path).unwrap().len() as usize;
        // Every offset of the small file, every 5th of the others (each read decodes 5,128 rows).
        let step = if len < 10_000 { 1 } else { 5 };
        let offsets: Vec<usize> = (0..len).step_by(step).collect();
        let flips = tally(&path, &offsets, flip);
        let inverted = tally(&path, &offsets, |b, off| b[off] = !b[off]);
        for (what, t) in [
            ("one bit flipped", &flips),
            ("one byte inverted", &inverted),
        ] {
            println!(
                "{rel}, {what}: {} reads: {} original, {} errors ({} of them caught decoder panics), {} different, {} panics",
                t.reads,
                t.same,
                t.errors,
                t.caught_panics,
                t.different.len(),
                t.escaped_panics.len()
            );
        }
        let covered = crc_covered(&path);
        let in_pages = |off: &usize| covered.iter().any(|r| r.contains(off));
        let covered_bytes: usize = covered.iter().map(|r| r.len()).sum();
        println!(
            "{rel}: {} pages with a CRC, {covered_bytes} of {len} bytes covered",
            covered.len()
        );
        if rel.starts_with("parquet-crc/") {
            assert!(
                covered_bytes > len / 2,
                "{rel}: the fixture's pages carry CRCs ({covered_bytes} of {len} bytes covered)"
            );
        }
        for t in [&flips, &inverted] {
            let silent: Vec<&usize> = t.different.iter().filter(|o| in_pages(o)).collect();
            assert!(
                silent.is_empty(),
                "{rel}: damage inside CRC-covered page data read back as different numbers at {silent:?}"
            );
            assert!(
                t.escaped_panics.is_empty(),
                "{rel}: reads panicked at offsets {:?}",
                t.escaped_panics
            );
            assert_eq!(t.same + t.errors + t.different.len(), t.reads);
        }
    }
}
