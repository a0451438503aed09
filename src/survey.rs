//! A photo survey on disk (one folder per scene) and its labelling: each
//! photo's scale from the single marker in it, or the reason it has none.
//!
//! A survey is `<root>/<scene>/<photo>` with JPEG or PNG photos (extensions
//! in any case). A scene is one surface location; later the dataset split
//! keeps each scene on one side, so photos directly under the root, which
//! belong to no scene, are reported rather than guessed at.

use crate::marker::{Detection, DetectorConfig, MarkerScale, detect};
use crate::photo;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// One photo of a survey.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SurveyPhoto {
    pub path: PathBuf,
    /// The scene folder's name.
    pub scene: String,
}

/// The photos of a survey, sorted by scene and name, the image files found
/// outside any scene folder, the scene folders that could not be read
/// (with the reason), the entries that look like photos or hold them but
/// cannot be labelled (with the reason), and the photos whose names are not
/// UTF-8 (labels and manifests store paths as text, so these are refused).
#[derive(Debug, Default)]
pub struct Survey {
    pub photos: Vec<SurveyPhoto>,
    pub outside_scenes: Vec<PathBuf>,
    pub unreadable_scenes: Vec<(PathBuf, String)>,
    pub left_out: Vec<(PathBuf, String)>,
    pub not_utf8: Vec<PathBuf>,
}

/// Whether a file name has a photo extension (`jpg`, `jpeg`, `png`, any case).
pub fn is_photo(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "jpg" | "jpeg" | "png"))
}

/// Lists a survey folder. Fails only when the root itself cannot be read;
/// a scene folder that cannot be read is reported in the survey, and so is
/// every entry that was not taken as a photo although it looks like one or
/// could hold some (other files, such as the JSON beside synthetic photos,
/// are passed over in silence).
pub fn list_survey(root: &Path) -> std::io::Result<Survey> {
    let mut survey = Survey::default();
    for entry in sorted_entries(root)? {
        if entry.is_dir() {
            if entry.file_name().and_then(|n| n.to_str()).is_none() {
                survey.not_utf8.push(entry);
                continue;
            }
            list_scene(&entry, &mut survey);
        } else if is_photo(&entry) {
            match why_not_a_photo_file(&entry) {
                None => survey.outside_scenes.push(entry),
                Some(reason) => survey.left_out.push((entry, reason)),
            }
        }
    }
    Ok(survey)
}

fn list_scene(folder: &Path, survey: &mut Survey) {
    let scene = folder.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let files = match sorted_entries(folder) {
        Ok(files) => files,
        Err(e) => {
            survey.unreadable_scenes.push((folder.to_path_buf(), e.to_string()));
            return;
        }
    };
    for file in files {
        if std::fs::symlink_metadata(&file).is_ok_and(|m| m.is_dir()) || file.is_dir() {
            let reason = if is_photo(&file) {
                "a folder, although named like a photo".to_string()
            } else {
                "a folder inside a scene folder: photos must sit directly in <root>/<scene>/".to_string()
            };
            survey.left_out.push((file, reason));
        } else if is_photo(&file) {
            if let Some(reason) = why_not_a_photo_file(&file) {
                survey.left_out.push((file, reason));
            } else if file.to_str().is_none() {
                survey.not_utf8.push(file);
            } else {
                survey.photos.push(SurveyPhoto { path: file, scene: scene.clone() });
            }
        }
    }
}

/// Why an entry named like a photo cannot be read as one, if it cannot.
fn why_not_a_photo_file(path: &Path) -> Option<String> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => None,
        Ok(m) => Some(format!("{}, not a regular file", crate::fsutil::kind_of(&m.file_type()))),
        Err(e) if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) => {
            Some(format!("a symbolic link that leads to no file ({e})"))
        }
        Err(e) => Some(e.to_string()),
    }
}

fn sorted_entries(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut entries = std::fs::read_dir(dir)?.map(|e| e.map(|e| e.path())).collect::<Result<Vec<_>, _>>()?;
    entries.sort();
    Ok(entries)
}

/// The outcome of labelling one photo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelStatus {
    /// Exactly one marker, plausible: the photo is labelled.
    Ok,
    NoMarker,
    SeveralMarkers,
    /// One marker, but seen so obliquely or so faintly that its scale is not
    /// to be trusted.
    Implausible,
    /// The file could not be read as a photo.
    Unreadable,
}

impl fmt::Display for LabelStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LabelStatus::Ok => "ok",
            LabelStatus::NoMarker => "no_marker",
            LabelStatus::SeveralMarkers => "several_markers",
            LabelStatus::Implausible => "implausible",
            LabelStatus::Unreadable => "unreadable",
        })
    }
}

/// A photo's label: its scale when `status` is `Ok`, and why not otherwise.
#[derive(Debug, Clone)]
pub struct Label {
    pub photo: SurveyPhoto,
    pub width: u32,
    pub height: u32,
    pub status: LabelStatus,
    /// Why the photo is not labelled, or empty.
    pub reason: String,
    /// The single marker used (also kept for `Implausible`).
    pub marker: Option<Detection>,
    pub scale: Option<MarkerScale>,
}

