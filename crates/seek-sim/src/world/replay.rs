//! A recorded concentration movie as the world (SPEC section 12, `kind = "replay"`).
//!
//! Frame `k` of a movie of `T` frames holds the concentration over `(k ft, (k + 1) ft]`
//! (`ft` = `frame_time` seconds); the movie loops. A measurement over `(from, from + dt]` at
//! cell `x` counts the frames whose interval ends in the window and whose value at `x`
//! exceeds `threshold`. An episode starts at frame `start_frame` of the movie, or, when it
//! is not given, at a frame drawn uniformly from the episode's world stream (so episodes
//! see the plume in different phases and every policy of an episode the same one). Only whether each value exceeds the threshold matters, so a movie is
//! held as one bit per frame and cell (a 101 x 101 movie of 2,000 frames takes 2.5 MB).

use std::sync::Arc;

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use seek_core::{Cell, Grid, ParamError};

use super::{Picture, World, WorldRun, substeps_in};

/// A movie of `frames` frames on a `width x height` grid, reduced to whether each value
/// exceeds the threshold.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Movie {
    frames: usize,
    width: usize,
    height: usize,
    /// Bit `(k H + y) W + x`: frame `k` exceeds the threshold at `(x, y)`.
    bits: Vec<u64>,
}

impl Movie {
    /// The movie of `values`, frame-major then row-major (`values[(k H + y) W + x]`, the
    /// order of a C-ordered NumPy array of shape `(T, H, W)`), thresholded at `threshold`.
    ///
    /// # Errors
    /// No frames or an empty grid, `values` not `T H W` long, a threshold that is NaN, or a
    /// value that is NaN (a NaN is neither above nor below a threshold); the key is
    /// `path` for the data and `threshold` for the threshold.
    pub fn new(
        [frames, height, width]: [usize; 3],
        values: impl IntoIterator<Item = f64>,
        threshold: f64,
    ) -> Result<Self, ParamError> {
        if threshold.is_nan() {
            return Err(ParamError::new("threshold", threshold, "must be a number"));
        }
        if frames == 0 || width == 0 || height == 0 {
            return Err(ParamError::new(
                "path",
                format!("a movie of shape ({frames}, {height}, {width})"),
                "must hold at least one frame of at least one cell",
            ));
        }
        let len = frames
            .checked_mul(height)
            .and_then(|n| n.checked_mul(width))
            .ok_or_else(|| {
                ParamError::new(
                    "path",
                    format!("a movie of shape ({frames}, {height}, {width})"),
                    "must hold fewer values than the address space",
                )
            })?;
        // Words pushed as the values come, not allocated from the shape: a shape that asks
        // for more values than `values` holds allocates no more than they fill.
        let mut bits = Vec::new();
        let mut word = 0u64;
        let mut n = 0;
        for v in values {
            if n == len {
                n += 1;
                break;
            }
            if v.is_nan() {
                return Err(ParamError::new(
                    "path",
                    format!("NaN at frame {}", n / (height * width)),
                    "must hold numbers only",
                ));
            }
            if v > threshold {
                word |= 1 << (n % 64);
            }
            n += 1;
            if n % 64 == 0 {
                bits.push(word);
                word = 0;
            }
        }
        if n == len && n % 64 != 0 {
            bits.push(word);
        }
        if n != len {
            return Err(ParamError::new(
                "path",
                format!(
                    "{} values",
                    if n > len {
                        "more than".into()
                    } else {
                        n.to_string()
                    }
                ),
                format!("must hold {frames} x {height} x {width} = {len} values"),
            ));
        }
        Ok(Self {
            frames,
            width,
            height,
            bits,
        })
    }

    /// Frames in the movie.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// `(width, height)`: columns are `x`, rows are `y`.
    #[must_use]
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Whether frame `k` (taken modulo the movie's length) exceeds the threshold at `cell`.
    #[must_use]
    pub fn exceeds(&self, k: usize, cell: Cell) -> bool {
        let n = ((k % self.frames) * self.height + cell.y) * self.width + cell.x;
        self.bits[n / 64] >> (n % 64) & 1 == 1
    }
}

/// A validated replay world.
#[derive(Debug, Clone)]
pub struct ReplayWorld {
    movie: Arc<Movie>,
    frame_time: f64,
    start_frame: Option<usize>,
}

/// A replay world's episode: the movie from its first frame.
#[derive(Debug, Clone)]
struct ReplayRun {
    world: ReplayWorld,
    offset: usize,
}

impl ReplayWorld {
    /// `movie` played at `frame_time` seconds per frame, each episode from frame
    /// `start_frame` (or from a frame drawn from its world stream).
    ///
    /// # Errors
    /// `frame_time` not a finite positive number, or `start_frame` not a frame of the movie.
    pub fn new(
        movie: Arc<Movie>,
        frame_time: f64,
        start_frame: Option<usize>,
    ) -> Result<Self, ParamError> {
        if let Some(k) = start_frame {
            if k >= movie.frames {
                return Err(ParamError::new(
                    "start_frame",
                    k,
                    format!("must be a frame of the movie, 0 to {}", movie.frames - 1),
                ));
            }
        }
        if !(frame_time > 0.0 && frame_time.is_finite()) {
            return Err(ParamError::new(
                "frame_time",
                frame_time,
                "must be a finite number > 0",
            ));
        }
        Ok(Self {
            movie,
            frame_time,
            start_frame,
        })
    }

    /// The movie.
    #[must_use]
    pub fn movie(&self) -> &Movie {
        &self.movie
    }
}

impl World for ReplayWorld {
    fn begin(&self, _source: Cell, mut rng: ChaCha8Rng) -> Box<dyn WorldRun> {
        let offset = self
            .start_frame
            .unwrap_or_else(|| rng.random_range(0..self.movie.frames));
        Box::new(ReplayRun {
            world: self.clone(),
            offset,
        })
    }

