//! A small, stable, dependency-free content hash (FNV-1a, 64 bit) used to tie an artifact to the
//! problem it was solved from. It identifies, it does not authenticate.

/// FNV-1a over `bytes`, rendered as `fnv1a64:<16 hex digits>`.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_vectors() {
        // Reference values of the FNV-1a 64-bit specification.
        assert_eq!(fnv1a64(b""), "fnv1a64:cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "fnv1a64:af63dc4c8601ec8c");
        assert_ne!(fnv1a64(b"ab"), fnv1a64(b"ba"));
    }
}
