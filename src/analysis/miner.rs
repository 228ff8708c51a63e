//! Miner's damage sum of a rainflow histogram of load against a specimen's
//! S-N curve: Palmgren-Miner linear damage, D = sum n_i / N_f,i (Miner,
//! "Cumulative damage in fatigue", J. Appl. Mech. 12, 1945, A159-A164).
//!
//! - S-N: Basquin sigma_ar = sigma_f' (2 N_f)^b with the specimen's
//!   `fatigue_strength_coefficient_mpa` and `fatigue_strength_exponent`.
//! - Mean stress by Smith, Watson and Topper (J. Materials 5(4), 1970,
//!   767-778): sigma_ar = sqrt(sigma_max sigma_a), sigma_max = sigma_m +
//!   sigma_a; a cycle with sigma_max <= 0 does no damage. The specimen
//!   model's own correction (`specimen::material`); why not Goodman: see
//!   docs/guide/blocks-spectrum-rainflow.md, "The streaming count".
//! - Stresses are the load over S0. A cycle counts 1/N_f, a half cycle
//!   1/(2 N_f) (ASTM E1049-85's half cycles).

use super::RainflowCycle;

/// The Miner sum of `bins` (range and mean in kN, count in cycles) on a
/// specimen of section `area_mm2` with Basquin's `sf_mpa` and `b` (< 0).
pub fn miner_damage(bins: &[RainflowCycle], area_mm2: f64, sf_mpa: f64, b: f64) -> f64 {
    bins.iter()
        .map(|c| {
            let sa = 0.5 * c.range * 1e3 / area_mm2;
            let smax = c.mean * 1e3 / area_mm2 + sa;
            if sa <= 0.0 || smax <= 0.0 {
                return 0.0;
            }
            let sar = (smax * sa).sqrt();
            let n_f = 0.5 * (sar / sf_mpa).powf(1.0 / b);
            c.count / n_f
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_fully_reversed_cycle_at_sigma_f_is_half_a_life() {
        // At sigma_ar = sigma_f', 2 N_f = 1: one cycle is two lives' worth.
        let area = 100.0;
        let c = RainflowCycle {
            range: 2.0 * 300.0 * area / 1e3,
            mean: 0.0,
            count: 1.0,
        };
        assert!((miner_damage(&[c], area, 300.0, -0.1) - 2.0).abs() < 1e-12);
        // A compressive cycle does nothing.
        let c = RainflowCycle {
            range: 1.0,
            mean: -1.0,
            count: 1.0,
        };
        assert_eq!(miner_damage(&[c], area, 300.0, -0.1), 0.0);
    }
}
