//! Rainflow cycle counting of a load (or any) history, ASTM E1049-85
//! (reapproved 2017), clause 5.4.4 (the three-point method with the residue
//! counted as half cycles).
//!
//! 1. Reversals (clause 5.4.1, first and last points kept). With a gate
//!    G > 0 a reversal counts once the signal has moved more than G back
//!    from it, and the first reversal starts the first excursion beyond G
//!    (our choice; the standard has no gate).
//! 2. Clause 5.4.4, steps 1-6: with X the range of the newest two points on
//!    the stack and Y the two before, while X >= Y: if Y holds the start S,
//!    count Y as a half cycle and drop its first point; else count Y as one
//!    cycle and drop both. Each range left is a half cycle.
//!
//! Each cycle carries its range, its mean (the mid-point of its two
//! reversals) and its count (0.5 or 1).

use serde::Serialize;

/// One counted cycle or half cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RainflowCycle {
    /// Peak-to-valley range, in the history's unit.
    pub range: f64,
    /// Mean of the two reversals, in the history's unit.
    pub mean: f64,
    /// 1 for a full cycle, 0.5 for a half cycle.
    pub count: f64,
}

/// The reversals of `history` (clause 5.4.1), with hysteresis `gate`
/// (0: every change of direction). Non-finite values are skipped.
pub fn reversals(history: &[f64], gate: f64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let mut it = history.iter().copied().filter(|v| v.is_finite());
    let Some(first) = it.next() else {
        return out;
    };
    // Until the first excursion beyond the gate, the range seen so far; then
    // the running extreme since the last reversal and the direction.
    let (mut lo, mut hi) = (first, first);
    let mut extreme = first;
    let mut dir = 0i8;
    for v in it {
        match dir {
            0 => {
                lo = lo.min(v);
                hi = hi.max(v);
                if v == hi && v - lo > gate && v > lo {
                    out.push(lo);
                    dir = 1;
                    extreme = v;
                } else if v == lo && hi - v > gate && v < hi {
                    out.push(hi);
                    dir = -1;
                    extreme = v;
                }
            }
            1 => {
                if v > extreme {
                    extreme = v;
                } else if extreme - v > gate && v < extreme {
                    out.push(extreme);
                    dir = -1;
                    extreme = v;
                }
            }
            _ => {
                if v < extreme {
                    extreme = v;
                } else if v - extreme > gate && v > extreme {
                    out.push(extreme);
                    dir = 1;
                    extreme = v;
                }
            }
        }
    }
    out.push(if dir == 0 { first } else { extreme });
    out
}

/// Rainflow counting of `history` (clause 5.4.4) with reversal gate `gate`.
pub fn rainflow(history: &[f64], gate: f64) -> Vec<RainflowCycle> {
    let points = reversals(history, gate);
    let mut cycles = Vec::new();
    let mut stack: Vec<f64> = Vec::with_capacity(points.len());
    let cycle = |a: f64, b: f64, count: f64| RainflowCycle {
        range: (a - b).abs(),
        mean: 0.5 * (a + b),
        count,
    };
    for p in points {
        stack.push(p);
        while stack.len() >= 3 {
            let n = stack.len();
            let x = (stack[n - 1] - stack[n - 2]).abs();
            let y = (stack[n - 2] - stack[n - 3]).abs();
            if x < y {
                break;
            }
            if n == 3 {
                // Y holds the starting point: a half cycle, S moves on.
                cycles.push(cycle(stack[0], stack[1], 0.5));
                stack.remove(0);
            } else {
                cycles.push(cycle(stack[n - 3], stack[n - 2], 1.0));
                stack.drain(n - 3..n - 1);
            }
        }
    }
    for w in stack.windows(2) {
        cycles.push(cycle(w[0], w[1], 0.5));
    }
    cycles
}

/// `cycles` with range and mean put in bins of `width`: the range to its
/// bin's upper edge, `ceil(range / width) * width` (the convention of the
/// Python `rainflow` package's `binsize`), the mean to its bin's centre,
/// `(floor(mean / width) + 0.5) * width`.
pub fn bin_cycles(cycles: &[RainflowCycle], width: f64) -> Vec<RainflowCycle> {
    cycles
        .iter()
        .map(|c| RainflowCycle {
            range: (c.range / width).ceil() * width,
            mean: ((c.mean / width).floor() + 0.5) * width,
            count: c.count,
        })
        .collect()
}

/// Why a history could not be read from a CSV file.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed CSV record.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: String,
        /// The cause.
        source: csv::Error,
    },
    /// The header row has no such column.
    #[error("{path}: no column `{column}` in the header (columns: {have})")]
    NoColumn {
        /// The file.
        path: String,
        /// The column asked for.
        column: String,
        /// The header's columns.
        have: String,
    },
    /// A cell is not a number.
    #[error("{path}, line {line}, column `{column}`: `{cell}` is not a number")]
    Cell {
        /// The file.
        path: String,
        /// 1-based line.
        line: u64,
        /// The column.
        column: String,
        /// The cell's text.
        cell: String,
    },
}

