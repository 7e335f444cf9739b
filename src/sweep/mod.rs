//! The bench: runs scenes through the renderer and the measurement and
//! compares the two. [`compare`] pairs each measured window with the truth.

pub mod compare;
