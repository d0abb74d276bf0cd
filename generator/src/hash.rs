//! A small, stable, dependency-free content hash (FNV-1a, 64 bit), used to tie an artifact to
//! the problem it was solved from (`problem_hash`) and to its own content (`content_hash`, see
//! [`crate::artifact::ContentHash`]). It identifies, it does not authenticate: it catches an
//! edited or damaged file, not a forger who recomputes it.

/// FNV-1a 64 as a streaming hasher: feed it with [`Fnv1a64::update`] or as an
/// [`std::io::Write`] (so a serializer can write into it without building the bytes).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a64 {
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// The hash so far, rendered as `fnv1a64:<16 hex digits>`.
    pub fn finish(&self) -> String {
        format!("fnv1a64:{:016x}", self.0)
    }
}

impl std::io::Write for Fnv1a64 {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.update(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// FNV-1a over `bytes`, rendered as `fnv1a64:<16 hex digits>`.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h = Fnv1a64::default();
    h.update(bytes);
    h.finish()
}

/// The hash an artifact's `problem_hash` must equal: FNV-1a 64 over the canonical JSON of the
/// problem spec ([`canonical_json`]). The one definition: `synth` writes it, every load and
/// `verify` check it, and the simulator's cache is keyed by it.
pub fn problem_hash(spec: &serde_json::Value) -> String {
    fnv1a64(canonical_json(spec).as_bytes())
}

/// Compact JSON with object keys sorted (byte order) at every level, numbers as serde_json
/// writes them: one text per value, whatever order its maps were built or read in.
pub fn canonical_json(value: &serde_json::Value) -> String {
    fn write(v: &serde_json::Value, out: &mut String) {
        match v {
            serde_json::Value::Object(map) => {
                let mut keys: Vec<&String> = map.keys().collect();
                keys.sort();
                out.push('{');
                for (i, k) in keys.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&serde_json::Value::String((*k).clone()).to_string());
                    out.push(':');
                    write(&map[*k], out);
                }
                out.push('}');
            }
            serde_json::Value::Array(items) => {
                out.push('[');
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    write(item, out);
                }
                out.push(']');
            }
            scalar => out.push_str(&scalar.to_string()),
        }
    }
    let mut out = String::new();
    write(value, &mut out);
    out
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

    #[test]
    fn streaming_equals_one_shot() {
        let mut h = Fnv1a64::default();
        h.update(b"fo");
        std::io::Write::write_all(&mut h, b"obar").unwrap();
        assert_eq!(h.finish(), fnv1a64(b"foobar"));
    }

    #[test]
    fn the_problem_hash_ignores_key_order() {
        let a: serde_json::Value =
            serde_json::from_str(r#"{"b":1,"a":{"d":[1.5],"c":2}}"#).unwrap();
        let b: serde_json::Value =
            serde_json::from_str(r#"{"a":{"c":2,"d":[1.5]},"b":1}"#).unwrap();
        assert_eq!(canonical_json(&a), r#"{"a":{"c":2,"d":[1.5]},"b":1}"#);
        assert_eq!(problem_hash(&a), problem_hash(&b));
    }
}
