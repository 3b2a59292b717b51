//! A small binary codec for resumable state (training snapshots). Little-endian, length-prefixed,
//! closed by a BLAKE3 checksum so a truncated or foreign file is rejected rather than misread.

/// A snapshot that cannot be read back.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("snapshot unusable: {0}")]
pub struct SnapshotError(pub String);

/// Appends values to a buffer.
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    pub fn new(magic: &[u8; 8]) -> Self {
        Writer {
            buf: magic.to_vec(),
        }
    }

    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn bytes(&mut self, v: &[u8]) {
        self.u64(v.len() as u64);
        self.buf.extend_from_slice(v);
    }

    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.buf.extend_from_slice(&x.to_bits().to_le_bytes());
        }
    }

    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }

    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.u32(*x);
        }
    }

    pub fn u64s(&mut self, v: &[u64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.u64(*x);
        }
    }

    /// The encoded bytes with their checksum appended.
    pub fn finish(mut self) -> Vec<u8> {
        let sum = blake3::hash(&self.buf);
        self.buf.extend_from_slice(sum.as_bytes());
        self.buf
    }
}

/// Reads values back in the order they were written.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// Checks magic and checksum.
    pub fn new(data: &'a [u8], magic: &[u8; 8]) -> Result<Self, SnapshotError> {
        if data.len() < 8 + 32 || &data[..8] != magic {
            return Err(SnapshotError("not a snapshot of this kind".into()));
        }
        let (body, sum) = data.split_at(data.len() - 32);
        if blake3::hash(body).as_bytes() != sum {
            return Err(SnapshotError(
                "checksum mismatch (truncated or damaged)".into(),
            ));
        }
        Ok(Reader { buf: body, at: 8 })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SnapshotError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or_else(|| SnapshotError("ends early".into()))?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }

    pub fn u32(&mut self) -> Result<u32, SnapshotError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub fn u64(&mut self) -> Result<u64, SnapshotError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    pub fn f64(&mut self) -> Result<f64, SnapshotError> {
        Ok(f64::from_bits(self.u64()?))
    }

    pub fn bool(&mut self) -> Result<bool, SnapshotError> {
        Ok(self.take(1)?[0] != 0)
    }

    fn len(&mut self) -> Result<usize, SnapshotError> {
        let n = self.u64()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.buf.len())
            .ok_or_else(|| SnapshotError("implausible length".into()))
    }

    pub fn bytes(&mut self) -> Result<Vec<u8>, SnapshotError> {
        let n = self.len()?;
        Ok(self.take(n)?.to_vec())
    }

    pub fn f32s(&mut self) -> Result<Vec<f32>, SnapshotError> {
        let n = self.len()?;
        let b = self.take(
            n.checked_mul(4)
                .ok_or_else(|| SnapshotError("implausible length".into()))?,
        )?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_bits(u32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect())
    }

    pub fn f64s(&mut self) -> Result<Vec<f64>, SnapshotError> {
        let n = self.len()?;
        (0..n).map(|_| self.f64()).collect()
    }

    pub fn u32s(&mut self) -> Result<Vec<u32>, SnapshotError> {
        let n = self.len()?;
        (0..n).map(|_| self.u32()).collect()
    }

    pub fn u64s(&mut self) -> Result<Vec<u64>, SnapshotError> {
        let n = self.len()?;
        (0..n).map(|_| self.u64()).collect()
    }

    /// Copies exactly `into.len()` values (a fixed-size buffer).
    pub fn f32s_into(&mut self, into: &mut [f32]) -> Result<(), SnapshotError> {
        fill(self.f32s()?, into)
    }

    pub fn f64s_into(&mut self, into: &mut [f64]) -> Result<(), SnapshotError> {
        fill(self.f64s()?, into)
    }
}

fn fill<T: Copy>(v: Vec<T>, into: &mut [T]) -> Result<(), SnapshotError> {
    if v.len() != into.len() {
        return Err(SnapshotError(format!(
            "expected {} values, found {}",
            into.len(),
            v.len()
        )));
    }
    into.copy_from_slice(&v);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_damage_detection() {
        let mut w = Writer::new(b"TESTSNAP");
        w.u64(7);
        w.f32s(&[1.5, f32::NAN]);
        w.f64s(&[0.1]);
        w.bool(true);
        w.bytes(b"abc");
        let data = w.finish();
        let mut r = Reader::new(&data, b"TESTSNAP").unwrap();
        assert_eq!(r.u64().unwrap(), 7);
        let f = r.f32s().unwrap();
        assert!(f[0] == 1.5 && f[1].is_nan());
        assert_eq!(r.f64s().unwrap(), vec![0.1]);
        assert!(r.bool().unwrap());
        assert_eq!(r.bytes().unwrap(), b"abc");
        assert!(r.u64().is_err());
        assert!(Reader::new(&data[..data.len() - 1], b"TESTSNAP").is_err());
        assert!(Reader::new(&data, b"OTHERSNP").is_err());
    }
}
