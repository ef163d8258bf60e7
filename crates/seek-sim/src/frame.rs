//! A posterior stored compactly, for viewers: 16 bits per cell on a log scale.
//!
//! A full `f64` snapshot of a 101 x 101 posterior is about 200 kB of JSON; a viewer needs
//! to colour cells and read a probability off them, not the last digit. A
//! [`CompactPosterior`] keeps `log10 pi(x)` between [`FLOOR`] and 1 in 65535 levels (two
//! bytes per cell, base64 in JSON: 27 kB at 101 x 101), a relative error of at most
//! 0.027 % of the probability; cells below the floor (zeroed ones included) are stored as
//! 0 and read back as 0.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;
use seek_core::math;
use serde::{Deserialize, Serialize};

/// The smallest probability a compact posterior distinguishes from zero.
pub const FLOOR: f64 = 1e-15;

/// The encoding's name, written with the data so that a reader can refuse another.
pub const ENCODING: &str = "log10-u16-le-base64";

/// The largest level: `log10 p = 0`.
const TOP: f64 = 65535.0;

/// A posterior of `W x H` cells in grid index order (`y * W + x`), 16 bits per cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompactPosterior {
    /// How `data` is written: [`ENCODING`], level `v` (little-endian `u16`) meaning 0 for
    /// `v = 0` and `10^(log10(floor) (1 - (v - 1) / 65534))` otherwise.
    pub encoding: String,
    /// The smallest probability kept.
    pub floor: f64,
    /// The levels, two bytes per cell, base64 (standard alphabet, padded).
    pub data: String,
}

impl CompactPosterior {
    /// Encodes probabilities (grid index order).
    #[must_use]
    pub fn encode(probs: &[f64]) -> Self {
        let lf = math::log10(FLOOR);
        let mut bytes = Vec::with_capacity(probs.len() * 2);
        for &p in probs {
            let v: u16 = if p >= FLOOR {
                let t = (math::log10(p.min(1.0)) - lf) / -lf;
                // t in [0, 1]: levels 1..=65535.
                (1.0 + (t * (TOP - 1.0)).round()) as u16
            } else {
                0
            };
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        Self {
            encoding: ENCODING.to_owned(),
            floor: FLOOR,
            data: STANDARD.encode(bytes),
        }
    }

    /// The levels, one per cell.
    ///
    /// # Errors
    /// A message saying what is wrong: another encoding, a floor outside `(0, 1)`, data
    /// that is not base64 or not two bytes per cell of `cells`.
    pub fn levels(&self, cells: usize) -> Result<Vec<u16>, String> {
        if self.encoding != ENCODING {
            return Err(format!(
                "posterior encoding \"{}\" is not the one this version reads (\"{ENCODING}\")",
                self.encoding
            ));
        }
        if !(self.floor > 0.0 && self.floor < 1.0) {
            return Err(format!(
                "posterior floor must be in (0, 1), got {}",
                self.floor
            ));
        }
        let bytes = STANDARD
            .decode(&self.data)
            .map_err(|e| format!("posterior data is not base64: {e}"))?;
        if bytes.len() != cells * 2 {
            return Err(format!(
                "posterior data has {} bytes, {} cells need {}",
                bytes.len(),
                cells,
                cells * 2
            ));
        }
        Ok(bytes
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect())
    }

    /// The probabilities, one per cell (0 below the floor).
    ///
    /// # Errors
    /// As [`levels`](Self::levels).
    pub fn decode(&self, cells: usize) -> Result<Vec<f64>, String> {
        let lf = math::log10(self.floor);
        Ok(self
            .levels(cells)?
            .into_iter()
            .map(|v| level_probability(v, lf))
            .collect())
    }
}

/// The probability of level `v` for a floor of `10^lf`.
fn level_probability(v: u16, lf: f64) -> f64 {
    if v == 0 {
        0.0
    } else {
        math::powf(10.0, lf * (1.0 - (f64::from(v) - 1.0) / (TOP - 1.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_come_back_within_the_stated_relative_error() {
        // Half a level is 15 / 65534 / 2 decades: 10^(1.14e-4) - 1 = 2.64e-4 relative.
        let probs: Vec<f64> = (0..2000)
            .map(|i| math::powf(10.0, -15.0 * f64::from(i) / 1999.0))
            .collect();
        let back = CompactPosterior::encode(&probs)
            .decode(probs.len())
            .unwrap();
        for (p, q) in probs.iter().zip(&back) {
            assert!((q / p - 1.0).abs() <= 2.64e-4, "{p} came back as {q}");
        }
        assert_eq!(back[0], 1.0);
    }

    #[test]
    fn cells_below_the_floor_read_as_zero_and_the_size_is_two_bytes_per_cell() {
        let probs = [0.0, 1e-16, 1e-15, 0.5];
        let c = CompactPosterior::encode(&probs);
        // 0.5: 1 + round((15 - 0.30103) / 15 * 65534) = 1 + round(64218.8).
        assert_eq!(c.levels(4).unwrap(), vec![0, 0, 1, 64220]);
        let back = c.decode(4).unwrap();
        assert_eq!(&back[..2], &[0.0, 0.0]);
        assert!((back[2] / 1e-15 - 1.0).abs() < 1e-12);
        assert_eq!(c.data.len(), 12); // 8 bytes, base64
    }

    #[test]
    fn malformed_data_is_refused_with_what_is_wrong() {
        let mut c = CompactPosterior::encode(&[0.25; 4]);
        assert!(
            c.decode(5)
                .unwrap_err()
                .contains("8 bytes, 5 cells need 10")
        );
        c.data.push('!');
        assert!(c.decode(4).unwrap_err().contains("not base64"));
        c.encoding = "f32".into();
        assert!(c.decode(4).unwrap_err().contains("\"f32\""));
    }
}
