//! The sweep's report: a self-contained HTML page (inline SVG, no scripts,
//! readable offline) built from `cells.csv`.
//!
//! For each method and sticker count: heatmaps over rotation-axis angle ×
//! speed (other axes pooled: rates averaged, errors by median) of the
//! answered (success) rate, the correct rate (answered within the sweep's
//! tolerance), the confidently-wrong rate (answered `ok`, off by more than
//! 10 % or 10°), and the median |ω| error, with labelled axes and colour
//! bars; a map of which failure mode dominates where; and the config and
//! version that produced it.

use std::collections::BTreeMap;
use std::fmt::Write;

/// One parsed `cells.csv` row (the columns the report uses).
#[derive(Debug, Clone, PartialEq)]
struct Row {
    polar: f64,
    speed: f64,
    count: u32,
    method: String,
    success: f64,
    correct: f64,
    wrong: f64,
    error: Option<f64>,
    failure: String,
}

fn parse(cells_csv: &str) -> Result<Vec<Row>, String> {
    let mut lines = cells_csv.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or("cells.csv is empty")?
        .split(',')
        .collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .ok_or(format!("cells.csv has no column {n}"))
    };
    let (right, wrong) = (col("correct_rate")?, col("wrong_rate")?);
    let (p, s, c, m, ok, e, f) = (
        col("polar_deg")?,
        col("deg_per_frame")?,
        col("sticker_count")?,
        col("method")?,
        col("success_rate")?,
        col("speed_err_median")?,
        col("dominant_failure")?,
    );
    let mut rows = Vec::new();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() < header.len() {
            return Err(format!("short row in cells.csv: {l}"));
        }
        let num = |i: usize| {
            v[i].parse::<f64>()
                .map_err(|_| format!("bad number {:?} in cells.csv", v[i]))
        };
        rows.push(Row {
            polar: num(p)?,
            speed: num(s)?,
            count: v[c]
                .parse()
                .map_err(|_| format!("bad sticker_count {:?}", v[c]))?,
            method: v[m].to_string(),
            success: num(ok)?,
            correct: num(right)?,
            wrong: num(wrong)?,
            error: v[e].parse().ok(),
            failure: v[f].to_string(),
        });
    }
    Ok(rows)
}

/// Colour of `t` in [0, 1] on a dark-blue → yellow ramp (viridis-like).
fn ramp(t: f64) -> String {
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

const FAILURE_COLOURS: [(&str, &str); 9] = [
    ("", "#2e7d32"),
    ("sphere_not_found", "#6d4c41"),
    ("too_few_sticker_pixels", "#ef6c00"),
    ("sticker_at_limb", "#ad1457"),
    ("track_ambiguous", "#c62828"),
    ("too_few_frames", "#f9a825"),
    ("degenerate_fit", "#5e35b1"),
    ("axis_in_image_plane", "#1565c0"),
    ("no_markers", "#424242"),
];

/// One heatmap: `value(polar, speed)` in [0, 1] for the colour, `label` the text.
fn heatmap(
    title: &str,
    polars: &[f64],
    speeds: &[f64],
    cell: impl Fn(f64, f64) -> Option<(String, String)>,
    legend: &str,
) -> String {
    let (cw, ch, left, top) = (56.0, 28.0, 70.0, 30.0);
    let w = (left + cw * speeds.len() as f64 + 20.0).max(300.0);
    let h = top + ch * polars.len() as f64 + 54.0;
    let mut s = format!(
        r##"<svg width="{w}" height="{h}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" font-size="11">"##
    );
    let _ = write!(
        s,
        r##"<text x="{left}" y="16" font-weight="bold">{title}</text>"##
    );
    for (i, &p) in polars.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = write!(
            s,
            r##"<text x="{}" y="{}" text-anchor="end">{p}°</text>"##,
            left - 6.0,
            y + ch / 2.0 + 4.0
        );
        for (j, &sp) in speeds.iter().enumerate() {
            let x = left + cw * j as f64;
            let (fill, label) = cell(p, sp).unwrap_or(("#ddd".into(), "–".into()));
            let _ = write!(
                s,
                r##"<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{fill}" stroke="#fff"/><text x="{}" y="{}" text-anchor="middle" fill="{}">{label}</text>"##,
                x + cw / 2.0,
                y + ch / 2.0 + 4.0,
                ink(&fill)
            );
        }
    }
    let yb = top + ch * polars.len() as f64;
    for (j, &sp) in speeds.iter().enumerate() {
        let _ = write!(
            s,
            r##"<text x="{}" y="{}" text-anchor="middle">{sp}</text>"##,
            left + cw * (j as f64 + 0.5),
            yb + 14.0
        );
    }
    let _ = write!(
        s,
        r##"<text x="{}" y="{}" text-anchor="middle">speed, degrees per frame</text><text x="12" y="{}" transform="rotate(-90 12 {})" text-anchor="middle">axis from optical axis</text>"##,
        left + cw * speeds.len() as f64 / 2.0,
        yb + 30.0,
        top + ch * polars.len() as f64 / 2.0,
        top + ch * polars.len() as f64 / 2.0
    );
    let _ = write!(
        s,
        r##"<text x="4" y="{}" fill="#555" font-size="10">{legend}</text>"##,
        yb + 46.0
    );
    s.push_str("</svg>");
    s
}

