//! spinbench's one integration-test binary, built from modules (after ripgrep).

mod helpers;
mod render_roundtrip;
mod scenes;
