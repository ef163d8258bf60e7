//! A turbulent plume made of puffs (SPEC section 12), in the spirit of the filament model of
//! Farrell, Murlis, Long, Li and Cardé (Environmental Fluid Mechanics 2, 2002).
//!
//! The source emits puffs as a Poisson process of rate `puff_rate`. The world advances in
//! substeps of `substep` seconds; in each, in this order:
//! 1. the wind's direction meanders: its angle `phi` (a rotation of `wind`) is a stationary
//!    Ornstein-Uhlenbeck process of standard deviation `meander` and correlation time
//!    `meander_time`, `phi <- a phi + meander sqrt(1 - a^2) N(0, 1)` with
//!    `a = exp(-substep / meander_time)`;
//! 2. every puff is carried by the wind `R(phi) wind` and takes a random-walk step of
//!    diffusivity `puff_diffusivity`, `N(0, 2 D substep)` on each axis;
//! 3. puffs of age `puff_lifetime` or more die;
//! 4. `Poisson(puff_rate substep)` new puffs appear at the source's centre.
//!
//! A puff of age `t` is a disc of radius `r`, `r^2 = puff_radius^2 + growth t`. A measurement
//! over `(from, from + dt]` at cell `x` counts the distinct puffs whose disc covered `x`'s
//! centre at some substep of the window: hits come in bursts while a puff passes and not at
//! all between puffs, unlike the model's Poisson counts.
//!
//! Before the episode the world has run for `spin_up` seconds. That state is drawn exactly
//! rather than stepped: a puff emitted `k` substeps before the start is at the source plus
//! the wind's displacement over those `k` substeps plus `N(0, 2 D k substep)` per axis, the
//! distribution `k` random-walk steps give, so the cost is the puffs alive, not the puffs
//! times the substeps of a plume's life.
//!
//! Normal deviates come from Marsaglia's polar method with [`seek_core::math::ln`], the
//! wind's rotation from [`seek_core::math::sin`] and [`seek_core::math::cos`] and the
//! emissions from [`seek_field::poisson_sample`]: the same puffs on every platform.

use std::sync::Arc;

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use seek_core::{Cell, Grid, ParamError, math};

use super::{Picture, World, WorldRun, steps_until, substeps_in};

fn default_puff_rate() -> f64 {
    1.0
}
fn default_meander_time() -> f64 {
    10.0
}
fn default_one() -> f64 {
    1.0
}
fn default_lifetime() -> f64 {
    2500.0
}

/// The puff world's keys (`[scenario.world] kind = "puff"`); every one has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PuffParams {
    /// Puffs emitted per second (a Poisson process).
    #[serde(default = "default_puff_rate")]
    pub puff_rate: f64,
    /// The mean wind `[u, v]`, cells per second.
    #[serde(default)]
    pub wind: [f64; 2],
    /// Standard deviation of the wind's direction, radians (0: a steady wind).
    #[serde(default)]
    pub meander: f64,
    /// Correlation time of the wind's direction, seconds.
    #[serde(default = "default_meander_time")]
    pub meander_time: f64,
    /// Diffusivity of a puff's own random walk, cells^2 per second.
    #[serde(default = "default_one")]
    pub puff_diffusivity: f64,
    /// A new puff's radius, cells.
    #[serde(default = "default_one")]
    pub puff_radius: f64,
    /// Growth of the squared radius, cells^2 per second.
    #[serde(default)]
    pub growth: f64,
    /// Seconds a puff lives.
    #[serde(default = "default_lifetime")]
    pub puff_lifetime: f64,
    /// Seconds the world runs before the episode starts (default `puff_lifetime`: a
    /// developed plume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spin_up: Option<f64>,
    /// Seconds per substep of the world.
    #[serde(default = "default_one")]
    pub substep: f64,
}

impl Default for PuffParams {
    fn default() -> Self {
        Self {
            puff_rate: default_puff_rate(),
            wind: [0.0, 0.0],
            meander: 0.0,
            meander_time: default_meander_time(),
            puff_diffusivity: 1.0,
            puff_radius: 1.0,
            growth: 0.0,
            puff_lifetime: default_lifetime(),
            spin_up: None,
            substep: 1.0,
        }
    }
}

fn positive(key: &str, v: f64) -> Result<f64, ParamError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(ParamError::new(key, v, "must be a finite number > 0"))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, ParamError> {
    if v >= 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(ParamError::new(key, v, "must be a finite number >= 0"))
    }
}

