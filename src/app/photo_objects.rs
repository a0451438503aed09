//! The browser objects behind the photos the state names only by their
//! analysis id: each photo's file (as chosen, or made from the blob a
//! reopened inspection kept) and the preview bitmap the worker made of it.
//!
//! The state stays plain Rust ([`super::state`]); the page keeps these
//! here, and releases a preview's memory (`ImageBitmap.close()`) when the
//! photo shown changes, in an effect of the app component.

use std::cell::RefCell;
use std::rc::Rc;
use web_sys::{File, ImageBitmap};

/// How many files are kept besides the shown photo's: room for a few later
/// ones that failed or are still being read.
const KEPT_FILES: usize = 4;

/// The objects of the photos in play, by analysis id, oldest first.
#[derive(Default)]
pub struct PhotoObjects {
    entries: Vec<Entry>,
    /// The photo shown, never let go while shown.
    shown: Option<u32>,
}

struct Entry {
    id: u32,
    file: File,
    preview: Option<ImageBitmap>,
}

/// What the page's components share.
pub type SharedPhotoObjects = Rc<RefCell<PhotoObjects>>;

impl PhotoObjects {
    /// The file handed to analysis `id`; the oldest files beyond
    /// [`KEPT_FILES`] that are not shown are let go.
    pub fn add_file(&mut self, id: u32, file: File) {
        self.entries.push(Entry { id, file, preview: None });
        while self.entries.iter().filter(|e| Some(e.id) != self.shown).count() > KEPT_FILES {
            let oldest = self.entries.iter().position(|e| Some(e.id) != self.shown).expect("counted above");
            release(self.entries.remove(oldest));
        }
    }

    /// The preview the worker made for analysis `id` (a late one, whose file
    /// was let go, is closed at once).
    pub fn set_preview(&mut self, id: u32, preview: ImageBitmap) {
        match self.entries.iter_mut().find(|e| e.id == id) {
            Some(e) => {
                if let Some(old) = e.preview.replace(preview) {
                    old.close();
                }
            }
            None => preview.close(),
        }
    }

    pub fn file(&self, id: u32) -> Option<File> {
        self.entry(id).map(|e| e.file.clone())
    }

    pub fn preview(&self, id: u32) -> Option<ImageBitmap> {
        self.entry(id).and_then(|e| e.preview.clone())
    }

    /// The photo shown now (`None`: none): every other photo's preview is
    /// closed, since only the shown one is ever drawn again.
    pub fn show(&mut self, shown: Option<u32>) {
        self.shown = shown;
        for e in self.entries.iter_mut().filter(|e| Some(e.id) != shown) {
            if let Some(p) = e.preview.take() {
                p.close();
            }
        }
    }

    fn entry(&self, id: u32) -> Option<&Entry> {
        self.entries.iter().find(|e| e.id == id)
    }
}

fn release(entry: Entry) {
    if let Some(p) = entry.preview {
        p.close();
    }
}
