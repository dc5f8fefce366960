//! The instruction-set dispatch of the convolution kernels: portable loops, or AVX2 + FMA.
//!
//! An [`Isa`] exists only for a level this CPU runs: it is made by detection ([`Isa::detect`],
//! [`Isa::new`], [`Isa::available`]), never from a bare level, so holding one is what makes
//! calling the kernels compiled for it sound. Tests run every available level against the
//! naive references.

use std::fmt;
use std::sync::OnceLock;

/// An instruction-set level the kernels are compiled for, lowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum IsaLevel {
    /// The baseline target: the portable loops, vectorised by the compiler for it.
    Portable,
    /// AVX2 and FMA (runtime-detected).
    Avx2,
}

impl IsaLevel {
    /// Every level, lowest first.
    pub const ALL: [IsaLevel; 2] = [IsaLevel::Portable, IsaLevel::Avx2];

    /// `"portable"` or `"avx2"`.
    pub fn name(self) -> &'static str {
        match self {
            IsaLevel::Portable => "portable",
            IsaLevel::Avx2 => "avx2",
        }
    }
}

impl fmt::Display for IsaLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An instruction-set level this machine runs (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Isa(IsaLevel);

impl Isa {
    /// The portable loops, which run everywhere.
    pub fn portable() -> Isa {
        Isa(IsaLevel::Portable)
    }

    /// The best level of this CPU, detected once.
    pub fn detect() -> Isa {
        static BEST: OnceLock<IsaLevel> = OnceLock::new();
        Isa(*BEST.get_or_init(detect_best))
    }

    /// `level` where this machine runs it.
    pub fn new(level: IsaLevel) -> Option<Isa> {
        (level <= Isa::detect().0).then_some(Isa(level))
    }

    /// Every level this machine runs, lowest first.
    pub fn available() -> Vec<Isa> {
        IsaLevel::ALL.into_iter().filter_map(Isa::new).collect()
    }

    /// The level.
    pub fn level(self) -> IsaLevel {
        self.0
    }

    /// The level's name.
    pub fn name(self) -> &'static str {
        self.0.name()
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

fn detect_best() -> IsaLevel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return IsaLevel::Avx2;
        }
    }
    IsaLevel::Portable
}
