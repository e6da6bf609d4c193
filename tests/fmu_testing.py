"""Tiny helpers to drive the FMUs of the tests with fmpy.

fmpy's ``freeInstance()`` also unloads the shared library, so every helper makes a
fresh fmpy model object and frees it before returning.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Float64

__all__ = [
    "OpenedFMU",
    "open_fmu",
    "me_instance",
    "me_eval",
    "me_jacobian",
    "me_held_inputs",
    "cs_run",
    "restore_fmpy_logger",
    "VARIANTS",
    "write_modelica_package",
    "assert_refused_in_one_line",
    "build_variants",
    "unicycle_ode",
    "time_dependent_ode",
    "oscillator_ode",
    "SYNTHETIC_MODELS",
]


#: fmpy's default FMI 2 logger, held for the life of the process (see :func:`restore_fmpy_logger`).
_PRINT_LOGGER = fmi2CallbackLoggerTYPE(printLogMessage)


def restore_fmpy_logger() -> None:
    """Point fmpy's FMI 2 logger proxy back at its default ``printLogMessage``.

    fmpy formats an FMI 2 FMU's variadic log message in a C proxy (``fmpy.logging``) that calls the
    Python logger it wraps, kept in one global of that library: a ``logger`` given to
    ``simulate_fmu`` or ``instantiate_fmu`` for an FMI 2 FMU stays there after that instance is gone,
    and the next FMI 2 FMU that logs through fmpy's default callbacks calls it -- freed by then: a
    segmentation fault. Call this after every run with such a logger (``tests/conftest.py`` does,
    after every test).
    """
    from ctypes import byref

    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _PRINT_LOGGER
    addLoggerProxy(byref(callbacks))


@dataclass(frozen=True)
class OpenedFMU:
    """An extracted FMU and its model description; ``vr`` maps variable names to value references."""

    path: Path
    unzipdir: Path
    md: object
    vr: dict[str, int]

    @property
    def states(self) -> list[str]:
        """Names of the continuous states, in FMU order (ME FMUs only)."""
        return [d.variable.derivative.name for d in self.md.derivatives]

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == causality]


def open_fmu(path: Path, unzipdir: Path) -> OpenedFMU:
    """Extract ``path`` into ``unzipdir`` (a fresh directory) and read its model description."""
    md = read_model_description(str(path))
    extract(str(path), str(unzipdir))
    return OpenedFMU(Path(path), Path(unzipdir), md, {v.name: v.valueReference for v in md.modelVariables})


def _array(values: Sequence[float]):
    values = [float(v) for v in values]
    return (fmi3Float64 * len(values))(*values)


@contextmanager
def me_instance(fmu: OpenedFMU, *, start: Mapping[str, float] | None = None, t0: float = 0.0):
    """A fresh, initialised FMI 3 ME instance in Continuous-Time Mode (``start`` set before init)."""
    model = FMU3Model(guid=fmu.md.guid, unzipDirectory=str(fmu.unzipdir),
                      modelIdentifier=fmu.md.modelExchange.modelIdentifier, instanceName="test")
    model.instantiate()
    try:
        if start:
            model.setFloat64([fmu.vr[n] for n in start], list(start.values()))
        model.enterInitializationMode(startTime=t0)
        model.exitInitializationMode()
        model.enterContinuousTimeMode()
        yield model
        model.terminate()
    finally:
        model.freeInstance()


def _eval(model, fmu: OpenedFMU, t, x, u: Mapping[str, float]):
    nx = len(x)
    model.setTime(float(t))
    model.setContinuousStates(_array(x), nx)
    if u:
        model.setFloat64([fmu.vr[n] for n in u], list(u.values()))
    xdot = (fmi3Float64 * nx)()
    model.getContinuousStateDerivatives(xdot, nx)
    return np.array(xdot[:])


def me_eval(fmu: OpenedFMU, points: Sequence[tuple[float, Sequence[float], Mapping[str, float]]],
            *, params: Mapping[str, float] | None = None, outputs: Sequence[str] = ()) -> list:
    """``[(xdot, y)]`` of the ME FMU at each ``(t, x, {input: value})``; ``y`` ordered as ``outputs``."""
    results = []
    with me_instance(fmu, start=params) as model:
        for t, x, u in points:
            xdot = _eval(model, fmu, t, x, u)
            y = np.array(model.getFloat64([fmu.vr[n] for n in outputs])) if outputs else np.zeros(0)
            results.append((xdot, y))
    return results


def me_jacobian(fmu: OpenedFMU, t: float, x: Sequence[float], u: Mapping[str, float], *,
                unknowns: Sequence[str], knowns: Sequence[str], params: Mapping[str, float] | None = None,
                fd_step: float | None = None) -> np.ndarray:
    """d(unknowns)/d(knowns) at ``(t, x, u)``: by fmi3GetDirectionalDerivative, or central differences
    of step ``fd_step`` when given (knowns may be states and inputs)."""
    states = fmu.states
    with me_instance(fmu, start=params) as model:
        def evaluate(xv, uv):
            _eval(model, fmu, t, xv, uv)
            return np.array(model.getFloat64([fmu.vr[n] for n in unknowns]))

        jac = np.zeros((len(unknowns), len(knowns)))
        for j, name in enumerate(knowns):
            if fd_step is None:
                evaluate(x, u)
                jac[:, j] = model.getDirectionalDerivative([fmu.vr[n] for n in unknowns], [fmu.vr[name]], [1.0])
                continue
            columns = []
            for sign in (1.0, -1.0):
                xv, uv = np.array(x, dtype=float), dict(u)
                if name in states:
                    xv[states.index(name)] += sign * fd_step
                else:
                    uv[name] += sign * fd_step
                columns.append(evaluate(xv, uv))
            jac[:, j] = (columns[0] - columns[1]) / (2.0 * fd_step)
    return jac


def me_held_inputs(fmu: OpenedFMU, t_grid: Sequence[float], inputs: Callable[[float], Mapping[str, float]], *,
                   params: Mapping[str, float] | None = None, outputs: Sequence[str] = (),
                   rtol: float = 1e-12, method: str = "DOP853") -> np.ndarray:
    """The ME FMU's derivatives integrated by scipy's ``solve_ivp`` (``method``: DOP853, the explicit
    8(5,3) pair, or Radau, implicit; each with its own step and error control; ``rtol``,
    ``atol = rtol * 1e-2``), restarted at every grid time with the inputs ``inputs(t_k)`` held over the
    interval, as a CS FMU holds them over a ``doStep``. Returns ``outputs`` at every grid time (a
    reference independent of the CS FMUs' integrator)."""
    from scipy.integrate import solve_ivp

    rows = []
    with me_instance(fmu, start=params, t0=t_grid[0]) as model:
        nx = model.getNumberOfContinuousStates()
        buf = (fmi3Float64 * nx)()
        model.getContinuousStates(buf, nx)
        x = np.array(buf[:])
        for k, t0 in enumerate(t_grid):
            u = dict(inputs(t0))
            if u:
                model.setFloat64([fmu.vr[n] for n in u], list(u.values()))
            model.setTime(float(t0))
            model.setContinuousStates(_array(x), nx)
            rows.append(model.getFloat64([fmu.vr[n] for n in outputs]))
            if k + 1 == len(t_grid) or nx == 0:
                continue
            sol = solve_ivp(lambda t, xv: _eval(model, fmu, t, xv, {}), (float(t0), float(t_grid[k + 1])), x,
                            method=method, rtol=rtol, atol=rtol * 1e-2)
            assert sol.success, sol.message
            x = sol.y[:, -1]
    return np.array(rows)


def cs_run(fmu: OpenedFMU, t_grid: Sequence[float], inputs: Callable[[float], Mapping[str, float]], *,
           params: Mapping[str, float] | None = None, outputs: Sequence[str] = (),
           tolerance: float | None = None) -> np.ndarray:
    """Run a CS FMU (FMI 2 or 3) over ``t_grid``: set ``inputs(t_k)``, read ``outputs``, doStep.
    ``tolerance`` is passed at initialization (None: the FMU's default). Returns ``outputs`` at
    every grid time."""
    fmi3 = fmu.md.fmiVersion.startswith("3")
    cls = FMU3Slave if fmi3 else FMU2Slave
    slave = cls(guid=fmu.md.guid, unzipDirectory=str(fmu.unzipdir),
                modelIdentifier=fmu.md.coSimulation.modelIdentifier, instanceName="test")
    slave.instantiate()
    get, set_ = (slave.getFloat64, slave.setFloat64) if fmi3 else (slave.getReal, slave.setReal)
    rows = []
    try:
        if params:
            set_([fmu.vr[n] for n in params], list(params.values()))
        if fmi3:
            slave.enterInitializationMode(tolerance=tolerance, startTime=t_grid[0])
        else:
            slave.setupExperiment(tolerance=tolerance, startTime=t_grid[0])
            slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k, t0 in enumerate(t_grid):
            u = dict(inputs(t0))
            if u:
                set_([fmu.vr[n] for n in u], list(u.values()))
            rows.append(get([fmu.vr[n] for n in outputs]))
            if k + 1 < len(t_grid):
                slave.doStep(currentCommunicationPoint=t0, communicationStepSize=t_grid[k + 1] - t0)
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


# --------------------------------------------------------------------------------------
# Small Modelica packages written by a test, built into the four FMUs by the project's compiler
# --------------------------------------------------------------------------------------

#: The four FMUs the build makes of one model.
VARIANTS = ("ME3", "ME2", "CS3", "CS2")


def write_modelica_package(root: Path, package: str, models: Mapping[str, str], description: str = "") -> Path:
    """Write ``root/<package>/package.mo`` and one ``<name>.mo`` per model (``within <package>;``).

    Parameters
    ----------
    root
        An existing directory: the library root the front end is given.
    package
        The package's name, e.g. ``"Ev"``.
    models
        ``{model name: Modelica text of the model}``.
    description
        The package's description string.

    Returns
    -------
    Path
        ``root``.
    """
    pkg = Path(root) / package
    pkg.mkdir()
    (pkg / "package.mo").write_text(f'package {package} "{description}"\nend {package};\n')
    for name, text in models.items():
        (pkg / f"{name}.mo").write_text(f"within {package};\n" + text.strip() + "\n")
    return Path(root)


def assert_refused_in_one_line(root: Path, model: str, source: str, pattern: str,
                               error: type[Exception] = Exception) -> str:
    """Write ``root/<model>.mo``, load it, and check the front end refuses it in one line matching ``pattern``.

    Parameters
    ----------
    root
        An existing directory: the library root the front end is given.
    model
        The model's name (also the file's).
    source
        Its Modelica text.
    pattern
        A regex the message must match; ``{f}`` stands for the file's path.
    error
        The class the refusal must be an instance of (besides ``WmrCosimError``).

    Returns
    -------
    str
        The message.
    """
    from orchestrate.compiler.frontend import load_explicit_ode
    from orchestrate.errors import WmrCosimError

    path = Path(root) / f"{model}.mo"
    path.write_text(source)
    try:
        load_explicit_ode(Path(root), model)
    except WmrCosimError as exc:
        message = str(exc)
        assert isinstance(exc, error), f"{type(exc).__name__} is no {error.__name__}: {message}"
    else:
        raise AssertionError(f"{model} was not refused")
    assert "\n" not in message, message
    assert re.search(pattern.format(f=re.escape(str(path))), message), message
    return message


def build_variants(library: Path, model: str, out: Path, *, object_cache: Path | None = None,
                   variants: tuple[str, ...] = VARIANTS) -> dict[str, Path]:
    """Build ``model`` (qualified, e.g. ``"Ev.Tank"``) of ``library`` into the :data:`VARIANTS`.

    Parameters
    ----------
    library
        The library root (see :func:`write_modelica_package`).
    model
        The model's qualified name.
    out
        The directory the FMUs are written to, as ``<model's last name>_<variant>.fmu``.
    object_cache
        A folder of gcc objects the four builds share (``compile_shared_library``'s ``object_cache``,
        as ``wmr-cosim build`` does): the CasADi model code is compiled once, not four times.
    variants
        The variants wanted (ME3 is always built: the others are wrapped from it).

    Returns
    -------
    dict
        ``{variant: FMU path}``: ME3 by the project's writer, ME2, CS3 and CS2 wrapped from it.
    """
    from orchestrate.compiler.cosim_wrap import wrap_cosim
    from orchestrate.compiler.fmu_writer import write_me_fmu
    from orchestrate.compiler.frontend import load_explicit_ode
    from orchestrate.compiler.me2_wrap import wrap_me2

    name = model.rsplit(".", 1)[-1]
    me3 = write_me_fmu(load_explicit_ode(library, model), out / f"{name}_ME3.fmu", object_cache=object_cache)
    wrap = {"ME2": lambda: wrap_me2(me3, out / f"{name}_ME2.fmu", object_cache=object_cache),
            "CS3": lambda: wrap_cosim(me3, out / f"{name}_CS3.fmu", fmi_version=3, object_cache=object_cache),
            "CS2": lambda: wrap_cosim(me3, out / f"{name}_CS2.fmu", fmi_version=2, object_cache=object_cache)}
    return {"ME3": me3, **{v: wrap[v]() for v in VARIANTS[1:] if v in variants}}


# --------------------------------------------------------------------------------------
# Synthetic ExplicitODEs (built directly with CasADi, independent of the Modelica front end)
# --------------------------------------------------------------------------------------

def unicycle_ode():
    """Kinematic unicycle: xdot = v cos(theta), ydot = v sin(theta), thetadot = omega; outputs = states."""
    import casadi as ca

    from orchestrate.compiler.ode import ExplicitODE, Variable

    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("u", 2), ca.SX.sym("p", 0)
    xdot = ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])
    states = [Variable("x", "m", "position along X", 0.1), Variable("y", "m", "position along Y", -0.2),
              Variable("theta", "rad", "heading angle", 0.3)]
    return ExplicitODE(
        name="Test.Unicycle", description="Kinematic unicycle (synthetic test model)",
        states=states,
        inputs=[Variable("v", "m/s", "forward speed", 1.0), Variable("omega", "rad/s", "turn rate", 0.5)],
        outputs=[Variable(s.name, s.unit, s.description) for s in states], parameters=[],
        rhs=ca.Function("rhs", [t, x, u, p], [xdot, x], ["t", "x", "u", "p"], ["xdot", "y"]))


