//! Little-endian plain CDR (OMG XCDR1), as ROS 2 writes it: a 4-byte
//! encapsulation header (`00 01 00 00`), then every primitive aligned to
//! its own size counted from the end of that header; a string is a `u32`
//! length that counts its closing NUL, the bytes, then the NUL; a sequence
//! is a `u32` count, then its elements.

/// The encapsulation header of little-endian plain CDR.
pub(crate) const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why bytes are not the message expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("CDR: {0}")]
pub struct CdrError(pub(crate) String);

/// Writes CDR into a buffer that starts with the encapsulation header.
pub(crate) struct Writer(pub(crate) Vec<u8>);

impl Writer {
    pub(crate) fn new() -> Writer {
        Writer(CDR_LE.to_vec())
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    pub(crate) fn bool(&mut self, v: bool) {
        self.0.push(u8::from(v));
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn i32(&mut self, v: i32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f32(&mut self, v: f32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// A sequence's count. ROS counts fit in 32 bits; a longer one is
    /// cut to what fits rather than written wrong.
    pub(crate) fn count(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    pub(crate) fn string(&mut self, s: &str) {
        // A string longer than 4 GiB cannot be written; none here is.
        let s = &s.as_bytes()[..s.len().min(u32::MAX as usize - 1)];
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s);
        self.0.push(0);
    }
    pub(crate) fn header(&mut self, stamp: (i32, u32), frame_id: &str) {
        self.i32(stamp.0);
        self.u32(stamp.1);
        self.string(frame_id);
    }
}

/// Reads CDR, strictly.
pub(crate) struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(b: &'a [u8]) -> Result<Reader<'a>, CdrError> {
        match b.get(..4) {
            Some(h) if h == CDR_LE => Ok(Reader { b, at: 4 }),
            Some(h) => Err(CdrError(format!(
                "encapsulation {h:02x?}, expected little-endian CDR 00 01 00 00"
            ))),
            None => Err(CdrError(format!("{} bytes, too short", b.len()))),
        }
    }
    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        while !(self.at - 4).is_multiple_of(align) {
            self.at += 1;
        }
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(CdrError(format!(
                "ends at byte {}, needs {} more at {}",
                self.b.len(),
                n,
                self.at
            )));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    pub(crate) fn u32(&mut self) -> Result<u32, CdrError> {
        let s = self.take(4, 4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    pub(crate) fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(self.u32()? as i32)
    }
    pub(crate) fn f64(&mut self) -> Result<f64, CdrError> {
        let s = self.take(8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(f64::from_le_bytes(a))
    }
    pub(crate) fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut a = [0.0; N];
        for v in &mut a {
            *v = self.f64()?;
        }
        Ok(a)
    }
    pub(crate) fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()? as usize;
        if n == 0 {
            return Err(CdrError("string of length 0 (no NUL)".into()));
        }
        let s = self.take(n, 1)?;
        match s.split_last() {
            Some((0, text)) => {
                String::from_utf8(text.to_vec()).map_err(|_| CdrError("string is not UTF-8".into()))
            }
            _ => Err(CdrError("string without its closing NUL".into())),
        }
    }
    pub(crate) fn end(&self) -> Result<(), CdrError> {
        if self.at == self.b.len() {
            Ok(())
        } else {
            Err(CdrError(format!(
                "{} bytes left over",
                self.b.len() - self.at
            )))
        }
    }
}
