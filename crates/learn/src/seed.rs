//! Deriving independent seeds from a run's seed, portably.

/// SplitMix64's finaliser: a bijective mix of 64 bits.
#[inline]
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed given to [`tabletop_grid::Env::reset`] for episode `episode` of a run seeded `seed`.
#[inline]
pub fn episode_seed(seed: u64, episode: u32) -> u64 {
    mix(mix(seed) ^ episode as u64)
}

/// A seed for one named stream of a run (the agent, the oracle's noise, evaluation…).
#[inline]
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    mix(seed ^ mix(stream.wrapping_mul(0xd1b5_4a32_d192_ed03)))
}