def time_dependent_ode():
    """q' = sin(t) + u, r' = cos(t) r; outputs q (a state) and s = t q (computed)."""
    import casadi as ca

    from orchestrate.compiler.ode import ExplicitODE, Variable

    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    xdot = ca.vertcat(ca.sin(t) + u[0], ca.cos(t) * x[1])
    y = ca.vertcat(x[0], t * x[0])
    return ExplicitODE(
        name="Test.TimeDependent", description="Explicitly time-dependent test model",
        states=[Variable("q", "m", "driven state", 0.5), Variable("r", "", "modulated state", 2.0)],
        inputs=[Variable("u", "m/s", "input rate", 0.25)],
        outputs=[Variable("q", "m", "driven state"), Variable("s", "m.s", "time times q")],
        parameters=[], rhs=ca.Function("rhs", [t, x, u, p], [xdot, y]), time_dependent=True)


def oscillator_ode():
    """Mass-spring-damper m a = F - k pos - c vel (MX function); outputs pos (state) and energy."""
    import casadi as ca

    from orchestrate.compiler.ode import ExplicitODE, Variable

    t, x, u, p = ca.MX.sym("t"), ca.MX.sym("x", 2), ca.MX.sym("u", 1), ca.MX.sym("p", 3)
    pos, vel, force = x[0], x[1], u[0]
    k, c, m = p[0], p[1], p[2]
    xdot = ca.vertcat(vel, (force - k * pos - c * vel) / m)
    energy = 0.5 * m * vel**2 + 0.5 * k * pos**2
    return ExplicitODE(
        name="Test.Oscillator", description="Mass-spring-damper with parameters",
        states=[Variable("pos", "m", "position", 1.0), Variable("vel", "m/s", "velocity", 0.0)],
        inputs=[Variable("F", "N", "applied force", 0.0)],
        outputs=[Variable("pos", "m", "position"), Variable("energy", "J", "mechanical energy")],
        parameters=[Variable("k", "N/m", "spring stiffness", 4.0), Variable("c", "N.s/m", "damping", 0.3),
                    Variable("m", "kg", "mass", 2.0)],
        rhs=ca.Function("rhs", [t, x, u, p], [xdot, ca.vertcat(pos, energy)]))


SYNTHETIC_MODELS = {"unicycle": unicycle_ode, "time_dependent": time_dependent_ode, "oscillator": oscillator_ode}
