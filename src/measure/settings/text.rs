//! The text of the flags that take more than one number: a radius range,
//! a point, a tolerance.

use crate::measure::Tolerance;

/// `MIN:MAX` pixels, 0 < MIN <= MAX (`--radius-px`).
///
/// # Errors
/// Text that is not two such numbers.
pub fn parse_radius_range(s: &str) -> Result<(f64, f64), String> {
    let v: Result<Vec<f64>, _> = s.split(':').map(|x| x.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([a, b]) if *a > 0.0 && b >= a => Ok((*a, *b)),
        Ok([_, _]) => Err(format!("{s}: expected 0 < MIN <= MAX")),
        _ => Err(format!("{s}: expected MIN:MAX in pixels")),
    }
}

/// `X,Y` pixels, two finite numbers (`--principal-px`).
///
/// # Errors
/// Text that is not two such numbers.
pub fn parse_point(s: &str) -> Result<(f64, f64), String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([x, y]) if x.is_finite() && y.is_finite() => Ok((*x, *y)),
        _ => Err(format!("{s}: expected X,Y in pixels")),
    }
}

/// `P%,Ddeg` (or `none`: every answer ok), as `--tolerance` takes it.
///
/// # Errors
/// Text of another shape, or a bound that is not > 0.
pub fn parse_tolerance(text: &str) -> Result<Option<Tolerance>, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let bad = || format!("--tolerance wants P%,Ddeg (e.g. 5%,5deg) or none, got {text:?}");
    let (w, a) = text.split_once(',').ok_or_else(bad)?;
    let number = |t: &str, unit: &str| -> Result<f64, String> {
        t.trim()
            .strip_suffix(unit)
            .ok_or_else(bad)?
            .trim()
            .parse()
            .map_err(|_| bad())
    };
    let (w, a) = (number(w, "%")?, number(a, "deg")?);
    if !(w > 0.0 && w.is_finite() && a > 0.0 && a.is_finite()) {
        return Err(bad());
    }
    Ok(Some(Tolerance {
        omega_rel: w / 100.0,
        axis_deg: a,
    }))
}
