"""Model Exchange members (FMI 2.0 and 3.0): the master integrates the FMU across each
communication step with fmpy's own solvers, so that to the coupling loops it steps like a
Co-Simulation FMU (its c_do_step is the integration).

- `cvode`: SUNDIALS CVODE (BDF, Newton with a dense linear solver) as fmpy ships it, relative
  tolerance `rtol`, absolute tolerance rtol times each state's nominal value (fmpy's choice),
  internal steps of at most `max_step`. The master's inputs are held over a communication step
  and jump at its start, so the solver is restarted (CVodeReInit) at a communication point where
  inputs were set: no step reaches across an input jump. Each restart begins again at order 1
  with a small step, and its local error (within the tolerances) adds up over the restarts: a
  member whose inputs change at every step has a global error of about the number of steps times
  the local tolerance, one without inputs is integrated in one piece.
- `euler`: fmpy's forward Euler at the fixed `step`, which divides the communication step.

Events are handled as fmpy's simulate_fmu does: a time event ends an integration step at the
event time, state events are located by CVODE's root finding (Euler detects a sign change at the
end of a step), and a completedIntegratorStep that asks for it enters Event Mode; each event is
the FMU's event iteration (newDiscreteStates / updateDiscreteStates until converged) and a solver
restart. An FMU that asks to terminate fails the step with a message saying so. Inputs of
discrete variability are set in Event Mode, with its event iteration."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from fmpy.fmi3 import FMU3Model

from srm_cosim.fmi.flat import FlatDescription
from srm_cosim.fmi.fmu import Fmu
from srm_cosim.fmi.fmu3 import Fmi3Instance
from srm_cosim.fmi.instance import FMI2_ERROR, FMI2_OK, FmuCallError
from srm_cosim.fmi.kinds import Kind
from srm_cosim.fmi.solver import Solver


class _Held:
    """fmpy's solvers apply their inputs as they go; the master holds them over each step."""

    def apply(self, *args: Any, **kwargs: Any) -> None:
        pass


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-12 * max(1.0, abs(b))


class Integrator:
    """The integration across communication steps, shared by both versions' members. The host
    class provides fmpy (the instance), kind, model_description, messages, name and _call."""

    fmpy: Any
    kind: Kind
    model_description: Any
    messages: list[str]
    name: str
    solver: Solver
    _call: Callable[..., Any]

    def _me_setup(self, solver: Solver) -> None:
        self.solver = solver
        self._engine: Any = None
        self._failure = FMI2_OK
        self._next_event: float | None = None
        self._inputs_changed = True  # set since the last step: the solver restarts
        me = self.model_description.modelExchange
        self._completed = (
            me.needsCompletedIntegratorStep if self.kind.version == "2.0" else not me.completedIntegratorStepNotNeeded
        )
        self.c_do_step = self._integrate

    @property
    def notes(self) -> list[str]:
        return [f"{self.name}: {self.kind.label}, integrated by {self.solver.describe()}"]

    # ------------------------------------------------------------------ the FMU's modes
    def _event_iteration(self) -> None:
        """Discrete states updated until converged; the next time event, if any."""
        update = self.fmpy.newDiscreteStates if self.kind.version == "2.0" else self.fmpy.updateDiscreteStates
        label = "fmi2NewDiscreteStates" if self.kind.version == "2.0" else "fmi3UpdateDiscreteStates"
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, when = self._call(label, update)
        if terminate:
            self.messages.append(
                f"[Error] master: {self.name} asked to terminate the simulation in its event iteration"
            )
            raise FmuCallError(self.name, label, FMI2_ERROR, None, self.messages)
        self._next_event = when if defined else None

    def _guarded(self, function: Callable[..., Any]) -> Callable[..., Any]:
        """A solver callback that records a failing FMI call instead of raising through ctypes."""

        def call(*args: Any) -> Any:
            try:
                return function(*args)
            except Exception as exc:
                self._failure = max(self._failure, getattr(exc, "status", FMI2_ERROR))
                if not hasattr(exc, "status"):
                    self.messages.append(f"[Error] {self.solver.name}: {exc}")
                return 0

        return call

    def _start_integration(self, start_time: float) -> None:
        """After initialization: the initial event iteration, continuous-time mode, the solver."""
        md = self.model_description
        self._event_iteration()
        self._call("EnterContinuousTimeMode", self.fmpy.enterContinuousTimeMode)
        get_dx = self.fmpy.getDerivatives if self.kind.version == "2.0" else self.fmpy.getContinuousStateDerivatives
        callbacks = {
            "nx": md.numberOfContinuousStates,
            "nz": md.numberOfEventIndicators,
            "get_x": self._guarded(self.fmpy.getContinuousStates),
            "set_x": self._guarded(self.fmpy.setContinuousStates),
            "get_dx": self._guarded(get_dx),
            "get_z": self._guarded(self.fmpy.getEventIndicators),
            "input": _Held(),
        }
        if self.solver.name == "euler":
            from fmpy.simulation import ForwardEuler  # noqa: PLC0415 (fmpy's simulation loop: only here)

            self._engine = ForwardEuler(**callbacks)
            return
        from fmpy.sundials import CVodeSolver  # noqa: PLC0415 (loads SUNDIALS: only for a cvode member)

        self._engine = CVodeSolver(
            get_nominals=self._guarded(self.fmpy.getNominalsOfContinuousStates),
            set_time=self._guarded(self.fmpy.setTime),
            startTime=start_time,
            maxStep=self.solver.max_step,
            relativeTolerance=self.solver.rtol,
            maxNumSteps=100000,
            **callbacks,
        )

    # ------------------------------------------------------------------ one communication step
    def _integrate(self, component: Any, t: float, h: float, _flag: int) -> int:
        """c_do_step: from t to t + h; a status, as an FMI call returns one."""
        self._failure = FMI2_OK
        try:
            self._advance(t, t + h)
        except FmuCallError as exc:
            return exc.status
        except Exception as exc:  # a solver failure (CVODE's RuntimeError)
            self.messages.append(f"[Error] {self.solver.name}: {exc}")
            return FMI2_ERROR
        return self._failure

    def _advance(self, t: float, end: float) -> None:
        """Integrates from t to end: in Euler steps of the grid t + j*step, each ended early by a
        time event or a state event, each event handled before going on."""
        engine, time = self._engine, t
        if self._inputs_changed:  # the right-hand side jumped at t: no step across it
            engine.reset(time)
            self._inputs_changed = False
        n = 1 if self.solver.step is None else max(1, round((end - t) / self.solver.step))
        for j in range(1, n + 1):
            target = end if j == n else t + (end - t) * j / n
            while time < target and not _close(time, target):
                stop = target
                if self._next_event is not None and time < self._next_event < stop:
                    stop = self._next_event
                state_event, _, time = engine.step(time, stop)
                if self._failure != FMI2_OK:
                    return
                self._after_step(time, state_event)

    def _after_step(self, time: float, state_event: bool) -> None:
        """What follows an integration step: the FMU's time, completedIntegratorStep if it needs
        it, and the event iteration after any event."""
        self._call("SetTime", self.fmpy.setTime, time)
        step_event, terminate = False, False
        if self._completed:
            step_event, terminate = self._call("CompletedIntegratorStep", self.fmpy.completedIntegratorStep)
        if terminate:
            self.messages.append(f"[Error] master: {self.name} asked to terminate the simulation at t = {time:.9g} s")
            raise FmuCallError(self.name, "CompletedIntegratorStep", FMI2_ERROR, time, self.messages)
        time_event = self._next_event is not None and _close(time, self._next_event)
        if state_event or time_event or step_event:
            self._call("EnterEventMode", self.fmpy.enterEventMode)
            self._event_iteration()
            self._call("EnterContinuousTimeMode", self.fmpy.enterContinuousTimeMode)
            self._engine.reset(time)

    def _discrete_inputs(self) -> set[int]:
        return {
            v.valueReference
            for v in self.model_description.modelVariables
            if v.causality == "input" and v.variability == "discrete"
        }

    def _setter(self, set_real: Callable[..., int]) -> Callable[..., int]:
        """set_real that marks the inputs changed (the solver restarts at the next step) and sets
        a list with discrete inputs in Event Mode, followed by the event iteration."""
        discrete = self._discrete_inputs()

        def call(component: Any, vrs: Any, count: int, where: Any) -> int:
            self._inputs_changed = True
            if not discrete or not discrete.intersection(vrs[:count]):
                return set_real(component, vrs, count, where)
            try:
                self._call("EnterEventMode", self.fmpy.enterEventMode)
                status = set_real(component, vrs, count, where)
                self._event_iteration()
                self._call("EnterContinuousTimeMode", self.fmpy.enterContinuousTimeMode)
            except FmuCallError as exc:
                return exc.status
            return status

        return call


