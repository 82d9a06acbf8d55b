//! Numbers in messages, for people: the shortest exact decimal at ordinary magnitudes, the
//! exponent form beyond them (`-1e300`, not three hundred digits; `1e-300`, not `0.000...`).

/// `x` as a message shows it.
pub fn number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn huge_and_tiny_numbers_read_in_exponent_form() {
        assert_eq!(number(-1e300), "-1e300");
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(4e302), "4e302");
        assert_eq!(number(0.45), "0.45");
        assert_eq!(number(-0.2), "-0.2");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(f64::NEG_INFINITY), "-inf");
    }
}
