//! spinbench's one integration-test binary, built from modules (after ripgrep).

mod avalanche;
mod cli;
mod foreign;
mod formats;
mod fuzz;
mod helpers;
mod lens;
mod limb;
mod measure_roundtrip;
mod recordings;
mod render_roundtrip;
mod report;
mod scenes;
mod stickers;
mod sweep;
mod walls;