/// Black or white text, whichever reads on `fill` (an `rgb(r,g,b)` or `#rrggbb`).
fn ink(fill: &str) -> &'static str {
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

fn colour_bar(lo: &str, hi: &str, what: &str) -> String {
    let mut s = String::from(
        r##"<svg width="460" height="34" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" font-size="11">"##,
    );
    for i in 0..50 {
        let _ = write!(
            s,
            r##"<rect x="{}" y="2" width="4" height="14" fill="{}"/>"##,
            30 + i * 4,
            ramp(i as f64 / 49.0)
        );
    }
    let _ = write!(
        s,
        r##"<text x="0" y="13">{lo}</text><text x="236" y="13">{hi}</text><text x="30" y="30">{what}</text></svg>"##
    );
    s
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// One heatmap of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Sticker count it shows.
    pub count: u32,
    /// Method it shows.
    pub method: String,
    /// `success`, `correct`, `wrong`, `error` or `failure`.
    pub metric: &'static str,
    /// A standalone SVG document.
    pub svg: String,
}

impl Figure {
    /// A file name for the figure's PNG copy, e.g. `20_stickers_tls_error.png`.
    pub fn file_name(&self) -> String {
        format!(
            "{}_stickers_{}_{}.png",
            self.count, self.method, self.metric
        )
    }
}

/// The heatmaps for a sweep's `cells.csv`: per sticker count and method,
/// success rate, median |ω| error and dominant failure over axis × speed.
///
/// # Errors
/// A message when `cells.csv` cannot be parsed.
pub fn figures(cells_csv: &str) -> Result<Vec<Figure>, String> {
    let rows = parse(cells_csv)?;
    let uniq = |f: &dyn Fn(&Row) -> f64| -> Vec<f64> {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let polars = uniq(&|r| r.polar);
    let speeds = uniq(&|r| r.speed);
    let mut counts: Vec<u32> = rows.iter().map(|r| r.count).collect();
    counts.sort_unstable();
    counts.dedup();
    let methods = methods(&rows);
    let mut out = Vec::new();
    for &n in &counts {
        for m in &methods {
            let pick = |p: f64, s: f64| -> Vec<&Row> {
                rows.iter()
                    .filter(|r| r.count == n && &r.method == m && r.polar == p && r.speed == s)
                    .collect()
            };
            let mut fig = |metric: &'static str, svg: String| {
                out.push(Figure {
                    count: n,
                    method: m.clone(),
                    metric,
                    svg,
                })
            };
            fig(
                "success",
                heatmap(
                    &format!("{m}, {n} stickers: success rate"),
                    &polars,
                    &speeds,
                    |p, s| {
                        let v = pick(p, s);
                        (!v.is_empty()).then(|| {
                            let rate = v.iter().map(|r| r.success).sum::<f64>() / v.len() as f64;
                            (ramp(rate), format!("{:.0}%", 100.0 * rate))
                        })
                    },
                    "pooled over the other axes",
                ),
            );
            let rate_map = |title: &str, get: fn(&Row) -> f64, good_high: bool| {
                heatmap(
                    &format!("{m}, {n} stickers: {title}"),
                    &polars,
                    &speeds,
                    |p, s| {
                        let v = pick(p, s);
                        (!v.is_empty()).then(|| {
                            let rate = v.iter().map(|r| get(r)).sum::<f64>() / v.len() as f64;
                            let t = if good_high { rate } else { 1.0 - rate };
                            (ramp(t), format!("{:.0}%", 100.0 * rate))
                        })
                    },
                    "pooled over the other axes",
                )
            };
            fig(
                "correct",
                rate_map(
                    "correct (answered within the tolerance)",
                    |r| r.correct,
                    true,
                ),
            );
            fig(
                "wrong",
                rate_map(
                    "confidently wrong (ok, off by > 10 % or 10°)",
                    |r| r.wrong,
                    false,
                ),
            );
            fig(
                "error",
                heatmap(
                    &format!("{m}, {n} stickers: median |ω| error"),
                    &polars,
                    &speeds,
                    |p, s| {
                        let e = median(
                            pick(p, s)
                                .iter()
                                .filter_map(|r| r.error.map(f64::abs))
                                .collect(),
                        )?;
                        // log scale: 10 % → 0, 0.1 % → 1.
                        let t = (-(e.max(1e-6)).log10() - 1.0) / 2.0;
                        Some((
                            ramp(t),
                            if e >= 1.0 {
                                format!("{:.0}×", e)
                            } else {
                                format!("{:.1}%", 100.0 * e)
                            },
                        ))
                    },
                    "successful trials only",
                ),
            );
            fig(
                "failure",
                heatmap(
                    &format!("{m}, {n} stickers: dominant failure"),
                    &polars,
                    &speeds,
                    |p, s| {
                        let v = pick(p, s);
                        let mut tally: BTreeMap<&str, usize> = BTreeMap::new();
                        for r in &v {
                            *tally.entry(r.failure.as_str()).or_insert(0) += 1;
                        }
                        let (name, _) = tally.into_iter().max_by_key(|(_, c)| *c)?;
                        let colour = FAILURE_COLOURS
                            .iter()
                            .find(|(n, _)| *n == name)
                            .map(|(_, c)| *c)
                            .unwrap_or("#999");
                        Some((colour.to_string(), initials(name)))
                    },
                    "initials of the commonest failure (none: trials succeed)",
                ),
            );
        }
    }
    Ok(out)
}

