//! Flight-time lists given on the command line: `T` or `a:b:n` (n evenly spaced, ends included).

/// Parses `T` or `a:b:n`.
pub fn parse(text: &str) -> Result<Vec<f64>, String> {
    let number = |s: &str| {
        s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("`{s}` is not a number"))
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.as_slice() {
        [t] => Ok(vec![number(t)?]),
        [a, b, n] => {
            let (a, b) = (number(a)?, number(b)?);
            let n: usize = n.trim().parse().map_err(|_| format!("`{n}` is not a count"))?;
            if n < 2 || b <= a {
                return Err(format!("`{text}`: need a < b and n >= 2"));
            }
            Ok((0..n).map(|i| if i + 1 == n { b } else { a + (b - a) * i as f64 / (n - 1) as f64 }).collect())
        }
        _ => Err(format!("`{text}` is neither a time nor a:b:n")),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn parses_single_and_ranges() {
        assert_eq!(super::parse("12.5").unwrap(), vec![12.5]);
        assert_eq!(super::parse("0:10:3").unwrap(), vec![0.0, 5.0, 10.0]);
        assert!(super::parse("10:0:3").is_err());
        assert!(super::parse("a").is_err());
    }
}
