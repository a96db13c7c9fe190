//! The firmware's 32-bit quaternion compression (`quatcompress.h`), used by full-state
//! setpoints and packed external poses.
//!
//! The largest-magnitude component is dropped (it is recovered from the unit norm) and its
//! index stored in bits 31..30; the other three follow in index order from bit 29 down,
//! 10 bits each: a sign bit and a 9-bit magnitude scaled so that √½ (the largest value a
//! non-largest component of a unit quaternion can take) maps to 511.

use std::f32::consts::FRAC_1_SQRT_2;

/// Compresses a unit quaternion given as `[x, y, z, w]`.
///
/// The quaternion is negated when needed so the dropped component is positive (q and −q
/// are the same rotation). A non-finite or zero quaternion compresses to identity, so a
/// glitch in the input never reaches the drone as an arbitrary attitude.
pub fn compress(q_xyzw: [f32; 4]) -> u32 {
    let norm = q_xyzw.iter().map(|c| c * c).sum::<f32>().sqrt();
    if !norm.is_finite() || norm == 0.0 {
        return 3 << 30;
    }
    let q = q_xyzw.map(|c| c / norm);
    let mut largest = 0;
    for i in 1..4 {
        if q[i].abs() > q[largest].abs() {
            largest = i;
        }
    }
    let negate = q[largest] < 0.0;
    // Seeded with the index, which three 10-bit shifts carry up to bits 31..30.
    let mut packed = largest as u32;
    for (i, &c) in q.iter().enumerate() {
        if i == largest {
            continue;
        }
        let negative = (c < 0.0) != negate;
        let magnitude = ((511.0 * c.abs() / FRAC_1_SQRT_2).round() as u32).min(511);
        packed = (packed << 10) | (u32::from(negative) << 9) | magnitude;
    }
    packed
}

/// Inverts [`compress`], returning `[x, y, z, w]` with the dropped component positive.
pub fn decompress(packed: u32) -> [f32; 4] {
    let largest = (packed >> 30) as usize;
    let mut q = [0.0f32; 4];
    let mut sum_squares = 0.0;
    let mut shift = 30;
    for (i, slot) in q.iter_mut().enumerate() {
        if i == largest {
            continue;
        }
        shift -= 10;
        let field = (packed >> shift) & 0x3FF;
        let magnitude = FRAC_1_SQRT_2 * (field & 0x1FF) as f32 / 511.0;
        *slot = if field & 0x200 != 0 { -magnitude } else { magnitude };
        sum_squares += magnitude * magnitude;
    }
    q[largest] = (1.0 - sum_squares).max(0.0).sqrt();
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn identity_is_the_documented_constant() {
        assert_eq!(compress([0.0, 0.0, 0.0, 1.0]), 0xC000_0000);
        // Like the firmware, a negated quaternion sets the sign bit of its zero components
        // (−0): a different word, the same rotation.
        assert_eq!(decompress(compress([0.0, 0.0, 0.0, -1.0]))[3], 1.0);
        assert_eq!(decompress(0xC000_0000), [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn yaw_of_ninety_degrees_keeps_its_sign() {
        let h = FRAC_1_SQRT_2;
        let q = decompress(compress([0.0, 0.0, h, h]));
        assert!((q[2] - h).abs() < 2e-3 && (q[3] - h).abs() < 2e-3, "{q:?}");
        let q = decompress(compress([0.0, 0.0, -0.5, 0.866_025_4]));
        assert!((q[2] + 0.5).abs() < 2e-3, "{q:?}");
    }

    proptest! {
        #[test]
        fn round_trip_is_the_same_rotation(x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0, w in -1.0f32..1.0) {
            let n = (x * x + y * y + z * z + w * w).sqrt();
            prop_assume!(n > 0.1);
            let q = [x / n, y / n, z / n, w / n];
            let r = decompress(compress(q));
            // q and -q are one rotation: compare |<q, r>| with 1.
            let dot: f32 = q.iter().zip(r).map(|(a, b)| a * b).sum();
            prop_assert!(dot.abs() > 0.9999 - 2e-3, "q {q:?} r {r:?}");
        }
    }
}
