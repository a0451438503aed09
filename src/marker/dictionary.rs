//! The bit tables of OpenCV's predefined ArUco and AprilTag dictionaries, and
//! matching of observed marker bits against them.
//!
//! # Bits
//! A marker of size `n` has `n × n` inner cells (its black border excluded).
//! Their bits are held in the low `n²` bits of a `u64`, read row-major from the
//! top-left cell, which is the most significant of the `n²` bits; a 1 is a white
//! cell. A dictionary's codes are in the marker's canonical orientation
//! (rotation 0), as `cv2.aruco.generateImageMarker` draws it.
//!
//! # Source
//! The tables in `dictionaries/` were extracted from OpenCV 5.1.0's
//! `cv2.aruco.getPredefinedDictionary` by `scripts/gen_dictionaries.py`, which
//! also draws the PNG fixtures that the tests below compare against. Every
//! OpenCV name is available ([`Dictionary::names`]), each with OpenCV's marker
//! count and `maxCorrectionBits`.
//!
//! # Shared tables and the names a detector reports
//! OpenCV's `_50`, `_100` and `_250` dictionaries are the first 50, 100 and 250
//! codes of the `_1000` one of the same size, so searching `5X5_1000` also finds
//! every `5X5_50` marker, under its same id, and a detector reports the name of
//! the dictionary it searched (`5X5_1000`), not the smaller one the marker may
//! have been printed from. Search the smaller dictionary to have its name
//! reported and fewer false matches.
//!
//! Distinct tables of one marker size are not disjoint either: of the 1024
//! `ARUCO_ORIGINAL` codes, 3 lie within 1 bit and 36 within 2 bits of some
//! `5X5_1000` code (whose `max_correction_bits` is 2), and 3 `APRILTAG_36h11`
//! codes lie within 4 bits of a `6X6_1000` code (its correction allows 4). When
//! several dictionaries of one size are searched, take the match with the lowest
//! distance ([`identify_best`]): a clean read of a marker is at distance 0 in its
//! own dictionary.
//!
//! `ARUCO_ORIGINAL` is the loosest table: 10 of its codes are 1 bit from another
//! code (in some rotation) and 129 more are 2 bits away, although OpenCV
//! corrects 1 bit in it. A read one bit off such a code can match the wrong id;
//! in the other tables OpenCV's `max_correction_bits` is below half the least
//! distance between codes, so a correction never reaches a second code.
//!
//! One code is symmetric under rotation: `ARUCO_ORIGINAL` id 1023 looks the same
//! turned by 180°, so its reported rotation (and corner order) is ambiguous;
//! [`Dictionary::identify`] gives the lower rotation.

use std::sync::OnceLock;

/// The table files, by the name `index.txt` gives them.
const TABLE_FILES: &[(&str, &str)] = &[
    ("ARUCO_ORIGINAL.txt", include_str!("dictionaries/ARUCO_ORIGINAL.txt")),
    ("4X4_1000.txt", include_str!("dictionaries/4X4_1000.txt")),
    ("5X5_1000.txt", include_str!("dictionaries/5X5_1000.txt")),
    ("6X6_1000.txt", include_str!("dictionaries/6X6_1000.txt")),
    ("7X7_1000.txt", include_str!("dictionaries/7X7_1000.txt")),
    ("APRILTAG_16h5.txt", include_str!("dictionaries/APRILTAG_16h5.txt")),
    ("APRILTAG_25h9.txt", include_str!("dictionaries/APRILTAG_25h9.txt")),
    ("APRILTAG_36h10.txt", include_str!("dictionaries/APRILTAG_36h10.txt")),
    ("APRILTAG_36h11.txt", include_str!("dictionaries/APRILTAG_36h11.txt")),
    ("ARUCO_MIP_36h12.txt", include_str!("dictionaries/ARUCO_MIP_36h12.txt")),
];

const INDEX: &str = include_str!("dictionaries/index.txt");

