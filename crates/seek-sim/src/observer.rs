//! What watches an episode: traces, plots, progress.

use seek_bayes::{JointPosterior, Posterior, SourceTermModel};
use seek_core::Cell;
use seek_policy::Plan;

/// Watches an episode as it unfolds (traces, plots, progress); every hook is optional.
pub trait Observer {
    /// The episode is placed; `posterior` is the prior.
    fn on_start(&mut self, _start: Cell, _source: Cell, _posterior: &Posterior) {}
    /// A measurement `z` was taken at `cell` and the posterior updated with it.
    fn on_measurement(&mut self, _time: f64, _cell: Cell, _z: u32, _posterior: &Posterior) {}
    /// The policy returned a plan.
    fn on_plan(&mut self, _plan: &Plan) {}
    /// The robot stepped into `cell`.
    fn on_step(&mut self, _time: f64, _cell: Cell, _found: bool) {}
    /// A visit to `cell` did not find the source, and the search-theory update took its
    /// probability from `prior` to `posterior.prob(cell)`.
    fn on_absence(&mut self, _cell: Cell, _prior: f64, _posterior: &Posterior) {}
    /// With unknown source parameters (SPEC section 13): the belief over cells and levels
    /// after the measurement just reported to [`Observer::on_measurement`].
    fn on_source_terms(&mut self, _time: f64, _model: &SourceTermModel, _belief: &JointPosterior) {}

    /// An episode with several sources is placed (SPEC section 15); `posterior` is the
    /// occupancy marginal of the prior. The default reports the first source to
    /// [`Observer::on_start`].
    fn on_sources_start(&mut self, start: Cell, sources: &[Cell], posterior: &Posterior) {
        self.on_start(start, sources[0], posterior);
    }

    /// A team's episode is placed (SPEC section 14): every robot's start. The default
    /// reports robot 0's to [`Observer::on_start`].
    fn on_team_start(&mut self, starts: &[Cell], source: Cell, posterior: &Posterior) {
        self.on_start(starts[0], source, posterior);
    }
    /// Robot `robot` of a team took the measurement `z` at `cell`; `posterior` is the
    /// belief it went into. The default reports it to [`Observer::on_measurement`].
    fn on_robot_measurement(
        &mut self,
        time: f64,
        _robot: usize,
        cell: Cell,
        z: u32,
        posterior: &Posterior,
    ) {
        self.on_measurement(time, cell, z, posterior);
    }
    /// Robot `robot` of a team was given `plan`. The default reports it to
    /// [`Observer::on_plan`].
    fn on_robot_plan(&mut self, _robot: usize, plan: &Plan) {
        self.on_plan(plan);
    }
    /// Robot `robot` of a team stepped into `cell`. The default reports it to
    /// [`Observer::on_step`].
    fn on_robot_step(&mut self, time: f64, _robot: usize, cell: Cell, found: bool) {
        self.on_step(time, cell, found);
    }
}

/// The observer that watches nothing.
impl Observer for () {}
