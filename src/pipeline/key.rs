//! Content keys: BLAKE3 over a canonical, length-prefixed encoding of the stage kind, its VERSION, the
//! fully resolved params (sorted) and the ids and keys of its inputs in order (ids too, because a
//! stage may record which instances it read). Same key ⇔ same computation.

use super::stage::Canonical;

fn field(h: &mut blake3::Hasher, bytes: &[u8]) {
    h.update(&(bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

/// The key of one instance (32 hex digits = 128 bits).
pub fn instance_key(
    kind: &str,
    version: u32,
    params: &Canonical,
    inputs: &[(&str, &str)],
) -> String {
    let mut h = blake3::Hasher::new();
    field(&mut h, b"mwm-pipe instance key v1");
    field(&mut h, kind.as_bytes());
    field(&mut h, &version.to_le_bytes());
    field(&mut h, &(params.len() as u64).to_le_bytes());
    for (k, v) in params {
        field(&mut h, k.as_bytes());
        // Compact JSON: deterministic (sorted maps, shortest round-trip floats).
        field(&mut h, v.to_string().as_bytes());
    }
    field(&mut h, &(inputs.len() as u64).to_le_bytes());
    for (id, k) in inputs {
        field(&mut h, id.as_bytes());
        field(&mut h, k.as_bytes());
    }
    h.finalize().to_hex()[..32].to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_ingredient_changes_the_key() {
        let p: Canonical = [("lr".to_string(), serde_json::json!(0.0007))]
            .into_iter()
            .collect();
        let i = [("fit[seed=0]", "abc")];
        let base = instance_key("fit", 1, &p, &i);
        assert_eq!(base, instance_key("fit", 1, &p.clone(), &i));
        assert_eq!(base.len(), 32);
        assert_ne!(base, instance_key("fit", 2, &p, &i));
        assert_ne!(base, instance_key("draw", 1, &p, &i));
        assert_ne!(base, instance_key("fit", 1, &p, &[("fit[seed=0]", "abd")]));
        assert_ne!(base, instance_key("fit", 1, &p, &[("fit[seed=1]", "abc")]));
        assert_ne!(base, instance_key("fit", 1, &p, &[]));
        let q: Canonical = [("lr".to_string(), serde_json::json!(0.0003))]
            .into_iter()
            .collect();
        assert_ne!(base, instance_key("fit", 1, &q, &i));
        // Length prefixes keep ("a", "bc") and ("ab", "c") apart.
        let a: Canonical = [("a".to_string(), serde_json::json!("bc"))]
            .into_iter()
            .collect();
        let b: Canonical = [("ab".to_string(), serde_json::json!("c"))]
            .into_iter()
            .collect();
        assert_ne!(instance_key("k", 1, &a, &[]), instance_key("k", 1, &b, &[]));
    }
}
