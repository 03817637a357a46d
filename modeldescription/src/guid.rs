//! Content hashes: the GUID of a model description and the checksum of an FMU state.

/// FNV-1a, 64 bit: the checksum of serialized FMU states.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a, 128 bit: the hash behind the GUID.
pub fn fnv1a128(bytes: &[u8]) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    h
}

/// Formats 128 bits as `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
pub fn format_guid(h: u128) -> String {
    let x = format!("{h:032x}");
    format!("{{{}-{}-{}-{}-{}}}", &x[0..8], &x[8..12], &x[12..16], &x[16..20], &x[20..32])
}

/// The GUID of a model description rendered with an empty `guid` attribute.
pub fn guid_of(unsigned_xml: &str) -> String {
    format_guid(fnv1a128(unsigned_xml.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Published FNV test vectors (Fowler/Noll/Vo reference implementation).
    #[test]
    fn fnv_matches_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
        assert_eq!(fnv1a128(b""), 0x6c62272e07bb014262b821756295c58d);
        assert_eq!(fnv1a128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
    }

    #[test]
    fn guid_has_the_registry_format() {
        let g = format_guid(0x0123456789abcdef_fedcba9876543210);
        assert_eq!(g, "{01234567-89ab-cdef-fedc-ba9876543210}");
    }
}