class ModelExchange2(Integrator, Fmu):
    """An FMI 2.0 Model Exchange member: fmpy's FMU2Model, its values through fmi2GetReal /
    fmi2SetReal as a Co-Simulation member's, stepped by the integration."""

    calls = {"fmi2DoStep": "the integration (fmi2GetDerivatives ...)"}

    def __init__(self, path: Path, instance_name: str, solver: Solver, **options: Any):
        Fmu.__init__(self, path, instance_name, model_exchange=True, **options)
        self._me_setup(solver)
        self.c_set_real = self._setter(self.c_set_real)

    def initialize(
        self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0, stop_time: float | None = None
    ) -> ModelExchange2:
        Fmu.initialize(self, parameters, start_time, stop_time)
        self._start_integration(start_time)
        return self

    def close(self) -> None:
        self._engine = None
        Fmu.close(self)


class ModelExchange3(Integrator, Fmi3Instance):
    """An FMI 3.0 Model Exchange member: fmpy's FMU3Model, its values through the scalar view."""

    calls = {**Fmi3Instance.calls, "fmi2DoStep": "the integration (fmi3GetContinuousStateDerivatives ...)"}

    def __init__(
        self,
        path: Path,
        instance_name: str,
        md: FlatDescription,
        kind: Kind,
        unzipdir: str,
        solver: Solver,
        **options: Any,
    ):
        Fmi3Instance.__init__(self, path, instance_name, md, kind, unzipdir)
        assert md.modelExchange is not None
        self.fmpy = FMU3Model(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName=instance_name,
        )
        logging_on = bool(options.get("logging_on", False))
        self._instantiate(lambda: self.fmpy.instantiate(loggingOn=logging_on, logMessage=self._log3))
        self._bind()
        self._me_setup(solver)
        self.c_set_real = self._setter(self.c_set_real)

    def initialize(
        self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0, stop_time: float | None = None
    ) -> ModelExchange3:
        Fmi3Instance.initialize(self, parameters, start_time, stop_time)
        self._start_integration(start_time)
        return self

    def close(self) -> None:
        self._engine = None
        Fmi3Instance.close(self)
