//! The inspections kept on the device.
//!
//! Plain Rust, on every target: the record of one ([`record`]: its schema,
//! JSON and summary), where it was made ([`site`]), what each shape is
//! ([`defect`]), a defect's [`history`] across inspections and the backup of
//! them all ([`backup`]).
//!
//! The page's: where records are kept ([`store`]: the API and the in-memory
//! store; [`idb`]: IndexedDB; [`Store`] ([`device`]) is the one the app
//! uses, memory where the browser refuses IndexedDB), the side that opens,
//! saves, reopens and deletes them ([`keeper`]), the list it shows
//! ([`list`], grouped by structure) and the open one's own fields
//! ([`details`], with the device's [`position`] on request), and the backup
//! written, shared and restored ([`transfer`], [`backup_panel`]). Which
//! inspection was open is remembered in localStorage
//! ([`crate::app::storage`]), so the app reopens it on the next visit.

pub mod backup;
pub mod defect;
pub mod history;
pub mod record;
pub mod site;

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod backup_panel;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod details;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod device;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod idb;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod keeper;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod list;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod position;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod store;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod transfer;

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub use device::Store;
