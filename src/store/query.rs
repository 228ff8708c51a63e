//! The read-only SQL gateway of the `sql` command: one statement, checked
//! to be read-only before SQLite sees it.

use super::*;

/// The answer to [`Store::query_readonly`], every value as text.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct QueryTable {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows; NULL is the empty string, reals use Rust's `Display`, blobs are
    /// `x'hex'`.
    pub rows: Vec<Vec<String>>,
}

impl Store {
    /// Runs one read-only SQL statement and returns its result as text.
    /// Refused before anything executes: more than one statement, ATTACH and
    /// DETACH, statements not starting with SELECT, WITH, VALUES, EXPLAIN or
    /// PRAGMA, statements SQLite does not report read-only
    /// (`sqlite3_stmt_readonly`), and PRAGMA assignments (`PRAGMA x = v`).
    /// Use it on a store from [`Store::open_readonly`] so the connection cannot
    /// write either.
    pub fn query_readonly(&self, sql: &str) -> Result<QueryTable> {
        let mut batch = Batch::new(&self.conn, sql);
        let Some(mut stmt) = batch.next().ctx(self, "sql")? else {
            return Err(StoreError::EmptyQuery);
        };
        // Anything after the first statement but whitespace, `;` and comments.
        if !matches!(batch.next(), Ok(None)) {
            return Err(StoreError::MultipleStatements);
        }
        let (keyword, rest) = first_keyword(sql);
        match keyword.as_str() {
            "ATTACH" | "DETACH" => return Err(StoreError::Attach),
            "SELECT" | "WITH" | "VALUES" | "EXPLAIN" => {}
            "PRAGMA" if !rest.contains('=') => {}
            _ => return Err(StoreError::NotReadOnly),
        }
        if !stmt.readonly() {
            return Err(StoreError::NotReadOnly);
        }
        let columns: Vec<String> = stmt.column_names().into_iter().map(String::from).collect();
        let mut rows = stmt.query([]).ctx(self, "sql")?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().ctx(self, "sql")? {
            let mut cells = Vec::with_capacity(columns.len());
            for i in 0..columns.len() {
                cells.push(match row.get_ref(i).ctx(self, "sql")? {
                    ValueRef::Null => String::new(),
                    ValueRef::Integer(v) => v.to_string(),
                    ValueRef::Real(v) => v.to_string(),
                    ValueRef::Text(t) => String::from_utf8_lossy(t).into_owned(),
                    ValueRef::Blob(b) => {
                        let mut s = String::with_capacity(3 + 2 * b.len());
                        s.push_str("x'");
                        for byte in b {
                            let _ = write!(s, "{byte:02x}");
                        }
                        s.push('\'');
                        s
                    }
                });
            }
            out.push(cells);
        }
        Ok(QueryTable { columns, rows: out })
    }
}

/// The first keyword of `sql` (upper case) after whitespace, `;` and
/// comments, and the text after it.
pub(super) fn first_keyword(sql: &str) -> (String, &str) {
    let mut s = sql;
    loop {
        s = s.trim_start_matches(|c: char| c.is_whitespace() || c == ';');
        if let Some(rest) = s.strip_prefix("--") {
            s = rest.split_once('\n').map_or("", |(_, r)| r);
        } else if let Some(rest) = s.strip_prefix("/*") {
            s = rest.split_once("*/").map_or("", |(_, r)| r);
        } else {
            break;
        }
    }
    let end = s
        .find(|c: char| !c.is_ascii_alphabetic())
        .unwrap_or(s.len());
    (s[..end].to_ascii_uppercase(), &s[end..])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_keyword_skips_comments() {
        assert_eq!(first_keyword(" -- x\n /* y */ select 1").0, "SELECT");
        assert_eq!(first_keyword(";attach 'x' as y").0, "ATTACH");
        assert_eq!(
            first_keyword("PRAGMA user_version=5"),
            ("PRAGMA".into(), " user_version=5")
        );
    }
}