/// The values of column `column` (by its header name) of CSV file `path`,
/// in file order. Empty cells are skipped; anything else that is not a
/// number is an error naming the line.
pub fn read_column(path: &std::path::Path, column: &str) -> Result<Vec<f64>, HistoryError> {
    let p = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| HistoryError::Io {
        path: p.clone(),
        source,
    })?;
    let mut rd = csv::ReaderBuilder::new().flexible(true).from_reader(file);
    let csv_err = |source| HistoryError::Csv {
        path: p.clone(),
        source,
    };
    let header = rd.headers().map_err(csv_err)?.clone();
    let Some(idx) = header.iter().position(|h| h.trim() == column) else {
        return Err(HistoryError::NoColumn {
            path: p.clone(),
            column: column.into(),
            have: header.iter().collect::<Vec<_>>().join(", "),
        });
    };
    let mut out = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(csv_err)?;
        let cell = rec.get(idx).unwrap_or("").trim();
        if cell.is_empty() {
            continue;
        }
        let v: f64 = cell.parse().map_err(|_| HistoryError::Cell {
            path: p.clone(),
            line: rec.position().map_or(0, |pos| pos.line()),
            column: column.into(),
            cell: cell.into(),
        })?;
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ASTM E1049-85 figure 6 and table 4 (the rainflow example): the
    /// history -2, 1, -3, 5, -1, 3, -4, 4, -2 counts range 3: 0.5, range 4:
    /// 1.5, range 6: 0.5, range 8: 1.0, range 9: 0.5.
    #[test]
    fn astm_e1049_worked_example() {
        let h = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
        let c = rainflow(&h, 0.0);
        let mut by_range = std::collections::BTreeMap::<i64, f64>::new();
        for x in &c {
            *by_range.entry(x.range as i64).or_default() += x.count;
        }
        let want: Vec<(i64, f64)> = vec![(3, 0.5), (4, 1.5), (6, 0.5), (8, 1.0), (9, 0.5)];
        assert_eq!(by_range.into_iter().collect::<Vec<_>>(), want);
        // Table 4's events: one full cycle E-F (range 4 about mean 1); the
        // half cycles A-B, B-C, C-D, D-G, G-H and H-I.
        let full: Vec<(f64, f64)> = c
            .iter()
            .filter(|x| x.count == 1.0)
            .map(|x| (x.range, x.mean))
            .collect();
        assert_eq!(full, [(4.0, 1.0)]);
        let halves: Vec<(f64, f64)> = c
            .iter()
            .filter(|x| x.count == 0.5)
            .map(|x| (x.range, x.mean))
            .collect();
        assert_eq!(
            halves,
            [
                (3.0, -0.5),
                (4.0, -1.0),
                (8.0, 1.0),
                (9.0, 0.5),
                (8.0, 0.0),
                (6.0, 1.0)
            ]
        );
    }

    #[test]
    fn reversals_drop_plateaus_and_monotone_runs_and_honour_the_gate() {
        let h = [0.0, 1.0, 2.0, 2.0, 1.5, 1.9, 0.0, 3.0];
        assert_eq!(reversals(&h, 0.0), [0.0, 2.0, 1.5, 1.9, 0.0, 3.0]);
        assert_eq!(reversals(&h, 0.5), [0.0, 2.0, 0.0, 3.0]);
        assert!(reversals(&[], 0.0).is_empty());
        assert_eq!(reversals(&[1.0, 1.0], 0.0), [1.0]);
    }

    #[test]
    fn counts_add_up_to_half_the_reversal_ranges() {
        // Every reversal-to-reversal segment is in exactly one (half) cycle:
        // sum(count * 2 ) over cycles = number of segments.
        let h: Vec<f64> = (0..500)
            .map(|i| ((i * 7919 % 1000) as f64 / 100.0) - 5.0)
            .collect();
        let r = reversals(&h, 0.0);
        let c = rainflow(&h, 0.0);
        let half_cycles: f64 = c.iter().map(|x| 2.0 * x.count).sum();
        assert_eq!(half_cycles as usize, r.len() - 1);
    }

    #[test]
    fn bins_are_upper_edges_for_range_and_centres_for_mean() {
        let c = [RainflowCycle {
            range: 3.2,
            mean: -0.4,
            count: 1.0,
        }];
        let b = bin_cycles(&c, 1.0);
        assert_eq!((b[0].range, b[0].mean, b[0].count), (4.0, -0.5, 1.0));
    }
}
