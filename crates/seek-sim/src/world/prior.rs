//! The truth of a robot that does not know its source's release rate or wind direction and
//! has no world table (SPEC section 13): each episode draws them from the robot's prior.

use std::fmt;
use std::sync::Arc;

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;

use seek_core::{Cell, math};
use seek_field::{Field, Sensor};

use super::{SourceValues, World, WorldRun};

/// A parameter's prior as the truth draws it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterPrior {
    /// A known value.
    Fixed(f64),
    /// Uniform on `[min, max]`.
    Uniform {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// `ln` of the value uniform on `[ln min, ln max]`.
    LogUniform {
        /// Lower end, `> 0`.
        min: f64,
        /// Upper end.
        max: f64,
    },
}

impl ParameterPrior {
    /// A draw with one uniform number of `rng` (none for a fixed value).
    pub fn draw(&self, rng: &mut dyn Rng) -> f64 {
        match *self {
            Self::Fixed(v) => v,
            Self::Uniform { min, max } => min + rng.random::<f64>() * (max - min),
            Self::LogUniform { min, max } => {
                let (a, b) = (math::ln(min), math::ln(max));
                math::exp(a + rng.random::<f64>() * (b - a))
            }
        }
    }

    /// Whether the value is unknown.
    #[must_use]
    pub fn is_unknown(&self) -> bool {
        !matches!(self, Self::Fixed(_))
    }
}

/// Builds the world's field at `(release_rate, wind_angle)`. It must succeed for every value
/// the priors can draw: [`PriorWorld::new`] tries both ends of each.
pub type FieldAt = Arc<dyn Fn(f64, f64) -> Result<Arc<dyn Field>, String> + Send + Sync>;

/// A world whose field has its release rate and wind angle drawn from their priors at the
/// start of each episode (from the episode's world stream, so every policy of a scenario
/// meets the same source), then draws measurements from `sensor` as the model does.
#[derive(Clone)]
pub struct PriorWorld {
    release_rate: ParameterPrior,
    wind_angle: ParameterPrior,
    field_at: FieldAt,
    sensor: Arc<dyn Sensor>,
    /// Which values the episodes report as the truth (release rate, wind angle).
    reported: (bool, bool),
}

impl fmt::Debug for PriorWorld {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PriorWorld")
            .field("release_rate", &self.release_rate)
            .field("wind_angle", &self.wind_angle)
            .field("sensor", &self.sensor)
            .finish_non_exhaustive()
    }
}

impl PriorWorld {
    /// The world of `field_at` and `sensor` with the parameters drawn from these priors.
    ///
    /// # Errors
    /// The message of `field_at` at the first combination of the priors' ends it refuses.
    pub fn new(
        release_rate: ParameterPrior,
        wind_angle: ParameterPrior,
        field_at: FieldAt,
        sensor: Arc<dyn Sensor>,
    ) -> Result<Self, String> {
        let ends = |p: ParameterPrior| match p {
            ParameterPrior::Fixed(v) => [v, v],
            ParameterPrior::Uniform { min, max } | ParameterPrior::LogUniform { min, max } => {
                [min, max]
            }
        };
        for q in ends(release_rate) {
            for a in ends(wind_angle) {
                field_at(q, a)?;
            }
        }
        Ok(Self {
            release_rate,
            wind_angle,
            field_at,
            sensor,
            reported: (release_rate.is_unknown(), wind_angle.is_unknown()),
        })
    }

    /// Which values the episodes report as the truth: by default the drawn ones; a robot
    /// that estimates a parameter this world fixes wants that one too.
    #[must_use]
    pub fn reporting(mut self, release_rate: bool, wind_angle: bool) -> Self {
        self.reported = (release_rate, wind_angle);
        self
    }
}

