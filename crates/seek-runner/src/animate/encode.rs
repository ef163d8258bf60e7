//! GIF encoding on one fixed palette, each frame storing only what changed.
//!
//! Every frame shares a global palette built from the colours the animation draws (the
//! posterior's colour ramp, greys, the marker colours and their blends with white), so a
//! pixel that did not change from the previous frame can be written as the transparent
//! index: the LZW coder then packs the unchanged parts of the picture (most of it between
//! two decisions) into almost nothing. Colours the palette lacks (blended text edges) go to
//! the nearest entry. The same frames give the same bytes: no quantiser with state, no
//! clock, no randomness.

use std::collections::HashMap;

use plotters::style::RGBColor;

use crate::{Error, Result};

/// The index written for "unchanged from the previous frame"; no colour maps to it.
const TRANSPARENT: u8 = 0;

/// A palette of at most 255 colours (index 0 is the transparent one) and a cache of the
/// nearest entry of each colour met.
pub(crate) struct Palette {
    colours: Vec<[u8; 3]>,
    cache: HashMap<[u8; 3], u8>,
}

impl Palette {
    /// A palette holding `colours` (duplicates dropped, order kept) after the transparent
    /// entry.
    ///
    /// # Panics
    /// More than 255 distinct colours (a programming error: the palette is fixed).
    pub(crate) fn new(colours: impl IntoIterator<Item = RGBColor>) -> Self {
        let mut list = vec![[255, 0, 255]];
        let mut cache = HashMap::new();
        for c in colours {
            let rgb = [c.0, c.1, c.2];
            if let std::collections::hash_map::Entry::Vacant(e) = cache.entry(rgb) {
                let index = u8::try_from(list.len()).expect("at most 255 palette colours");
                e.insert(index);
                list.push(rgb);
            }
        }
        Self {
            colours: list,
            cache,
        }
    }

    /// The index of `rgb`, or of the nearest colour (squared RGB distance; the lower index
    /// on a tie), never the transparent one.
    pub(crate) fn index(&mut self, rgb: [u8; 3]) -> u8 {
        if let Some(&i) = self.cache.get(&rgb) {
            return i;
        }
        let d = |c: &[u8; 3]| {
            (0..3)
                .map(|k| (i32::from(c[k]) - i32::from(rgb[k])).pow(2))
                .sum::<i32>()
        };
        let best = (1..self.colours.len())
            .min_by_key(|&i| d(&self.colours[i]))
            .unwrap_or(1);
        let best = u8::try_from(best).unwrap_or(1);
        self.cache.insert(rgb, best);
        best
    }

    /// The palette as GIF wants it: 256 RGB triples.
    fn flat(&self) -> Vec<u8> {
        let mut flat: Vec<u8> = self.colours.iter().flatten().copied().collect();
        flat.resize(256 * 3, 0);
        flat
    }
}

/// Writes GIF frames into memory.
pub(crate) struct GifWriter {
    encoder: gif::Encoder<Vec<u8>>,
    width: usize,
    height: usize,
    previous: Option<Vec<u8>>,
}

fn gif_error(e: gif::EncodingError) -> Error {
    Error::Plot(format!("gif: {e}"))
}

impl GifWriter {
    /// A looping GIF of `width x height` on `palette`.
    pub(crate) fn new(width: usize, height: usize, palette: &Palette) -> Result<Self> {
        let (w, h) = (dim(width)?, dim(height)?);
        let mut encoder =
            gif::Encoder::new(Vec::new(), w, h, &palette.flat()).map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(Self {
            encoder,
            width,
            height,
            previous: None,
        })
    }