/// The default search set of [`Dictionary::common`].
const COMMON: &[&str] = &["ARUCO_ORIGINAL", "4X4_1000", "5X5_1000", "6X6_1000", "7X7_1000", "APRILTAG_36h11"];

/// One table file, parsed: its codes and their rotations.
struct Table {
    file: &'static str,
    marker_size: usize,
    codes: Vec<u64>,
    /// `rotations[4 * id + k]` is `codes[id]` turned `k` times by 90° clockwise.
    rotations: Vec<u64>,
}

/// A predefined dictionary: a prefix of one of the bit tables.
pub struct Dictionary {
    /// OpenCV's name without the `DICT_` prefix, e.g. `5X5_100`, `APRILTAG_36h11`.
    pub name: &'static str,
    /// Cells per side of the marker's inner bit grid (border excluded).
    pub marker_size: usize,
    /// OpenCV's `maxCorrectionBits`: the most bits [`Dictionary::identify`] corrects.
    pub max_correction_bits: u32,
    table: &'static Table,
    count: usize,
}

impl std::fmt::Debug for Dictionary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dictionary")
            .field("name", &self.name)
            .field("marker_size", &self.marker_size)
            .field("max_correction_bits", &self.max_correction_bits)
            .field("len", &self.count)
            .field("table", &self.table.file)
            .finish()
    }
}

/// The result of matching observed bits against a dictionary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Match {
    /// The marker id.
    pub id: u32,
    /// The observed bits equal the code turned `rotation` times by 90° clockwise
    /// (as seen in the image, x right and y down): `bits ==
    /// rotate_bits^rotation(code(id))`, up to `distance` flipped bits. So if the
    /// bits were read with the candidate's corner `i` (of four, clockwise from
    /// the one read as top-left) as the top-left, the marker's canonical corner
    /// `j` (0 = top-left, then clockwise) is the candidate's corner
    /// `(j + rotation) % 4`.
    pub rotation: u8,
    /// Hamming distance between the observed bits and the rotated code.
    pub distance: u32,
}

fn mask(n: usize) -> u64 {
    let len = n * n;
    if len >= 64 { u64::MAX } else { (1u64 << len) - 1 }
}

/// Turns an `n × n` bit grid (layout as in the module docs) by 90° clockwise:
/// the bottom-left cell becomes the top-left one. Bits above the low `n²` are
/// ignored.
pub fn rotate_bits(bits: u64, n: usize) -> u64 {
    assert!(n * n <= 64, "marker size {n} does not fit in 64 bits");
    let top = n * n - 1;
    let mut out = 0u64;
    for r in 0..n {
        for c in 0..n {
            // new[r][c] = old[n - 1 - c][r]
            let src = (n - 1 - c) * n + r;
            let bit = (bits >> (top - src)) & 1;
            out |= bit << (top - (r * n + c));
        }
    }
    out
}

fn parse_table(file: &'static str, text: &'static str, marker_size: usize) -> Table {
    let codes: Vec<u64> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| u64::from_str_radix(l, 16).unwrap_or_else(|_| panic!("bad code {l:?} in dictionary table {file}")))
        .collect();
    let m = mask(marker_size);
    let mut rotations = Vec::with_capacity(codes.len() * 4);
    for &code in &codes {
        assert!(code & !m == 0, "code {code:x} in {file} is wider than {marker_size}x{marker_size}");
        let mut r = code;
        for _ in 0..4 {
            rotations.push(r);
            r = rotate_bits(r, marker_size);
        }
    }
    Table { file, marker_size, codes, rotations }
}

struct Registry {
    dictionaries: Vec<Dictionary>,
}

