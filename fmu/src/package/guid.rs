//! FMU GUIDs: a SHA-256 of the model description itself, so the GUID changes exactly when the
//! interface does. The binary computes the same value from the same table at `fmi2Instantiate`
//! and compares it with the importer's, so an XML and a binary from different builds never pair.

use sha2::{Digest, Sha256};

use super::description;
use ipm::models::ModelKind;
use ipm::unit::UnitKind;

/// What stands in the `guid` attribute while the description is hashed.
pub const GUID_PLACEHOLDER: &str = "{00000000-0000-0000-0000-000000000000}";

/// Formats the first 16 bytes of a digest as a braced RFC 9562 UUID of version 8 (custom).
fn uuid_text(digest: &[u8]) -> String {
    let mut b = [0u8; 16];
    b.copy_from_slice(&digest[..16]);
    b[6] = (b[6] & 0x0f) | 0x80; // version 8
    b[8] = (b[8] & 0x3f) | 0x80; // RFC variant
    let hex: String = b.iter().map(|byte| format!("{byte:02x}")).collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// The GUID of a unit's FMU: a UUID made from the SHA-256 of its modelDescription.xml rendered
/// with [`GUID_PLACEHOLDER`] in place of the GUID.
pub fn guid(kind: impl Into<UnitKind>) -> String {
    let text = description::render(kind.into(), GUID_PLACEHOLDER);
    uuid_text(&Sha256::digest(text.as_bytes()))
}

/// The unit whose GUID is exactly `text`, if any (what `fmi2Instantiate` dispatches on).
pub fn unit_for_guid(text: &str) -> Option<UnitKind> {
    // Cheap shape check first, so junk never costs seven renders.
    if text.len() != GUID_PLACEHOLDER.len() || !text.starts_with('{') {
        return None;
    }
    UnitKind::ALL.into_iter().find(|k| guid(*k) == text)
}

/// The balance model whose GUID is exactly `text`, if any.
pub fn model_for_guid(text: &str) -> Option<ModelKind> {
    match unit_for_guid(text)? {
        UnitKind::Model(k) => Some(k),
        UnitKind::WalkingEngine => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guids_are_distinct_uuid_shaped_and_stable() {
        let all: Vec<String> = UnitKind::ALL.iter().map(|k| guid(*k)).collect();
        for (i, g) in all.iter().enumerate() {
            assert_eq!(g.len(), GUID_PLACEHOLDER.len());
            assert_eq!(&g[15..16], "8", "{g}");
            assert_eq!(*g, guid(UnitKind::ALL[i]));
            assert_eq!(unit_for_guid(g), Some(UnitKind::ALL[i]));
            for other in &all[i + 1..] {
                assert_ne!(g, other);
            }
        }
        assert_eq!(model_for_guid(&guid(UnitKind::WalkingEngine)), None);
        assert_eq!(model_for_guid(GUID_PLACEHOLDER), None);
        assert_eq!(model_for_guid(""), None);
    }
}
