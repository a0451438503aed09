//! The inspections kept on the device: the record of one ([`record`]: its
//! schema, JSON and summary; plain Rust, on every target), where records are kept ([`store`]: the API and
//! the in-memory store; [`idb`]: IndexedDB), the page's side that opens,
//! saves, reopens and deletes them ([`keeper`]) and the list it shows
//! ([`list`]). [`Store`] ([`device`]) is the store the app uses: IndexedDB,
//! or memory where the browser refuses it. Which inspection was open is remembered
//! in localStorage ([`crate::app::storage`]), so the app reopens it on the
//! next visit.

pub mod defect;
pub mod record;

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod device;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod idb;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod keeper;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod list;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod store;

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub use device::Store;
