//! A bounded, allocation-free table of Nash gains keyed by the exact bits of (κ₁, κ₂, λ₁, λ₂).
//!
//! Why: the privilege ramps of eqs. 8–10 change κ on every step, and every change costs a full eq. 28 / eq. 25
//! solve (two QRs, the Schur complement of I − L, its condition number). The ramps start from Λ or 0 and move by
//! the same rate·T each step, so the κ values on them repeat bit for bit across runs and events; a table of the
//! solved gains turns those repeats into a copy of 2 × 2N_p·p numbers.
//!
//! Why the controller output does not depend on the table: for a fixed model, horizon and r₁, r₂, the gains
//! are a deterministic function of (κ₁, κ₂, λ₁, λ₂); the table stores exactly what the solver produced for those
//! bits (the first-input rows of K and the condition number of I − L), so a hit returns bit-identical numbers.
//! The owner ([`crate::controller::NashMpc`]) clears the table whenever the model changes.
//!
//! Layout: open addressing with linear probing over a window of [`PROBE_WINDOW`] slots starting at the key's
//! hash. A key is stored in the first empty slot of its window; when the window is full, one of its slots is
//! overwritten (the victim rotates, so the choice is deterministic). Entries are never deleted one by one, so a
//! lookup may stop at the first empty slot. Clearing bumps a generation counter (O(1)). Every buffer is
//! allocated in [`GainCache::new`]; lookups and inserts allocate nothing. Capacity 0 disables the table.

/// Most slots examined per lookup / insert (a lookup stops at the first empty slot, so at the default load of
/// 0.59 it typically examines 1–4). 64 keeps window overflows away: prefilling the 601 lattice κ into 1024 slots
/// for 40 combinations of λ (0.5–1000) and Λ (0.1–1) evicts nothing (tested; a window of 16 or 32 did evict).
pub const PROBE_WINDOW: usize = 64;

/// Counters of a [`GainCache`] (cumulative since construction; clearing keeps them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GainCacheStats {
    /// Slots (the `gain_cache_entries` setting).
    pub capacity: usize,
    /// Slots holding a valid entry now.
    pub entries: usize,
    /// Lookups that found the gains.
    pub hits: u64,
    /// Lookups that did not (each followed by a solve).
    pub misses: u64,
    /// Valid entries overwritten because their probe window was full.
    pub evictions: u64,
}

/// The table (see the module documentation).
#[derive(Debug, Clone)]
pub struct GainCache {
    capacity: usize,
    width: usize,
    keys: Vec<[u64; 4]>,
    generation_of: Vec<u32>,
    generation: u32,
    values: Vec<f64>,
    conditions: Vec<f64>,
    victim: usize,
    stats: GainCacheStats,
}

impl GainCache {
    /// `capacity` slots of `width` gain values each (0 slots: disabled).
    pub fn new(capacity: usize, width: usize) -> Self {
        Self {
            capacity,
            width,
            keys: vec![[0; 4]; capacity],
            generation_of: vec![0; capacity],
            generation: 1,
            values: vec![0.0; capacity * width],
            conditions: vec![0.0; capacity],
            victim: 0,
            stats: GainCacheStats { capacity, ..GainCacheStats::default() },
        }
    }

    /// The key of a weight set: the exact bits of (κ₁, κ₂, λ₁, λ₂).
    pub fn key(kappa: (f64, f64), lambda: (f64, f64)) -> [u64; 4] {
        [kappa.0.to_bits(), kappa.1.to_bits(), lambda.0.to_bits(), lambda.1.to_bits()]
    }

    /// Slots.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Counters.
    pub fn stats(&self) -> GainCacheStats {
        self.stats
    }

