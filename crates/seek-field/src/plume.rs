//! The turbulent-plume hit rate of eq. (16).

use serde::{Deserialize, Serialize};

use seek_core::{Cell, math};

use crate::error::{finite, positive};
use seek_core::ParamError;

use crate::{Field, bessel_k0};

/// Parameters of the plume model as they appear in a configuration (`[scenario.field]`,
/// `model = "plume"`); defaults are the paper's (section VI), without wind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlumeParams {
    /// Release rate `Rs` of the source (particles per second).
    #[serde(default = "defaults::release_rate")]
    pub release_rate: f64,
    /// Particle lifetime `tau` (seconds).
    #[serde(default = "defaults::lifetime")]
    pub lifetime: f64,
    /// Diffusivity `D` (cells^2 per second).
    #[serde(default = "defaults::diffusivity")]
    pub diffusivity: f64,
    /// Mean wind `V = [vx, vy]` (cells per second).
    #[serde(default)]
    pub wind: [f64; 2],
    /// A rotation of `wind` (radians, counter-clockwise; SPEC section 13): the plume's wind
    /// is `wind` turned by this angle. Default 0, when it is not written out, so tables
    /// resolved before the key existed read and write the same.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub wind_angle: f64,
    /// Sensor size `a` (cells).
    #[serde(default = "defaults::sensor_size")]
    pub sensor_size: f64,
}

#[allow(
    clippy::trivially_copy_pass_by_ref,
    reason = "serde's skip_serializing_if signature"
)]
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

mod defaults {
    pub(super) fn release_rate() -> f64 {
        1.0
    }
    pub(super) fn lifetime() -> f64 {
        2500.0
    }
    pub(super) fn diffusivity() -> f64 {
        1.0
    }
    pub(super) fn sensor_size() -> f64 {
        1.0
    }
}

impl Default for PlumeParams {
    fn default() -> Self {
        Self {
            release_rate: defaults::release_rate(),
            lifetime: defaults::lifetime(),
            diffusivity: defaults::diffusivity(),
            wind: [0.0, 0.0],
            wind_angle: 0.0,
            sensor_size: defaults::sensor_size(),
        }
    }
}

impl PlumeParams {
    /// The isotropic model of OTTO (Loisy & Eloy 2022) as a plume: no wind, `a = 1/2`,
    /// `gamma = lambda_over_dx` (so `tau = lambda^2 / D` with `D = 1`), and
    /// `Rs = r_dt / dt`, so that the mean hits per measurement are
    /// `r_dt K0(d / lambda) / ln(2 lambda)` (SPEC section 10).
    #[must_use]
    pub fn isotropic(lambda_over_dx: f64, r_dt: f64, dt: f64) -> Self {
        Self {
            release_rate: r_dt / dt,
            lifetime: lambda_over_dx * lambda_over_dx,
            diffusivity: 1.0,
            wind: [0.0, 0.0],
            wind_angle: 0.0,
            sensor_size: 0.5,
        }
    }

    /// With another wind.
    #[must_use]
    pub fn with_wind(mut self, wind: [f64; 2]) -> Self {
        self.wind = wind;
        self
    }

    /// Checks every parameter and precomputes `gamma` and `ln(gamma / a)`.
    ///
    /// # Errors
    /// A parameter that is not finite, a non-positive rate, lifetime, diffusivity or sensor
    /// size, or a plume whose `gamma` does not exceed the sensor size.
    pub fn validate(self) -> Result<Plume, ParamError> {
        let release_rate = positive("release_rate", self.release_rate)?;
        let lifetime = positive("lifetime", self.lifetime)?;
        let diffusivity = positive("diffusivity", self.diffusivity)?;
        let wind = [
            finite("wind", self.wind[0]).map_err(|e| e.at_index(0))?,
            finite("wind", self.wind[1]).map_err(|e| e.at_index(1))?,
        ];
        let wind_angle = finite("wind_angle", self.wind_angle)?;
        // Without a rotation the wind is used as given, so every old plume keeps its bits.
        let wind = if wind_angle == 0.0 {
            wind
        } else {
            rotate(wind, wind_angle)
        };
        let sensor_size = positive("sensor_size", self.sensor_size)?;
        let speed2 = wind[0] * wind[0] + wind[1] * wind[1];
        let gamma =
            (diffusivity * lifetime / (1.0 + speed2 * lifetime / (4.0 * diffusivity))).sqrt();
        if !(gamma > sensor_size) {
            // ln(gamma / a) of eq. (16) must be positive.
            return Err(ParamError::new(
                "sensor_size",
                sensor_size,
                format!(
                    "must be below the plume travel distance gamma = {gamma} (ln(gamma/a) > 0 in eq. 16)"
                ),
            ));
        }
        Ok(Plume {
            params: self,
            gamma,
            prefactor: release_rate / math::ln(gamma / sensor_size),
            drift: [wind[0] / (2.0 * diffusivity), wind[1] / (2.0 * diffusivity)],
        })
    }
}

