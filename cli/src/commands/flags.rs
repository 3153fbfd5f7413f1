//! Parsers of the commands' numeric flags, so that a value out of range is refused by the
//! command line (exit code 2, naming the flag) before anything is loaded or started.

/// A number that is finite and > 0 (`--realtime F`, `--duration S`).
pub fn positive(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite number > 0")),
        Err(e) => Err(format!("`{text}` is not a number: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::positive;

    #[test]
    fn only_finite_positive_numbers_pass() {
        assert_eq!(positive("1e-9"), Ok(1e-9));
        assert_eq!(positive("2"), Ok(2.0));
        for bad in ["0", "-1", "nan", "inf", "-0"] {
            let e = positive(bad).unwrap_err();
            assert!(e.ends_with("is not a finite number > 0"), "{bad}: {e}");
        }
        assert!(positive("fast").unwrap_err().starts_with("`fast` is not a number"));
    }
}
