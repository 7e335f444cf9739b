//! The sticker layout file, `marker,x,y,z[,diameter_deg][,color]`: one row
//! per sticker of a ball, its body-frame direction. A data format between
//! the stages, as a frame is: the renderer writes it for each ball it
//! draws ([`crate::sequence`]), the measurement reads it
//! ([`crate::measure::known_layout::Layout::from_csv`]), and neither imports the
//! other.

use serde::{Deserialize, Serialize};

/// One row of a layout file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayoutSticker {
    /// Sticker number (the CSV column `marker`).
    #[serde(rename = "marker")]
    pub sticker: usize,
    /// Body-frame direction of its centre (normalised on reading): the x component.
    pub x: f64,
    /// Body-frame direction of its centre (normalised on reading): the y component.
    pub y: f64,
    /// Body-frame direction of its centre (normalised on reading): the z component.
    pub z: f64,
    /// Angular diameter seen from the ball's centre, degrees (optional).
    #[serde(default)]
    pub diameter_deg: Option<f64>,
    /// Its colour, as a sticker word (optional).
    #[serde(default)]
    pub color: Option<String>,
}

/// The rows of a layout file's text.
///
/// # Errors
/// A message naming the first bad line.
pub fn from_csv(text: &str) -> Result<Vec<LayoutSticker>, String> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, row) in r.deserialize::<LayoutSticker>().enumerate() {
        rows.push(row.map_err(|e| format!("layout line {}: {e}", i + 2))?);
    }
    Ok(rows)
}

/// Rows as a layout file's text.
pub fn to_csv(rows: &[LayoutSticker]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for m in rows {
        let _ = w.serialize(m);
    }
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default()).into_owned()
}
