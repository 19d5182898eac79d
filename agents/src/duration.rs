//! Durations as people type them: `300`, `300s`, `5min`, `1.5h` (the one syntax of every time
//! option of `arson` and `arson-agent`).

/// A text that is not a duration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0:?} is not a duration: use seconds with an optional unit, e.g. 300, 300s, 5min, 1.5h")]
pub struct NotADuration(pub String);

/// Parses a duration in seconds: a non-negative finite number with an optional unit `s`, `min`
/// or `h`.
pub fn parse_duration_s(text: &str) -> Result<f64, NotADuration> {
    let t = text.trim();
    let (number, scale) = if let Some(n) = t.strip_suffix("min") {
        (n, 60.0)
    } else if let Some(n) = t.strip_suffix('h') {
        (n, 3600.0)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0)
    } else {
        (t, 1.0)
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v * scale),
        _ => Err(NotADuration(text.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_take_seconds_minutes_and_hours() {
        assert_eq!(parse_duration_s("300"), Ok(300.0));
        assert_eq!(parse_duration_s("300s"), Ok(300.0));
        assert_eq!(parse_duration_s("5min"), Ok(300.0));
        assert_eq!(parse_duration_s(" 1.5h "), Ok(5400.0));
        for bad in ["", "-1", "5 parsecs", "inf", "NaNs", "1e400"] {
            assert!(parse_duration_s(bad).is_err(), "{bad}");
        }
    }
}