fn registry() -> &'static Registry {
    static TABLES: OnceLock<Vec<Table>> = OnceLock::new();
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(|| {
        let rows: Vec<(&'static str, &'static str, usize, usize, u32)> = INDEX
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(|l| {
                let f: Vec<&'static str> = l.split_whitespace().collect();
                assert!(f.len() == 5, "bad dictionary index line {l:?}");
                let num = |s: &str| s.parse::<usize>().unwrap_or_else(|_| panic!("bad number in {l:?}"));
                (f[0], f[1], num(f[2]), num(f[3]), num(f[4]) as u32)
            })
            .collect();
        let tables: &'static Vec<Table> = TABLES.get_or_init(|| {
            TABLE_FILES
                .iter()
                .map(|&(file, text)| {
                    let size = rows
                        .iter()
                        .find(|r| r.1 == file)
                        .unwrap_or_else(|| panic!("table {file} is in no index line"))
                        .3;
                    parse_table(file, text, size)
                })
                .collect()
        });
        let dictionaries = rows
            .iter()
            .map(|&(name, file, count, marker_size, max_correction_bits)| {
                let table = tables
                    .iter()
                    .find(|t| t.file == file)
                    .unwrap_or_else(|| panic!("dictionary {name}: no table file {file}"));
                assert_eq!(table.marker_size, marker_size, "dictionary {name}: marker size");
                assert!(count <= table.codes.len(), "dictionary {name}: {count} ids, table has fewer");
                Dictionary { name, marker_size, max_correction_bits, table, count }
            })
            .collect();
        Registry { dictionaries }
    })
}

fn normalise(name: &str) -> String {
    let upper = name.trim().to_ascii_uppercase();
    upper.strip_prefix("DICT_").map(str::to_owned).unwrap_or(upper)
}

