//! Where an inspection was made: the structure, the element or location on
//! it, and, only if the inspector asked for it, where the device was. The
//! structure groups inspections in the list, so that a bridge's photos stay
//! together across visits. Plain Rust, on every target.

use super::record::Summary;
use crate::measure::format_sig;
use serde::{Deserialize, Serialize};

/// The longest structure and location texts kept, in characters.
pub const MAX_STRUCTURE_CHARS: usize = 120;
pub const MAX_LOCATION_CHARS: usize = 200;

/// The place of one inspection; every part optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// The structure, e.g. "Bridge A12 over the Rhône".
    #[serde(default)]
    pub structure: String,
    /// The element or location on it, e.g. "Pier 3, north face".
    #[serde(default)]
    pub location: String,
    /// The device's position when the inspector tapped "Add position".
    #[serde(default)]
    pub position: Option<Position>,
}

/// A position the browser gave (Geolocation API), as it gave it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// WGS 84 degrees.
    pub latitude: f64,
    pub longitude: f64,
    /// The radius of 95 % confidence the browser states, m.
    pub accuracy_m: f64,
    /// When it was taken, ms since 1970-01-01 UTC.
    pub at_ms: f64,
}

impl Position {
    /// Refuses what no device reports (a position off the globe, an
    /// accuracy that is negative or not a number).
    pub fn checked(latitude: f64, longitude: f64, accuracy_m: f64, at_ms: f64) -> Result<Position, String> {
        if !(-90.0..=90.0).contains(&latitude) || !(-180.0..=180.0).contains(&longitude) {
            return Err(format!("the position {latitude}, {longitude} is not on the globe"));
        }
        if !(accuracy_m.is_finite() && accuracy_m >= 0.0) {
            return Err(format!("the position's accuracy {accuracy_m} m is not a distance"));
        }
        Ok(Position { latitude, longitude, accuracy_m, at_ms })
    }

    /// "46.51910, 6.56680 ± 12 m": five decimals are a metre, finer than
    /// any phone's fix.
    pub fn describe(&self) -> String {
        format!("{:.5}, {:.5} ± {} m", self.latitude, self.longitude, format_sig(self.accuracy_m.max(1.0), 2))
    }
}

/// A change to one part of the site.
#[derive(Debug, Clone, PartialEq)]
pub enum SiteEdit {
    Structure(String),
    Location(String),
    Position(Option<Position>),
}

impl Site {
    pub fn apply(&mut self, edit: SiteEdit) {
        match edit {
            SiteEdit::Structure(s) => self.structure = s.chars().take(MAX_STRUCTURE_CHARS).collect(),
            SiteEdit::Location(s) => self.location = s.chars().take(MAX_LOCATION_CHARS).collect(),
            SiteEdit::Position(p) => self.position = p,
        }
    }

    /// "Bridge A12 · Pier 3, north face", or "" when neither is given.
    pub fn describe(&self) -> String {
        let parts = [self.structure.trim(), self.location.trim()];
        parts.into_iter().filter(|p| !p.is_empty()).collect::<Vec<_>>().join(" · ")
    }
}

/// The key two inspections share when they are of one structure: the name
/// as typed, less surrounding spaces and case, so that "Bridge A12" and
/// "bridge a12 " are the same structure.
pub fn structure_key(structure: &str) -> String {
    structure.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase()
}

/// One structure's inspections in the list.
#[derive(Debug, Clone, PartialEq)]
pub struct Group<'a> {
    /// The structure's name as the newest of them spells it; "" for those
    /// with none.
    pub structure: String,
    pub items: Vec<&'a Summary>,
}

/// The list grouped by structure: each group keeps the list's order (newest
/// first), groups come in the order of their newest inspection, and those
/// without a structure come last.
pub fn by_structure(items: &[Summary]) -> Vec<Group<'_>> {
    let mut groups: Vec<(String, Group)> = Vec::new();
    for item in items {
        let key = structure_key(&item.structure);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.items.push(item),
            None => groups.push((key, Group { structure: item.structure.trim().to_string(), items: vec![item] })),
        }
    }
    let (named, unnamed): (Vec<_>, Vec<_>) = groups.into_iter().partition(|(k, _)| !k.is_empty());
    named.into_iter().chain(unnamed).map(|(_, g)| g).collect()
}

/// The structures known on this device, each once, as the newest
/// inspection spells it: what the structure field offers.
pub fn known_structures(items: &[Summary]) -> Vec<String> {
    by_structure(items).into_iter().map(|g| g.structure).filter(|s| !s.is_empty()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(id: &str, structure: &str, created_ms: f64) -> Summary {
        Summary {
            id: id.into(),
            name: id.into(),
            structure: structure.into(),
            location: String::new(),
            created_ms,
            updated_ms: created_ms,
            roi_count: 0,
            scale: None,
        }
    }

    #[test]
    fn inspections_group_by_structure_in_the_order_of_their_newest_and_unnamed_last() {
        let items = [
            item("e", "", 5.0),
            item("d", "Bridge A12", 4.0),
            item("c", "Wall 3", 3.0),
            item("b", " bridge  a12", 2.0),
        ];
        let groups = by_structure(&items);
        let ids: Vec<Vec<&str>> = groups.iter().map(|g| g.items.iter().map(|i| i.id.as_str()).collect()).collect();
        assert_eq!(ids, [vec!["d", "b"], vec!["c"], vec!["e"]]);
        assert_eq!(groups[0].structure, "Bridge A12", "the newest spelling names the group");
        assert_eq!(groups[2].structure, "");
        assert_eq!(known_structures(&items), ["Bridge A12", "Wall 3"]);
    }

    #[test]
    fn long_texts_are_cut_at_a_character_not_a_byte() {
        let mut site = Site::default();
        site.apply(SiteEdit::Structure("é".repeat(MAX_STRUCTURE_CHARS + 5)));
        assert_eq!(site.structure.chars().count(), MAX_STRUCTURE_CHARS);
        site.apply(SiteEdit::Location("Pier 3".into()));
        assert_eq!(site.location, "Pier 3");
    }

    #[test]
    fn a_site_is_described_by_what_was_given() {
        let mut site = Site { structure: "Bridge A12".into(), location: String::new(), position: None };
        assert_eq!(site.describe(), "Bridge A12");
        site.location = "Pier 3, north face".into();
        assert_eq!(site.describe(), "Bridge A12 · Pier 3, north face");
        assert_eq!(Site::default().describe(), "");
    }

    #[test]
    fn positions_off_the_globe_or_without_a_distance_are_refused() {
        let p = Position::checked(46.5191, 6.5668, 12.4, 1.0).unwrap();
        assert_eq!(p.describe(), "46.51910, 6.56680 ± 12 m");
        assert!(Position::checked(91.0, 0.0, 5.0, 0.0).unwrap_err().contains("not on the globe"));
        assert!(Position::checked(0.0, 181.0, 5.0, 0.0).is_err());
        assert!(Position::checked(0.0, 0.0, f64::NAN, 0.0).unwrap_err().contains("accuracy"));
        assert!(Position::checked(0.0, 0.0, -1.0, 0.0).is_err());
    }

    #[test]
    fn a_record_without_a_site_reads_as_an_empty_one() {
        let site: Site = serde_json::from_str("{}").unwrap();
        assert_eq!(site, Site::default());
    }
}
