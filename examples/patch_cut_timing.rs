//! Times cutting thesis-sized patches (850 source px to a 299 px network
//! input, rotated, area-averaged) from a 20 MP photo, as the estimator does
//! for each of its ~50 background patches.
//!
//! `cargo run --release --example patch_cut_timing`

use image::{GrayImage, Luma};
use lise::geometry::Point;
use lise::patches::{Patch, cut_patch};
use std::time::Instant;

fn main() {
    let (w, h) = (5472u32, 3648u32);
    let mut state = 0x1234_5678u32;
    let img = GrayImage::from_fn(w, h, |_, _| {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        Luma([(state >> 24) as u8])
    });
    let patches: Vec<Patch> = (0..50)
        .map(|k| Patch {
            centre: Point::new(700.0 + (k as f64 * 97.0) % 4000.0, 700.0 + (k as f64 * 61.0) % 2200.0),
            angle_rad: k as f64 * 0.0628,
            size_px: 850.0,
        })
        .collect();
    let _ = cut_patch(&img, &patches[0], 299);
    // CPU time of this thread as well as wall time: the machine may be shared.
    let cpu_ns = || {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
    };
    let (start, cpu_start) = (Instant::now(), cpu_ns());
    let mut checksum = 0u64;
    for p in &patches {
        checksum += cut_patch(&img, p, 299).as_raw().iter().map(|&v| u64::from(v)).sum::<u64>();
    }
    let n = patches.len() as f64;
    let wall = start.elapsed().as_secs_f64() * 1000.0 / n;
    let cpu = cpu_start.zip(cpu_ns()).map(|(a, b)| format!("{:.2}", (b - a) / 1e6 / n)).unwrap_or("?".into());
    println!("850 → 299 px cut: {wall:.2} ms wall, {cpu} ms CPU per patch ({n} patches, checksum {checksum})");
}