impl World for PriorWorld {
    fn begin(&self, source: Cell, mut rng: ChaCha8Rng) -> Box<dyn WorldRun> {
        let release_rate = self.release_rate.draw(&mut rng);
        let wind_angle = self.wind_angle.draw(&mut rng);
        // Both ends of each prior built in `new`; the field is smooth in between.
        let field = (self.field_at)(release_rate, wind_angle).unwrap_or_else(|e| {
            panic!(
                "the world's field at release_rate = {release_rate}, wind_angle = {wind_angle}: {e}"
            )
        });
        Box::new(PriorRun {
            field,
            sensor: Arc::clone(&self.sensor),
            source,
            truth: SourceValues {
                release_rate: self.reported.0.then_some(release_rate),
                wind_angle: self.reported.1.then_some(wind_angle),
            },
        })
    }
}

/// A [`PriorWorld`]'s episode: its drawn field, every measurement a fresh sensor draw.
#[derive(Debug, Clone)]
struct PriorRun {
    field: Arc<dyn Field>,
    sensor: Arc<dyn Sensor>,
    source: Cell,
    truth: SourceValues,
}

impl WorldRun for PriorRun {
    fn measure(&mut self, cell: Cell, _from: f64, _dt: f64, noise: &mut dyn Rng) -> u32 {
        self.sensor
            .sample(self.field.rate(self.source, cell), noise)
    }

    fn clone_run(&self) -> Box<dyn WorldRun> {
        Box::new(self.clone())
    }

    fn source_values(&self) -> SourceValues {
        self.truth
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use seek_field::{PlumeParams, PoissonSensor};

    fn world(release: ParameterPrior, wind: ParameterPrior) -> Result<PriorWorld, String> {
        let field_at: FieldAt = Arc::new(|q, a| {
            PlumeParams {
                release_rate: q,
                wind: [0.0, 1.0],
                wind_angle: a,
                ..PlumeParams::default()
            }
            .validate()
            .map(|p| Arc::new(p) as Arc<dyn Field>)
            .map_err(|e| e.to_string())
        });
        PriorWorld::new(
            release,
            wind,
            field_at,
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
    }

    #[test]
    fn each_episode_draws_its_parameters_from_the_priors() {
        let w = world(
            ParameterPrior::LogUniform {
                min: 0.1,
                max: 10.0,
            },
            ParameterPrior::Uniform {
                min: -0.6,
                max: 0.6,
            },
        )
        .unwrap();
        let (mut below_one, n) = (0, 2000);
        for seed in 0..n {
            let run = w.begin(Cell::new(3, 3), ChaCha8Rng::seed_from_u64(seed));
            let v = run.source_values();
            let (q, a) = (v.release_rate.unwrap(), v.wind_angle.unwrap());
            assert!((0.1..=10.0).contains(&q) && (-0.6..=0.6).contains(&a));
            below_one += usize::from(q < 1.0);
        }
        // Log-uniform on [0.1, 10]: half the draws below 1 (binomial sd 22 of 2000).
        assert!((below_one as i64 - 1000).abs() < 100, "{below_one}");
        let same = |s| {
            w.begin(Cell::new(3, 3), ChaCha8Rng::seed_from_u64(s))
                .source_values()
        };
        assert_eq!(same(7), same(7));
        let fixed = world(
            ParameterPrior::Fixed(3.0),
            ParameterPrior::Uniform { min: 0.0, max: 0.1 },
        )
        .unwrap()
        .begin(Cell::new(1, 1), ChaCha8Rng::seed_from_u64(1))
        .source_values();
        assert_eq!(
            fixed.release_rate, None,
            "a known value is not reported as a truth"
        );
    }

    #[test]
    fn a_prior_whose_end_the_field_refuses_is_an_error() {
        let e = world(
            ParameterPrior::LogUniform {
                min: 0.1,
                max: 10.0,
            },
            ParameterPrior::Uniform {
                min: -0.6,
                max: f64::INFINITY,
            },
        )
        .unwrap_err();
        assert!(e.contains("wind_angle"), "{e}");
    }
}
