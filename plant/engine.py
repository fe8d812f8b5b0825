"""Incremental stepping of an Exudyn system: initialise the solver once, then advance it.

The implicit generalized-alpha solver is initialised once; each communication step
raises the solver's end time and calls its step routine (no ``SolveDynamic`` per step).
Snapshots hold Exudyn's system state and the solver's start-of-step algorithmic
accelerations, so a restore continues exactly as the original run would have.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np

from cosim.errors import ConfigurationError
from cosim.interrupt import stop_requested


@dataclass(frozen=True)
class SolverOptions:
    """Settings of the implicit integrator (the plant's constructor keywords).

    Attributes
    ----------
    internal_step : float
        Fixed internal step, s (0.25-1 ms; several fit in one communication step).
    spectral_radius : float
        Generalized-alpha spectral radius at infinity (numerical damping; 1 = none).
    modified_newton : bool
        Reuse the Jacobian across Newton iterations and steps (recomputed on failure).
    sparse : bool
        Sparse (Eigen) linear solver instead of the dense one.
    threads : int
        Exudyn's worker threads.
    newton_tolerance : float
        Relative Newton tolerance.
    max_newton_iterations : int
        Newton iterations per step before the step counts as failed.
    modified_newton_contractivity, max_modified_newton_iterations : float, int
        When modified Newton renews its Jacobian: on a contraction worse than this, or
        after this many iterations (Exudyn's defaults 0.5 and 8).
    adaptive_step : bool
        Let Exudyn halve a failing internal step (bounded below by ``internal_step / 64``).
    discontinuous_iterations : int
        Contact switching (post-Newton) iterations per step.
    jacobian_per_call : bool
        Let Exudyn recompute the Newton Jacobian at the start of every communication step
        (its default for a fresh ``SolveSteps`` call); False keeps the modified-Newton
        Jacobian across steps, which Exudyn still renews whenever convergence slows.
    loads_jacobian : bool
        Include the (orientation-dependent) motor torque loads in the Newton Jacobian.
    retry_tolerance : float
        Contact switching tolerance of the last retry of a failed step (Exudyn's
        ``discontinuous.iterationTolerance``; 1 otherwise).
    """

    internal_step: float = 5.0e-4
    spectral_radius: float = 0.8
    modified_newton: bool = True
    sparse: bool = True
    threads: int = 1
    newton_tolerance: float = 1.0e-8
    max_newton_iterations: int = 25
    modified_newton_contractivity: float = 0.5
    max_modified_newton_iterations: int = 8
    adaptive_step: bool = True
    discontinuous_iterations: int = 5
    retry_tolerance: float = 100.0
    jacobian_per_call: bool = False
    loads_jacobian: bool = True

    def check(self) -> None:
        """Raise ConfigurationError on settings that cannot work."""
        if not 1.0e-5 <= self.internal_step <= 1.0e-2:
            raise ConfigurationError(
                f"internal_step must be within 1e-5 .. 1e-2 s, got {self.internal_step}")
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ConfigurationError(
                f"spectral_radius must be within 0 .. 1, got {self.spectral_radius}")
        if int(self.threads) < 1:
            raise ConfigurationError(f"threads must be >= 1, got {self.threads}")


MIN_STEP_DIVISOR = 64.0
"""Exudyn's adaptive step reduction stops at ``internal_step`` / this."""
LAST_RETRY_MIN_STEP_DIVISOR = 1024.0
"""The same on the last retries of a failed step: ten halvings of the internal step."""


def simulation_settings(opts: SolverOptions) -> exu.SimulationSettings:
    """Exudyn settings for incremental implicit stepping without any file output."""
    s = exu.SimulationSettings()
    ti = s.timeIntegration
    ti.numberOfSteps = 1
    ti.endTime = opts.internal_step
    ti.verboseMode = 0
    ti.stepInformation = 0
    ti.adaptiveStep = bool(opts.adaptive_step)
    ti.minimumStepSize = opts.internal_step / MIN_STEP_DIVISOR
    ti.generalizedAlpha.spectralRadius = float(opts.spectral_radius)
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.generalizedAlpha.resetAccelerations = False
    ti.newton.useModifiedNewton = bool(opts.modified_newton)
    ti.computeLoadsJacobian = int(opts.loads_jacobian)
    ti.newton.relativeTolerance = float(opts.newton_tolerance)
    ti.newton.maxIterations = int(opts.max_newton_iterations)
    ti.newton.modifiedNewtonContractivity = float(opts.modified_newton_contractivity)
    ti.newton.maxModifiedNewtonIterations = int(opts.max_modified_newton_iterations)
    ti.discontinuous.maxIterations = int(opts.discontinuous_iterations)
    ti.discontinuous.useRecommendedStepSize = False
    ti.discontinuous.ignoreMaxIterations = True
    s.linearSolver.solverType = (exu.LinearSolverType.EigenSparse if opts.sparse
                                 else exu.LinearSolverType.EXUdense)
    s.parallel.numberOfThreads = int(opts.threads)
    s.solution.file.write = False
    s.solution.sensors.active = False
    s.solution.sensors.writePeriod = 1.0e9
    s.solution.restart.write = False
    s.show.computationTime = False
    s.show.statistics = False
    s.show.globalTimers = False
    return s


class StepError(RuntimeError):
    """Raised by :class:`IncrementalSolver` when Exudyn cannot complete a step."""


class IncrementalSolver:
    """Owns Exudyn's implicit solver for one assembled system.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        An assembled system.
    options : SolverOptions
        Integrator settings.
    """

    def __init__(self, mbs: exu.MainSystem, options: SolverOptions) -> None:
        options.check()
        self.mbs = mbs
        self.options = options
        self.settings = simulation_settings(options)
        self.solver = exu.MainSolverImplicitSecondOrder()
        self._initialized = False
        self._restart = True
        self._solve_accelerations = False
        self.retries = 0

    def initialize(self, start_time: float) -> None:
        """Initialise the solver at ``start_time`` (s) from the system's initial state."""
        ti = self.settings.timeIntegration
        ti.startTime = float(start_time)
        ti.endTime = float(start_time) + self.options.internal_step
        if self._initialized:
            self.solver.FinalizeSolver(self.mbs, self.settings)
        ok = self.solver.InitializeSolver(self.mbs, self.settings)
        if not ok:
            raise StepError("Exudyn could not initialise the solver: "
                            + self.solver.GetErrorString())
        self.solver.it.endTime = float(start_time)
        self.solver.it.currentTime = float(start_time)
        # later restarts take the accelerations from the state instead of solving for them
        ti.generalizedAlpha.computeInitialAccelerations = False
        self._initialized = True
        self._restart = True

    def advance(self, end_time: float) -> None:
        """Integrate up to ``end_time`` (s) with the fixed internal step.

        Normally the solver simply continues: its end time is raised and its step routine
        called. After a snapshot or a restore (and after a retried step) it is restarted
        from the current coordinates, velocities and accelerations instead (Exudyn's
        ``InitializeSolverInitialConditions``, algorithmic accelerations = accelerations,
        a fresh Jacobian): the state at that communication point alone then determines
        the future, so a restored snapshot continues exactly as the original run did.

        A step that Exudyn cannot complete (Newton stalling on a foot impact) is retried
        from the same start with a quarter of the internal step, then additionally with
        the contact switching tolerance raised to ``retry_tolerance``, then the same two
        with a sixteenth of the internal step, last with Exudyn's own step halving allowed
        down to ``internal_step / 1024`` instead of ``/ 64``; only when all fail does
        :class:`StepError` reach the caller. The retries depend on the state alone, so runs stay
        deterministic, and a step that needs none is integrated as before; ``retries``
        adds up the failed attempts that a later one made good.
        """
        sd = self.mbs.systemData
        cur = exu.ConfigurationType.Current
        state = sd.GetSystemState(cur)
        acc = sd.GetODE2Coordinates_tt(cur)
        start = float(self.solver.it.currentTime)
        n = max(1, int(round((end_time - start) / self.options.internal_step)))
        if not self._restart:
            self.solver.it.endTime = float(end_time)
            if not self.options.jacobian_per_call:
                self.solver.conv.jacobianUpdateRequested = False
            if self._solve(end_time) is None:
                return
        tol = self.options.retry_tolerance
        normal, last = MIN_STEP_DIVISOR, LAST_RETRY_MIN_STEP_DIVISOR
        attempts = ((n, 1.0, normal), (4 * n, 1.0, normal), (4 * n, tol, normal),
                    (16 * n, 1.0, normal), (16 * n, tol, normal), (n, 1.0, last),
                    (4 * n, tol, last))
        first = 0 if self._restart else 1
        error = ""
        for i, (steps, tolerance, divisor) in enumerate(attempts[first:], start=first):
            self._restart_from(state, acc, start, end_time, steps, tolerance, divisor)
            error = self._solve(end_time)
            if error is None:
                self.retries += i
                self._restart = i > 0  # the next step restarts with the normal settings
                self._solve_accelerations = False
                return
        self.solver.it.currentTime = start
        raise StepError(error)

    def restart(self, solve_accelerations: bool = False) -> None:
        """Restart the solver from the current state at the next :meth:`advance`.

        For a change of the model between steps (a body's mass) or of its state (a moved
        start pose): the next step begins with a fresh Jacobian.

        Parameters
        ----------
        solve_accelerations : bool
            Solve the equations of motion for the accelerations at the restart instead of
            taking those of the state (for a state that was moved by hand).
        """
        self._restart = True
        self._solve_accelerations = self._solve_accelerations or bool(solve_accelerations)

    def _restart_from(self, state, acc, start: float, end_time: float, steps: int,
                      tolerance: float, min_step_divisor: float) -> None:
        sd = self.mbs.systemData
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetSystemState(state, configuration=config)
            sd.SetODE2Coordinates_tt(acc, configuration=config)
        ti = self.settings.timeIntegration
        ti.startTime = start
        ti.endTime = float(end_time)
        ti.numberOfSteps = steps
        ti.discontinuous.iterationTolerance = tolerance
        ti.minimumStepSize = self.options.internal_step / min_step_divisor
        ti.generalizedAlpha.computeInitialAccelerations = self._solve_accelerations
        self.solver.InitializeSolverInitialConditions(self.mbs, self.settings)
        self.solver.it.endTime = float(end_time)

    def _solve(self, end_time: float) -> str | None:
        """Run the solver to ``end_time``; None on success, else what went wrong.

        Raises
        ------
        KeyboardInterrupt
            The step fell short because a signal asked the process to stop
            (:mod:`cosim.interrupt`): an interruption, not a failure of the plant.
        """
        try:
            ok = self.solver.SolveSteps(self.mbs, self.settings)
        except Exception as exc:  # Exudyn raises RuntimeError on some failures
            error: str | None = f"Exudyn raised: {exc}"
        else:
            error = self._shortfall(ok, end_time)
        if error is not None and stop_requested():
            raise KeyboardInterrupt
        return error

    def _shortfall(self, ok: bool, end_time: float) -> str | None:
        """What kept a finished ``SolveSteps`` call from reaching ``end_time``, or None."""
        if not ok:
            msg = self.solver.GetErrorString().strip()
            return msg.splitlines()[0] if msg else "Newton iteration did not converge"
        if not math.isclose(self.solver.it.currentTime, end_time, rel_tol=0.0, abs_tol=1e-9):
            return (f"solver stopped at t = {self.solver.it.currentTime} s instead of "
                    f"{end_time} s")
        return None

    # ------------------------------------------------------------------ state
    def snapshot(self) -> dict[str, Any]:
        """A deep copy of the system state and the solver's algorithmic accelerations."""
        sd = self.mbs.systemData
        state = [np.array(v, copy=True) for v in sd.GetSystemState()]
        acc = np.array(sd.GetODE2Coordinates_tt(), copy=True)
        self._restart = True  # the original run restarts here too, as a restored one will
        return {"state": state, "acc": acc, "time": float(self.solver.it.currentTime)}

    def restore(self, snap: dict[str, Any]) -> None:
        """Put the system and solver back to a snapshot taken by :meth:`snapshot`."""
        sd = self.mbs.systemData
        state = copy.deepcopy(snap["state"])
        sd.SetSystemState(state, configuration=exu.ConfigurationType.Current)
        sd.SetODE2Coordinates_tt(np.array(snap["acc"], copy=True),
                                 configuration=exu.ConfigurationType.Current)
        self.solver.it.currentTime = snap["time"]
        self.solver.it.endTime = snap["time"]
        self._restart = True

    def finalize(self) -> None:
        """Release the solver."""
        if self._initialized:
            self.solver.FinalizeSolver(self.mbs, self.settings)
            self._initialized = False
