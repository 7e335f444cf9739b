//! Drawing: the colour ramp, standalone SVG heatmaps (title, the slice
//! they show, axes in degrees per frame and rpm, a colour bar or a failure
//! legend), and their PNG rasterisation.

use std::fmt::Write;

/// Colour of `t` in [0, 1] on a dark-blue → yellow ramp (viridis-like).
pub fn ramp(t: f64) -> String {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    format!(
        "rgb({:.0},{:.0},{:.0})",
        a.0 + (b.0 - a.0) * f,
        a.1 + (b.1 - a.1) * f,
        a.2 + (b.2 - a.2) * f
    )
}

/// A colour per failure name (`""`: the trials answered).
pub(crate) const FAILURE_COLOURS: [(&str, &str); 11] = [
    ("", "#2e7d32"),
    ("sphere_not_found", "#6d4c41"),
    ("too_few_sticker_pixels", "#ef6c00"),
    ("sticker_at_limb", "#ad1457"),
    ("track_ambiguous", "#c62828"),
    ("too_few_frames", "#f9a825"),
    ("degenerate_fit", "#5e35b1"),
    ("axis_in_image_plane", "#1565c0"),
    ("no_markers", "#424242"),
    ("layout_unmatched", "#00838f"),
    ("scene_invalid", "#000000"),
];

/// The colour of failure `name`.
pub(crate) fn failure_colour(name: &str) -> &'static str {
    FAILURE_COLOURS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, c)| *c)
        .unwrap_or("#999")
}

/// What a heatmap's colours mean: a ramp between two labelled ends, or the
/// failure colours.
pub(crate) enum Key<'a> {
    /// Low-end label, high-end label, what the ramp measures.
    Ramp(&'a str, &'a str, &'a str),
    /// The failure legend, full names.
    Failures,
}

/// One heatmap over axis angle (rows) × speed (columns).
pub(crate) struct Heatmap<'a> {
    /// Bold title.
    pub title: &'a str,
    /// The slice shown (what is pooled), under the title.
    pub slice: &'a str,
    /// Axis angles, degrees (rows).
    pub polars: &'a [f64],
    /// Speeds, degrees per frame (columns).
    pub speeds: &'a [f64],
    /// rpm per degree per frame at the sweep's fps (second axis label).
    pub rpm_per_deg: f64,
    /// The colour key drawn under the map.
    pub key: Key<'a>,
}

