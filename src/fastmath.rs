//! Rounding without libm: `round` and `floor` bit for bit as the standard
//! library's, for the converters' quantisation (`frame::ChannelScale`) and
//! the demand's cycle phase, on the loop's hot path.

/// `x.round()` (half away from zero), bit for bit, without the libm call
/// the baseline x86-64 target makes for it (no SSE4.1 `roundsd`): the rig
/// quantises four signals a tick and the call was 3 % of a fatigue run's
/// profile (docs/performance.md). For |x| < 2^52 the truncation through
/// `i64` is exact, so is `a - t` (0 <= a - t < 1), and the sign (-0.0
/// included) is restored by `copysign`; anything else (large, NaN,
/// infinite) takes `f64::round`.
#[inline]
pub fn round_half_away(x: f64) -> f64 {
    let a = x.abs();
    if a < 4_503_599_627_370_496.0 {
        let t = (a as i64) as f64;
        let r = if a - t >= 0.5 { t + 1.0 } else { t };
        r.copysign(x)
    } else {
        x.round()
    }
}

/// `x.floor()`, bit for bit, without the libm call (see
/// [`round_half_away`]): exact through `i64` for 0 <= x < 2^52, which the
/// demand's cycle phase always is; anything else (-0.0 included, whose
/// floor is -0.0) takes `f64::floor`.
#[inline]
pub fn floor_nonnegative(x: f64) -> f64 {
    if x.is_sign_positive() && x < 4_503_599_627_370_496.0 {
        (x as i64) as f64
    } else {
        x.floor()
    }
}

#[cfg(test)]
mod tests {
    use super::{floor_nonnegative, round_half_away};
    use rand::{Rng, SeedableRng};

    /// Bit for bit `f64::round` and `f64::floor` on the edge cases (halves,
    /// the largest double below 0.5, signed zeros, 2^52 and beyond, NaN,
    /// infinities) and on 10^6 seeded random values over the converter's
    /// range and far beyond it.
    #[test]
    fn fast_round_and_floor_equal_the_library_bit_for_bit() {
        let edge = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            2047.5,
            -2048.5,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            -4_503_599_627_370_497.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let random = (0..1_000_000).map(|i| {
            let scale = [1.0, 4096.0, 1e9, 1e17][i % 4];
            (rng.r#gen::<f64>() * 2.0 - 1.0) * scale
        });
        for x in edge.into_iter().chain(random) {
            assert_eq!(
                round_half_away(x).to_bits(),
                x.round().to_bits(),
                "round({x:e})"
            );
            assert_eq!(
                floor_nonnegative(x).to_bits(),
                x.floor().to_bits(),
                "floor({x:e})"
            );
        }
    }
}
