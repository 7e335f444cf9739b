//! The report's interactive map: every `cells.csv` row embedded as JSON and
//! a small inline script (no network, no libraries) that draws axis angle ×
//! speed for any method, metric and slice of the other swept dimensions
//! (each one value, or all pooled). The initial selection can come from the
//! page address (`report.html#method=tls&metric=wrong&count=20`), so a
//! slice can be linked to.

use std::fmt::Write;

use crate::tables::CellRow;

use super::svg::{FAILURE_COLOURS, esc, initials};

/// The metrics the map can show: key, label.
pub(crate) const METRICS: [(&str, &str); 6] = [
    ("correct", "correct (answered within the tolerance)"),
    ("answered", "answered (most windows gave ω)"),
    (
        "wrong",
        "confidently wrong (ok, off by > 10 % or 10°, or outside 99 %)",
    ),
    ("omega", "median |ω| error of answered trials"),
    ("axis", "median axis error of answered trials"),
    ("failure", "commonest failure of unanswered trials"),
];

/// The rows as the script's JSON: methods and failure names once, then
/// one array per row.
fn data(rows: &[CellRow], rpm_per_deg: f64) -> String {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let num = |x: Option<f64>| x.map(|v| format!("{v}")).unwrap_or_else(|| "null".into());
    let mut s = format!(
        "{{\"rpm_per_deg\":{rpm_per_deg},\"methods\":[{}],\"failures\":[{}],\"rows\":[",
        methods
            .iter()
            .map(|m| format!("\"{}\"", m.replace('"', "")))
            .collect::<Vec<_>>()
            .join(","),
        rows.first()
            .map(|r| r.failure_counts())
            .unwrap_or_default()
            .iter()
            .map(|(n, _)| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(",")
    );
    for (i, r) in rows.iter().enumerate() {
        let k = |rate: f64| (rate * r.trials as f64).round() as usize;
        let _ = write!(
            s,
            "{}[{},{},{},{},{},{},{},{},{},{},{},{},{},{},[{}]]",
            if i > 0 { "," } else { "" },
            r.key.polar_deg,
            r.key.deg_per_frame,
            r.key.sticker_count,
            r.key.sticker_size,
            r.key.radius_px,
            r.key.noise_dn,
            r.key.window,
            methods.iter().position(|m| *m == r.method).unwrap_or(0),
            r.trials,
            k(r.answered_rate),
            k(r.correct_rate),
            k(r.wrong_rate),
            num(r.omega_err_median),
            num(r.axis_err_median_deg),
            r.failure_counts()
                .iter()
                .map(|(_, c)| c.to_string())
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    s.push_str("]}");
    // Safe inside a <script> element.
    s.replace("</", "<\\/")
}

fn select(id: &str, label: &str, options: &[(String, String)]) -> String {
    let mut s = format!("<label>{label} <select id=\"s-{id}\">");
    for (v, t) in options {
        let _ = write!(s, "<option value=\"{}\">{}</option>", esc(v), esc(t));
    }
    s.push_str("</select></label> ");
    s
}

fn values<T: PartialOrd + Copy + std::fmt::Display>(
    rows: &[CellRow],
    f: impl Fn(&CellRow) -> T,
) -> Vec<(String, String)> {
    let mut v: Vec<T> = Vec::new();
    for r in rows {
        if !v.contains(&f(r)) {
            v.push(f(r));
        }
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let mut out = vec![("all".to_string(), "all (pooled)".to_string())];
    out.extend(v.iter().map(|x| (x.to_string(), x.to_string())));
    out
}

/// The map section: selectors, the map, its legend, the data and script.
pub fn section(rows: &[CellRow], rpm_per_deg: f64) -> String {
    let mut methods: Vec<(String, String)> = Vec::new();
    for r in rows {
        if !methods.iter().any(|(m, _)| *m == r.method) {
            methods.push((r.method.clone(), r.method.clone()));
        }
    }
    // `auto` first when swept: the method the summary speaks of.
    if let Some(i) = methods.iter().position(|(m, _)| m == "auto") {
        let a = methods.remove(i);
        methods.insert(0, a);
    }
    let metrics: Vec<(String, String)> = METRICS
        .iter()
        .map(|(k, l)| (k.to_string(), l.to_string()))
        .collect();
    let mut s = String::from(
        "<section id=\"maps\"><h2>Maps</h2><p>Axis angle × speed for one method and metric; every other swept dimension is one value or pooled (rates over all pooled trials, errors as the median of the cells' medians). Hover a cell for its counts.</p><form id=\"sel\">",
    );
    s.push_str(&select("method", "method", &methods));
    s.push_str(&select("metric", "metric", &metrics));
    s.push_str(&select(
        "count",
        "stickers",
        &values(rows, |r| r.key.sticker_count),
    ));
    s.push_str(&select(
        "size",
        "sticker size (× diameter)",
        &values(rows, |r| r.key.sticker_size),
    ));
    s.push_str(&select(
        "radius",
        "radius (px)",
        &values(rows, |r| r.key.radius_px),
    ));
    s.push_str(&select(
        "noise",
        "noise (DN)",
        &values(rows, |r| r.key.noise_dn),
    ));
    s.push_str(&select(
        "window",
        "window (frames)",
        &values(rows, |r| r.key.window),
    ));
    s.push_str("</form><p id=\"slice\"></p><div class=\"mapwrap\"><div id=\"map\"></div><div id=\"legend\"></div></div>");
    let _ = write!(
        s,
        "<script id=\"cells\" type=\"application/json\">{}</script>",
        data(rows, rpm_per_deg)
    );
    let colours: Vec<String> = FAILURE_COLOURS
        .iter()
        .map(|(n, c)| format!("[\"{n}\",\"{c}\",\"{}\"]", initials(n)))
        .collect();
    let _ = write!(
        s,
        "<script>var FAILURE_COLOURS=[{}];{}</script></section>",
        colours.join(","),
        SCRIPT
    );
    s
}

/// The map's script: pools the selected rows per (axis angle, speed) and
/// draws a table coloured like the PNG heatmaps.
const SCRIPT: &str = r#"
(function () {
  var D = JSON.parse(document.getElementById('cells').textContent);
  var R = D.rows, rpm = D.rpm_per_deg;
  var AX = [['count', 2], ['size', 3], ['radius', 4], ['noise', 5], ['window', 6]];
  function $(id) { return document.getElementById(id); }
  function uniq(i) {
    var v = [];
    R.forEach(function (r) { if (v.indexOf(r[i]) < 0) v.push(r[i]); });
    return v.sort(function (a, b) { return a - b; });
  }
  var P = uniq(0), S = uniq(1);
  function ramp(t) {
    var st = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    t = Math.max(0, Math.min(1, t));
    var x = t * 4, i = Math.min(3, Math.floor(x)), f = x - i, a = st[i], b = st[i + 1];
    return 'rgb(' + [0, 1, 2].map(function (k) { return Math.round(a[k] + (b[k] - a[k]) * f); }).join(',') + ')';
  }
  function ink(c) {
    var m = c.match(/\d+/g), h = c.charAt(0) === '#';
    var v = h ? [1, 3, 5].map(function (i) { return parseInt(c.substr(i, 2), 16); }) : m.map(Number);
    return 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2] > 140 ? '#000' : '#fff';
  }
  function median(v) {
    // As crate::stats::median: the mean of the middle two of an even count.
    if (!v.length) return null;
    v.sort(function (a, b) { return a - b; });
    var h = (v.length - 1) / 2;
    return (v[Math.floor(h)] + v[Math.ceil(h)]) / 2;
  }
  function pct(x) { return Math.round(100 * x) + '%'; }
  function legend(metric) {
    if (metric === 'failure') {
      return '<b>commonest failure</b><ul>' + FAILURE_COLOURS.map(function (f) {
        return '<li><span class="sw" style="background:' + f[1] + '"></span>' + f[2] + ': ' + (f[0] || 'answered (no failure)') + '</li>';
      }).join('') + '</ul>';
    }
    var lo = '0%', hi = '100%', what = 'share of trials';
    if (metric === 'wrong') { lo = '100%'; hi = '0%'; what = 'share confidently wrong (yellow: none)'; }
    if (metric === 'omega') { lo = '10%'; hi = '0.1%'; what = 'median |ω| error, log scale'; }
    if (metric === 'axis') { lo = '10°'; hi = '0.1°'; what = 'median axis error, log scale'; }
    var bar = '';
    for (var i = 0; i < 20; i++) bar += '<span class="bar" style="background:' + ramp(i / 19) + '"></span>';
    return '<b>' + what + '</b><div>' + lo + ' ' + bar + ' ' + hi + '</div>';
  }
  function draw() {
    var m = D.methods.indexOf($('s-method').value), metric = $('s-metric').value, f = {};
    var slice = [$('s-method').value];
    AX.forEach(function (a) {
      var v = $('s-' + a[0]).value;
      f[a[1]] = v === 'all' ? null : parseFloat(v);
      slice.push(a[0] + ' ' + (v === 'all' ? 'pooled' : v));
    });
    var h = '<table class="map"><tr><th>axis \\ speed</th>';
    S.forEach(function (s) { h += '<th>' + s + ' °/frame<br><small>' + Math.round(s * rpm) + ' rpm</small></th>'; });
    h += '</tr>';
    P.forEach(function (p) {
      h += '<tr><th>' + p + '°</th>';
      S.forEach(function (s) {
        var n = 0, a = 0, c = 0, w = 0, oe = [], ae = [], fails = D.failures.map(function () { return 0; });
        R.forEach(function (r) {
          if (r[7] !== m || r[0] !== p || r[1] !== s) return;
          for (var k in f) if (f[k] !== null && r[k] !== f[k]) return;
          n += r[8]; a += r[9]; c += r[10]; w += r[11];
          if (r[12] !== null) oe.push(r[12]);
          if (r[13] !== null) ae.push(r[13]);
          r[14].forEach(function (x, i) { fails[i] += x; });
        });
        var col = '#ddd', label = '–';
        if (n > 0) {
          if (metric === 'correct') { col = ramp(c / n); label = pct(c / n); }
          if (metric === 'answered') { col = ramp(a / n); label = pct(a / n); }
          if (metric === 'wrong') { col = ramp(1 - w / n); label = pct(w / n); }
          if (metric === 'omega' || metric === 'axis') {
            var e = median(metric === 'omega' ? oe : ae);
            if (e !== null) {
              var x = metric === 'omega' ? e : e / 100;
              col = ramp((-Math.log10(Math.max(x, 1e-6)) - 1) / 2);
              label = metric === 'omega' ? (100 * e).toFixed(1) + '%' : e.toFixed(1) + '°';
            }
          }
          if (metric === 'failure') {
            var best = -1, bi = -1;
            fails.forEach(function (x, i) { if (x > best) { best = x; bi = i; } });
            var name = best > 0 ? D.failures[bi] : '';
            FAILURE_COLOURS.forEach(function (fc) { if (fc[0] === name) { col = fc[1]; label = fc[2]; } });
          }
        }
        var tip = n + ' trials: ' + a + ' answered, ' + c + ' correct, ' + w + ' confidently wrong';
        h += '<td style="background:' + col + ';color:' + ink(col) + '" title="' + tip + '" data-trials="' + n + '">' + label + '</td>';
      });
      h += '</tr>';
    });
    $('map').innerHTML = h + '</table>';
    $('legend').innerHTML = legend(metric);
    $('slice').textContent = 'showing ' + $('s-metric').selectedOptions[0].text + ' — ' + slice.join(', ');
  }
  (location.hash || '').replace(/^#/, '').split('&').forEach(function (kv) {
    var p = kv.split('='), el = $('s-' + p[0]);
    if (el && p.length === 2) el.value = decodeURIComponent(p[1]);
  });
  ['method', 'metric'].concat(AX.map(function (a) { return a[0]; })).forEach(function (k) {
    $('s-' + k).addEventListener('change', draw);
  });
  draw();
})();
"#;