fn initials(name: &str) -> String {
    if name.is_empty() {
        "none".into()
    } else {
        name.split('_').filter_map(|w| w.get(..1)).collect()
    }
}

fn methods(rows: &[Row]) -> Vec<String> {
    let mut methods: Vec<String> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method) {
            methods.push(r.method.clone());
        }
    }
    methods
}

/// Rasterises one of [`figures`]' SVGs to PNG bytes (white background, 2×
/// scale), with an embedded font (DejaVu Sans) so that the labels render
/// the same on a machine without fonts.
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
    pixmap.encode_png().map_err(|e| format!("heatmap PNG: {e}"))
}

/// The report page for a sweep's `cells.csv` and config text.
///
/// # Errors
/// A message when `cells.csv` cannot be parsed.
pub fn html(cells_csv: &str, config_toml: &str) -> Result<String, String> {
    page(cells_csv, config_toml).map(|(html, _)| html)
}

/// The report page and the [`figures`] it shows (for their PNG copies).
///
/// # Errors
/// A message when `cells.csv` cannot be parsed.
pub fn page(cells_csv: &str, config_toml: &str) -> Result<(String, Vec<Figure>), String> {
    let rows = parse(cells_csv)?;
    let methods = methods(&rows);
    let mut out = String::from(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>spinbench sweep report</title>\
         <style>body{font-family:sans-serif;margin:2em;max-width:1400px}figure{display:inline-block;margin:0.5em;vertical-align:top}\
         pre{background:#f4f4f4;padding:1em}h2{margin-top:2em}</style></head><body>",
    );
    let _ = write!(
        out,
        "<h1>spinbench sweep report</h1><p>spinbench {} · {} cell rows · methods: {}</p>",
        env!("CARGO_PKG_VERSION"),
        rows.len(),
        methods.join(", ")
    );
    out.push_str(&colour_bar(
        "0",
        "1",
        "success rate (fraction of trials whose windows mostly gave ω)",
    ));
    out.push_str(&colour_bar(
        "10%",
        "0.1%",
        "median |ω| error, log scale (yellow is better)",
    ));
    let mut last = None;
    let figs = figures(cells_csv)?;
    for f in &figs {
        if last != Some(f.count) {
            let _ = write!(out, "<h2>{} stickers</h2>", f.count);
            last = Some(f.count);
        }
        let _ = write!(out, "<figure>{}</figure>", f.svg);
    }
    out.push_str("<h2>Failure modes</h2><ul>");
    for (n, c) in FAILURE_COLOURS.iter().skip(1) {
        let _ = write!(
            out,
            r##"<li><span style="background:{c};color:#fff;padding:0 6px">{}</span> {n}</li>"##,
            initials(n)
        );
    }
    out.push_str("</ul><h2>Config</h2><pre>");
    out.push_str(&config_toml.replace('&', "&amp;").replace('<', "&lt;"));
    out.push_str("</pre></body></html>\n");
    Ok((out, figs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_has_a_heatmap_per_method_and_count() {
        let csv = "cell,polar_deg,deg_per_frame,sticker_count,method,success_rate,correct_rate,wrong_rate,speed_err_median,dominant_failure\n\
                   0,0,1,4,tls,1.0,0.9,0.0,0.01,\n0,0,1,4,paper,0.5,0.1,0.35,0.2,degenerate_fit\n1,60,1,4,tls,0.0,0.0,0.0,,too_few_frames\n1,60,1,4,paper,0.0,0.0,0.0,,axis_in_image_plane\n";
        let h = html(csv, "seed = 1").unwrap();
        assert_eq!(h.matches("<svg width=\"").count(), 2 + 5 * 2);
        assert!(h.contains("paper, 4 stickers: confidently wrong") && h.contains("35%"));
        assert!(h.contains("tls, 4 stickers: correct") && h.contains("90%"));
        assert!(
            h.contains("tls, 4 stickers: success rate")
                && h.contains("paper, 4 stickers: dominant failure")
        );
        assert!(h.contains("100%") && h.contains("1.0%") && h.contains("seed = 1"));
        assert!(html("cell\n0\n", "").is_err());
    }
}
