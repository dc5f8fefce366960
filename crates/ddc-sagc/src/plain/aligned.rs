//! [`Aligned`]: a growable buffer of plain numbers that starts on a 64-byte cache line.
//!
//! The inference kernels read 16-feature rows (64 bytes in f32) and kernel rows of 8 or 16
//! values. In a `Vec<f32>` of a few hundred KiB (an allocation the system allocator serves from
//! its own mapping, 16 bytes past a page boundary) every such row straddles two cache lines, and
//! every other 32-byte load of an f32 kernel is split across lines. A buffer of whole cache
//! lines keeps each row in one line.

use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};

use super::simd::Bf16;

/// A value any bit pattern of which is valid and that a cache line holds a whole number of
/// (f32, u16, [`Bf16`]).
///
/// # Safety
/// Implementors must be plain data: `Copy`, no padding, every bit pattern a valid value, size a
/// divisor of 64 and alignment at most 64.
pub(crate) unsafe trait Plain: Copy + Default {}
// SAFETY: f32 and u16 are plain data of 4 and 2 bytes; `Bf16` is a `repr(transparent)` u16.
unsafe impl Plain for f32 {}
// SAFETY: as above.
unsafe impl Plain for u16 {}
// SAFETY: as above.
unsafe impl Plain for Bf16 {}
// SAFETY: as above (`Bf16Pair` is a `repr(transparent)` u16).
#[cfg(target_arch = "x86_64")]
unsafe impl Plain for super::avx2::Bf16Pair {}

/// One cache line.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([u8; 64]);

const ZERO_LINE: Line = Line([0; 64]);

/// `len` values of `T` at the start of a run of cache lines (the bytes past `len` are zero).
#[derive(Clone)]
pub(crate) struct Aligned<T: Plain> {
    lines: Vec<Line>,
    len: usize,
    _values: PhantomData<T>,
}

impl<T: Plain> Aligned<T> {
    const PER_LINE: usize = 64 / std::mem::size_of::<T>();

    /// `len` copies of `value`.
    pub(crate) fn filled(len: usize, value: T) -> Self {
        let mut a = Self {
            lines: Vec::new(),
            len: 0,
            _values: PhantomData,
        };
        a.resize(len, value);
        a
    }

    /// The values of `v`.
    pub(crate) fn from_slice(v: &[T]) -> Self {
        let mut a = Self::filled(v.len(), T::default());
        a.copy_from_slice(v);
        a
    }

    /// Grows or shrinks to `len` values; new ones are `value`.
    pub(crate) fn resize(&mut self, len: usize, value: T) {
        let old = self.len;
        self.lines.resize(len.div_ceil(Self::PER_LINE), ZERO_LINE);
        self.len = len;
        if len > old {
            self[old..].fill(value);
        }
    }
}

impl<T: Plain> Default for Aligned<T> {
    /// No values.
    fn default() -> Self {
        Self::filled(0, T::default())
    }
}

impl<T: Plain> Deref for Aligned<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        // SAFETY: `lines` holds ≥ len · size_of::<T>() initialised bytes (`resize`), aligned to
        // 64 ≥ align_of::<T>(); every bit pattern is a valid `T` (`Plain`).
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr() as *const T, self.len) }
    }
}

impl<T: Plain> DerefMut for Aligned<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `deref`, borrowed mutably through `&mut self`.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr() as *mut T, self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_buffers_start_on_a_cache_line_and_keep_their_values() {
        let mut a = Aligned::from_slice(&[1.0f32, 2.0, 3.0]);
        assert_eq!(a.as_ptr() as usize % 64, 0);
        assert_eq!(&a[..], &[1.0, 2.0, 3.0]);
        a.resize(40, 7.0);
        assert_eq!(a.as_ptr() as usize % 64, 0);
        assert_eq!(a.len(), 40);
        assert_eq!((a[2], a[3], a[39]), (3.0, 7.0, 7.0));
        a.resize(2, 0.0);
        assert_eq!(&a[..], &[1.0, 2.0]);
        a.resize(4, 5.0);
        assert_eq!(
            &a[..],
            &[1.0, 2.0, 5.0, 5.0],
            "values past a shrink are refilled"
        );
        let b = Aligned::filled(33, 9u16);
        assert_eq!((b.len(), b[32], b.as_ptr() as usize % 64), (33, 9, 0));
        assert!(Aligned::<f32>::filled(0, 0.0).is_empty());
    }
}
