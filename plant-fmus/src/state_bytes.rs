//! Little-endian `f64` records for the FMU crates' `save_state` / `load_state`: a writer that
//! appends, and a reader that checks the length before anything is used.

/// Appends `values` to `out`, 8 bytes each, little-endian.
pub fn put(out: &mut Vec<u8>, values: &[f64]) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Reads exactly `N` finite `f64`s from `bytes`, or says why not (`what` names the record).
pub fn take<const N: usize>(what: &str, bytes: &[u8]) -> Result<[f64; N], String> {
    if bytes.len() != 8 * N {
        return Err(format!("{what}: expected {} bytes, got {}", 8 * N, bytes.len()));
    }
    let values: [f64; N] =
        core::array::from_fn(|i| f64::from_le_bytes(bytes[8 * i..8 * i + 8].try_into().expect("8 bytes")));
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(format!("{what}: value {i} is not finite")),
        None => Ok(values),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let mut out = Vec::new();
        put(&mut out, &[1.5, -2.0, 3.25]);
        assert_eq!(take::<3>("x", &out), Ok([1.5, -2.0, 3.25]));
        assert!(take::<2>("x", &out).unwrap_err().contains("expected 16 bytes, got 24"));
        let mut bad = Vec::new();
        put(&mut bad, &[1.0, f64::NAN]);
        assert!(take::<2>("x", &bad).unwrap_err().contains("value 1 is not finite"));
    }
}
