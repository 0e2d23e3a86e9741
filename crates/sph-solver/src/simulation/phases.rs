//! Where the steps' wall time goes: one clock read between the phases of a step.

use std::time::{Duration, Instant};

/// Wall time spent in each phase of the steps taken since the simulation was built (or since
/// [`Simulation::reset_phase_times`](crate::Simulation::reset_phase_times)), for profiling a
/// scene: which share of a step the neighbour lists, the walls, the density and the forces
/// take. The phases cover the whole step; reading the clock costs ≈ 0.1 µs per step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    /// Steps timed.
    pub steps: u64,
    /// Of them, steps that rebuilt the neighbour lists.
    pub list_builds: u64,
    /// Keeping the neighbour lists valid: in the steps that rebuild them, the grid's rebuild,
    /// the reorder of the particle arrays along it, the lists' build and the boundary model's
    /// per-build work ([`Boundary::refresh_candidates`](crate::Boundary::refresh_candidates));
    /// the emitters' inflow.
    pub neighbor_lists: Duration,
    /// The boundary model's terms: its per-step wall data
    /// ([`Boundary::update`](crate::Boundary::update)), its density, its accelerations and eq. 26.
    pub boundary: Duration,
    /// The fluid's density pass (eq. 5); DFSPH: the one pass that sums the densities and the
    /// solves' factors, and the records' velocities and densities for the passes after it.
    pub density: Duration,
    /// WCSPH: the equation of state (eq. 12). DFSPH: the divergence and density solves.
    pub pressure: Duration,
    /// The fluid's force pass: pressure, viscosity and artificial viscosity pairs and gravity
    /// (DFSPH: the non-pressure forces).
    pub forces: Duration,
    /// The time step, the finite-value check, the integrator and the step's statistics.
    pub integrate: Duration,
}

impl PhaseTimes {
    /// The sum of the phases: the steps' wall time.
    #[must_use]
    pub fn total(&self) -> Duration {
        self.neighbor_lists
            + self.boundary
            + self.density
            + self.pressure
            + self.forces
            + self.integrate
    }
}

/// Charges the time since its last reading to a phase.
pub(crate) struct PhaseClock {
    last: Instant,
}

impl PhaseClock {
    pub(crate) fn start() -> Self {
        Self {
            last: Instant::now(),
        }
    }

    /// Adds the time since the last lap (or the start) to `phase`, one of a [`PhaseTimes`]'
    /// durations.
    pub(crate) fn lap(&mut self, phase: &mut Duration) {
        let now = Instant::now();
        *phase += now - self.last;
        self.last = now;
    }
}
