//! The plain decimal numbers mesh files are mostly made of (`-0.004877`,
//! `12`, `1.5`), read in one pass over the bytes, with the result every
//! correct parser gives (the nearest f32); anything else — exponents, more
//! than 15 digits, `inf`, stray characters — is left to fast-float2.
//!
//! A number of at most 15 digits is an integer m below 2^53 over 10^k with
//! k ≤ 15, both exact in f64, so m / 10^k in f64 is the true value correctly
//! rounded to f64. Rounding that once more to f32 gives the nearest f32
//! unless the f64 result sits exactly on the midpoint between two f32
//! neighbours (the low 29 bits of its significand 1000…0): only then could
//! the true value have been on the other side, and those few go to
//! fast-float2.

/// 10^k for k = 0..=15, exact in f64.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// 10^k for k = 0..=8.
const POW10_U64: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// The digits (at most 8) that start `line` at `i`: their value and count,
/// eight bytes at a time.
#[inline]
fn leading_digits(line: &[u8], i: usize) -> (u64, usize) {
    let rest = &line[i.min(line.len())..];
    let word = if rest.len() >= 8 {
        u64::from_le_bytes(rest[..8].try_into().unwrap())
    } else {
        let mut padded = [b' '; 8];
        padded[..rest.len()].copy_from_slice(rest);
        u64::from_le_bytes(padded)
    };
    // Each byte minus '0': a digit is 0..=9 there; the high bit of each byte
    // of `below | above` marks a byte that is not a digit.
    let values = word.wrapping_sub(0x3030_3030_3030_3030);
    let above = word.wrapping_add(0x4646_4646_4646_4646);
    let not_digit = (values | above) & 0x8080_8080_8080_8080;
    let n = (not_digit.trailing_zeros() / 8) as usize; // 8 when all are digits
    if n == 0 {
        return (0, 0);
    }
    // Keep the n digits, moved to the top bytes: the bytes below are zeros
    // that lead (the first character is the lowest byte).
    let mut v = values << (8 * (8 - n));
    // Pairs, then quadruples, then the eight: 10·a + b at each step.
    v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
    v = v.wrapping_mul(10_000) + (v >> 32);
    (v & 0xFFFF_FFFF, n)
}

/// The plain decimal number (`[+-]digits[.digits]`, or `[+-].digits`) that
/// starts `line` at `*at` after spaces and ends at a space or the end of the
/// line, as the nearest f32; `*at` moves past it. `None`, with `*at` as it
/// was, for the end of the line and for anything that is not such a number
/// (or is one of the rare midpoint cases): the caller's general path reads it.
#[inline]
pub(crate) fn plain_f32(line: &[u8], at: &mut usize) -> Option<f32> {
    let (negative, value, end) = plain(line, *at)?;
    if value.to_bits() & 0x1FFF_FFFF == 0x1000_0000 {
        return None; // on an f32 midpoint: let the general parser decide
    }
    let v = value as f32;
    *at = end;
    Some(if negative { -v } else { v })
}

/// [`plain_f32`] as the nearest f64 (no case is left out).
#[inline]
pub(crate) fn plain_f64(line: &[u8], at: &mut usize) -> Option<f64> {
    let (negative, value, end) = plain(line, *at)?;
    *at = end;
    Some(if negative { -value } else { value })
}

