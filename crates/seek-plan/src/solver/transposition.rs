//! A transposition table for branch and bound: partial plans that reach the same state by
//! different move orders are searched once.
//!
//! The value of a partial plan and every completion of it depend only on its *state*: the
//! current cell, the steps left, and the plan's visit count of every cell (the step reward
//! of a visit depends on the cell and its earlier plan visits only). Two partial plans in
//! one state have the same best completion, so once the first has been searched, a second
//! whose value does not exceed the first's can add nothing: its completions are the first
//! one's, each worth no more, and the search has already either found them or pruned them
//! against an incumbent no better than today's. Tours among a few cells with decaying
//! rewards reach each state by many orders of their stays and revisits, which is where
//! this pays.
//!
//! A visit count past the last nonzero step reward of its cell changes neither the value
//! nor any completion, so it is capped there: cells whose rewards are all zero (every
//! visited cell under the detection reward) never enter the state. The steps left are part
//! of the key, since the capped counts no longer add up to the depth.
//!
//! States are keyed by an incremental Zobrist hash of 128 bits (two independent 64-bit
//! hashes of the `(cell, capped count)` pairs, the cell and the steps left), all of which
//! is compared on a lookup, so two states are confused only if both hashes collide. The
//! table has a bounded size: it grows by doubling up to [`MAX_ENTRIES`] and then replaces
//! the entry with the fewest steps left in a bucket, so forgetting a state costs only
//! search, never correctness. Everything is a function of the search order, never of time.

/// Entries of the table when it is first needed.
const MIN_ENTRIES: usize = 1 << 6;

/// The largest table: `32 * 2^20` bytes, 32 MiB.
pub(crate) const MAX_ENTRIES: usize = 1 << 20;

/// Entries per bucket (two cache lines).
const BUCKET: usize = 4;

/// One stored state: the two hashes of its key, the best value of a partial plan in it
/// searched so far, and its steps left (`0` marks an empty slot: leaves are not stored).
#[derive(Debug, Clone, Copy, Default)]
struct Entry {
    key: u64,
    check: u64,
    value: f64,
    left: u32,
}

/// The 128-bit hash of a state, kept up to date as the search moves.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub(crate) struct Key(u64, u64);

/// SplitMix64's finaliser: a bijection of `u64` that mixes every bit into every other.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Seeds of the two independent hashes, and tags that keep the kinds of word apart.
const SEED: [u64; 2] = [0x9e37_79b9_7f4a_7c15, 0xd1b5_4a32_d192_ed03];
const COUNT: u64 = 1 << 62;
const AT: u64 = 2 << 62;
const LEFT: u64 = 3 << 62;

#[inline]
fn word(tagged: u64) -> Key {
    Key(mix(tagged ^ SEED[0]), mix(tagged.rotate_left(17) ^ SEED[1]))
}

impl Key {
    /// The hash of the empty plan.
    pub(crate) const EMPTY: Self = Self(0, 0);

    /// The hash after the plan's count of `node` rose from `count` to `count + 1`.
    #[inline]
    #[must_use]
    pub(crate) fn with_visit(self, node: usize, count: u32) -> Self {
        let pair = |k: u32| COUNT | ((node as u64) << 24) | u64::from(k);
        let mut h = self.xor(word(pair(count + 1)));
        if count > 0 {
            h = h.xor(word(pair(count)));
        }
        h
    }

    /// The key of the state: this hash of the counts, at `node` with `left` steps left.
    #[inline]
    #[must_use]
    pub(crate) fn at(self, node: usize, left: usize) -> Self {
        self.xor(word(AT | node as u64))
            .xor(word(LEFT | left as u64))
    }

    #[inline]
    fn xor(self, other: Self) -> Self {
        Self(self.0 ^ other.0, self.1 ^ other.1)
    }
}

/// The table: states searched so far and the best value with which each was entered.
#[derive(Debug, Default)]
pub(crate) struct Transpositions {
    entries: Vec<Entry>,
    stored: usize,
}

impl Transpositions {
    /// Whether a partial plan of `value` in the state `key` is dominated: a plan in the
    /// same state worth at least as much has been searched.
    #[inline]
    pub(crate) fn dominated(&self, key: Key, value: f64) -> bool {
        let Some(bucket) = self.bucket(key) else {
            return false;
        };
        bucket
            .iter()
            .any(|e| e.left != 0 && e.key == key.0 && e.check == key.1 && e.value >= value)
    }

    /// Records that a partial plan of `value` in the state `key` (with `left >= 1` steps
    /// left) is being searched.
    pub(crate) fn insert(&mut self, key: Key, left: usize, value: f64) {
        if self.entries.is_empty() {
            self.entries = vec![Entry::default(); MIN_ENTRIES];
        } else if 2 * self.stored >= self.entries.len() && self.entries.len() < MAX_ENTRIES {
            self.grow();
        }
        let left = u32::try_from(left).unwrap_or(u32::MAX).max(1);
        let fresh = Entry {
            key: key.0,
            check: key.1,
            value,
            left,
        };
        let start = self.start(key.0);
        let bucket = &mut self.entries[start..start + BUCKET];
        if let Some(e) = bucket
            .iter_mut()
            .find(|e| e.left != 0 && e.key == key.0 && e.check == key.1)
        {
            e.value = e.value.max(value);
            return;
        }
        // An empty slot, else the state with the fewest steps left (the least search to
        // save), the first of equals.
        let mut slot = 0;
        for (i, e) in bucket.iter().enumerate() {
            if e.left < bucket[slot].left {
                slot = i;
            }
        }
        if bucket[slot].left == 0 {
            self.stored += 1;
        }
        bucket[slot] = fresh;
    }

    fn grow(&mut self) {
        let old = std::mem::take(&mut self.entries);
        self.entries = vec![Entry::default(); old.len() * 2];
        self.stored = 0;
        for e in old.into_iter().filter(|e| e.left != 0) {
            let start = self.start(e.key);
            let bucket = &mut self.entries[start..start + BUCKET];
            if let Some(slot) = bucket.iter_mut().find(|s| s.left == 0) {
                *slot = e;
                self.stored += 1;
            }
        }
    }

    #[inline]
    fn start(&self, key: u64) -> usize {
        // The length is a power of two, a multiple of the bucket.
        (key as usize & (self.entries.len() - 1)) & !(BUCKET - 1)
    }

    #[inline]
    fn bucket(&self, key: Key) -> Option<&[Entry]> {
        if self.entries.is_empty() {
            return None;
        }
        let start = self.start(key.0);
        Some(&self.entries[start..start + BUCKET])
    }
}