impl Dictionary {
    /// The dictionary of that OpenCV name, with or without `DICT_`, in any case:
    /// `5X5_100`, `DICT_5X5_100`, `dict_apriltag_36h11`.
    pub fn by_name(name: &str) -> Option<&'static Dictionary> {
        let wanted = normalise(name);
        Self::all().iter().find(|d| d.name.eq_ignore_ascii_case(&wanted))
    }

    /// Every predefined dictionary, in OpenCV's order by size then count,
    /// followed by `ARUCO_ORIGINAL` and the AprilTag families.
    pub fn all() -> &'static [Dictionary] {
        &registry().dictionaries
    }

    /// The names of [`Dictionary::all`].
    pub fn names() -> Vec<&'static str> {
        Self::all().iter().map(|d| d.name).collect()
    }

    /// The default search set: `ARUCO_ORIGINAL`, `4X4_1000`, `5X5_1000`,
    /// `6X6_1000`, `7X7_1000` and `APRILTAG_36h11`. Every smaller ArUco
    /// dictionary is a prefix of one of these, so its markers are found, but
    /// reported under the larger name (see the module docs); the 5×5 and 6×6
    /// entries overlap each other at low distances, so pick the closest match.
    pub fn common() -> Vec<&'static Dictionary> {
        COMMON.iter().map(|n| Self::by_name(n).expect("common dictionary missing from the index")).collect()
    }

    /// Number of markers (ids `0..len`).
    pub fn len(&self) -> usize {
        self.count
    }

    /// Always false: every predefined dictionary has markers.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The bits of marker `id` in its canonical orientation. Panics if `id >= len`.
    pub fn code(&self, id: u32) -> u64 {
        let id = id as usize;
        assert!(id < self.count, "id {id} out of range for {} ({} ids)", self.name, self.count);
        self.table.codes[id]
    }

    /// The `n × n` cells of marker `id`, row-major from the top-left, true = white.
    pub fn cells(&self, id: u32) -> Vec<bool> {
        let code = self.code(id);
        let len = self.marker_size * self.marker_size;
        (0..len).map(|i| (code >> (len - 1 - i)) & 1 == 1).collect()
    }

    /// Packs `n × n` cells (row-major, true = white) into bits as [`Dictionary::code`] holds them.
    pub fn pack_cells(cells: &[bool]) -> u64 {
        assert!(cells.len() <= 64, "{} cells do not fit in 64 bits", cells.len());
        cells.iter().fold(0u64, |acc, &white| (acc << 1) | white as u64)
    }

    /// The closest code to the observed bits over all ids and the four
    /// rotations, whatever its distance. Ties go to the lower id, then the lower
    /// rotation. Bits above the low `n²` are ignored.
    pub fn nearest(&self, bits: u64) -> Match {
        let bits = bits & mask(self.marker_size);
        let rotations = &self.table.rotations[..4 * self.count];
        let mut best_index = 0usize;
        let mut best_distance = u32::MAX;
        for (i, &code) in rotations.iter().enumerate() {
            let d = (code ^ bits).count_ones();
            if d < best_distance {
                best_distance = d;
                best_index = i;
                if d == 0 {
                    break;
                }
            }
        }
        Match { id: (best_index / 4) as u32, rotation: (best_index % 4) as u8, distance: best_distance }
    }

    /// The marker whose code, in one of its four rotations, is within
    /// [`Dictionary::max_correction_bits`] of the observed bits (`n × n`,
    /// row-major, true = white, as in the module docs); the closest if several.
    /// See [`Match::rotation`] for the rotation's meaning.
    pub fn identify(&self, bits: u64) -> Option<Match> {
        self.identify_within(bits, self.max_correction_bits)
    }

    /// The chance, at most, that a grid of random cells reads as one of the
    /// codes (in any rotation) within `max_distance` bits: `4 × len ×
    /// Σ_{d ≤ max_distance} C(n², d) / 2^(n²)`, capped at 1. Texture that
    /// happens to form a dark square reads as such a grid; for an exact read
    /// (`max_distance` 0) of `4X4_1000` the chance is 6 %, for the 5×5 to 7×7
    /// tables below 0.02 % (unit test below).
    pub fn chance_of_random_match(&self, max_distance: u32) -> f64 {
        let cells = (self.marker_size * self.marker_size) as u64;
        let within: f64 = (0..=u64::from(max_distance)).map(|k| binomial(cells, k)).sum();
        (4.0 * self.count as f64 * within / 2f64.powi(cells as i32)).min(1.0)
    }

    /// As [`Dictionary::identify`], with a caller's limit on corrected bits
    /// (OpenCV's detector, for one, allows `errorCorrectionRate ×
    /// maxCorrectionBits`, 0.6 × by default).
    pub fn identify_within(&self, bits: u64, max_distance: u32) -> Option<Match> {
        let m = self.nearest(bits);
        (m.distance <= max_distance).then_some(m)
    }
}

