//! `seek view`: a traced search as one self-contained HTML file.
//!
//! The file holds its data (the trace's decisions and its compact posterior frames, 16
//! bits per cell in base64, see [`seek_sim::frame`]) and a small script that draws them on
//! canvases: the posterior heatmap with every source and every robot, the paths so far,
//! the measurement points coloured by their hits, the current plans and the entropy over
//! time; a time slider, a play button, the arrow keys, a legend, and the probability of
//! the cell under the mouse. No network, no server: it opens from disk in any browser.
//!
//! The data lists robots and sources (one of each for the traces of today), so a team's
//! or several sources' searches need no new viewer.
//!
//! Opening it with `#k=N` shows decision `N` first; `#selftest` moves the slider from the
//! first position to the last and writes what it drew into the page (a check for headless
//! browsers: see the crate's `viewer_browser` test).

use serde::Serialize;

use seek_core::Cell;
use seek_sim::frame::{ENCODING, FLOOR};

use crate::plot::PALETTE;
use crate::timeline::Timeline;
use crate::{Error, Result};

const TEMPLATE: &str = include_str!("viewer.html");
const DATA_MARK: &str = "\"__SEEK_DATA__\"";

/// A source as the viewer shows it.
#[derive(Debug, Serialize)]
struct SourceData {
    cell: [usize; 2],
    found_at: Option<f64>,
}

/// One decision of a robot.
#[derive(Debug, Serialize)]
struct DecisionData {
    t: f64,
    cell: [usize; 2],
    z: u32,
    h: f64,
    plan: Vec<[usize; 2]>,
    horizon: Option<usize>,
}

/// A robot: its path (time, x, y) and decisions.
#[derive(Debug, Serialize)]
struct RobotData {
    name: String,
    colour: String,
    path: Vec<(f64, usize, usize)>,
    decisions: Vec<DecisionData>,
}

/// Everything the page draws.
#[derive(Debug, Serialize)]
struct ViewData {
    format: u32,
    title: String,
    grid: [usize; 2],
    encoding: &'static str,
    floor: f64,
    end_time: f64,
    sources: Vec<SourceData>,
    robots: Vec<RobotData>,
    /// The slider's positions: simulated times, and the frame shown at each.
    times: Vec<f64>,
    frame_at: Vec<Option<usize>>,
    frames: Vec<String>,
}

fn xy(c: Cell) -> [usize; 2] {
    [c.x, c.y]
}

fn hex(c: plotters::style::RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The HTML viewer of `timeline`, titled `title`.
///
/// # Errors
/// [`Error::Plot`] if the data cannot be serialised (it always can).
pub fn render_view(timeline: &Timeline, title: &str) -> Result<String> {
    let tl = timeline;
    let robot = RobotData {
        name: tl.policy.clone(),
        colour: hex(PALETTE[0]),
        path: tl.path.iter().map(|&(t, c)| (t, c.x, c.y)).collect(),
        decisions: tl
            .decisions
            .iter()
            .map(|d| DecisionData {
                t: d.time,
                cell: xy(d.cell),
                z: d.z,
                h: d.entropy_bits,
                plan: d.plan.iter().copied().map(xy).collect(),
                horizon: d.horizon,
            })
            .collect(),
    };
    let mut times: Vec<f64> = tl.decisions.iter().map(|d| d.time).collect();
    let mut frame_at: Vec<Option<usize>> = tl.decisions.iter().map(|d| d.frame).collect();
    if tl.end_time > times.last().copied().unwrap_or(0.0) {
        // The end of the last plan (the source found, or time up) is a position too.
        times.push(tl.end_time);
        frame_at.push(frame_at.last().copied().flatten());
    }
    let data = ViewData {
        format: 1,
        title: title.to_owned(),
        grid: tl.grid,
        encoding: ENCODING,
        floor: FLOOR,
        end_time: tl.end_time,
        sources: tl
            .sources
            .iter()
            .map(|&(cell, found_at)| SourceData {
                cell: xy(cell),
                found_at,
            })
            .collect(),
        robots: vec![robot],
        times,
        frame_at,
        frames: tl.frames.iter().map(|f| f.compact.data.clone()).collect(),
    };
    let json = serde_json::to_string(&data).map_err(|e| Error::Plot(e.to_string()))?;
    // Inside <script>, "</" could close the element: JSON allows "<\/" for it.
    let json = json.replace("</", "<\\/");
    let title_html = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    Ok(TEMPLATE
        .replacen("__SEEK_TITLE__", &title_html, 1)
        .replacen(DATA_MARK, &json, 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_has_one_place_for_the_data_and_the_title() {
        assert_eq!(TEMPLATE.matches(DATA_MARK).count(), 1);
        assert_eq!(TEMPLATE.matches("__SEEK_TITLE__").count(), 1);
        // Self-contained: nothing fetched from anywhere.
        for outside in ["http:", "https:", "src=", "@import", "fetch("] {
            assert!(!TEMPLATE.contains(outside), "the viewer mentions {outside}");
        }
    }
}
