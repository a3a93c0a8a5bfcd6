//! A results CSV (`ROLE.csv`, or the `.tmp` a killed process left) read as numeric
//! columns by name: what `teleop run`'s join and the timing replay read.

use std::collections::HashMap;
use std::path::Path;

/// A CSV file as columns by name (an empty field reads as NaN).
pub(crate) struct Table {
    columns: HashMap<String, usize>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    pub(crate) fn read(path: &Path) -> Result<Self, String> {
        let (text, _partial) = crate::atomic_file::read_partial(path)
            .map_err(|e| format!("cannot read {} (nor its .tmp): {e}", path.display()))?;
        let mut lines = text.lines();
        let header = lines
            .next()
            .ok_or_else(|| format!("{} is empty", path.display()))?;
        let columns = header
            .split(',')
            .enumerate()
            .map(|(i, c)| (c.to_string(), i))
            .collect();
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            let row = line
                .split(',')
                .map(|f| {
                    if f.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        f.parse::<f64>()
                    }
                })
                .collect::<Result<Vec<f64>, _>>()
                .map_err(|e| format!("{} line {}: {e}", path.display(), n + 2))?;
            rows.push(row);
        }
        Ok(Self { columns, rows })
    }

    /// Its rows, in file order.
    pub(crate) fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    pub(crate) fn col(&self, name: &str) -> Result<usize, String> {
        self.columns
            .get(name)
            .copied()
            .ok_or_else(|| format!("column {name} missing"))
    }

    pub(crate) fn cols<const M: usize>(&self, prefix: &str) -> Result<[usize; M], String> {
        let mut out = [0; M];
        for (j, c) in out.iter_mut().enumerate() {
            *c = self.col(&format!("{prefix}_{}", j + 1))?;
        }
        Ok(out)
    }

    /// Rows by tick index `k`.
    pub(crate) fn by_tick(&self) -> Result<HashMap<u64, &Vec<f64>>, String> {
        let k = self.col("k")?;
        Ok(self.rows.iter().map(|r| (r[k] as u64, r)).collect())
    }
}
