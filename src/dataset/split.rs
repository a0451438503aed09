//! Splitting a survey by scene into training, validation and test sets.
//!
//! A scene is one surface location; its photos share the texture, so a
//! scene on both sides would let the network be tested on texture it was
//! trained on. Whole scenes are therefore drawn: about 20 % of them held out
//! for test, and the rest split 80/20 into training and validation (the
//! thesis's proportions), by a seeded shuffle.

use super::DatasetError;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which set a scene, photo or patch belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Validation,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::Test];
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
        })
    }
}

/// The scenes of each set, sorted by name.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneSplit {
    pub train: Vec<String>,
    pub validation: Vec<String>,
    pub test: Vec<String>,
}

impl SceneSplit {
    /// The set `scene` is in, if it is in any.
    pub fn of(&self, scene: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|&s| self.scenes(s).iter().any(|x| x == scene))
    }

    pub fn scenes(&self, split: Split) -> &[String] {
        match split {
            Split::Train => &self.train,
            Split::Validation => &self.validation,
            Split::Test => &self.test,
        }
    }
}

/// How many of `n` scenes a fraction asks for: none for 0, else at least one.
fn share_of(n: usize, fraction: f64) -> usize {
    if fraction <= 0.0 { 0 } else { ((n as f64 * fraction).round() as usize).max(1) }
}

/// Draws `test_fraction` of the distinct `scenes` for test, then
/// `validation_fraction` of the rest for validation; the remainder trains.
/// At least one scene goes to each set whose fraction is not 0, and at least
/// one always trains.
pub fn split_scenes(
    scenes: &[String],
    test_fraction: f64,
    validation_fraction: f64,
    seed: u64,
) -> Result<SceneSplit, DatasetError> {
    let mut names: Vec<String> = scenes.to_vec();
    names.sort();
    names.dedup();
    let n = names.len();
    let needed = 1 + usize::from(test_fraction > 0.0) + usize::from(validation_fraction > 0.0);
    if n < needed {
        return Err(DatasetError::TooFewScenes { found: n, needed, scenes: names });
    }
    let held_for_validation = usize::from(validation_fraction > 0.0);
    let n_test = share_of(n, test_fraction).min(n - 1 - held_for_validation);
    let n_validation = share_of(n - n_test, validation_fraction).min(n - n_test - 1);
    let n_train = n - n_test - n_validation;
    names.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut take = |k: usize| {
        let mut part: Vec<String> = names.drain(..k).collect();
        part.sort();
        part
    };
    let test = take(n_test);
    let validation = take(n_validation);
    let train = take(n_train);
    Ok(SceneSplit { train, validation, test })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenes(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("scene{i:02}")).collect()
    }

    #[test]
    fn every_scene_lands_on_exactly_one_side() {
        for n in [3, 5, 10, 37] {
            for seed in 0..20 {
                let s = split_scenes(&scenes(n), 0.2, 0.2, seed).unwrap();
                let mut all: Vec<&String> = s.train.iter().chain(&s.validation).chain(&s.test).collect();
                assert_eq!(all.len(), n);
                all.sort();
                all.dedup();
                assert_eq!(all.len(), n, "a scene on two sides");
                assert!(!s.train.is_empty() && !s.validation.is_empty() && !s.test.is_empty());
            }
        }
    }

    #[test]
    fn proportions_follow_the_fractions() {
        let s = split_scenes(&scenes(50), 0.2, 0.2, 1).unwrap();
        assert_eq!((s.test.len(), s.validation.len(), s.train.len()), (10, 8, 32));
        let s = split_scenes(&scenes(10), 0.0, 0.2, 1).unwrap();
        assert_eq!((s.test.len(), s.validation.len(), s.train.len()), (0, 2, 8));
    }

    #[test]
    fn the_seed_decides_and_repeats() {
        let a = split_scenes(&scenes(20), 0.2, 0.2, 7).unwrap();
        assert_eq!(a, split_scenes(&scenes(20), 0.2, 0.2, 7).unwrap());
        assert!((0..10).any(|s| split_scenes(&scenes(20), 0.2, 0.2, s).unwrap().test != a.test));
        assert_eq!(a.of(&a.test[0]), Some(Split::Test));
        assert_eq!(a.of("elsewhere"), None);
    }

    #[test]
    fn too_few_scenes_are_refused_by_name() {
        let err = split_scenes(&scenes(2), 0.2, 0.2, 1).unwrap_err();
        assert_eq!(
            err.to_string(),
            "2 scenes (scene00, scene01) cannot be split by scene: at least 3 are needed, one to train on and one for each held-out set"
        );
        assert!(split_scenes(&scenes(1), 0.0, 0.0, 1).is_ok());
    }
}
