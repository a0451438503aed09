//! Objects of a known size that an inspector carries or finds at the site,
//! offered as the reference line's length so that it need not be looked up
//! and typed: each with its size and where that size is fixed.

/// An object whose length the reference line may span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceObject {
    /// Stable key, kept in the page's `<select>`.
    pub key: &'static str,
    /// What the user picks.
    pub label: &'static str,
    /// The length, mm, as the standard writes it (the text the length field gets).
    pub mm_text: &'static str,
    /// The standard that fixes it.
    pub source: &'static str,
}

/// The presets: ID-1 cards (bank, ID and driving-licence cards) are
/// 85.60 × 53.98 mm by ISO/IEC 7810; A4 paper is 297 × 210 mm by ISO 216.
pub const REFERENCE_OBJECTS: &[ReferenceObject] = &[
    ReferenceObject { key: "card-long", label: "Bank card, long side", mm_text: "85.60", source: "ISO/IEC 7810 ID-1" },
    ReferenceObject {
        key: "card-short",
        label: "Bank card, short side",
        mm_text: "53.98",
        source: "ISO/IEC 7810 ID-1",
    },
    ReferenceObject { key: "a4-long", label: "A4 sheet, long side", mm_text: "297", source: "ISO 216" },
    ReferenceObject { key: "a4-short", label: "A4 sheet, short side", mm_text: "210", source: "ISO 216" },
];

/// The preset with this key.
pub fn reference_object(key: &str) -> Option<&'static ReferenceObject> {
    REFERENCE_OBJECTS.iter().find(|o| o.key == key)
}

/// The preset whose length `typed` is (as the length field parses it), so
/// that a reloaded inspection shows the object it was measured against; a
/// length typed by hand that happens to equal one reads as that object too.
pub fn reference_object_of(typed: &str) -> Option<&'static ReferenceObject> {
    let mm = parse_mm(typed)?;
    REFERENCE_OBJECTS.iter().find(|o| parse_mm(o.mm_text) == Some(mm))
}

/// A typed length in mm: a decimal point or comma, positive and finite.
pub fn parse_mm(text: &str) -> Option<f64> {
    let mm = text.trim().replace(',', ".").parse::<f64>().ok()?;
    (mm.is_finite() && mm > 0.0).then_some(mm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_are_the_standard_sizes() {
        let mm = |key| parse_mm(reference_object(key).unwrap().mm_text).unwrap();
        assert_eq!((mm("card-long"), mm("card-short")), (85.6, 53.98));
        assert_eq!((mm("a4-long"), mm("a4-short")), (297.0, 210.0));
        assert!(reference_object("ruler").is_none());
        let keys: std::collections::BTreeSet<_> = REFERENCE_OBJECTS.iter().map(|o| o.key).collect();
        assert_eq!(keys.len(), REFERENCE_OBJECTS.len(), "keys are unique");
    }

    #[test]
    fn a_typed_length_finds_its_object() {
        assert_eq!(reference_object_of("85,6").map(|o| o.key), Some("card-long"));
        assert_eq!(reference_object_of(" 297 ").map(|o| o.key), Some("a4-long"));
        assert_eq!(reference_object_of("100"), None);
        assert_eq!(reference_object_of("zero"), None);
    }

    #[test]
    fn lengths_parse_with_either_decimal_mark() {
        assert_eq!(parse_mm("12,5"), Some(12.5));
        assert_eq!(parse_mm("0"), None);
        assert_eq!(parse_mm("-3"), None);
        assert_eq!(parse_mm("inf"), None);
    }
}
