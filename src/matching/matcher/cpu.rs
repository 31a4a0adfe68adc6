//! CPU-feature tokens: a value of one of these types exists only where run-time detection found
//! its instruction sets on this CPU (their one field is private to this module, and `detect` is
//! the only constructor). A function that takes a token may therefore call code compiled for
//! those instruction sets; without one it cannot be reached, so no safe call can run an
//! instruction the CPU lacks.

/// AVX2 is available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Avx2 {
    _detected: (),
}

/// AVX-512 F is available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Avx512F {
    _detected: (),
}

/// AVX-512 F and BW are available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Avx512Bw {
    _detected: (),
}

/// AVX-512 F, BW and VNNI are available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Avx512Vnni {
    _detected: (),
}

/// Whether the CPU has every one of `features` (`is_x86_feature_detected!` names); `false` off
/// x86-64. `std` caches the detection, so this is a few loads.
macro_rules! has {
    ($($feature:tt),+) => {{
        #[cfg(target_arch = "x86_64")]
        let found = $(std::arch::is_x86_feature_detected!($feature))&&+;
        #[cfg(not(target_arch = "x86_64"))]
        let found = false;
        found
    }};
}

impl Avx2 {
    pub(crate) fn detect() -> Option<Avx2> {
        has!("avx2").then_some(Avx2 { _detected: () })
    }
}

impl Avx512F {
    pub(crate) fn detect() -> Option<Avx512F> {
        has!("avx512f").then_some(Avx512F { _detected: () })
    }
}

impl Avx512Bw {
    pub(crate) fn detect() -> Option<Avx512Bw> {
        has!("avx512f", "avx512bw").then_some(Avx512Bw { _detected: () })
    }
}

impl Avx512Vnni {
    pub(crate) fn detect() -> Option<Avx512Vnni> {
        has!("avx512f", "avx512bw", "avx512vnni").then_some(Avx512Vnni { _detected: () })
    }
}
