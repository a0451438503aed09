//! The arithmetic behind the photo view, kept apart from the browser so it
//! compiles and is tested natively: where a screen point falls on the photo
//! at any zoom and pan ([`viewport`]), which shape or vertex a click means
//! and how a vertex moves ([`hit`]), and the binning of the texture
//! patches' estimates for their histogram ([`histogram`]), and the sizes
//! the photo is drawn at ([`sizes`]).

pub mod histogram;
pub mod hit;
pub mod sizes;
pub mod viewport;

pub use hit::Target;
pub use viewport::{Frame, Viewport};