pub use crate::marker::scale::{MAX_OPPOSITE_SIDE_RATIO, MIN_QUALITY};

/// Labels one photo by its marker of `marker_mm` printed side.
pub fn label_photo(photo: &SurveyPhoto, marker_mm: f64, cfg: &DetectorConfig) -> Label {
    let mut label = Label {
        photo: photo.clone(),
        width: 0,
        height: 0,
        status: LabelStatus::Unreadable,
        reason: String::new(),
        marker: None,
        scale: None,
    };
    let gray = match crate::fsutil::read_file(&photo.path, crate::fsutil::MAX_PHOTO_FILE_BYTES)
        .map_err(|e| e.to_string())
        .and_then(|b| photo::decode_gray(&b).map_err(|e| e.to_string()))
    {
        Ok(g) => g,
        Err(reason) => {
            label.reason = reason;
            return label;
        }
    };
    (label.width, label.height) = gray.dimensions();
    let found = detect(&gray, cfg);
    classify(&mut label, found, marker_mm);
    label
}

fn classify(label: &mut Label, mut found: Vec<Detection>, marker_mm: f64) {
    match found.len() {
        0 => {
            label.status = LabelStatus::NoMarker;
            label.reason = "no marker of the searched dictionaries was found".into();
        }
        1 => {
            let marker = found.remove(0);
            let scale = MarkerScale::from_corners(&marker.corners, marker_mm);
            (label.status, label.reason) = if scale.opposite_side_ratio > MAX_OPPOSITE_SIDE_RATIO {
                (
                    LabelStatus::Implausible,
                    format!(
                        "opposite sides differ by {:.2}×: the marker is seen too obliquely",
                        scale.opposite_side_ratio
                    ),
                )
            } else if marker.quality < MIN_QUALITY {
                (
                    LabelStatus::Implausible,
                    format!("marker cells read with low confidence (quality {:.2})", marker.quality),
                )
            } else {
                (LabelStatus::Ok, String::new())
            };
            label.marker = Some(marker);
            label.scale = Some(scale);
        }
        n => {
            label.status = LabelStatus::SeveralMarkers;
            let ids: Vec<String> = found.iter().map(|d| format!("{} #{}", d.dictionary, d.id)).collect();
            label.reason = format!("{n} markers found ({}): which one gives the scale is ambiguous", ids.join(", "));
        }
    }
}

/// Counts of each status, for the summary.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct LabelSummary {
    pub ok: usize,
    pub no_marker: usize,
    pub several_markers: usize,
    pub implausible: usize,
    pub unreadable: usize,
}

impl LabelSummary {
    pub fn of(labels: &[Label]) -> Self {
        let mut s = LabelSummary::default();
        for l in labels {
            match l.status {
                LabelStatus::Ok => s.ok += 1,
                LabelStatus::NoMarker => s.no_marker += 1,
                LabelStatus::SeveralMarkers => s.several_markers += 1,
                LabelStatus::Implausible => s.implausible += 1,
                LabelStatus::Unreadable => s.unreadable += 1,
            }
        }
        s
    }

    pub fn total(&self) -> usize {
        self.ok + self.no_marker + self.several_markers + self.implausible + self.unreadable
    }
}

/// The CSV header of `labels.csv`.
pub const CSV_HEADER: [&str; 19] = [
    "path",
    "scene",
    "width",
    "height",
    "px_per_mm",
    "dictionary",
    "marker_id",
    "tl_x",
    "tl_y",
    "tr_x",
    "tr_y",
    "br_x",
    "br_y",
    "bl_x",
    "bl_y",
    "opposite_side_ratio",
    "quality",
    "status",
    "reason",
];