/// The sign, the magnitude correctly rounded to f64, and the end of the
/// plain decimal number at `line[at..]` (after spaces).
#[inline(always)]
fn plain(line: &[u8], at: usize) -> Option<(bool, f64, usize)> {
    let mut i = at;
    while i < line.len() && line[i].is_ascii_whitespace() {
        i += 1;
    }
    let negative = match line.get(i) {
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        _ => false,
    };
    let (mut m, mut digits) = (0u64, 0usize);
    loop {
        let (value, n) = leading_digits(line, i);
        m = m * POW10_U64[n] + value;
        digits += n;
        i += n;
        if digits > 15 {
            return None;
        }
        if n < 8 {
            break;
        }
    }
    let mut fraction = 0usize;
    if line.get(i) == Some(&b'.') {
        i += 1;
        loop {
            let (value, n) = leading_digits(line, i);
            m = m * POW10_U64[n] + value;
            fraction += n;
            i += n;
            if digits + fraction > 15 {
                return None;
            }
            if n < 8 {
                break;
            }
        }
    }
    if digits + fraction == 0 {
        return None;
    }
    if let Some(&end) = line.get(i)
        && !end.is_ascii_whitespace()
    {
        return None;
    }
    Some((negative, m as f64 / POW10[fraction], i))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn leading_digits_reads_up_to_eight() {
        assert_eq!(leading_digits(b"12345678", 0), (12345678, 8));
        assert_eq!(leading_digits(b"123456789", 0), (12345678, 8));
        assert_eq!(leading_digits(b"x0950000 ", 1), (950000, 7));
        assert_eq!(leading_digits(b"07.", 0), (7, 2));
        assert_eq!(leading_digits(b"5", 0), (5, 1));
        assert_eq!(leading_digits(b"a1", 0), (0, 0));
        assert_eq!(leading_digits(b"12", 2), (0, 0));
        assert_eq!(leading_digits(b"9:/", 0), (9, 1));
    }

    fn reference(w: &str) -> f32 {
        fast_float2::parse::<f32, _>(w).unwrap()
    }

    #[test]
    fn reads_the_usual_forms_and_moves_past_them() {
        let line = b"  -0.004877 12\t+1.5 .25 7. ";
        let mut at = 0;
        let mut got = Vec::new();
        while let Some(v) = plain_f32(line, &mut at) {
            got.push(v);
        }
        assert_eq!(got, [-0.004877, 12.0, 1.5, 0.25, 7.0]);
        assert_eq!(&line[at..], b" ");
    }

    #[test]
    fn leaves_everything_else_to_the_general_parser() {
        for w in [
            "1e5",
            "1.5e-3",
            "inf",
            "nan",
            "-",
            ".",
            "+.",
            "1.2.3",
            "1,5",
            "0x10",
            "1234567890123456",
            "0.1234567890123456",
            "",
            "   ",
        ] {
            let mut at = 0;
            assert_eq!(plain_f32(w.as_bytes(), &mut at), None, "{w}");
            assert_eq!(at, 0, "{w}");
        }
    }

    #[test]
    fn negative_zero_keeps_its_sign() {
        let mut at = 0;
        let v = plain_f32(b"-0.000000", &mut at).unwrap();
        assert_eq!(v.to_bits(), (-0.0f32).to_bits());
    }

    #[test]
    fn midpoints_are_refused() {
        // 2^24 + 1 lies exactly between the f32 neighbours 2^24 and 2^24 + 2.
        let mut at = 0;
        assert_eq!(plain_f32(b"16777217", &mut at), None);
        // The general parser rounds it to even.
        assert_eq!(reference("16777217"), 16777216.0);
    }

    #[test]
    fn agrees_with_fast_float_on_many_printed_numbers() {
        // Six decimals as exporters print them, and integers around 2^24 and
        // 2^25, where f32 midpoints are integers.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut refused = 0;
        for n in 0..300_000 {
            let r = next();
            let w = match n % 3 {
                0 => format!("{:.6}", (r % 2_000_000_000) as f64 / 1e6 - 1000.0),
                1 => format!("{}", (1u64 << 24) + r % (1 << 25)),
                _ => format!("{}.5", (1u64 << 23) + r % (1 << 24)),
            };
            let mut at = 0;
            match plain_f32(w.as_bytes(), &mut at) {
                Some(v) => assert_eq!(v.to_bits(), reference(&w).to_bits(), "{w}"),
                None => refused += 1,
            }
        }
        // Only midpoints are refused: half the odd integers above 2^24 and
        // all of the .5 ones above 2^23 are, nothing else.
        assert!(refused < 200_000, "{refused}");
    }

    #[test]
    fn f64_agrees_with_fast_float() {
        for w in [
            "0.032027",
            "-0.0503644",
            "1",
            "-0",
            "123456789012345",
            ".5",
            "7.",
            "0.1",
        ] {
            let mut at = 0;
            let v = plain_f64(w.as_bytes(), &mut at).unwrap();
            let r: f64 = fast_float2::parse(w).unwrap();
            assert_eq!(v.to_bits(), r.to_bits(), "{w}");
        }
    }

    proptest! {
        #[test]
        fn agrees_with_fast_float_bit_for_bit(
            negative in any::<bool>(),
            int in 0u64..10_000_000,
            frac in 0u64..100_000_000,
            frac_digits in 0usize..9,
        ) {
            let frac_text = format!("{frac:08}");
            let w = format!(
                "{}{int}{}{}",
                if negative { "-" } else { "" },
                if frac_digits > 0 { "." } else { "" },
                &frac_text[..frac_digits.min(8)],
            );
            let mut at = 0;
            if let Some(v) = plain_f32(w.as_bytes(), &mut at) {
                prop_assert_eq!(v.to_bits(), reference(&w).to_bits(), "{}", w);
                prop_assert_eq!(at, w.len());
            }
        }

        #[test]
        fn agrees_on_long_mantissas(m in 0u64..1_000_000_000_000_000, k in 0usize..16) {
            let digits = format!("{m}");
            let w = if k == 0 || k >= digits.len() {
                digits.clone()
            } else {
                format!("{}.{}", &digits[..digits.len() - k], &digits[digits.len() - k..])
            };
            let mut at = 0;
            if let Some(v) = plain_f32(w.as_bytes(), &mut at) {
                prop_assert_eq!(v.to_bits(), reference(&w).to_bits(), "{}", w);
            }
            let mut at = 0;
            let v = plain_f64(w.as_bytes(), &mut at).unwrap();
            let r: f64 = fast_float2::parse(&w).unwrap();
            prop_assert_eq!(v.to_bits(), r.to_bits(), "{}", w);
        }
    }
}