    /// Adds a frame of palette indices (row by row), shown for `delay` hundredths of a
    /// second: only the rectangle that changed, its unchanged pixels transparent.
    pub(crate) fn push(&mut self, indices: Vec<u8>, delay: u16) -> Result<()> {
        let (w, h) = (self.width, self.height);
        let mut frame = gif::Frame {
            delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        match &self.previous {
            None => {
                frame.width = dim(w)?;
                frame.height = dim(h)?;
                frame.buffer = indices.as_slice().into();
                self.encoder.write_frame(&frame).map_err(gif_error)?;
            }
            Some(prev) => {
                let changed = |i: usize| prev[i] != indices[i];
                let rows: Vec<usize> = (0..h)
                    .filter(|&y| (0..w).any(|x| changed(y * w + x)))
                    .collect();
                let cols: Vec<usize> = (0..w)
                    .filter(|&x| rows.iter().any(|&y| changed(y * w + x)))
                    .collect();
                frame.transparent = Some(TRANSPARENT);
                let (x0, x1, y0, y1) = match (rows.first(), rows.last(), cols.first(), cols.last())
                {
                    (Some(&y0), Some(&y1), Some(&x0), Some(&x1)) => (x0, x1, y0, y1),
                    // Nothing changed: one transparent pixel carries the delay.
                    _ => (0, 0, 0, 0),
                };
                let mut buffer = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let i = y * w + x;
                        buffer.push(if changed(i) { indices[i] } else { TRANSPARENT });
                    }
                }
                frame.left = dim(x0)?;
                frame.top = dim(y0)?;
                frame.width = dim(x1 - x0 + 1)?;
                frame.height = dim(y1 - y0 + 1)?;
                frame.buffer = buffer.into();
                self.encoder.write_frame(&frame).map_err(gif_error)?;
            }
        }
        self.previous = Some(indices);
        Ok(())
    }

    /// The GIF's bytes.
    pub(crate) fn finish(self) -> Result<Vec<u8>> {
        self.encoder
            .into_inner()
            .map_err(|e| Error::Plot(format!("gif: {e}")))
    }
}

/// A GIF dimension (at most 65535 pixels).
fn dim(n: usize) -> Result<u16> {
    u16::try_from(n)
        .map_err(|_| Error::Plot(format!("gif frames are at most 65535 pixels wide, got {n}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_colours_keep_their_index_and_others_go_to_the_nearest() {
        let mut p = Palette::new([
            RGBColor(0, 0, 0),
            RGBColor(255, 255, 255),
            RGBColor(0, 0, 0),
            RGBColor(200, 0, 0),
        ]);
        assert_eq!(p.index([0, 0, 0]), 1);
        assert_eq!(p.index([255, 255, 255]), 2);
        assert_eq!(p.index([200, 0, 0]), 3);
        assert_eq!(p.index([180, 20, 10]), 3);
        assert_eq!(p.index([240, 240, 250]), 2);
        // The transparent entry's colour (255, 0, 255) is never chosen, even for itself
        // (white is 255^2 away, (200, 0, 0) 55^2 + 255^2) or next to it ((250, 0, 250):
        // 50^2 + 250^2 = 65000 from (200, 0, 0), 5^2 + 255^2 + 5^2 = 65075 from white).
        assert_eq!(p.index([255, 0, 255]), 2);
        assert_eq!(p.index([250, 0, 250]), 3);
    }

    #[test]
    fn an_unchanged_frame_costs_a_few_bytes_and_the_gif_decodes_to_what_was_pushed() {
        let palette = Palette::new([RGBColor(0, 0, 0), RGBColor(250, 250, 250)]);
        let (w, h) = (64, 48);
        let a: Vec<u8> = (0..w * h).map(|i| 1 + u8::from(i % 7 == 0)).collect();
        let mut b = a.clone();
        b[10 * w + 20] = 2;
        b[12 * w + 30] = 1;
        let mut gif = GifWriter::new(w, h, &palette).unwrap();
        gif.push(a.clone(), 10).unwrap();
        let one = gif.encoder.get_ref().len();
        gif.push(a.clone(), 10).unwrap();
        let two = gif.encoder.get_ref().len();
        gif.push(b.clone(), 10).unwrap();
        let bytes = gif.finish().unwrap();
        assert!(
            two - one < 40,
            "an unchanged frame took {} bytes",
            two - one
        );

        // Decoded and composed as a viewer does, the frames are the pictures pushed.
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(bytes.as_slice()).unwrap();
        let mut canvas = vec![0u8; w * h];
        let mut shown = Vec::new();
        while let Some(f) = decoder.read_next_frame().unwrap() {
            for y in 0..usize::from(f.height) {
                for x in 0..usize::from(f.width) {
                    let v = f.buffer[y * usize::from(f.width) + x];
                    if Some(v) != f.transparent {
                        canvas[(y + usize::from(f.top)) * w + x + usize::from(f.left)] = v;
                    }
                }
            }
            shown.push(canvas.clone());
        }
        assert_eq!(shown, vec![a.clone(), a, b]);
    }
}