/// Live puffs allowed: beyond this the emission rate times the lifetime is a mistake, not a
/// plume (and would not fit in memory).
const MAX_EXPECTED_PUFFS: f64 = 1e7;

impl PuffParams {
    /// Checks every key once.
    ///
    /// # Errors
    /// A rate, time or size that is not a finite positive number (`meander`, `growth` and
    /// `puff_diffusivity` may be 0; `spin_up` may be 0), a wind that is not finite, or
    /// more live puffs than fit in memory.
    pub fn validate(self) -> Result<PuffWorld, ParamError> {
        positive("puff_rate", self.puff_rate)?;
        for (i, w) in self.wind.iter().enumerate() {
            if !w.is_finite() {
                return Err(ParamError::new("wind", w, "must be finite").at_index(i));
            }
        }
        non_negative("meander", self.meander)?;
        positive("meander_time", self.meander_time)?;
        non_negative("puff_diffusivity", self.puff_diffusivity)?;
        positive("puff_radius", self.puff_radius)?;
        non_negative("growth", self.growth)?;
        positive("puff_lifetime", self.puff_lifetime)?;
        if let Some(s) = self.spin_up {
            non_negative("spin_up", s)?;
        }
        positive("substep", self.substep)?;
        if self.substep > self.puff_lifetime {
            return Err(ParamError::new(
                "substep",
                self.substep,
                format!("must be at most puff_lifetime ({})", self.puff_lifetime),
            ));
        }
        if self.puff_rate * self.puff_lifetime > MAX_EXPECTED_PUFFS {
            return Err(ParamError::new(
                "puff_rate",
                self.puff_rate,
                format!(
                    "times puff_lifetime ({}) must be at most {MAX_EXPECTED_PUFFS:e} live puffs",
                    self.puff_lifetime
                ),
            ));
        }
        let h = self.substep;
        let a = math::exp(-h / self.meander_time);
        Ok(PuffWorld {
            decay: a,
            kick: self.meander * (1.0 - a * a).sqrt(),
            walk: (2.0 * self.puff_diffusivity * h).sqrt(),
            emit_mean: self.puff_rate * h,
            max_age: (self.puff_lifetime / h).ceil() as i64,
            spin_up: (self.spin_up.unwrap_or(self.puff_lifetime) / h).round() as i64,
            params: self,
        })
    }
}

/// A validated puff world; [`World::begin`] makes an episode's [`PuffRun`].
#[derive(Debug, Clone)]
pub struct PuffWorld {
    params: PuffParams,
    /// `a = exp(-substep / meander_time)`.
    decay: f64,
    /// `meander sqrt(1 - a^2)`.
    kick: f64,
    /// `sqrt(2 D substep)`.
    walk: f64,
    /// `puff_rate * substep`.
    emit_mean: f64,
    /// Substeps a puff lives.
    max_age: i64,
    /// Substeps of spin-up.
    spin_up: i64,
}

impl PuffWorld {
    /// The parameters as validated.
    #[must_use]
    pub fn params(&self) -> &PuffParams {
        &self.params
    }

    /// The run of an episode with the source at `source`, as [`World::begin`] but typed.
    #[must_use]
    pub fn run(&self, source: Cell, rng: ChaCha8Rng) -> PuffRun {
        let mut run = PuffRun {
            world: Arc::new(self.clone()),
            source: [source.x as f64, source.y as f64],
            rng,
            spare: None,
            step: 0,
            angle: 0.0,
            puffs: Vec::new(),
            next_id: 0,
            window: 0,
        };
        run.spin_up();
        run
    }
}

impl World for PuffWorld {
    fn begin(&self, source: Cell, rng: ChaCha8Rng) -> Box<dyn WorldRun> {
        Box::new(self.run(source, rng))
    }
}

/// One puff: where its centre is, when it was born (a substep index) and the last window
/// that counted it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Puff {
    /// Centre, cells.
    pub x: f64,
    /// Centre, cells.
    pub y: f64,
    /// Substep of birth (negative: before the episode started).
    pub born: i64,
    id: u64,
    counted_in: u64,
}

/// A puff world's episode: the live puffs, the wind's angle and the world's clock.
#[derive(Debug, Clone)]
pub struct PuffRun {
    world: Arc<PuffWorld>,
    source: [f64; 2],
    rng: ChaCha8Rng,
    /// The second deviate of the last polar pair.
    spare: Option<f64>,
    /// Substeps done: the world's time is `step * substep`.
    step: i64,
    angle: f64,
    puffs: Vec<Puff>,
    next_id: u64,
    /// Windows measured so far (a puff counts once per window).
    window: u64,
}