    /// Forgets every entry (O(1)); the counters are kept.
    pub fn clear(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.generation_of.fill(0);
            self.generation = 1;
        }
        self.stats.entries = 0;
    }

    /// First slot of a key's probe window: the four words folded and passed through the splitmix64 finaliser
    /// (full avalanche, so the regular bit patterns of lattice κ values spread evenly), reduced to [0, capacity).
    fn home(&self, key: &[u64; 4]) -> usize {
        let mut h: u64 = 0x9E37_79B9_7F4A_7C15;
        for &k in key {
            h = (h ^ k).wrapping_mul(0xBF58_476D_1CE4_E5B9).rotate_left(29);
        }
        h ^= h >> 30;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 27;
        h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
        ((u128::from(h) * self.capacity as u128) >> 64) as usize
    }

    fn window(&self) -> usize {
        PROBE_WINDOW.min(self.capacity)
    }

    /// The stored gains and condition number for `key`, counting a hit or a miss.
    pub fn get(&mut self, key: &[u64; 4]) -> Option<(&[f64], f64)> {
        if self.capacity == 0 {
            self.stats.misses += 1;
            return None;
        }
        let home = self.home(key);
        for i in 0..self.window() {
            let s = (home + i) % self.capacity;
            if self.generation_of[s] != self.generation {
                break;
            }
            if self.keys[s] == *key {
                self.stats.hits += 1;
                return Some((&self.values[s * self.width..(s + 1) * self.width], self.conditions[s]));
            }
        }
        self.stats.misses += 1;
        None
    }

    /// Whether `key` is stored (not counted as a hit or miss).
    pub fn contains(&self, key: &[u64; 4]) -> bool {
        if self.capacity == 0 {
            return false;
        }
        let home = self.home(key);
        (0..self.window())
            .map(|i| (home + i) % self.capacity)
            .take_while(|&s| self.generation_of[s] == self.generation)
            .any(|s| self.keys[s] == *key)
    }

    /// Stores `values` (exactly `width` numbers; otherwise nothing is stored) and `condition` for `key`.
    pub fn insert(&mut self, key: &[u64; 4], values: &[f64], condition: f64) {
        if self.capacity == 0 || values.len() != self.width {
            return;
        }
        let home = self.home(key);
        let window = self.window();
        let mut slot = None;
        for i in 0..window {
            let s = (home + i) % self.capacity;
            if self.generation_of[s] != self.generation {
                self.stats.entries += 1;
                slot = Some(s);
                break;
            }
            if self.keys[s] == *key {
                slot = Some(s);
                break;
            }
        }
        let s = slot.unwrap_or_else(|| {
            self.stats.evictions += 1;
            self.victim = (self.victim + 1) % window;
            (home + self.victim) % self.capacity
        });
        self.keys[s] = *key;
        self.generation_of[s] = self.generation;
        self.values[s * self.width..(s + 1) * self.width].copy_from_slice(values);
        self.conditions[s] = condition;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vals(x: f64) -> [f64; 3] {
        [x, 2.0 * x, 3.0 * x]
    }

    #[test]
    fn stores_finds_and_clears() {
        let mut c = GainCache::new(16, 3);
        let k = GainCache::key((0.1, 0.0), (100.0, 100.0));
        assert!(c.get(&k).is_none());
        c.insert(&k, &vals(1.5), 2.13);
        let (v, cond) = c.get(&k).map(|(v, c)| (v.to_vec(), c)).unwrap_or_default();
        assert_eq!((v.as_slice(), cond), (&vals(1.5)[..], 2.13));
        // −0.0 and 0.0 are different keys (exact bits).
        assert!(c.get(&GainCache::key((0.1, -0.0), (100.0, 100.0))).is_none());
        assert_eq!(c.stats(), GainCacheStats { capacity: 16, entries: 1, hits: 1, misses: 2, evictions: 0 });
        c.clear();
        assert!(c.get(&k).is_none());
        assert_eq!(c.stats().entries, 0);
    }

    #[test]
    fn full_table_overwrites_and_stays_correct() {
        // 4 slots, 100 keys: every lookup that hits must return the values stored for that very key.
        let mut c = GainCache::new(4, 3);
        for round in 0..3 {
            for i in 0..100 {
                let x = f64::from(i) * 0.001;
                let k = GainCache::key((x, 0.1 - x), (2.0, 2.0));
                match c.get(&k).map(|(v, _)| v.to_vec()) {
                    Some(v) => assert_eq!(v, vals(x), "round {round} key {i}"),
                    None => c.insert(&k, &vals(x), x),
                }
            }
        }
        let s = c.stats();
        assert_eq!(s.entries, 4);
        assert!(s.evictions > 0 && s.hits + s.misses == 300, "{s:?}");
    }

    #[test]
    fn disabled_table_never_hits() {
        let mut c = GainCache::new(0, 3);
        let k = GainCache::key((0.1, 0.0), (1.0, 1.0));
        c.insert(&k, &vals(1.0), 1.0);
        assert!(c.get(&k).is_none());
        assert_eq!(c.stats().misses, 1);
        c.clear();
    }

    #[test]
    fn lattice_keys_fit_the_default_table_without_evictions() {
        // The 601 κ of the paper's lattice (crate::privilege) for 40 combinations of λ and Λ, each set in a
        // table of the default 1024 slots (the PROBE_WINDOW documentation quotes this).
        for lam in [0.5, 1.0, 2.0, 3.3, 5.0, 10.0, 50.0, 100.0, 200.0, 1000.0] {
            for total in [0.1, 0.25, 0.7, 1.0] {
                let mut h = crate::Calibration::paper().handover;
                h.total_privilege = total;
                let m = crate::PrivilegeMachine::from_handover(h, 0.0);
                let mut c = GainCache::new(crate::controller::DEFAULT_GAIN_CACHE_ENTRIES, 1);
                for k in m.lattice_kappas(0.01) {
                    c.insert(&GainCache::key(k, (lam, lam)), &[k.0], 1.0);
                }
                assert_eq!(c.stats().entries, 601, "λ {lam}, Λ {total}");
                assert_eq!(c.stats().evictions, 0, "λ {lam}, Λ {total}");
            }
        }
    }
}