/// `v` turned counter-clockwise by `angle` radians.
#[must_use]
pub fn rotate(v: [f64; 2], angle: f64) -> [f64; 2] {
    let (sin, cos) = (math::sin(angle), math::cos(angle));
    [v[0] * cos - v[1] * sin, v[0] * sin + v[1] * cos]
}

/// The turbulent-plume field, eq. (16):
/// `R = Rs / ln(gamma/a) * exp(-<theta - x, V> / (2D)) * K0(|theta - x| / gamma)`,
/// `gamma = sqrt(D tau / (1 + |V|^2 tau / (4D)))`.
///
/// `K0` diverges at zero distance, so at `x = theta` the distance is taken as `a / 2`
/// (SPEC section 2): the rate is finite there and, for the paper's parameters, the unique
/// maximum. Translation invariant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plume {
    params: PlumeParams,
    gamma: f64,
    prefactor: f64,
    drift: [f64; 2],
}

impl Plume {
    /// The validated parameters.
    #[must_use]
    pub fn params(&self) -> &PlumeParams {
        &self.params
    }

    /// The mean distance a particle travels in its lifetime, `gamma`.
    #[must_use]
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Eq. (16) at the offset `(dx, dy) = theta - x`.
    #[must_use]
    pub fn rate_offset(&self, dx: i64, dy: i64) -> f64 {
        let (dx, dy) = (dx as f64, dy as f64);
        let distance = if dx == 0.0 && dy == 0.0 {
            0.5 * self.params.sensor_size
        } else {
            (dx * dx + dy * dy).sqrt()
        };
        let advection = math::exp(-(dx * self.drift[0] + dy * self.drift[1]));
        self.prefactor * advection * bessel_k0(distance / self.gamma)
    }
}

