//! Byte mutations of a seed, libFuzzer's in miniature, for the proptest generators that
//! feed parsers mutated real inputs (docs/fuzzing.md).

use proptest::prelude::*;
use proptest::sample::Index;

/// 32-bit words that break parsers: counts and lengths at their limits, floats that are not
/// numbers or are far beyond any arena.
pub const WORDS: [[u8; 4]; 14] = [
    (-1i32).to_le_bytes(),
    0i32.to_le_bytes(),
    1i32.to_le_bytes(),
    i32::MAX.to_le_bytes(),
    i32::MIN.to_le_bytes(),
    (1i32 << 24).to_le_bytes(),
    0xffffu32.to_le_bytes(),
    f32::NAN.to_le_bytes(),
    f32::INFINITY.to_le_bytes(),
    f32::NEG_INFINITY.to_le_bytes(),
    f32::MAX.to_le_bytes(),
    1e25f32.to_le_bytes(),
    (-0.0f32).to_le_bytes(),
    f32::MIN_POSITIVE.to_le_bytes(),
];

/// One edit of a seed (libFuzzer's mutations, in miniature).
#[derive(Debug, Clone)]
pub enum Edit {
    Set(Index, u8),
    Flip(Index, u8),
    Word(Index, usize),
    Truncate(Index),
    Insert(Index, Vec<u8>),
    Remove(Index, u8),
    /// Copies a run of the other seed over this one.
    Splice(Index, Index, u8),
    /// Repeats a run of this seed in place.
    Repeat(Index, u8, u8),
}

/// One edit.
pub fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        4 => (any::<Index>(), 0..WORDS.len()).prop_map(|(i, w)| Edit::Word(i, w)),
        1 => any::<Index>().prop_map(Edit::Truncate),
        1 => (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, n)| Edit::Remove(i, n)),
        1 => (any::<Index>(), any::<Index>(), any::<u8>()).prop_map(|(a, b, n)| Edit::Splice(a, b, n)),
        1 => (any::<Index>(), 1u8..32, 1u8..4).prop_map(|(i, n, k)| Edit::Repeat(i, n, k)),
    ]
}

/// Up to `max` edits.
pub fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    proptest::collection::vec(edit(), 0..=max)
}

/// Applies `edits` to `bytes`; `other` is the seed a splice copies from.
pub fn apply(bytes: &mut Vec<u8>, other: &[u8], edits: &[Edit]) {
    for e in edits {
        let len = bytes.len();
        match e {
            Edit::Set(i, b) if len > 0 => bytes[i.index(len)] = *b,
            Edit::Flip(i, bit) if len > 0 => bytes[i.index(len)] ^= 1 << bit,
            Edit::Word(i, w) if len >= 4 => {
                let at = i.index(len - 3);
                bytes[at..at + 4].copy_from_slice(&WORDS[*w]);
            }
            Edit::Truncate(i) => bytes.truncate(i.index(len + 1)),
            Edit::Insert(i, b) => {
                let at = i.index(len + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Remove(i, n) if len > 0 => {
                let at = i.index(len);
                bytes.drain(at..(at + usize::from(*n)).min(len));
            }
            Edit::Splice(i, j, n) if len > 0 && !other.is_empty() => {
                let at = i.index(len);
                let from = j.index(other.len());
                let n = usize::from(*n).min(len - at).min(other.len() - from);
                bytes[at..at + n].copy_from_slice(&other[from..from + n]);
            }
            Edit::Repeat(i, n, k) if len > 0 => {
                let at = i.index(len);
                let run = bytes[at..(at + usize::from(*n)).min(len)].to_vec();
                for _ in 0..*k {
                    bytes.splice(at..at, run.iter().copied());
                }
            }
            _ => {}
        }
    }
}

// ---------------------------------------------------------------------------------------
// Whole files

/// One change to a file: overwrite a byte, overwrite a little-endian length field with an
/// arbitrary value (the fields these formats trust), insert bytes, or cut the file.
#[derive(Clone, Debug)]
pub enum Mutation {
    Byte(usize, u8),
    Word(usize, u64, usize),
    Insert(usize, Vec<u8>),
    Cut(usize),
}

/// One [`Mutation`].
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Mutation::Byte(at, b)),
        3 => (any::<usize>(), any::<u64>(), prop_oneof![Just(2usize), Just(4), Just(8)])
            .prop_map(|(at, v, n)| Mutation::Word(at, v, n)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert(at, bytes)),
        1 => any::<usize>().prop_map(Mutation::Cut),
    ]
}

/// `bytes` with `mutations` applied in order; offsets wrap around the length.
pub fn mutate(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len().max(1);
        match m {
            Mutation::Byte(at, b) => {
                if let Some(x) = bytes.get_mut(at % len) {
                    *x = *b;
                }
            }
            Mutation::Word(at, v, n) => {
                let at = at % len;
                for (k, b) in v.to_le_bytes().iter().take(*n).enumerate() {
                    if let Some(x) = bytes.get_mut(at + k) {
                        *x = *b;
                    }
                }
            }
            Mutation::Insert(at, more) => {
                let at = at % (bytes.len() + 1);
                bytes.splice(at..at, more.iter().copied());
            }
            Mutation::Cut(at) => bytes.truncate(at % len),
        }
    }
    bytes
}
