//! Fingerprints that decide whether stored work is still current: FNV-1a (64-bit) of a
//! canonical text, as 16 hex digits. Not cryptographic; stable across platforms and versions.

/// FNV-1a 64 of `bytes`, as 16 lower-case hex digits.
pub fn fnv64(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    format!("{h:016x}")
}

/// The fingerprint of a JSON value's compact text (`serde_json` keeps object keys in the order
/// they were inserted, so equal recipes built the same way give equal texts).
pub fn of_json(value: &serde_json::Value) -> String {
    fnv64(value.to_string().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values_and_sensitivity() {
        // FNV-1a test vectors.
        assert_eq!(fnv64(b""), "cbf29ce484222325");
        assert_eq!(fnv64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv64(b"foobar"), "85944171f73967e8");
        let a = of_json(&serde_json::json!({"spp": 16, "view": "x"}));
        let b = of_json(&serde_json::json!({"spp": 17, "view": "x"}));
        assert_ne!(a, b);
        assert_eq!(a, of_json(&serde_json::json!({"spp": 16, "view": "x"})));
    }
}
