//! Every baseline by its configuration name (`[policies.NAME] kind = "..."`).

use serde::{Deserialize, Serialize};

use seek_policy::Policy;

use crate::{
    EntrotaxisParams, ExpectedRateParams, InfotaxisParams, RandomWalkParams, Result,
    SpaceAwareInfotaxisParams, ThompsonParams,
};

/// The `kind` values of the baselines, in the order of [`BaselineParams`].
pub const KINDS: [&str; 6] = [
    "expected-rate",
    "infotaxis",
    "entrotaxis",
    "space-aware-infotaxis",
    "thompson",
    "random-walk",
];

/// A baseline's parameters tagged by `kind`, as a `[policies.NAME]` table reads.
///
/// A runner that strips `kind` itself can deserialise the per-kind parameter structs
/// directly; this enum is the same thing in one type.
///
/// # Example
/// ```
/// use seek_baselines::{BaselineParams, InfotaxisParams};
///
/// let p: BaselineParams = toml::from_str("kind = \"infotaxis\"")?;
/// assert_eq!(p, BaselineParams::Infotaxis(InfotaxisParams::default()));
/// assert_eq!(p.kind(), "infotaxis");
/// let _policy = p.build()?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum BaselineParams {
    /// [`ExpectedRate`](crate::ExpectedRate).
    ExpectedRate(ExpectedRateParams),
    /// [`Infotaxis`](crate::Infotaxis).
    Infotaxis(InfotaxisParams),
    /// [`Entrotaxis`](crate::Entrotaxis).
    Entrotaxis(EntrotaxisParams),
    /// [`SpaceAwareInfotaxis`](crate::SpaceAwareInfotaxis).
    SpaceAwareInfotaxis(SpaceAwareInfotaxisParams),
    /// [`Thompson`](crate::Thompson).
    Thompson(ThompsonParams),
    /// [`RandomWalk`](crate::RandomWalk).
    RandomWalk(RandomWalkParams),
}

impl BaselineParams {
    /// The `kind` value.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::ExpectedRate(_) => KINDS[0],
            Self::Infotaxis(_) => KINDS[1],
            Self::Entrotaxis(_) => KINDS[2],
            Self::SpaceAwareInfotaxis(_) => KINDS[3],
            Self::Thompson(_) => KINDS[4],
            Self::RandomWalk(_) => KINDS[5],
        }
    }

    /// Validates the parameters into the policy.
    ///
    /// # Errors
    /// The kind's parameter errors.
    pub fn build(self) -> Result<Box<dyn Policy>> {
        Ok(match self {
            Self::ExpectedRate(p) => Box::new(p.validate()?),
            Self::Infotaxis(p) => Box::new(p.validate()?),
            Self::Entrotaxis(p) => Box::new(p.validate()?),
            Self::SpaceAwareInfotaxis(p) => Box::new(p.validate()?),
            Self::Thompson(p) => Box::new(p.validate()?),
            Self::RandomWalk(p) => Box::new(p.validate()?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses_and_builds() {
        for kind in KINDS {
            let p: BaselineParams = toml::from_str(&format!("kind = \"{kind}\"")).unwrap();
            assert_eq!(p.kind(), kind);
            assert!(p.build().is_ok());
        }
    }

    #[test]
    fn knobs_parse_and_unknown_keys_are_refused() {
        let p: BaselineParams =
            toml::from_str("kind = \"space-aware-infotaxis\"\ntie_tolerance = 1e-9").unwrap();
        assert_eq!(
            p,
            BaselineParams::SpaceAwareInfotaxis(SpaceAwareInfotaxisParams {
                tie_tolerance: 1e-9
            })
        );
        let bad = toml::from_str::<BaselineParams>("kind = \"infotaxis\"\nhorizon = 3");
        assert!(bad.unwrap_err().to_string().contains("horizon"));
        let bad = toml::from_str::<BaselineParams>("kind = \"thompson\"\nseed = 3");
        assert!(bad.unwrap_err().to_string().contains("seed"));
        assert!(toml::from_str::<BaselineParams>("kind = \"blmpc\"").is_err());
    }

    #[test]
    fn per_kind_structs_parse_without_kind() {
        // What a runner that strips `kind` does.
        let p: InfotaxisParams = toml::from_str("").unwrap();
        assert_eq!(p, InfotaxisParams::default());
        let t: ThompsonParams = toml::from_str("").unwrap();
        assert!(t.validate().is_ok());
        let e = toml::from_str::<ExpectedRateParams>("tie_tolerance = 2.0")
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(e.to_string(), "tie_tolerance must be in [0, 1e-3], got 2");
    }
}
