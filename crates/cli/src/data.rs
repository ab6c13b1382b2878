//! CSV tables for `gprl gp fit / predict`: a header row, numeric cells, one target column.

use std::io::Read;
use std::path::Path;

use anyhow::{bail, Context, Result};

/// The largest CSV file `gp fit / predict` read (64 MiB); longer inputs (or endless ones such
/// as `/dev/zero`) are refused once that much has been read.
pub const MAX_DATA_BYTES: u64 = 64 * 1024 * 1024;

/// A reader that stops with an error after [`MAX_DATA_BYTES`] bytes or at a NUL byte (binary
/// data is not CSV).
struct Bounded<R> {
    inner: R,
    read: u64,
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some(i) = buf[..n].iter().position(|&b| b == 0) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "binary data (a NUL byte at offset {}): not a CSV file",
                    self.read + i as u64
                ),
            ));
        }
        self.read += n as u64;
        if self.read > MAX_DATA_BYTES {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "larger than the {} MiB limit on data files",
                    MAX_DATA_BYTES >> 20
                ),
            ));
        }
        Ok(n)
    }
}

/// A numeric table read from CSV: column names and row-major values.
#[derive(Debug, Clone)]
pub struct Table {
    /// Column names in file order.
    pub columns: Vec<String>,
    /// Rows, each `columns.len()` long.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Read a CSV file with a header; every cell must parse as a finite number.
    pub fn read(path: &Path) -> Result<Self> {
        let file =
            std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
        if file.metadata().is_ok_and(|m| m.is_dir()) {
            bail!(
                "cannot read {}: a directory, not a CSV file",
                path.display()
            );
        }
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(Bounded {
                inner: file,
                read: 0,
            });
        let columns: Vec<String> = rdr
            .headers()
            .with_context(|| format!("{}: cannot read the header row", path.display()))?
            .iter()
            .map(str::to_string)
            .collect();
        if columns.is_empty() || columns.iter().all(|c| c.is_empty()) {
            bail!(
                "{}: empty file (a header row and at least one data row are needed)",
                path.display()
            );
        }
        for (j, c) in columns.iter().enumerate() {
            if let Some(k) = columns[..j].iter().position(|p| p == c) {
                bail!(
                    "{}: duplicate column name '{c}' (columns {} and {}): every column needs its own name",
                    path.display(),
                    k + 1,
                    j + 1
                );
            }
        }
        let mut rows = Vec::new();
        for (i, rec) in rdr.records().enumerate() {
            let line = i + 2;
            let rec =
                rec.with_context(|| format!("{}: line {line}: malformed CSV", path.display()))?;
            if rec.len() != columns.len() {
                bail!(
                    "{}: line {line}: {} cells, the header has {}",
                    path.display(),
                    rec.len(),
                    columns.len()
                );
            }
            let mut row = Vec::with_capacity(rec.len());
            for (j, cell) in rec.iter().enumerate() {
                let v: f64 = cell.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "{}: line {line}, column '{}': '{cell}' is not a number",
                        path.display(),
                        columns[j]
                    )
                })?;
                if !v.is_finite() {
                    bail!(
                        "{}: line {line}, column '{}': non-finite value '{cell}'",
                        path.display(),
                        columns[j]
                    );
                }
                row.push(v);
            }
            rows.push(row);
        }
        if rows.is_empty() {
            bail!("{}: no data rows", path.display());
        }
        Ok(Self { columns, rows })
    }

    /// Index of a named column.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.columns.iter().position(|c| c == name).ok_or_else(|| {
            anyhow::anyhow!(
                "column '{name}' not found (columns: {})",
                self.columns.join(", ")
            )
        })
    }

    /// Split into inputs (the given columns, in order) and an optional target.
    pub fn split(
        &self,
        inputs: &[String],
        target: Option<&str>,
    ) -> Result<(faer::Mat<f64>, Option<Vec<f64>>)> {
        for (j, c) in inputs.iter().enumerate() {
            if inputs[..j].contains(c) {
                bail!("input column '{c}' is listed twice");
            }
        }
        let idx: Vec<usize> = inputs
            .iter()
            .map(|c| self.column(c))
            .collect::<Result<_>>()?;
        let t = target.map(|t| self.column(t)).transpose()?;
        let x = faer::Mat::from_fn(self.rows.len(), idx.len(), |i, j| self.rows[i][idx[j]]);
        let y = t.map(|t| self.rows.iter().map(|r| r[t]).collect());
        Ok((x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, s: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("gprl_data_{}_{name}.csv", std::process::id()));
        std::fs::write(&p, s).unwrap();
        p
    }

    #[test]
    fn reads_and_splits() {
        let p = write("ok", "a,b,y\n1,2,3\n4,5,6\n");
        let t = Table::read(&p).unwrap();
        let (x, y) = t.split(&["b".into(), "a".into()], Some("y")).unwrap();
        assert_eq!((x.nrows(), x.ncols()), (2, 2));
        assert_eq!(x[(1, 0)], 5.0);
        assert_eq!(y.unwrap(), vec![3.0, 6.0]);
    }

    #[test]
    fn clear_errors() {
        let cases = [
            ("empty", "", "empty file"),
            ("norows", "a,b\n", "no data rows"),
            ("nan", "a,y\n1,NaN\n", "non-finite"),
            ("text", "a,y\n1,abc\n", "not a number"),
            ("ragged", "a,y\n1,2,3\n", "malformed"),
            ("binary", "a,y\n1,\u{0}\n", "binary data"),
            ("dup", "x1,x1,y\n1,2,3\n", "duplicate column name 'x1'"),
        ];
        for (name, body, want) in cases {
            let err = Table::read(&write(name, body)).unwrap_err();
            let msg = format!("{err:#}");
            assert!(msg.contains(want), "{name}: {msg}");
        }
        let t = Table::read(&write("cols", "a,y\n1,2\n")).unwrap();
        let msg = format!("{:#}", t.split(&["a".into()], Some("target")).unwrap_err());
        assert!(msg.contains("column 'target' not found"), "{msg}");
    }
}
