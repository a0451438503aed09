//! Procedural survey scenes with exact ground truth (to be written).
