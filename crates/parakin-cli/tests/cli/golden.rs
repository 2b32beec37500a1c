//! Golden files: fingerprints of an output's bytes.

/// FNV-1a, 64 bits: a fingerprint of a file's bytes.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}
