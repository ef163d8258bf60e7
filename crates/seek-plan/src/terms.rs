//! The reward terms as a configuration names them (`terms = [{ term = "detection" }, ...]`,
//! SPEC section 11): each term's parameters, validated once into the term.
//!
//! The policy's own parameters come in as well: the detection term takes the policy's
//! `alpha` unless it gives its own. Which name means which term is the runner's registry's
//! business; these are the built-in ones it registers.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use seek_core::ParamError;

use crate::detection::Geometric;
use crate::params::BlmpcParams;
use crate::reward::{DetectionReward, InformationReward, TerminalReward};

/// `{ term = "detection" }`: the detection reward `pi_k(x) beta(x, m)` with the geometric
/// `beta` of eq. (2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionTermParams {
    /// Detection probability per visit, in `(0, 1]`; default the policy's `alpha`.
    pub alpha: Option<f64>,
}

impl DetectionTermParams {
    /// The term, with `alpha` or else the policy's.
    ///
    /// # Errors
    /// An `alpha` outside `(0, 1]`.
    pub fn validate(self, policy: &BlmpcParams) -> Result<DetectionReward, ParamError> {
        let beta = Geometric::new(self.alpha.unwrap_or(policy.alpha))?;
        Ok(DetectionReward::new(Arc::new(beta)))
    }
}

/// `{ term = "terminal", lambda = 0.8 }`: the terminal reward `lambda T(x_I)` of problem
/// (11).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerminalTermParams {
    /// The weight `lambda`, finite and `>= 0`; default the paper's 0.8.
    pub lambda: f64,
}

impl Default for TerminalTermParams {
    fn default() -> Self {
        Self {
            lambda: BlmpcParams::default().lambda,
        }
    }
}

impl TerminalTermParams {
    /// The term.
    ///
    /// # Errors
    /// A `lambda` that is negative or not finite.
    pub fn validate(self) -> Result<TerminalReward, ParamError> {
        if self.lambda.is_finite() && self.lambda >= 0.0 {
            Ok(TerminalReward::new(self.lambda))
        } else {
            Err(ParamError::new(
                "lambda",
                self.lambda,
                "must be finite and >= 0",
            ))
        }
    }
}

/// `{ term = "information", weight = 1.0 }`: the information reward `weight H(pi_k)` of the
/// closing measurement (problem 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InformationTermParams {
    /// The weight of `H(pi_k)`, finite; default 1.
    pub weight: f64,
}

impl Default for InformationTermParams {
    fn default() -> Self {
        Self { weight: 1.0 }
    }
}

impl InformationTermParams {
    /// The term.
    ///
    /// # Errors
    /// A `weight` that is not finite.
    pub fn validate(self) -> Result<InformationReward, ParamError> {
        if self.weight.is_finite() {
            Ok(InformationReward::new(self.weight))
        } else {
            Err(ParamError::new("weight", self.weight, "must be finite"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_parse_with_defaults_and_check_their_keys() {
        let policy = BlmpcParams {
            alpha: 0.25,
            ..BlmpcParams::default()
        };
        let d: DetectionTermParams = toml::from_str("").unwrap();
        assert!(d.validate(&policy).is_ok());
        let e = DetectionTermParams { alpha: Some(0.0) }
            .validate(&policy)
            .unwrap_err();
        assert_eq!(e.to_string(), "alpha must be in (0, 1], got 0");
        let t: TerminalTermParams = toml::from_str("").unwrap();
        assert_eq!(t.validate().unwrap().lambda(), 0.8);
        let t: TerminalTermParams = toml::from_str("lambda = 1.5").unwrap();
        assert_eq!(t.validate().unwrap().lambda(), 1.5);
        let e = TerminalTermParams { lambda: -1.0 }.validate().unwrap_err();
        assert_eq!((e.key.as_str(), e.value.as_str()), ("lambda", "-1"));
        let i: InformationTermParams = toml::from_str("").unwrap();
        assert_eq!(i.weight, 1.0);
        let e = InformationTermParams { weight: f64::NAN }
            .validate()
            .unwrap_err();
        assert_eq!(e.key, "weight");
        let bad = toml::from_str::<TerminalTermParams>("lamda = 1.0").unwrap_err();
        assert!(bad.to_string().contains("lamda"), "{bad}");
    }
}
