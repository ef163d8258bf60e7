//! Several sources in `[scenario]` (SPEC section 15): `sources`, a list of cells in
//! `source`, `source_estimator` and `particles`, read into a [`Sources`].

use seek_bayes::{EXACT_SET_LIMIT, MAX_SOURCES, SetEstimator};
use seek_core::{Cell, Grid};
use seek_sim::Sources;

use super::placement::{SourceEstimatorParam, SourceParam};
use super::problem::Problem;
use super::scenario::ScenarioParams;

/// The particle filter's default size for several sources: 4,000 sets (`docs/design.md`,
/// "Several sources", for the cost and the check behind it).
pub const DEFAULT_PARTICLES: usize = 4_000;

impl ScenarioParams {
    /// Several sources (SPEC section 15) when `sources > 1`: their number, cells and
    /// estimator, with `auto` resolved on `grid` (exact up to `EXACT_SET_LIMIT` sets).
    ///
    /// # Errors
    /// `sources` outside `1..=MAX_SOURCES`, a source list of another length, an estimator
    /// key without several sources, or `particles` with the exact belief.
    pub(super) fn several_sources(&self, grid: Grid) -> Result<Option<Sources>, Problem> {
        let k = self.sources.unwrap_or(1);
        if !(1..=MAX_SOURCES).contains(&k) {
            return Err(Problem::new(
                "scenario.sources",
                format!("must be in 1..={MAX_SOURCES}, got {k}"),
            ));
        }
        let cells = match &self.source {
            SourceParam::List(cells) if cells.len() != k => {
                return Err(Problem::new(
                    "scenario.source",
                    format!(
                        "must be \"uniform\" or a list of scenario.sources = {k} cells, got a list of {}",
                        cells.len()
                    ),
                ));
            }
            SourceParam::List(cells) => Some(cells.iter().map(|&[x, y]| Cell::new(x, y)).collect()),
            SourceParam::Cell(_) if k > 1 => {
                return Err(Problem::new(
                    "scenario.source",
                    format!(
                        "must be \"uniform\" or a list of scenario.sources = {k} cells, got one cell"
                    ),
                ));
            }
            _ => None,
        };
        if k == 1 {
            for (key, given) in [
                ("scenario.source_estimator", self.source_estimator.is_some()),
                ("scenario.particles", self.particles.is_some()),
            ] {
                if given {
                    return Err(Problem::new(
                        key,
                        "holds the belief over several sources: only with scenario.sources > 1",
                    ));
                }
            }
            return Ok(None);
        }
        let free = grid.len().saturating_sub(1) as u64;
        let mut sets: u64 = 1;
        for j in 0..k as u64 {
            sets = sets.saturating_mul(free.saturating_sub(j)) / (j + 1);
        }
        let estimator = match self.source_estimator.unwrap_or_default() {
            SourceEstimatorParam::Exact => {
                if let Some(n) = self.particles {
                    return Err(Problem::new(
                        "scenario.particles",
                        format!(
                            "is the particle filter's, got {n} with source_estimator = \"exact\""
                        ),
                    ));
                }
                SetEstimator::Exact
            }
            SourceEstimatorParam::Auto if sets <= EXACT_SET_LIMIT && self.particles.is_none() => {
                SetEstimator::Exact
            }
            _ => SetEstimator::Particles(self.particles.unwrap_or(DEFAULT_PARTICLES)),
        };
        Ok(Some(Sources {
            count: k,
            cells,
            estimator,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::scenario::tests::params;
    use crate::registry::Registry;

    #[test]
    fn several_sources_parse_and_bad_ones_name_the_key() {
        let registry = Registry::standard();
        let sources = |text: &str| params(&format!("grid = [11, 9]\nstart = [0, 0]\n{text}"));
        let (s, resolved) = sources("sources = 2\nsource = [[3, 3], [8, 5]]")
            .validate(&registry)
            .unwrap();
        let m = s.sources().unwrap();
        assert_eq!(m.count, 2);
        assert_eq!(
            m.cells.as_deref(),
            Some(&[Cell::new(3, 3), Cell::new(8, 5)][..])
        );
        // 98 cells outside the start: 4,753 pairs, held exactly under `auto`.
        assert_eq!(m.estimator, SetEstimator::Exact);
        assert_eq!(resolved.sources, Some(2));
        let (s, _) = sources("sources = 3\nsource = \"uniform\"\nparticles = 500")
            .validate(&registry)
            .unwrap();
        let m = s.sources().unwrap();
        assert_eq!(
            (m.cells.is_none(), m.estimator),
            (true, SetEstimator::Particles(500))
        );
        let big = params("grid = [101, 101]\nsources = 2\nsource = \"uniform\"")
            .validate(&registry)
            .unwrap()
            .0;
        assert_eq!(
            big.sources().unwrap().estimator,
            SetEstimator::Particles(DEFAULT_PARTICLES)
        );
        // One source: no Sources, the plain scenario.
        let (s, _) = sources("sources = 1\nsource = [3, 3]")
            .validate(&registry)
            .unwrap();
        assert!(s.sources().is_none());
        let error = |text: &str| {
            let e = sources(text).validate(&registry).unwrap_err();
            (e.key, e.message)
        };
        let cases: [(&str, &str, &[&str]); 11] = [
            ("sources = 0", "scenario.sources", &["1..=8", "got 0"]),
            ("sources = 9", "scenario.sources", &["got 9"]),
            (
                "sources = 3\nsource = [[3, 3], [8, 5]]",
                "scenario.source",
                &["sources = 3", "list of 2"],
            ),
            (
                "sources = 2\nsource = [3, 3]",
                "scenario.source",
                &["one cell"],
            ),
            (
                "sources = 2\nsource = [[3, 3], [3, 3]]",
                "scenario.source",
                &["[3, 3]", "every other source"],
            ),
            (
                "sources = 2\nsource = [[3, 3], [30, 3]]",
                "scenario.source",
                &["[30, 3]", "11 x 9"],
            ),
            (
                "sources = 2\nsource = [[3, 3], [0, 0]]",
                "scenario.source",
                &["[0, 0]", "scenario.start"],
            ),
            (
                "source_estimator = \"particles\"",
                "scenario.source_estimator",
                &["scenario.sources > 1"],
            ),
            (
                "sources = 2\nsource_estimator = \"exact\"\nparticles = 100",
                "scenario.particles",
                &["got 100"],
            ),
            (
                "sources = 2\nparticles = 5",
                "scenario.particles",
                &["10..=1000000", "got 5"],
            ),
            ("sources = 2\nrobots = 2", "scenario.robots", &["one robot"]),
        ];
        for (text, key, words) in cases {
            let (k, message) = error(text);
            assert_eq!(k, key, "{text}: {message}");
            for w in words {
                assert!(message.contains(w), "{text}: {message}");
            }
        }
        let e = params("grid = [101, 101]\nsources = 2\nsource_estimator = \"exact\"")
            .validate(&registry)
            .unwrap_err();
        assert_eq!(e.key, "scenario.source_estimator");
        assert!(
            e.message.contains("2000000") && e.message.contains("52014900"),
            "{}",
            e.message
        );
    }
}