impl Heatmap<'_> {
    /// The standalone SVG; `cell(polar, speed)` gives a fill colour, the
    /// label printed in the cell and a hover text (counts).
    pub(crate) fn svg(
        &self,
        cell: impl Fn(f64, f64) -> Option<(String, String, String)>,
    ) -> String {
        let (cw, ch, left, top) = (56.0, 28.0, 70.0, 46.0);
        let nx = self.speeds.len() as f64;
        let ny = self.polars.len() as f64;
        let key_h = match self.key {
            Key::Ramp(..) => 34.0,
            Key::Failures => 14.0 * FAILURE_COLOURS.len().div_ceil(2) as f64 + 6.0,
        };
        let w = (left + cw * nx + 20.0).max(420.0);
        let yb = top + ch * ny;
        let h = yb + 50.0 + key_h;
        let mut s = format!(
            r##"<svg width="{w}" height="{h}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" font-size="11">"##
        );
        let _ = write!(
            s,
            r##"<text x="8" y="16" font-weight="bold">{}</text><text x="8" y="32" fill="#555" font-size="10">{}</text>"##,
            esc(self.title),
            esc(self.slice)
        );
        for (i, &p) in self.polars.iter().enumerate() {
            let y = top + ch * i as f64;
            let _ = write!(
                s,
                r##"<text x="{}" y="{}" text-anchor="end">{p}°</text>"##,
                left - 6.0,
                y + ch / 2.0 + 4.0
            );
            for (j, &sp) in self.speeds.iter().enumerate() {
                let x = left + cw * j as f64;
                let (fill, label, hover) =
                    cell(p, sp).unwrap_or(("#ddd".into(), "–".into(), "no trials".into()));
                let _ = write!(
                    s,
                    r##"<g><title>{}</title><rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{fill}" stroke="#fff"/><text x="{}" y="{}" text-anchor="middle" fill="{}">{}</text></g>"##,
                    esc(&hover),
                    x + cw / 2.0,
                    y + ch / 2.0 + 4.0,
                    ink(&fill),
                    esc(&label)
                );
            }
        }
        for (j, &sp) in self.speeds.iter().enumerate() {
            let x = left + cw * (j as f64 + 0.5);
            let _ = write!(
                s,
                r##"<text x="{x}" y="{}" text-anchor="middle">{sp}</text><text x="{x}" y="{}" text-anchor="middle" fill="#555" font-size="9">{:.0} rpm</text>"##,
                yb + 13.0,
                yb + 24.0,
                sp * self.rpm_per_deg
            );
        }
        let _ = write!(
            s,
            r##"<text x="{}" y="{}" text-anchor="middle">speed, degrees per frame (rpm at the sweep's fps)</text><text x="12" y="{}" transform="rotate(-90 12 {})" text-anchor="middle">axis from optical axis</text>"##,
            left + cw * nx / 2.0,
            yb + 38.0,
            top + ch * ny / 2.0,
            top + ch * ny / 2.0
        );
        self.key_svg(&mut s, yb + 48.0);
        s.push_str("</svg>");
        s
    }

    /// The colour key below the map, from height `ky`.
    fn key_svg(&self, s: &mut String, ky: f64) {
        match self.key {
            Key::Ramp(lo, hi, what) => {
                for i in 0..50 {
                    let _ = write!(
                        s,
                        r##"<rect x="{}" y="{ky}" width="4" height="12" fill="{}"/>"##,
                        40 + i * 4,
                        ramp(i as f64 / 49.0)
                    );
                }
                let _ = write!(
                    s,
                    r##"<text x="36" y="{}" text-anchor="end">{}</text><text x="244" y="{}">{}</text><text x="40" y="{}" fill="#555" font-size="10">{}</text>"##,
                    ky + 10.0,
                    esc(lo),
                    ky + 10.0,
                    esc(hi),
                    ky + 24.0,
                    esc(what)
                );
            }
            Key::Failures => {
                for (k, (name, colour)) in FAILURE_COLOURS.iter().enumerate() {
                    let (x, y) = (8.0 + 200.0 * (k % 2) as f64, ky + 14.0 * (k / 2) as f64);
                    let _ = write!(
                        s,
                        r##"<rect x="{x}" y="{y}" width="10" height="10" fill="{colour}"/><text x="{}" y="{}" font-size="10">{}: {}</text>"##,
                        x + 14.0,
                        y + 9.0,
                        initials(name),
                        if name.is_empty() { "answered" } else { name }
                    );
                }
            }
        }
    }
}

/// The short code of a failure printed in map cells (the legend beside
/// each map spells it out): initials, `ok` for answered.
pub fn initials(name: &str) -> String {
    if name.is_empty() {
        "ok".into()
    } else {
        name.split('_').filter_map(|w| w.get(..1)).collect()
    }
}

/// XML-escapes text.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Black or white text, whichever reads on `fill` (an `rgb(r,g,b)` or `#rrggbb`).
pub fn ink(fill: &str) -> &'static str {
    let rgb: Vec<f64> = if let Some(hex) = fill.strip_prefix('#') {
        (0..3)
            .filter_map(|i| {
                hex.get(2 * i..2 * i + 2)
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                    .map(f64::from)
            })
            .collect()
    } else {
        fill.trim_start_matches("rgb(")
            .trim_end_matches(')')
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect()
    };
    let lum = if rgb.len() == 3 {
        0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]
    } else {
        255.0
    };
    if lum > 140.0 { "#000" } else { "#fff" }
}

/// Rasterises an SVG to PNG bytes (white background, 2× scale), with an
/// embedded font (DejaVu Sans) so that the labels render the same on a
/// machine without fonts.
///
/// # Errors
/// A message when the SVG cannot be parsed or the PNG encoded.
pub fn png(svg: &str) -> Result<Vec<u8>, String> {
    use resvg::{tiny_skia, usvg};
    // The fonts are loaded once per process, not once per figure.
    static FONTS: std::sync::OnceLock<std::sync::Arc<usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    let fonts = FONTS.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.load_font_data(dejavu::sans::bold().to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    });
    let opt = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: fonts.clone(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| format!("heatmap SVG: {e}"))?;
    let scale = 2.0;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pixmap = tiny_skia::Pixmap::new(w.max(1), h.max(1))
        .ok_or_else(|| format!("heatmap of {w}x{h} px cannot be allocated"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // Fast deflate: the maps are flat colours (small files either way), and
    // default compression cost more than drawing them.
    let mut bytes = Vec::new();
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    );
    image::ImageEncoder::write_image(
        enc,
        pixmap.data(),
        w.max(1),
        h.max(1),
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| format!("heatmap PNG: {e}"))?;
    Ok(bytes)
}
