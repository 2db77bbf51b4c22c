//! [`Mutator`]: seeded inputs from a target's seeds, without coverage feedback.
//!
//! Each case is one of: a seed as it is, a seed with a few mutations (bit flips, interesting
//! bytes and integers, tokens that parsers special-case, inserted, deleted, duplicated or
//! truncated ranges, a splice with another seed), or random bytes. The mix favours mutated seeds,
//! since the targets' inputs are structured (JSON, multipart bodies, gzip, `.rvox`).

/// Tokens that parsers of our formats treat specially.
const TOKENS: &[&[u8]] = &[
    b"\"",
    b"\\",
    b"\\u0000",
    b"\\ud800",
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"null",
    b"true",
    b"-0",
    b"1e999",
    b"-1e999",
    b"NaN",
    b"Infinity",
    b"18446744073709551616",
    b"-9223372036854775809",
    b"4294967296",
    b"0.000000000000000000000000000001",
    b"\r\n",
    b"\r\n--",
    b"--",
    b"\r\n\r\n",
    b"Content-Disposition: form-data; name=\"",
    b"\x00",
    b"\xff\xfe",
    b"\xc3",
    b"\xe2\x82",
    b"\xf0\x9f\x98",
    b"../",
    b"/",
    b"%2e%2e%2f",
];

/// Interesting integers, written as little- and big-endian words of 1, 2, 4 or 8 bytes.
const INTEGERS: &[u64] = &[
    0,
    1,
    2,
    0x7f,
    0x80,
    0xff,
    0x100,
    0x7fff,
    0x8000,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x1_0000_0000,
    0x7fff_ffff_ffff_ffff,
    0x8000_0000_0000_0000,
    u64::MAX,
];

/// A seeded source of fuzz inputs (`SplitMix64`: small, fast and the same on every platform).
#[derive(Debug, Clone)]
pub struct Mutator {
    state: u64,
}

impl Mutator {
    /// A mutator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(rememnav_geometry::SPLITMIX64_GAMMA);
        rememnav_geometry::mix64(self.state)
    }

    /// A draw in `0..n` (`0` when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next_u64() % n as u64) as usize }
    }

    /// A length in `0..=max`, small lengths more likely (log-uniform).
    fn length(&mut self, max: usize) -> usize {
        let bits = usize::BITS - max.leading_zeros();
        let cap = 1usize.checked_shl(self.below(bits as usize + 1) as u32).unwrap_or(usize::MAX);
        self.below(cap.min(max).saturating_add(1))
    }

    /// One input of at most `max_len` bytes from `seeds` (which may be empty).
    pub fn input(&mut self, seeds: &[Vec<u8>], max_len: usize) -> Vec<u8> {
        let roll = self.below(100);
        let mut data = if seeds.is_empty() || roll < 6 {
            let n = self.length(max_len);
            (0..n).map(|_| self.next_u64() as u8).collect()
        } else {
            seeds[self.below(seeds.len())].clone()
        };
        if !seeds.is_empty() && roll >= 8 {
            let rounds = 1 + self.length(7);
            for _ in 0..rounds {
                self.mutate(&mut data, seeds, max_len);
            }
        }
        data.truncate(max_len);
        data
    }

    /// One mutation of `data` in place.
    fn mutate(&mut self, data: &mut Vec<u8>, seeds: &[Vec<u8>], max_len: usize) {
        let len = data.len();
        match self.below(12) {
            // Flip a bit.
            0 if len > 0 => {
                let i = self.below(len);
                data[i] ^= 1 << self.below(8);
            }
            // A random byte.
            1 if len > 0 => {
                let i = self.below(len);
                data[i] = self.next_u64() as u8;
            }
            // An interesting integer over a few bytes.
            2 if len > 0 => {
                let value = INTEGERS[self.below(INTEGERS.len())];
                let width = [1usize, 2, 4, 8][self.below(4)];
                let bytes =
                    if self.below(2) == 0 { value.to_le_bytes() } else { value.to_be_bytes() };
                let at = self.below(len);
                let src =
                    if bytes[0] == 0 && width < 8 { &bytes[8 - width..] } else { &bytes[..width] };
                for (k, b) in src.iter().enumerate() {
                    if let Some(slot) = data.get_mut(at + k) {
                        *slot = *b;
                    }
                }
            }
            // Insert a token.
            3 | 4 => {
                let token = TOKENS[self.below(TOKENS.len())];
                let at = self.below(len + 1);
                data.splice(at..at, token.iter().copied());
            }
            // Replace an ASCII digit run with an interesting number.
            5 => {
                let digits: Vec<usize> = (0..len).filter(|&i| data[i].is_ascii_digit()).collect();
                if let Some(&start) = digits.get(self.below(digits.len())) {
                    let end = (start..len).find(|&i| !data[i].is_ascii_digit()).unwrap_or(len);
                    let value = INTEGERS[self.below(INTEGERS.len())].to_string();
                    let value = if self.below(3) == 0 { format!("-{value}") } else { value };
                    data.splice(start..end, value.into_bytes());
                }
            }
            // Delete a range.
            6 if len > 0 => {
                let at = self.below(len);
                let n = 1 + self.length(len - at - 1);
                data.drain(at..at + n);
            }
            // Duplicate a range (grows lists, repeats fields, nests deeper).
            7 if len > 0 => {
                let at = self.below(len);
                let n = 1 + self.length((len - at - 1).min(4096));
                let copy = data[at..at + n].to_vec();
                let most = if self.below(8) == 0 { 1024 } else { 4 };
                let times = 1 + self.length(most);
                let to = self.below(len + 1);
                let repeated: Vec<u8> = copy
                    .iter()
                    .copied()
                    .cycle()
                    .take(n.saturating_mul(times).min(max_len))
                    .collect();
                data.splice(to..to, repeated);
            }
            // Truncate.
            8 if len > 0 => {
                data.truncate(self.below(len));
            }
            // Splice with another seed.
            9 if !seeds.is_empty() => {
                let other = &seeds[self.below(seeds.len())];
                let cut = self.below(len + 1);
                let from = self.below(other.len() + 1);
                data.truncate(cut);
                data.extend_from_slice(&other[from..]);
            }
            // Insert random bytes.
            _ => {
                let n = 1 + self.length(16);
                let at = self.below(len + 1);
                let bytes: Vec<u8> = (0..n).map(|_| self.next_u64() as u8).collect();
                data.splice(at..at, bytes);
            }
        }
        if data.len() > max_len {
            data.truncate(max_len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Mutator;

    #[test]
    fn the_same_seed_gives_the_same_inputs_and_lengths_stay_bounded() {
        let seeds = vec![b"{\"a\": [1, 2, 3]}".to_vec(), b"hello".to_vec()];
        let a: Vec<Vec<u8>> = {
            let mut m = Mutator::new(7);
            (0..500).map(|_| m.input(&seeds, 64)).collect()
        };
        let mut m = Mutator::new(7);
        for expected in &a {
            assert_eq!(&m.input(&seeds, 64), expected);
        }
        assert!(a.iter().all(|x| x.len() <= 64));
        // Mutations happen: most inputs differ from both seeds.
        let changed = a.iter().filter(|x| !seeds.contains(x)).count();
        assert!(changed > 400, "{changed}");
    }
}
