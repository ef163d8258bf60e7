//! Portable, order-independent random streams for episodes.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of a label: stable across platforms and Rust versions (unlike `DefaultHasher`).
fn label_hash(label: &str) -> u64 {
    label.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// A 64-bit seed for the stream named by `parts` under the master seed.
#[must_use]
pub fn stream_seed(master: u64, parts: &[&str], index: u64) -> u64 {
    let mut h = mix(master);
    for p in parts {
        h = mix(h ^ label_hash(p));
    }
    mix(h ^ mix(index))
}

/// The seeds of one episode, derived from (master seed, scenario, policy, episode index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EpisodeSeeds {
    /// Placement of robot and source: depends on (master, scenario, episode) only, so every
    /// policy of a scenario meets the same sources and starts.
    pub world: u64,
    /// Measurement noise, detection draws and the policy's own randomness: depends on
    /// (master, scenario, policy, episode).
    pub run: u64,
}

impl EpisodeSeeds {
    /// The seeds of episode `episode` of `policy` in `scenario` under `master`.
    #[must_use]
    pub fn derive(master: u64, scenario: &str, policy: &str, episode: u64) -> Self {
        Self {
            world: stream_seed(master, &["world", scenario], episode),
            run: stream_seed(master, &["run", scenario, policy], episode),
        }
    }

    fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
        let mut bytes = [0u8; 32];
        for (i, chunk) in bytes.chunks_exact_mut(8).enumerate() {
            chunk.copy_from_slice(&mix(seed ^ mix(i as u64)).to_le_bytes());
        }
        let mut rng = ChaCha8Rng::from_seed(bytes);
        rng.set_stream(stream);
        rng
    }

    pub(crate) fn world_rng(self) -> ChaCha8Rng {
        Self::rng(self.world, 0)
    }

    /// The world's own randomness (puffs, the wind's meander): from the world seed, so every
    /// policy of a scenario meets the same world, on a stream of its own, so placement
    /// draws are those of a scenario without a world.
    #[must_use]
    pub fn world_run_rng(self) -> ChaCha8Rng {
        Self::rng(self.world, 3)
    }

    pub(crate) fn sensor_rng(self) -> ChaCha8Rng {
        Self::rng(self.run, 1)
    }

    pub(crate) fn policy_rng(self) -> ChaCha8Rng {
        Self::rng(self.run, 2)
    }

    /// The belief's own draws (the particle filter of several sources): a stream of its own,
    /// so the others are those of an episode without one.
    pub(crate) fn estimator_rng(self) -> ChaCha8Rng {
        Self::rng(self.run, 4)
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;

    #[test]
    fn seeds_are_stable_and_distinct() {
        let a = EpisodeSeeds::derive(2021, "wind", "blmpc", 3);
        assert_eq!(a, EpisodeSeeds::derive(2021, "wind", "blmpc", 3));
        assert_ne!(a.run, EpisodeSeeds::derive(2021, "wind", "blmpc", 4).run);
        assert_ne!(
            a.run,
            EpisodeSeeds::derive(2021, "wind", "expected-rate", 3).run
        );
        assert_ne!(
            a.world,
            EpisodeSeeds::derive(2022, "wind", "blmpc", 3).world
        );
        // The world does not depend on the policy.
        assert_eq!(
            a.world,
            EpisodeSeeds::derive(2021, "wind", "expected-rate", 3).world
        );
        let mut s = a.sensor_rng();
        let mut p = a.policy_rng();
        assert_ne!(s.next_u64(), p.next_u64());
    }

    /// Pins the streams: if this fails, recorded results would change.
    #[test]
    fn streams_are_pinned() {
        assert_eq!(stream_seed(0, &[], 0), mix(mix(0) ^ mix(0)));
        let mut rng = EpisodeSeeds { world: 1, run: 2 }.world_rng();
        let first = rng.next_u64();
        let mut again = EpisodeSeeds { world: 1, run: 99 }.world_rng();
        assert_eq!(first, again.next_u64());
        assert_eq!(label_hash(""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(label_hash("a"), 0xAF63_DC4C_8601_EC8C);
    }
}
