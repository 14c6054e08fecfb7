//! Finds the TOML line of a field path such as `tanks[1].radius_m`, so that checks done after
//! parsing can point at the line the user must edit, like the parser's own errors do.
//!
//! This understands the subset of TOML that vehicle files use (tables, arrays of tables and
//! `key = value` lines); when a path cannot be placed it returns `None` and the message carries
//! the field path alone.

/// 1-based line number of `path` in `text`.
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let (head, key) = match path.rsplit_once('.') {
        Some((h, k)) => (Some(h), k),
        None => (None, path),
    };
    let lines: Vec<&str> = text.lines().collect();
    // Range of lines that belong to the table `head`.
    let (start, end) = match head {
        None => (0, lines.iter().position(|l| l.trim_start().starts_with('[')).unwrap_or(lines.len())),
        Some(h) => table_range(&lines, h)?,
    };
    let key_line = (start..end).find(|&i| {
        let l = lines[i].trim_start();
        l.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('='))
    });
    Some(key_line.unwrap_or(start.saturating_sub(1)) + 1)
}

/// Lines `[first, end)` of the body of table `head` (`design` or `tanks[2]`).
fn table_range(lines: &[&str], head: &str) -> Option<(usize, usize)> {
    let (name, index) = match head.split_once('[') {
        Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()?),
        None => (head, 0),
    };
    let array_header = format!("[[{name}]]");
    let table_header = format!("[{name}]");
    let mut seen = 0;
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t == array_header || t == table_header {
            if seen == index {
                let end = lines[i + 1..]
                    .iter()
                    .position(|l| l.trim_start().starts_with('['))
                    .map_or(lines.len(), |p| i + 1 + p);
                return Some((i + 1, end));
            }
            seen += 1;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::line_of;

    #[test]
    fn finds_keys_in_arrays_of_tables() {
        let text = "name = 1\n[[tanks]]\nradius_m = 1\n[[tanks]]\nmass = 2\nradius_m = 3\n[design]\nrate = 4\n";
        assert_eq!(line_of(text, "name"), Some(1));
        assert_eq!(line_of(text, "tanks[0].radius_m"), Some(3));
        assert_eq!(line_of(text, "tanks[1].radius_m"), Some(6));
        assert_eq!(line_of(text, "design.rate"), Some(8));
        // A missing key points at the table header.
        assert_eq!(line_of(text, "tanks[1].absent"), Some(4));
        assert_eq!(line_of(text, "tanks[5].radius_m"), None);
    }
}
