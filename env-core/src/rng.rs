//! Seed derivation: one independent random stream per (seed, env index).
//!
//! Streams are keyed by mixing the pair through SplitMix64 (as NumPy's SeedSequence mixes its
//! entropy), so that seed 1's env 0 and seed 0's env 1 do not share a stream, and fed to
//! ChaCha8, whose output does not depend on the platform.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The generator used for every draw in env-core.
pub type EnvRng = ChaCha8Rng;

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of env `index` under `seed`.
pub fn env_rng(seed: u64, index: u64) -> EnvRng {
    let a = splitmix64(seed);
    let b = splitmix64(a ^ splitmix64(index.wrapping_add(0xD1B5_4A32_D192_ED03)));
    let mut key = [0u8; 32];
    for (k, chunk) in key.chunks_mut(8).enumerate() {
        chunk.copy_from_slice(&splitmix64(b.wrapping_add(k as u64)).to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_and_repeat() {
        let draw = |s, i| env_rng(s, i).gen::<u64>();
        assert_eq!(draw(3, 5), draw(3, 5));
        assert_ne!(draw(1, 0), draw(0, 1));
        assert_ne!(draw(0, 0), draw(0, 1));
    }
}
