//! Bounds-checked little-endian access to a binary file held in memory.
//!
//! Every array a header describes goes through [`Bin::array`], which checks
//! `offset + count * stride <= file length` in 64-bit arithmetic before the
//! caller allocates anything.

use std::path::Path;

use crate::{ErrorKind, IoError, Location};

/// A binary file and its name, for error messages.
pub(crate) struct Bin<'a> {
    pub path: &'a Path,
    pub data: &'a [u8],
}

impl<'a> Bin<'a> {
    pub fn new(path: &'a Path, data: &'a [u8]) -> Self {
        Self { path, data }
    }

    pub fn len(&self) -> u64 {
        self.data.len() as u64
    }

    pub fn err(&self, offset: u64, kind: ErrorKind) -> IoError {
        IoError::new(self.path, Location::Byte(offset), kind)
    }

    /// Requires `needed` bytes from `offset`, naming `what` when they are missing.
    pub fn need(&self, offset: u64, needed: u64, what: &'static str) -> Result<&'a [u8], IoError> {
        let available = self.len().saturating_sub(offset);
        if needed > available {
            return Err(self.err(
                offset,
                ErrorKind::Truncated {
                    what,
                    needed,
                    available,
                },
            ));
        }
        // Both fit in the file, so they fit in usize.
        Ok(&self.data[offset as usize..(offset + needed) as usize])
    }

    pub fn u32_at(&self, offset: u64, what: &'static str) -> Result<u32, IoError> {
        let b = self.need(offset, 4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub fn f32_at(&self, offset: u64, what: &'static str) -> Result<f32, IoError> {
        self.u32_at(offset, what).map(f32::from_bits)
    }

    /// The bytes of an array of `count` elements of `stride` bytes at
    /// `offset`, or [`ErrorKind::PastEnd`] if the header's numbers do not fit
    /// in the file (also when the product overflows).
    pub fn array(
        &self,
        what: &'static str,
        offset: u64,
        count: u64,
        stride: u64,
    ) -> Result<&'a [u8], IoError> {
        let past_end = || {
            self.err(
                offset,
                ErrorKind::PastEnd {
                    what,
                    count,
                    stride,
                    offset,
                    file_len: self.len(),
                },
            )
        };
        let bytes = count.checked_mul(stride).ok_or_else(past_end)?;
        let end = offset.checked_add(bytes).ok_or_else(past_end)?;
        if end > self.len() {
            return Err(past_end());
        }
        Ok(&self.data[offset as usize..end as usize])
    }
}

/// Little-endian f32 values of a byte slice whose length is a multiple of 4.
pub(crate) fn f32s(bytes: &[u8]) -> impl ExactSizeIterator<Item = f32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}