/// C(n, k), as a float (the counts overflow no f64 here).
fn binomial(n: u64, k: u64) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The best match of `bits` (an `n × n` grid) among those `dictionaries` whose
/// marker size is `n`, each within its own `max_correction_bits`: the lowest
/// distance wins, ties going to the dictionary listed first.
pub fn identify_best<'a>(
    dictionaries: &[&'a Dictionary],
    marker_size: usize,
    bits: u64,
) -> Option<(&'a Dictionary, Match)> {
    let mut best: Option<(&'a Dictionary, Match)> = None;
    for &d in dictionaries.iter().filter(|d| d.marker_size == marker_size) {
        if let Some(m) = d.identify(bits)
            && best.is_none_or(|(_, b)| m.distance < b.distance)
        {
            best = Some((d, m));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (SplitMix64) for the random-bits tests.
    struct SplitMix(u64);
    impl SplitMix {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
    }

    /// One dictionary per table, the one holding the whole table.
    fn full_tables() -> Vec<&'static Dictionary> {
        let mut out: Vec<&'static Dictionary> = Vec::new();
        for d in Dictionary::all() {
            if d.len() == d.table.codes.len() && !out.iter().any(|o| std::ptr::eq(o.table, d.table)) {
                out.push(d);
            }
        }
        out
    }

    #[test]
    fn index_matches_opencv_counts_and_sizes() {
        let expect: &[(&str, usize, usize, u32)] = &[
            ("4X4_50", 50, 4, 1),
            ("4X4_1000", 1000, 4, 0),
            ("5X5_100", 100, 5, 3),
            ("5X5_1000", 1000, 5, 2),
            ("6X6_250", 250, 6, 5),
            ("7X7_1000", 1000, 7, 6),
            ("ARUCO_ORIGINAL", 1024, 5, 1),
            ("APRILTAG_16h5", 30, 4, 2),
            ("APRILTAG_25h9", 35, 5, 4),
            ("APRILTAG_36h10", 2320, 6, 4),
            ("APRILTAG_36h11", 587, 6, 5),
            ("ARUCO_MIP_36h12", 250, 6, 5),
        ];
        for &(name, len, n, corr) in expect {
            let d = Dictionary::by_name(name).unwrap();
            assert_eq!((d.len(), d.marker_size, d.max_correction_bits), (len, n, corr), "{name}");
        }
        assert_eq!(Dictionary::all().len(), 22);
        assert_eq!(full_tables().len(), TABLE_FILES.len());
        // The subsets share the table of the _1000 dictionary.
        let small = Dictionary::by_name("6X6_50").unwrap();
        let big = Dictionary::by_name("6X6_1000").unwrap();
        assert!(std::ptr::eq(small.table, big.table));
        assert_eq!(small.code(49), big.code(49));
    }

    #[test]
    fn names_parse() {
        for (query, name) in [
            ("5X5_100", "5X5_100"),
            ("DICT_5X5_100", "5X5_100"),
            ("dict_5x5_100", "5X5_100"),
            (" 5x5_1000 ", "5X5_1000"),
            ("aruco_original", "ARUCO_ORIGINAL"),
            ("DICT_APRILTAG_36H11", "APRILTAG_36h11"),
            ("apriltag_36h11", "APRILTAG_36h11"),
        ] {
            assert_eq!(Dictionary::by_name(query).map(|d| d.name), Some(name), "{query}");
        }
        for bad in ["", "5X5", "5X5_99", "DICT_", "6X6_1000x"] {
            assert!(Dictionary::by_name(bad).is_none(), "{bad:?}");
        }
        let names = Dictionary::names();
        assert_eq!(names.len(), Dictionary::all().len());
        for name in &names {
            assert_eq!(Dictionary::by_name(name).unwrap().name, *name);
            assert_eq!(Dictionary::by_name(&format!("DICT_{name}")).unwrap().name, *name);
        }
        let common: Vec<_> = Dictionary::common().iter().map(|d| d.name).collect();
        assert_eq!(common, COMMON);
    }

    #[test]
    fn rotation_has_order_four_and_turns_clockwise() {
        // 3x3: row-major 1 2 3 / 4 5 6 / 7 8 9; only the top-left cell set.
        let top_left = 1u64 << 8;
        let top_right = 1u64 << 6;
        let bottom_right = 1u64;
        let bottom_left = 1u64 << 2;
        assert_eq!(rotate_bits(top_left, 3), top_right);
        assert_eq!(rotate_bits(top_right, 3), bottom_right);
        assert_eq!(rotate_bits(bottom_right, 3), bottom_left);
        assert_eq!(rotate_bits(bottom_left, 3), top_left);
        let mut rng = SplitMix(7);
        for n in 3..=8 {
            for _ in 0..100 {
                let b = rng.next() & mask(n);
                let r4 = (0..4).fold(b, |x, _| rotate_bits(x, n));
                assert_eq!(r4, b);
                assert_eq!(rotate_bits(b, n).count_ones(), b.count_ones());
            }
        }
    }

    #[test]
    fn every_code_identifies_in_every_rotation() {
        for d in full_tables() {
            let n = d.marker_size;
            for id in 0..d.len() as u32 {
                let mut observed = d.code(id);
                for k in 0..4u8 {
                    let m = d.identify(observed).unwrap_or_else(|| panic!("{} id {id} rot {k}", d.name));
                    assert_eq!((m.id, m.distance), (id, 0), "{} id {id} rotation {k}", d.name);
                    let back = (0..m.rotation).fold(d.code(id), |x, _| rotate_bits(x, n));
                    assert_eq!(back, observed, "{} id {id}: rotation {} does not give the bits", d.name, m.rotation);
                    // Only the one symmetric code may report another rotation.
                    if m.rotation != k {
                        assert_eq!((d.name, id), ("ARUCO_ORIGINAL", 1023));
                    }
                    observed = rotate_bits(observed, n);
                }
            }
        }
    }

    /// The distance from code `id` to the nearest other code in any rotation.
    fn separation(d: &Dictionary, id: u32) -> u32 {
        let code = d.code(id);
        (0..4 * d.len())
            .filter(|i| i / 4 != id as usize)
            .map(|i| (d.table.rotations[i] ^ code).count_ones())
            .min()
            .unwrap_or(u32::MAX)
    }

    #[test]
    fn one_flipped_bit_is_corrected() {
        let mut ambiguous = Vec::new();
        for d in Dictionary::all().iter().filter(|d| d.max_correction_bits >= 1) {
            let n = d.marker_size;
            let step = (d.len() / 40).max(1);
            for id in (0..d.len() as u32).step_by(step) {
                let unique = separation(d, id) >= 3;
                for bit in 0..n * n {
                    let rotated = rotate_bits(d.code(id), n);
                    let m = d.identify(rotated ^ (1u64 << bit)).unwrap();
                    if unique {
                        assert_eq!((m.id, m.rotation, m.distance), (id, 1, 1), "{} id {id} bit {bit}", d.name);
                    } else {
                        // Another code is as close: OpenCV's table allows it.
                        assert!(m.distance <= 1, "{} id {id} bit {bit}", d.name);
                        ambiguous.push((d.name, id));
                    }
                }
            }
        }
        assert!(ambiguous.iter().all(|&(name, _)| name == "ARUCO_ORIGINAL"), "{ambiguous:?}");
        // In ARUCO_ORIGINAL 139 codes are within 2 bits of another code (10 within 1).
        let d = Dictionary::by_name("ARUCO_ORIGINAL").unwrap();
        let close: Vec<u32> = (0..d.len() as u32).map(|id| separation(d, id)).collect();
        assert_eq!(close.iter().filter(|&&s| s <= 1).count(), 10);
        assert_eq!(close.iter().filter(|&&s| s <= 2).count(), 139);
        // 4X4_1000 corrects nothing.
        let d = Dictionary::by_name("4X4_1000").unwrap();
        let flipped = d.code(3) ^ 1;
        assert!(d.identify(flipped).is_none_or(|m| m.distance == 0));
        assert_eq!(d.identify_within(flipped, 1).map(|m| m.distance), Some(1));
    }

    #[test]
    fn higher_bits_are_ignored() {
        let d = Dictionary::by_name("5X5_1000").unwrap();
        let m = d.identify(d.code(17) | (0xffu64 << 25)).unwrap();
        assert_eq!((m.id, m.rotation, m.distance), (17, 0, 0));
    }

    #[test]
    fn of_the_common_tables_only_the_4x4_one_matches_random_cells_often() {
        let exact: Vec<(&str, f64)> =
            Dictionary::common().iter().map(|d| (d.name, d.chance_of_random_match(0))).collect();
        for (name, chance) in &exact {
            if *name == "4X4_1000" {
                assert!((chance - 4000.0 / 65536.0).abs() < 1e-12, "{name}: {chance}");
            } else {
                assert!(*chance < 2e-4, "{name}: {chance}");
            }
        }
        let five = Dictionary::by_name("5X5_1000").unwrap();
        assert!((five.chance_of_random_match(1) - 4000.0 * 26.0 / 2f64.powi(25)).abs() < 1e-12);
        assert_eq!(Dictionary::by_name("4X4_1000").unwrap().chance_of_random_match(3), 1.0);
    }

    #[test]
    fn random_bits_rarely_identify() {
        // A uniformly random grid is within t bits of one given code with
        // probability sum_{d<=t} C(n², d) / 2^(n²); over 4 × len codes the
        // expected rate is at most 4 × len times that.
        let mut rng = SplitMix(0x5eed);
        let trials = 20_000;
        for d in Dictionary::common() {
            let bound = d.chance_of_random_match(d.max_correction_bits);
            let hits = (0..trials).filter(|_| d.identify(rng.next()).is_some()).count();
            let rate = hits as f64 / trials as f64;
            assert!(rate <= bound * 1.2 + 0.002, "{}: {rate} of random grids identify (bound {bound})", d.name);
            if d.marker_size >= 7 {
                assert!(rate < 0.0005, "{}: {rate}", d.name);
            }
        }
    }

    #[test]
    fn overlapping_tables_prefer_the_exact_match() {
        let common = Dictionary::common();
        for name in ["ARUCO_ORIGINAL", "5X5_1000", "APRILTAG_36h11", "6X6_1000"] {
            let d = Dictionary::by_name(name).unwrap();
            for id in 0..d.len() as u32 {
                let (found, m) = identify_best(&common, d.marker_size, d.code(id)).unwrap();
                assert_eq!((found.name, m.id, m.distance), (name, id, 0));
            }
        }
        assert!(identify_best(&common, 3, 0).is_none());
    }

    /// The tables against markers drawn by OpenCV itself
    /// (`cv2.aruco.generateImageMarker`, 10 px per cell, one-cell black border,
    /// one-cell white margin; written by `scripts/gen_dictionaries.py`).
    #[test]
    fn tables_match_markers_drawn_by_opencv() {
        const PX: u32 = 10;
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/opencv_markers");
        let mut checked = 0;
        for d in full_tables() {
            let n = d.marker_size as u32;
            let prefix = format!("{}_", d.table.file.trim_end_matches(".txt"));
            let mut ids: Vec<u32> = std::fs::read_dir(&dir)
                .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .filter_map(|e| {
                    let name = e.ok()?.file_name().into_string().ok()?;
                    name.strip_prefix(&prefix)?.strip_suffix(".png")?.parse().ok()
                })
                .collect();
            ids.sort();
            assert!(ids.len() >= 3, "fewer than 3 fixtures for {}", d.name);
            for id in ids {
                let path = dir.join(format!("{prefix}{id}.png"));
                let img = image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_luma8();
                assert_eq!(img.dimensions(), ((n + 4) * PX, (n + 4) * PX), "{}", path.display());
                // Cell (r, c) of the (n + 2)-cell marker, border included.
                let white = |r: u32, c: u32| img.get_pixel((c + 1) * PX + PX / 2, (r + 1) * PX + PX / 2)[0] > 127;
                for i in 0..n + 2 {
                    for (r, c) in [(0, i), (n + 1, i), (i, 0), (i, n + 1)] {
                        assert!(!white(r, c), "{}: border cell ({r}, {c}) is white", path.display());
                    }
                }
                let seen: Vec<bool> = (0..n * n).map(|i| white(1 + i / n, 1 + i % n)).collect();
                assert_eq!(seen, d.cells(id), "{}", path.display());
                assert_eq!(Dictionary::pack_cells(&seen), d.code(id));
                checked += 1;
            }
        }
        assert!(checked >= 30);
    }

    #[test]
    fn dictionary_is_sync() {
        fn sync<T: Sync + Send>() {}
        sync::<Dictionary>();
        sync::<Match>();
    }
}
