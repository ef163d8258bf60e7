//! What a policy written in Python sees when it decides, and its plan read back.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use seek_core::{Cell, Grid};
use seek_policy::SearchState;

use crate::errors::PlanError;

/// A cell as Python writes it, `(x, y)`.
pub(crate) type XY = (usize, usize);

pub(crate) fn xy(cell: Cell) -> XY {
    (cell.x, cell.y)
}

/// A grid-shaped vector (index `y * W + x`) as a NumPy array of shape `(H, W)`.
pub(crate) fn grid_array<'py, T: numpy::Element>(
    py: Python<'py>,
    grid: Grid,
    values: Vec<T>,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    PyArray1::from_vec(py, values).reshape([grid.height(), grid.width()])
}

/// What the robot knows when it decides (the search state of the workspace's policies),
/// copied for Python: index arrays as `array[y, x]`.
#[pyclass(module = "seek", frozen, get_all)]
pub(crate) struct State {
    /// The posterior over the source's cell, shape `(H, W)`, after the latest measurement.
    posterior: Py<PyArray2<f64>>,
    /// Visits of every cell so far, shape `(H, W)`, the current cell included.
    visits: Py<PyArray2<u32>>,
    /// The robot's cell `(x, y)`, where the latest measurement was taken.
    position: XY,
    /// The cells one step reaches, in the motion model's tie-breaking order.
    successors: Vec<XY>,
    /// The grid's `(width, height)`.
    grid: XY,
    /// Steps taken so far.
    steps: usize,
    /// Measurements taken so far.
    measurements: usize,
    /// Simulated seconds left before the episode's limit, if it has one.
    budget_left: Option<f64>,
    /// Seconds per step.
    move_time: f64,
    /// Seconds per measurement.
    measurement_time: f64,
    /// Probability of finding the source on arriving in its cell.
    detection: f64,
    /// A number drawn from the episode's policy stream for this decision: seed a random
    /// generator with it (`numpy.random.default_rng(state.seed)`) and the policy's choices
    /// are as repeatable as the workspace's own.
    seed: u64,
}

#[pymethods]
impl State {
    fn __repr__(&self) -> String {
        format!(
            "State(position={:?}, steps={}, measurements={})",
            self.position, self.steps, self.measurements
        )
    }
}

impl State {
    /// A copy of `s`, with `seed` for the policy's own draws.
    pub(crate) fn new(py: Python<'_>, s: &SearchState<'_>, seed: u64) -> PyResult<Self> {
        let grid = s.model.grid();
        Ok(Self {
            posterior: grid_array(py, grid, s.posterior.to_vec())?.unbind(),
            visits: grid_array(py, grid, s.visits.as_slice().to_vec())?.unbind(),
            position: xy(s.robot),
            successors: s.successors().map(xy).collect(),
            grid: (grid.width(), grid.height()),
            steps: s.steps_taken,
            measurements: s.measurements_taken,
            budget_left: s.budget_left,
            move_time: s.costs.move_time,
            measurement_time: s.costs.measurement_time,
            detection: s.detection,
            seed,
        })
    }
}

/// A plan written in Python: a sequence of cells `(x, y)` on `grid`. Whether each is one
/// move from the one before is checked where the plan is executed.
pub(crate) fn plan_cells(plan: &Bound<'_, PyAny>, grid: Grid) -> PyResult<Vec<Cell>> {
    let Ok(cells) = plan.extract::<Vec<(i64, i64)>>() else {
        let kind = plan
            .get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        return Err(PlanError::new_err(format!(
            "invalid plan: must be a list of cells (x, y) of whole numbers, got {kind} {}",
            plan.repr()
                .map_or_else(|_| "?".to_owned(), |r| r.to_string())
        )));
    };
    if cells.is_empty() {
        return Err(PlanError::new_err("invalid plan: no steps"));
    }
    cells
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| {
            grid.cell_at(x, y).ok_or_else(|| {
                PlanError::new_err(format!(
                    "invalid plan: step {i}: ({x}, {y}) is outside the {} x {} grid",
                    grid.width(),
                    grid.height()
                ))
            })
        })
        .collect()
}
