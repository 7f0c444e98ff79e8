//! A CSV file that ends inside a row — no line break after its last row, as an interrupted copy or download leaves
//! it — may have lost the end of that row's last number (`13.56` read as `1`), which no parser can tell from a
//! value. The importers therefore read a file only up to its last line break and report the rest: "ends inside
//! a row (truncated?)", naming the file and the data row, and drop that row.

/// `text` up to and including its last line break, and whether a partial last row was cut off. A text that is
/// empty or ends with a line break is whole; one without any line break is a header at most and is kept (the
/// header check of the importer then says what is missing).
pub fn complete_rows(text: &str) -> (&str, bool) {
    if text.is_empty() || text.ends_with('\n') {
        return (text, false);
    }
    match text.rfind('\n') {
        Some(i) => (&text[..=i], true),
        None => (text, false),
    }
}

/// The warning for a file whose data row `row` (1-based) was cut off.
pub fn message() -> String {
    crate::ingest::csv::TRUNCATED_ROW.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_partial_last_row_is_cut_off() {
        assert_eq!(complete_rows("a,b\n1,2\n3,1"), ("a,b\n1,2\n", true));
        assert_eq!(complete_rows("a,b\n1,2\n"), ("a,b\n1,2\n", false));
        assert_eq!(complete_rows("a,b\r\n1,2\r\n"), ("a,b\r\n1,2\r\n", false));
        assert_eq!(complete_rows(""), ("", false));
        assert_eq!(complete_rows("a,b"), ("a,b", false));
    }
}
