//! Is an imported curve in loading order? `analyze` fits the modulus and
//! the offset line on the rows as they come, so rows in another order give
//! a wrong Rp0.2 with no warning (shuffled rows gave 135.6 MPa for a true
//! 154.1). A foreign CSV has no time column we can trust to sort by, so a
//! curve not in loading order is refused, and the message says why.

/// Checks that `strain` reads like a monotonic loading curve (tensile test
/// to fracture, with noise and the odd unload): the strain must vary, must
/// not end lower than it started by more than half its span (reversed
/// rows), and its decreases from row to row must not add up to more than
/// twice its span (shuffled rows: for n rows they add up to about n/3
/// spans; a noisy monotonic curve's add up to a small fraction of one).
pub fn check_loading_order(strain: &[f64]) -> Result<(), String> {
    let finite: Vec<f64> = strain.iter().copied().filter(|v| v.is_finite()).collect();
    let (Some(&first), Some(&last)) = (finite.first(), finite.last()) else {
        return Ok(());
    };
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = hi - lo;
    if finite.len() >= 2 && span <= 0.0 {
        return Err(format!(
            "the strain does not vary (all {} rows have strain {first}): nothing to fit",
            finite.len()
        ));
    }
    if last < first - 0.5 * span {
        return Err(format!(
            "the strain falls from {first} in the first row to {last} in the last: the rows are not in loading order (reversed?); sort them by time first"
        ));
    }
    let falling: f64 = finite.windows(2).map(|w| (w[0] - w[1]).max(0.0)).sum();
    if falling > 2.0 * span {
        return Err(format!(
            "the strain goes down by {:.1} times its whole span from row to row: the rows are not in loading order (shuffled?); sort them by time first",
            falling / span
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_noisy_and_unloaded_curves_pass_shuffled_and_reversed_do_not() {
        let n = 2000;
        let up: Vec<f64> = (0..n)
            .map(|i| i as f64 * 1e-5 + 2e-6 * ((i * 7919 % 13) as f64 - 6.0))
            .collect();
        assert_eq!(check_loading_order(&up), Ok(()));
        // One unload to zero and a reload.
        let mut cyc: Vec<f64> = (0..500).map(|i| i as f64 * 1e-5).collect();
        cyc.extend((0..500).map(|i| 5e-3 - i as f64 * 1e-5));
        cyc.extend((0..1000).map(|i| i as f64 * 1e-5));
        assert_eq!(check_loading_order(&cyc), Ok(()));
        let mut down = up.clone();
        down.reverse();
        assert!(check_loading_order(&down).unwrap_err().contains("reversed"));
        // A fixed permutation (i * 7 mod n with n coprime to 7).
        let shuffled: Vec<f64> = (0..n).map(|i| up[i * 7 % n]).collect();
        assert!(
            check_loading_order(&shuffled)
                .unwrap_err()
                .contains("shuffled")
        );
        assert!(
            check_loading_order(&[0.01; 28])
                .unwrap_err()
                .contains("does not vary")
        );
    }
}
