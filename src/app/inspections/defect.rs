//! What a drawn shape is on the structure: its defect type, the
//! inspector's name for it and a note. Kept beside the shape in the
//! inspection (see [`super::record`]) and shown in the results table and
//! its exports. Plain Rust, on every target.

use serde::{Deserialize, Serialize};

/// The defects an inspector of concrete and masonry structures records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DefectKind {
    Crack,
    Spall,
    Delamination,
    Efflorescence,
    CorrosionStain,
    ExposedRebar,
    Other,
}

impl DefectKind {
    pub const ALL: [DefectKind; 7] = [
        DefectKind::Crack,
        DefectKind::Spall,
        DefectKind::Delamination,
        DefectKind::Efflorescence,
        DefectKind::CorrosionStain,
        DefectKind::ExposedRebar,
        DefectKind::Other,
    ];

    /// The key in the JSON, the CSV and the page's `<select>`.
    pub fn key(self) -> &'static str {
        match self {
            DefectKind::Crack => "crack",
            DefectKind::Spall => "spall",
            DefectKind::Delamination => "delamination",
            DefectKind::Efflorescence => "efflorescence",
            DefectKind::CorrosionStain => "corrosion_stain",
            DefectKind::ExposedRebar => "exposed_rebar",
            DefectKind::Other => "other",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            DefectKind::Crack => "Crack",
            DefectKind::Spall => "Spall",
            DefectKind::Delamination => "Delamination",
            DefectKind::Efflorescence => "Efflorescence",
            DefectKind::CorrosionStain => "Corrosion stain",
            DefectKind::ExposedRebar => "Exposed rebar",
            DefectKind::Other => "Other",
        }
    }

    pub fn from_key(key: &str) -> Option<DefectKind> {
        DefectKind::ALL.into_iter().find(|k| k.key() == key)
    }
}

/// The longest name and note kept, in characters: a name labels a shape in
/// a table, a note is a few sentences; a paste of a whole document is cut.
pub const MAX_NAME_CHARS: usize = 80;
pub const MAX_NOTE_CHARS: usize = 2000;

/// One shape's description; all of it optional.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Defect {
    #[serde(default)]
    pub kind: Option<DefectKind>,
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub note: String,
}

/// A change to one field of a shape's description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DefectEdit {
    Kind(Option<DefectKind>),
    Name(String),
    Note(String),
}

impl DefectEdit {
    /// Whether `self` changes the same field as `other`: typing in one field
    /// is one undo step, not one a character.
    pub fn same_field(&self, other: &DefectEdit) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(other)
    }
}

impl Defect {
    /// `edit` applied, the texts cut to their longest.
    pub fn apply(&mut self, edit: DefectEdit) {
        match edit {
            DefectEdit::Kind(kind) => self.kind = kind,
            DefectEdit::Name(name) => self.name = name.chars().take(MAX_NAME_CHARS).collect(),
            DefectEdit::Note(note) => self.note = note.chars().take(MAX_NOTE_CHARS).collect(),
        }
    }

    /// The type's key, or "" when none is set.
    pub fn kind_key(&self) -> &'static str {
        self.kind.map_or("", DefectKind::key)
    }

    /// `defects` made to describe `shapes` shapes: records written before
    /// shapes had descriptions have none, and a damaged record is not
    /// trusted to have one per shape.
    pub fn one_per_shape(mut defects: Vec<Defect>, shapes: usize) -> Vec<Defect> {
        defects.resize(shapes, Defect::default());
        defects
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_read_back_from_their_keys_and_json() {
        for kind in DefectKind::ALL {
            assert_eq!(DefectKind::from_key(kind.key()), Some(kind));
            assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{}\"", kind.key()));
        }
        assert_eq!(DefectKind::from_key(""), None);
        assert_eq!(DefectKind::from_key("Crack"), None);
    }

    #[test]
    fn edits_change_one_field_and_cut_long_texts() {
        let mut d = Defect::default();
        d.apply(DefectEdit::Kind(Some(DefectKind::Spall)));
        d.apply(DefectEdit::Name("S1".into()));
        d.apply(DefectEdit::Note("é".repeat(MAX_NOTE_CHARS + 10)));
        assert_eq!((d.kind, d.name.as_str(), d.note.chars().count()), (Some(DefectKind::Spall), "S1", MAX_NOTE_CHARS));
        assert_eq!(d.kind_key(), "spall");
        d.apply(DefectEdit::Kind(None));
        assert_eq!(d.kind_key(), "");
        assert!(DefectEdit::Note("a".into()).same_field(&DefectEdit::Note("b".into())));
        assert!(!DefectEdit::Note("a".into()).same_field(&DefectEdit::Name("a".into())));
    }

    #[test]
    fn records_without_descriptions_get_empty_ones() {
        let old: Defect = serde_json::from_str("{}").unwrap();
        assert_eq!(old, Defect::default());
        let one = Defect { name: "C1".into(), ..Defect::default() };
        assert_eq!(
            Defect::one_per_shape(vec![one.clone()], 3),
            vec![one.clone(), Defect::default(), Defect::default()]
        );
        assert_eq!(Defect::one_per_shape(vec![one.clone(), one.clone()], 1), vec![one]);
    }
}
