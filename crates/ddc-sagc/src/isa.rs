//! The one instruction-set dispatch of the crate: the training kernels ([`crate::kernel`]) and
//! the inference kernels ([`crate::plain`]) are compiled for several instruction sets and pick
//! one through an [`Isa`] value.
//!
//! An [`Isa`] exists only for a level this CPU (and, for AMX, this OS) runs: it is made by
//! detection ([`Isa::detect`], [`Isa::new`], [`Isa::available`]), never from a bare level, so
//! holding one is what makes calling the kernels compiled for it sound. Tests force a lower
//! level by passing another value of [`Isa::available`] to the functions that take one.

use std::fmt;
use std::sync::OnceLock;

/// An instruction-set level the kernels are compiled for, lowest first (serialised in lower
/// case: `portable`, `avx2`, `avx512`, `amx`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum IsaLevel {
    /// The baseline target: the portable loops, vectorised by the compiler for it.
    Portable,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512 F, VL and BW (with AVX2 and FMA).
    Avx512,
    /// AVX-512 and the AMX bf16 tiles, with the tile state granted by the OS.
    Amx,
}

impl IsaLevel {
    /// Every level, lowest first.
    pub const ALL: [IsaLevel; 4] = [
        IsaLevel::Portable,
        IsaLevel::Avx2,
        IsaLevel::Avx512,
        IsaLevel::Amx,
    ];

    /// `"portable"`, `"avx2"`, `"avx512"` or `"avx512+amx"`.
    pub fn name(self) -> &'static str {
        match self {
            IsaLevel::Portable => "portable",
            IsaLevel::Avx2 => "avx2",
            IsaLevel::Avx512 => "avx512",
            IsaLevel::Amx => "avx512+amx",
        }
    }

    /// The level named `name` ([`Self::name`], or `amx` for [`IsaLevel::Amx`]).
    pub fn from_name(name: &str) -> Option<IsaLevel> {
        IsaLevel::ALL
            .into_iter()
            .find(|l| l.name() == name || (name == "amx" && *l == IsaLevel::Amx))
    }
}

impl fmt::Display for IsaLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An instruction-set level this machine runs (see the module docs): the token the kernels take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Isa(IsaLevel);

impl Isa {
    /// The portable loops, which run everywhere.
    pub fn portable() -> Isa {
        Isa(IsaLevel::Portable)
    }

    /// The best vector level of this CPU (portable, AVX2 or AVX-512), detected once. AMX tiles
    /// are not included: they need a grant of tile state from the OS, which is requested only
    /// when asked for with [`Isa::new`]`(IsaLevel::Amx)` (as a [`crate::Precision::Bf16Amx`]
    /// network does).
    pub fn detect() -> Isa {
        static BEST: OnceLock<IsaLevel> = OnceLock::new();
        Isa(*BEST.get_or_init(detect_vector))
    }

    /// `level` where this machine runs it.
    pub fn new(level: IsaLevel) -> Option<Isa> {
        let ok = match level {
            IsaLevel::Amx => amx_available(),
            _ => level <= Isa::detect().0,
        };
        ok.then_some(Isa(level))
    }

    /// Every level this machine runs, lowest first (asks the OS for the AMX tile state).
    pub fn available() -> Vec<Isa> {
        IsaLevel::ALL.into_iter().filter_map(Isa::new).collect()
    }

    /// The level.
    pub fn level(self) -> IsaLevel {
        self.0
    }

    /// The level's name ([`IsaLevel::name`]).
    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// This level or `cap`, whichever is lower (always runs: lower levels are subsets).
    pub fn at_most(self, cap: IsaLevel) -> Isa {
        Isa(self.0.min(cap))
    }

    /// Whether this value permits the kernels compiled for `level`.
    pub(crate) fn has(self, level: IsaLevel) -> bool {
        self.0 >= level
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(target_arch = "x86_64")]
fn avx512_detected() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
}

fn detect_vector() -> IsaLevel {
    #[cfg(target_arch = "x86_64")]
    {
        if avx512_detected() {
            return IsaLevel::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return IsaLevel::Avx2;
        }
    }
    IsaLevel::Portable
}

/// Whether this CPU and OS run AMX bf16 tiles next to AVX-512 (checked once; asks Linux for the
/// tile state).
fn amx_available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            // CPUID leaf 7: EDX bit 22 is AMX-BF16, bit 24 AMX-TILE.
            let leaf = std::arch::x86_64::__cpuid_count(7, 0);
            let (bf16, tile) = ((leaf.edx >> 22) & 1 == 1, (leaf.edx >> 24) & 1 == 1);
            avx512_detected() && bf16 && tile && request_tile_state()
        }
        #[cfg(not(target_arch = "x86_64"))]
        false
    })
}

/// Linux hands out the 8 KiB tile register state only on request (arch_prctl
/// ARCH_REQ_XCOMP_PERM for XFEATURE_XTILEDATA), once per process.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn request_tile_state() -> bool {
    const SYS_ARCH_PRCTL: isize = 158;
    const ARCH_REQ_XCOMP_PERM: usize = 0x1023;
    const XFEATURE_XTILEDATA: usize = 18;
    let ret: isize;
    // SAFETY: a plain system call with integer arguments; it only changes which xsave features
    // this process may use, and touches no memory of ours. rcx and r11 are clobbered by
    // `syscall` and declared so.
    unsafe {
        std::arch::asm!(
            "syscall",
            inlateout("rax") SYS_ARCH_PRCTL => ret,
            in("rdi") ARCH_REQ_XCOMP_PERM,
            in("rsi") XFEATURE_XTILEDATA,
            lateout("rcx") _,
            lateout("r11") _,
            options(nostack)
        );
    }
    ret == 0
}

#[cfg(all(target_arch = "x86_64", not(target_os = "linux")))]
fn request_tile_state() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn available_levels_start_portable_and_include_the_detected_one() {
        let all = Isa::available();
        assert_eq!(all.first().map(|i| i.level()), Some(IsaLevel::Portable));
        assert!(
            all.contains(&Isa::detect()),
            "{all:?} lacks {}",
            Isa::detect()
        );
        assert!(
            all.windows(2).all(|w| w[0] < w[1]),
            "not ascending: {all:?}"
        );
        for level in IsaLevel::ALL {
            let state = match Isa::new(level) {
                Some(_) => "available",
                None => "absent (CPU lacks it)",
            };
            eprintln!("isa {level}: {state}");
        }
        let best = Isa::detect();
        assert_eq!(best.at_most(IsaLevel::Portable), Isa::portable());
        assert_eq!(best.at_most(IsaLevel::Amx), best);
    }
}
