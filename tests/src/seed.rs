//! Seeds of the randomized tests: every one is fixed by default, printed, and can be changed with
//! `HESS_TEST_SEED=<u64>` (one value for all, so `tools/seed_sweep.sh` can rerun the lot under
//! other seeds). A red run is then reproducible from its own output.
//!
//! One file for both test crates: `e2e` has it as a module, the orchestrator's tests include it
//! with `#[path]` (a dev-dependency on `e2e` would be a cycle).
#![allow(dead_code)] // each including test uses some of these

use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// The environment variable that overrides every test's default seed.
pub const SEED_ENV: &str = "HESS_TEST_SEED";

/// The seed `test` uses: `HESS_TEST_SEED` if set, else `default`. Printed either way (cargo shows
/// it for a failing test, or with `--nocapture`).
pub fn test_seed(test: &str, default: u64) -> u64 {
    let seed = match std::env::var(SEED_ENV) {
        Ok(s) => s
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{SEED_ENV}={s:?} is not an unsigned 64-bit integer")),
        Err(_) => default,
    };
    println!("{test}: seed {seed} (rerun with {SEED_ENV}={seed})");
    seed
}

/// A proptest runner with `cases` cases drawn from `test_seed(test, default)`, no failure files.
pub fn seeded_runner(test: &str, default: u64, cases: u32) -> TestRunner {
    let seed = test_seed(test, default);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key))
}

/// SplitMix64: a fixed-seed generator, enough for test cases.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}