impl Label {
    /// The label as a CSV record in the order of [`CSV_HEADER`]; scale and
    /// corner fields are empty unless a single marker was found.
    pub fn csv_record(&self) -> Vec<String> {
        let mut rec = vec![
            self.photo.path.display().to_string(),
            self.photo.scene.clone(),
            self.width.to_string(),
            self.height.to_string(),
        ];
        let px_per_mm = match (self.status, self.scale) {
            (LabelStatus::Ok, Some(s)) => format!("{:.6}", s.px_per_mm),
            _ => String::new(),
        };
        rec.push(px_per_mm);
        match &self.marker {
            Some(m) => {
                rec.push(m.dictionary.to_string());
                rec.push(m.id.to_string());
                for p in &m.corners {
                    rec.push(format!("{:.3}", p.x));
                    rec.push(format!("{:.3}", p.y));
                }
            }
            None => rec.extend(std::iter::repeat_n(String::new(), 10)),
        }
        rec.push(self.scale.map(|s| format!("{:.4}", s.opposite_side_ratio)).unwrap_or_default());
        rec.push(self.marker.as_ref().map(|m| format!("{:.3}", m.quality)).unwrap_or_default());
        rec.push(self.status.to_string());
        rec.push(self.reason.clone());
        rec
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    fn marker(side: f64) -> Detection {
        Detection {
            id: 3,
            dictionary: "ARUCO_ORIGINAL",
            corners: [Point::new(0.0, 0.0), Point::new(side, 0.0), Point::new(side, side), Point::new(0.0, side)],
            quality: 0.9,
            corrected_bits: 0,
        }
    }

    fn blank_label() -> Label {
        Label {
            photo: SurveyPhoto { path: "s/a.jpg".into(), scene: "s".into() },
            width: 10,
            height: 10,
            status: LabelStatus::Unreadable,
            reason: String::new(),
            marker: None,
            scale: None,
        }
    }

    #[test]
    fn one_marker_labels_the_photo() {
        let mut l = blank_label();
        classify(&mut l, vec![marker(188.0)], 94.0);
        assert_eq!(l.status, LabelStatus::Ok);
        assert!((l.scale.unwrap().px_per_mm - 2.0).abs() < 1e-12);
        assert_eq!(l.csv_record().len(), CSV_HEADER.len());
        assert_eq!(l.csv_record()[4], "2.000000");
    }

    #[test]
    fn no_or_several_markers_leave_the_photo_unlabelled() {
        let mut none = blank_label();
        classify(&mut none, vec![], 94.0);
        assert_eq!(none.status, LabelStatus::NoMarker);
        let mut two = blank_label();
        classify(&mut two, vec![marker(100.0), marker(50.0)], 94.0);
        assert_eq!(two.status, LabelStatus::SeveralMarkers);
        assert!(two.csv_record()[4].is_empty());
        assert!(two.reason.contains("2 markers"));
    }

    #[test]
    fn an_oblique_marker_is_implausible() {
        let mut l = blank_label();
        let mut m = marker(100.0);
        m.corners[1] = Point::new(160.0, 0.0);
        classify(&mut l, vec![m], 94.0);
        assert_eq!(l.status, LabelStatus::Implausible);
    }

    #[test]
    fn lists_scenes_and_photos_with_any_case_extension() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("b")).unwrap();
        std::fs::create_dir_all(dir.path().join("a")).unwrap();
        for f in ["a/1.JPG", "a/2.png", "a/notes.txt", "b/x.Jpeg", "stray.jpg"] {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        let s = list_survey(dir.path()).unwrap();
        let names: Vec<(String, String)> = s
            .photos
            .iter()
            .map(|p| (p.scene.clone(), p.path.file_name().unwrap().to_string_lossy().into_owned()))
            .collect();
        assert_eq!(names, [("a".into(), "1.JPG".into()), ("a".into(), "2.png".into()), ("b".into(), "x.Jpeg".into())]);
        assert_eq!(s.outside_scenes.len(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn names_every_entry_it_cannot_label_and_every_name_that_is_not_utf8() {
        use std::os::unix::ffi::OsStrExt;
        use std::os::unix::fs::symlink;
        let dir = tempfile::tempdir().unwrap();
        let scene = dir.path().join("s");
        std::fs::create_dir_all(scene.join("x.jpg")).unwrap();
        std::fs::create_dir_all(scene.join("deeper")).unwrap();
        std::fs::write(scene.join("deeper/1.jpg"), b"x").unwrap();
        std::fs::write(scene.join("ok.jpg"), b"x").unwrap();
        assert!(std::process::Command::new("mkfifo").arg(scene.join("pipe.jpg")).status().unwrap().success());
        symlink("gone.jpg", scene.join("dangling.jpg")).unwrap();
        symlink("loop.jpg", scene.join("loop.jpg")).unwrap();
        let latin1 = scene.join(std::ffi::OsStr::from_bytes(b"caf\xe9.jpg"));
        std::fs::write(&latin1, b"x").unwrap();
        let s = list_survey(dir.path()).unwrap();
        assert_eq!(s.photos.len(), 1, "{:?}", s.photos);
        let left_out: Vec<(String, &str)> = s
            .left_out
            .iter()
            .map(|(p, why)| (p.file_name().unwrap().to_string_lossy().into_owned(), why.as_str()))
            .collect();
        let reason_of = |name: &str| left_out.iter().find(|(n, _)| n == name).map(|(_, w)| *w).unwrap_or("");
        assert_eq!(left_out.len(), 5, "{left_out:?}");
        assert!(reason_of("x.jpg").contains("a folder, although named like a photo"));
        assert!(reason_of("deeper").contains("a folder inside a scene folder"));
        assert!(reason_of("pipe.jpg").contains("a FIFO"));
        assert!(reason_of("dangling.jpg").contains("leads to no file"));
        assert!(reason_of("loop.jpg").contains("leads to no file"));
        assert_eq!(s.not_utf8, [latin1]);
    }

    #[test]
    fn an_unreadable_photo_says_why() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.jpg");
        std::fs::write(&path, b"not a jpeg").unwrap();
        let l = label_photo(&SurveyPhoto { path, scene: "s".into() }, 94.0, &DetectorConfig::default());
        assert_eq!(l.status, LabelStatus::Unreadable);
        assert!(l.reason.contains("not an image"), "{}", l.reason);
    }
}
