//! A stable least-significant-digit radix sort for the large integer-keyed
//! lists the checks sort (a mesh's edges, its triangles' grid cells): linear
//! in the list, with no worst case a crafted input can reach, where a
//! comparison sort of millions of pairs was a fifth of `futurist check`.

/// Most bits per digit: 4 096 counters (in the first-level cache), a pass
/// reads and writes the list once.
const DIGIT: u32 = 12;

/// Sorts `v` by `key` (whose values are below `2^bits`), stably: items with
/// equal keys keep their order. With `v` already in increasing order of a
/// second field, the result is the order of (key, that field).
///
/// The bits are split into as few digits as `DIGIT` allows, of equal
/// width, and every digit's counts are taken in one read of the list.
pub fn sort_by_key<T: Copy>(v: &mut Vec<T>, bits: u32, key: impl Fn(&T) -> u64) {
    if v.len() < 2 || bits == 0 {
        return;
    }
    let bits = bits.min(64);
    let passes = bits.div_ceil(DIGIT);
    let width = bits.div_ceil(passes);
    let mask = (1u64 << width) - 1;
    let size = 1usize << width;
    let mut counts = vec![0usize; passes as usize * size];
    for x in v.iter() {
        let k = key(x);
        for p in 0..passes as usize {
            counts[p * size + ((k >> (p as u32 * width)) & mask) as usize] += 1;
        }
    }
    let mut from = std::mem::take(v);
    let mut to = from.clone();
    for p in 0..passes as usize {
        let count = &counts[p * size..(p + 1) * size];
        // A digit every item shares moves nothing.
        if count.contains(&from.len()) {
            continue;
        }
        let mut start = Vec::with_capacity(size);
        let mut sum = 0;
        for c in count {
            start.push(sum);
            sum += c;
        }
        let shift = p as u32 * width;
        for x in &from {
            let d = ((key(x) >> shift) & mask) as usize;
            to[start[d]] = *x;
            start[d] += 1;
        }
        std::mem::swap(&mut from, &mut to);
    }
    *v = from;
}

/// As [`sort_by_key`] by a pair of numbers, each at most `top` (vertex
/// numbers, say): by the first, then the second, packed into the bits they
/// need.
pub fn sort_by_pair<T: Copy>(v: &mut Vec<T>, top: u32, pair: impl Fn(&T) -> (u32, u32)) {
    let b = bits_for(u64::from(top) + 1);
    sort_by_key(v, 2 * b, |x| {
        let (hi, lo) = pair(x);
        (u64::from(hi) << b) | u64::from(lo)
    });
}

/// The bits a key below `n` needs.
pub fn bits_for(n: u64) -> u32 {
    64 - n.saturating_sub(1).leading_zeros()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_as_a_comparison_sort_of_key_then_position() {
        let mut rng = crate::technique::exploded::Rng::new(3);
        let mut next = move || rng.next_u64() >> 20;
        for (n, range) in [
            (0usize, 1u64),
            (1, 1),
            (1000, 7),
            (50_000, 1 << 40),
            (5000, 1),
        ] {
            let v: Vec<(u64, u32)> = (0..n as u32).map(|i| (next() % range, i)).collect();
            let mut ours = v.clone();
            sort_by_key(&mut ours, bits_for(range), |x| x.0);
            let mut theirs = v;
            theirs.sort_unstable();
            assert_eq!(ours, theirs, "{n} keys below {range}");
        }
    }

    #[test]
    fn bits_cover_the_range() {
        assert_eq!(bits_for(1), 0);
        assert_eq!(bits_for(2), 1);
        assert_eq!(bits_for(1024), 10);
        assert_eq!(bits_for(1025), 11);
        assert_eq!(bits_for(u64::MAX), 64);
    }
}