    fn grid(&self) -> Option<Grid> {
        Grid::new(self.movie.width, self.movie.height).ok()
    }
}

impl WorldRun for ReplayRun {
    fn measure(&mut self, cell: Cell, from: f64, dt: f64, _: &mut dyn Rng) -> u32 {
        // Frame k ends at (k + 1) ft: the frames ending in the window are k + 1 in first..=last.
        let (first, last) = substeps_in(from, from + dt, self.world.frame_time);
        let mut count = 0;
        for end in first.max(1)..=last {
            if self
                .world
                .movie
                .exceeds((end - 1) as usize + self.offset, cell)
            {
                count += 1;
            }
        }
        count
    }

    fn clone_run(&self) -> Box<dyn WorldRun> {
        Box::new(self.clone())
    }

    fn frame(&mut self, grid: Grid, from: f64, span: f64) -> Option<Vec<f32>> {
        // A replay draws no noise; the stream is only what `measure` takes.
        let mut noise = ChaCha8Rng::seed_from_u64(0);
        Some(
            grid.cells()
                .map(|c| self.measure(c, from, span, &mut noise) as f32)
                .collect(),
        )
    }

    fn picture(&mut self, time: f64) -> Option<Picture> {
        let k = (time / self.world.frame_time).floor().max(0.0) as usize + self.offset;
        let movie = &self.world.movie;
        let (w, h) = movie.size();
        let cells = (0..h)
            .flat_map(|y| (0..w).map(move |x| Cell::new(x, y)))
            .map(|c| if movie.exceeds(k, c) { 1.0 } else { 0.0 })
            .collect();
        Some(Picture::Cells(cells))
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn a_window_counts_the_frames_that_end_in_it_above_the_threshold() {
        // 4 frames of a 2 x 1 grid: cell (0, 0) is 0, 1, 2, 3; cell (1, 0) is 9 throughout.
        let values = [0.0, 9.0, 1.0, 9.0, 2.0, 9.0, 3.0, 9.0];
        let movie = Movie::new([4, 1, 2], values, 1.5).unwrap();
        let mut world = ReplayWorld::new(Arc::new(movie), 2.0, Some(0))
            .unwrap()
            .begin(Cell::new(0, 0), ChaCha8Rng::seed_from_u64(1));
        let mut noise = ChaCha8Rng::seed_from_u64(0);
        let at = Cell::new(0, 0);
        // (0, 8]: frames 0..3 end at 2, 4, 6, 8; values 2 and 3 exceed 1.5.
        assert_eq!(world.measure(at, 0.0, 8.0, &mut noise), 2);
        // (4, 6]: frame 2 only.
        assert_eq!(world.measure(at, 4.0, 2.0, &mut noise), 1);
        // (8, 12]: frames 4 and 5 are frames 0 and 1 again (the movie loops).
        assert_eq!(world.measure(at, 8.0, 4.0, &mut noise), 0);
        assert_eq!(world.measure(Cell::new(1, 0), 0.0, 20.0, &mut noise), 10);
        // A window shorter than a frame that holds no frame's end sees nothing.
        assert_eq!(world.measure(at, 4.5, 1.0, &mut noise), 0);
    }

    #[test]
    fn every_value_lands_on_its_own_bit_across_words() {
        // 3 frames of 5 x 9 = 135 values, three words and a part: value n exceeds the
        // threshold when n is a multiple of 7 or one less than a multiple of 64.
        let above = |n: usize| n % 7 == 0 || n % 64 == 63;
        let values = (0..135).map(|n| if above(n) { 1.0 } else { 0.0 });
        let movie = Movie::new([3, 9, 5], values, 0.5).unwrap();
        for n in 0..135 {
            let (k, y, x) = (n / 45, (n % 45) / 5, n % 5);
            assert_eq!(movie.exceeds(k, Cell::new(x, y)), above(n), "value {n}");
        }
    }

    #[test]
    fn bad_movies_are_refused_with_the_key() {
        assert_eq!(
            Movie::new([2, 1, 2], [0.0; 3], 0.5).unwrap_err().key,
            "path"
        );
        assert_eq!(
            Movie::new([1, 1, 2], [0.0; 3], 0.5).unwrap_err().key,
            "path"
        );
        assert_eq!(
            Movie::new([1, 1, 2], [0.0, f64::NAN], 0.5).unwrap_err().key,
            "path"
        );
        assert_eq!(
            Movie::new([1, 1, 2], [0.0; 2], f64::NAN).unwrap_err().key,
            "threshold"
        );
        assert_eq!(Movie::new([0, 1, 2], [], 0.5).unwrap_err().key, "path");
        // A shape whose size passes the address space, and one of 2^48 values with three
        // given: refused, the second without allocating for the shape (2^42 words, 32 TiB).
        let huge = Movie::new([usize::MAX / 2, 3, 1], [0.0; 3], 0.5).unwrap_err();
        assert!(huge.expected.contains("address space"), "{huge:?}");
        let short = Movie::new([1 << 16, 1 << 16, 1 << 16], [0.0; 3], 0.5).unwrap_err();
        assert_eq!(short.key, "path");
        assert!(short.value.contains('3'), "{short:?}");
        let movie = Arc::new(Movie::new([1, 1, 1], [1.0], 0.5).unwrap());
        assert_eq!(
            ReplayWorld::new(Arc::clone(&movie), 0.0, None)
                .unwrap_err()
                .key,
            "frame_time"
        );
        assert_eq!(
            ReplayWorld::new(movie, 1.0, Some(1)).unwrap_err().key,
            "start_frame"
        );
    }
}