impl Field for Plume {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        let (dx, dy) = at.offset_to(source);
        self.rate_offset(dx, dy)
    }

    fn rate_at_offset(&self, dx: i64, dy: i64) -> Option<f64> {
        Some(self.rate_offset(dx, dy))
    }

    fn is_linear_in_release_rate(&self) -> bool {
        true
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use super::*;

    fn paper() -> Plume {
        PlumeParams::default().validate().unwrap()
    }

    #[test]
    fn gamma_matches_the_paper_formula() {
        assert!((paper().gamma() - 50.0).abs() < 1e-12);
        let windy = PlumeParams::default()
            .with_wind([0.0, 1.0])
            .validate()
            .unwrap();
        let expected = (2500.0_f64 / (1.0 + 2500.0 / 4.0)).sqrt();
        assert!((windy.gamma() - expected).abs() < 1e-12);
    }

    #[test]
    fn rate_is_eq_16_away_from_the_source() {
        let p = PlumeParams::default()
            .with_wind([0.3, -0.7])
            .validate()
            .unwrap();
        let theta = Cell::new(10, 10);
        let x = Cell::new(13, 6);
        let (dx, dy) = (-3.0_f64, 4.0_f64); // theta - x
        let gamma = p.gamma();
        let expected = 1.0 / (gamma / 1.0).ln()
            * (-(dx * 0.3 + dy * -0.7) / 2.0).exp()
            * bessel_k0(5.0 / gamma);
        assert!((p.rate(theta, x) - expected).abs() <= 1e-14 * expected);
    }

    #[test]
    fn rate_is_finite_and_maximal_at_the_source() {
        for wind in [[0.0, 0.0], [0.0, 1.0]] {
            let p = PlumeParams::default().with_wind(wind).validate().unwrap();
            let theta = Cell::new(20, 20);
            let at_source = p.rate(theta, theta);
            assert!(at_source.is_finite());
            for x in 0..41 {
                for y in 0..41 {
                    let c = Cell::new(x, y);
                    if c != theta {
                        assert!(p.rate(theta, c) < at_source, "{wind:?} {c}");
                    }
                }
            }
        }
    }

    #[test]
    fn wind_angle_turns_the_wind_counter_clockwise() {
        let turned = PlumeParams {
            wind: [0.0, 1.0],
            wind_angle: std::f64::consts::FRAC_PI_2,
            ..PlumeParams::default()
        }
        .validate()
        .unwrap();
        let west = PlumeParams::default()
            .with_wind([-1.0, 0.0])
            .validate()
            .unwrap();
        let theta = Cell::new(20, 20);
        for x in [Cell::new(10, 20), Cell::new(30, 20), Cell::new(17, 24)] {
            let (a, b) = (turned.rate(theta, x), west.rate(theta, x));
            assert!((a - b).abs() <= 1e-12 * b, "{x}: {a} vs {b}");
        }
        assert!(
            turned.rate(theta, Cell::new(10, 20)) > 1e3 * turned.rate(theta, Cell::new(30, 20))
        );
        // Zero is the key's absence: same bits, and not written out.
        let plain = PlumeParams::default().with_wind([0.3, 1.0]);
        assert_eq!(
            plain.validate().unwrap().rate(theta, x_of(3, 5)),
            PlumeParams {
                wind_angle: 0.0,
                ..plain
            }
            .validate()
            .unwrap()
            .rate(theta, x_of(3, 5))
        );
        assert!(!toml::to_string(&plain).unwrap().contains("wind_angle"));
        let e = PlumeParams {
            wind_angle: f64::NAN,
            ..plain
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.to_string(), "wind_angle must be finite, got NaN");
    }

    fn x_of(x: usize, y: usize) -> Cell {
        Cell::new(x, y)
    }

    #[test]
    fn wind_carries_the_plume_downwind() {
        let p = PlumeParams::default()
            .with_wind([0.0, 1.0])
            .validate()
            .unwrap();
        let theta = Cell::new(20, 20);
        assert!(p.rate(theta, Cell::new(20, 30)) > 1e3 * p.rate(theta, Cell::new(20, 10)));
    }

    #[test]
    fn invalid_parameters_are_named() {
        let err = |p: PlumeParams| p.validate().unwrap_err().to_string();
        let base = PlumeParams::default();
        assert_eq!(
            err(PlumeParams {
                diffusivity: -1.0,
                ..base
            }),
            "diffusivity must be > 0, got -1"
        );
        assert_eq!(
            err(PlumeParams {
                lifetime: 0.0,
                ..base
            }),
            "lifetime must be > 0, got 0"
        );
        assert_eq!(
            err(base.with_wind([f64::NAN, 0.0])),
            "wind[0] must be finite, got NaN"
        );
        assert_eq!(
            err(PlumeParams {
                release_rate: f64::NAN,
                ..base
            }),
            "release_rate must be finite, got NaN"
        );
        assert!(
            err(PlumeParams {
                sensor_size: 60.0,
                ..base
            })
            .starts_with("sensor_size must be below the plume travel distance gamma")
        );
    }

    #[test]
    fn isotropic_matches_otto_mean_hits() {
        // mu(d) = R_dt K0(d / lambda) / ln(2 lambda), SPEC section 10.
        let (lambda, r_dt, dt) = (3.0, 2.0, 1.0);
        let p = PlumeParams::isotropic(lambda, r_dt, dt).validate().unwrap();
        for d in 1..20 {
            let mu = r_dt * bessel_k0(f64::from(d) / lambda) / (2.0 * lambda).ln();
            let got = p.rate_offset(i64::from(d), 0) * dt;
            assert!((got - mu).abs() <= 1e-13 * mu);
        }
    }

    #[test]
    fn deserialises_with_paper_defaults() {
        let p: PlumeParams = toml::from_str("wind = [0.0, 1.0]").unwrap();
        assert_eq!(p, PlumeParams::default().with_wind([0.0, 1.0]));
        assert!(toml::from_str::<PlumeParams>("windd = [0.0, 1.0]").is_err());
    }
}