impl PuffRun {
    /// The world's time, seconds since the episode started.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.step as f64 * self.world.params.substep
    }

    /// The live puffs, oldest first.
    #[must_use]
    pub fn puffs(&self) -> &[Puff] {
        &self.puffs
    }

    /// The wind's direction now, radians from `wind`.
    #[must_use]
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// The squared radius of `puff` now.
    #[must_use]
    pub fn radius_squared(&self, puff: &Puff) -> f64 {
        let p = &self.world.params;
        let age = (self.step - puff.born) as f64 * p.substep;
        p.puff_radius * p.puff_radius + p.growth * age
    }

    /// A standard normal deviate (Marsaglia's polar method, portable).
    fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let u = 2.0 * self.rng.random::<f64>() - 1.0;
            let v = 2.0 * self.rng.random::<f64>() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * math::ln(s) / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }

    /// The wind at angle `phi`, cells per second.
    fn wind(&self, phi: f64) -> [f64; 2] {
        let [u, v] = self.world.params.wind;
        if phi == 0.0 {
            return [u, v];
        }
        let (s, c) = (math::sin(phi), math::cos(phi));
        [u * c - v * s, u * s + v * c]
    }

    fn emit(&mut self, born: i64, at: [f64; 2]) {
        self.puffs.push(Puff {
            x: at[0],
            y: at[1],
            born,
            id: self.next_id,
            counted_in: 0,
        });
        self.next_id += 1;
    }

    /// The plume `spin_up` seconds after the source started, drawn exactly (module docs).
    fn spin_up(&mut self) {
        let world = Arc::clone(&self.world);
        let h = world.params.substep;
        // Puffs alive at the start were emitted at most `max_age - 1` substeps before it.
        let m = world.spin_up.min(world.max_age);
        if world.params.meander > 0.0 {
            self.angle = world.params.meander * self.normal();
        }
        // Displacement of the move into each substep j = -m + 1 ..= 0.
        let mut moves = Vec::with_capacity(m as usize);
        for _ in 0..m {
            self.turn();
            let w = self.wind(self.angle);
            moves.push([w[0] * h, w[1] * h]);
        }
        // carried[k]: the wind's displacement over the last k moves.
        let mut carried = vec![[0.0, 0.0]; m as usize + 1];
        for k in 1..=m as usize {
            let d = moves[m as usize - k];
            carried[k] = [carried[k - 1][0] + d[0], carried[k - 1][1] + d[1]];
        }
        for born in (-m + 1)..=0 {
            let k = (-born) as usize;
            let n = seek_field::poisson_sample(world.emit_mean, &mut self.rng);
            let spread = world.walk * (k as f64).sqrt();
            for _ in 0..n {
                let (dx, dy) = if spread > 0.0 {
                    (spread * self.normal(), spread * self.normal())
                } else {
                    (0.0, 0.0)
                };
                let at = [
                    self.source[0] + carried[k][0] + dx,
                    self.source[1] + carried[k][1] + dy,
                ];
                self.emit(born, at);
            }
        }
    }

    /// Step 1 of a substep: the wind's angle moves on.
    fn turn(&mut self) {
        if self.world.kick > 0.0 {
            self.angle = self.world.decay * self.angle + self.world.kick * self.normal();
        }
    }

    /// One substep (steps 1 to 4 of the module docs).
    fn advance(&mut self) {
        let world = Arc::clone(&self.world);
        let h = world.params.substep;
        self.turn();
        let [u, v] = self.wind(self.angle);
        let walk = world.walk;
        let mut puffs = std::mem::take(&mut self.puffs);
        for p in &mut puffs {
            p.x += u * h;
            p.y += v * h;
            if walk > 0.0 {
                p.x += walk * self.normal();
                p.y += walk * self.normal();
            }
        }
        self.step += 1;
        let step = self.step;
        puffs.retain(|p| step - p.born < world.max_age);
        self.puffs = puffs;
        let n = seek_field::poisson_sample(world.emit_mean, &mut self.rng);
        for _ in 0..n {
            self.emit(step, self.source);
        }
    }

    /// Advances the world to the last substep at or before `time`.
    pub fn advance_to(&mut self, time: f64) {
        let target = steps_until(time, self.world.params.substep);
        while self.step < target {
            self.advance();
        }
    }

    /// Whether `puff` covers the centre of `cell` now.
    fn covers(&self, puff: &Puff, cell: [f64; 2]) -> bool {
        let (dx, dy) = (puff.x - cell[0], puff.y - cell[1]);
        dx * dx + dy * dy <= self.radius_squared(puff)
    }

    /// The distinct puffs covering `cell`'s centre at some substep of `(from, from + dt]`.
    pub fn hits(&mut self, cell: Cell, from: f64, dt: f64) -> u32 {
        let h = self.world.params.substep;
        self.advance_to(from);
        let (first, last) = substeps_in(from, from + dt, h);
        self.window += 1;
        let window = self.window;
        let at = [cell.x as f64, cell.y as f64];
        let mut count = 0;
        for _ in first.max(self.step + 1)..=last {
            self.advance();
            let mut puffs = std::mem::take(&mut self.puffs);
            for p in &mut puffs {
                if p.counted_in != window && self.covers(p, at) {
                    p.counted_in = window;
                    count += 1;
                }
            }
            self.puffs = puffs;
        }
        count
    }

    /// [`PuffRun::hits`] at several cells over one window (a team's round): each cell's
    /// distinct puffs, from one pass over the substeps.
    pub fn hits_all(&mut self, cells: &[Cell], from: f64, dt: f64) -> Vec<u32> {
        let h = self.world.params.substep;
        self.advance_to(from);
        let (first, last) = substeps_in(from, from + dt, h);
        let mut counted: Vec<Vec<u64>> = vec![Vec::new(); cells.len()];
        for _ in first.max(self.step + 1)..=last {
            self.advance();
            for (seen, cell) in counted.iter_mut().zip(cells) {
                let at = [cell.x as f64, cell.y as f64];
                for p in &self.puffs {
                    if self.covers(p, at) && !seen.contains(&p.id) {
                        seen.push(p.id);
                    }
                }
            }
        }
        counted.iter().map(|seen| seen.len() as u32).collect()
    }

    /// A frame of the world's concentration movie (SPEC section 12's `seek world`): for each
    /// cell of `grid`, row-major from `y = 0`, the distinct puffs that covered its centre at
    /// some substep of `(from, from + span]`. A replay of such frames, `span = substep` and
    /// threshold below 1, detects a hit exactly when this world does.
    pub fn concentration(&mut self, grid: Grid, from: f64, span: f64) -> Vec<f32> {
        let h = self.world.params.substep;
        self.advance_to(from);
        let (first, last) = substeps_in(from, from + span, h);
        let (w, hh) = (grid.width(), grid.height());
        let mut covered: Vec<(u64, usize)> = Vec::new();
        for _ in first.max(self.step + 1)..=last {
            self.advance();
            for p in &self.puffs {
                let r = self.radius_squared(p).sqrt();
                let x0 = (p.x - r).ceil().max(0.0);
                let x1 = (p.x + r).floor().min(w as f64 - 1.0);
                let y0 = (p.y - r).ceil().max(0.0);
                let y1 = (p.y + r).floor().min(hh as f64 - 1.0);
                if x0 > x1 || y0 > y1 {
                    continue;
                }
                for y in y0 as usize..=y1 as usize {
                    for x in x0 as usize..=x1 as usize {
                        if self.covers(p, [x as f64, y as f64]) {
                            covered.push((p.id, y * w + x));
                        }
                    }
                }
            }
        }
        covered.sort_unstable();
        covered.dedup();
        let mut frame = vec![0.0f32; w * hh];
        for (_, i) in covered {
            frame[i] += 1.0;
        }
        frame
    }
}

impl WorldRun for PuffRun {
    fn measure(&mut self, cell: Cell, from: f64, dt: f64, _noise: &mut dyn Rng) -> u32 {
        self.hits(cell, from, dt)
    }

    fn measure_all(
        &mut self,
        cells: &[Cell],
        from: f64,
        dt: f64,
        _noise: &mut dyn Rng,
    ) -> Vec<u32> {
        self.hits_all(cells, from, dt)
    }

    fn clone_run(&self) -> Box<dyn WorldRun> {
        Box::new(self.clone())
    }

    fn frame(&mut self, grid: Grid, from: f64, span: f64) -> Option<Vec<f32>> {
        Some(self.concentration(grid, from, span))
    }

    fn picture(&mut self, time: f64) -> Option<Picture> {
        self.advance_to(time);
        let discs = self
            .puffs
            .iter()
            .map(|p| [p.x, p.y, self.radius_squared(p).sqrt()])
            .collect();
        Some(Picture::Discs(discs))
    }
}

#[cfg(test)]
#[path = "puff_tests.rs"]
mod tests;
