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
    let mut fields = [0u32; 3];
    let kept = (0..4).filter(|&i| i != largest);
    for (field, i) in fields.iter_mut().zip(kept) {
        let c = q[i];
        // The sign bit of −0 too (a `< 0` test would drop it): the −0 that a negated zero
        // component decodes to then re-encodes to the word it came from.
        let negative = c.is_sign_negative() != negate;
        let magnitude = ((511.0 * c.abs() / FRAC_1_SQRT_2).round() as u32).min(511);
        *field = (u32::from(negative) << 9) | magnitude;
    }
    // Near a tie a kept component rounds up past the dropped one as the decoder rebuilds it
    // from the other three, and the word would not survive a round trip (its re-encoding
    // drops the other component, and that word's re-encoding this one; found by
    // link/tests/fuzz_decode.rs). Round such a component down instead, a step at a time,
    // until the dropped one comes back the largest: a word the firmware's `quatcompress`
    // would round the other way, within one quantisation step of the same rotation.
    loop {
        let packed = fields.iter().fold(largest as u32, |p, f| (p << 10) | f);
        let back = decompress(packed);
        let over = (0..3).find(|&k| {
            let i = if k < largest { k } else { k + 1 };
            back[i].abs() > back[largest] && fields[k] & 0x1FF > 0
        });
        match over {
            Some(k) => fields[k] -= 1,
            None => return packed,
        }
    }
}

/// Inverts [`compress`], returning `[x, y, z, w]` with the dropped component positive.
///
/// Always a unit quaternion. A word [`compress`] never makes, whose three fields' squares
/// sum past 1 (up to 1.5: each field reaches √½), is scaled back onto the unit sphere with
/// the dropped component 0: no rotation has that word, and before this it decoded to a
/// quaternion longer than 1 whose re-encoding did not settle (found by
/// `link/tests/fuzz_decode.rs`, docs/fuzzing.md).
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
    if sum_squares > 1.0 {
        let norm = sum_squares.sqrt();
        return q.map(|c| c / norm);
    }
    q[largest] = (1.0 - sum_squares).sqrt();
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

    /// Fuzz regression (link/tests/fuzz_decode.rs, `every_shape_with_every_word`): the
    /// packed-pose word 0x2007_1152 drops x but keeps y = 0.6255, and x comes back as 0.6245:
    /// its re-encoding dropped y instead, and that word re-encoded to a third. Words whose
    /// fields' squares pass 1 decoded to quaternions longer than 1.
    #[test]
    fn fuzz_a_word_compress_never_makes_decodes_to_a_unit_quaternion() {
        for word in [0x2007_1152, 0x9C48_0152, 0x1FF7_FDFF, 0xFFFF_FFFF, 0x7FFF_FFFF] {
            let q = decompress(word);
            let norm = q.iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-6, "{word:#x}: {q:?}");
            let once = compress(q);
            assert_eq!(compress(decompress(once)), once, "{word:#x}");
        }
    }

    proptest! {
        /// Any word decodes to a unit quaternion, and one round trip reaches a word that
        /// round-trips to itself (what the codec's re-encoding property needs).
        #[test]
        fn any_word_decodes_to_a_unit_quaternion_and_settles(word in any::<u32>()) {
            let q = decompress(word);
            let norm = q.iter().map(|c| c * c).sum::<f32>().sqrt();
            prop_assert!((norm - 1.0).abs() < 1e-5, "{word:#x}: {q:?}");
            let once = compress(q);
            prop_assert_eq!(compress(decompress(once)), once, "{:#x}", word);
        }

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
