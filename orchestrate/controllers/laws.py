"""One public constructor per law: the block a scenario's ``[controller] type`` builds, from Python.

    from orchestrate.controllers import backstepping, DixonGains
    law = backstepping(open_plant("fmus/RigidBody_ME3.fmu"), gains=DixonGains(k=1.0, alpha0=3.0, alpha1=0.4),
                       ka=(20.0, 20.0))
    res = simulate(plant, law, stop_time=10.0, step=0.01)

Each constructor hands its arguments to the very factory the scenario registry calls
(:data:`orchestrate.scenario.registry.CONTROLLERS` wraps the same functions: ``make_backstepping``,
``make_backstepping_current``, ``make_voltage_backstepping``, ``make_baseline``, and the Dixon
regulator's classes), so a law built here and one built from a scenario with the same table are
the same law, down to the last bit of their records. The
model-based laws (backstepping and the motor-level laws built on it) read their model from the
plant they are given (its declared parameters, ``start_values`` applied first); the kinematic
laws (Dixon's and the baselines) need only the setpoint and their gains.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Mapping, Sequence

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.docstrings import fill_doc

__all__ = ["aicardi", "backstepping", "backstepping_current", "backstepping_voltage", "canudas_sordalen",
           "dixon_regulator", "mcloskey_murray", "samson", "teel"]

Pose = Sequence[float]

#: The parameters the constructors share (:func:`orchestrate.docstrings.fill_doc`).
_LAW_DOC = {
    "setpoint": """
    setpoint : sequence of 3 floats
        The pose to regulate to [m, m, rad].
""",
    "gains": """
    gains : DixonGains or mapping, optional
        The kinematic law's gains, (13)-(17) and (29).
""",
    "start_values": """
    start_values : mapping, optional
        The scenario's start values (by FMU variable name), applied to the plant's parameters first.
""",
    "motor_plant": """
    plant : Plant
        The motor-driven plant; its motor and body parameters are the law's model.
""",
}


def _gain_table(gains: DixonGains | Mapping[str, Any] | None) -> dict[str, Any]:
    """The kinematic gains as the ``[controller]`` table's keys (``k, alpha0, alpha1, delta_min, phase0``)."""
    if gains is None:
        return {}
    if isinstance(gains, DixonGains):
        return asdict(gains)
    return dict(gains)


def dixon_regulator(setpoint: Pose = (0.0, 0.0, 0.0), gains: DixonGains | Mapping[str, Any] | None = None, *,
                    compiled: bool = False):
    """Dixon--Jiang--Dawson's setpoint regulator, (13)-(17) with the oscillator (16)-(17).

    Parameters
    ----------
    setpoint : sequence of 3 floats
        The pose ``(x_r, y_r, theta_r)`` [m, m, rad] to regulate to; the error coordinates are (5)-(9).
    gains : DixonGains or mapping, optional
        ``k`` of (13), ``alpha0`` and ``alpha1`` of (17), ``delta_min`` (Remark 4's floor) and
        ``phase0``; conditions (29) are checked. Default :class:`DixonGains`'s.
    compiled : bool
        The same law as a C kernel compiled at first use (bit-identical records, faster).

    Returns
    -------
    DixonRegulator or CompiledDixonRegulator
    """
    g = gains if isinstance(gains, DixonGains) else DixonGains(**_gain_table(gains))
    if compiled:
        from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator   # gcc at first use

        return CompiledDixonRegulator(g, setpoint)
    from orchestrate.controllers.dixon.regulator import DixonRegulator

    return DixonRegulator(g, setpoint)


@fill_doc(_LAW_DOC)
def backstepping(plant, setpoint: Pose = (0.0, 0.0, 0.0), gains: DixonGains | Mapping[str, Any] | None = None, *,
                 ka: Sequence[float] | None = None, tau_max: float | None = None,
                 start_values: Mapping[str, float] | None = None, **model: float):
    """Torque-level backstepping on Dixon's kinematic law (Remark 5), for a ``rigid_body`` plant.

    Parameters
    ----------
    plant : Plant
        The rigid-body plant (:func:`orchestrate.open_plant`); its parameters ``m, I, d, r, L, f_v,
        f_omega`` are the controller's model of (2)-(4).
    %(setpoint)s
    %(gains)s
    ka : pair of floats, optional
        ``K_a = diag(KA1, KA2)``, the velocity-error gain of the backstepping step.
    tau_max : float, optional
        A wheel-torque limit [N m] (voids the guarantee while active).
    %(start_values)s
    **model : float
        Model parameters of the controller that differ from the plant's (a mismatch study).

    Returns
    -------
    BacksteppingController
    """
    from orchestrate.controllers.dynamic.backstepping import make_backstepping

    params = _gain_table(gains) | dict(model)
    if ka is not None:
        params["ka"] = list(ka)
    if tau_max is not None:
        params["tau_max"] = tau_max
    return make_backstepping(params, setpoint, plant, start_values)


@fill_doc(_LAW_DOC)
def backstepping_current(plant, setpoint: Pose = (0.0, 0.0, 0.0),
                         gains: DixonGains | Mapping[str, Any] | None = None, *,
                         start_values: Mapping[str, float] | None = None, **options: Any):
    """The PI current cascade under torque-level backstepping, for a ``motor_driven`` plant.

    Parameters
    ----------
    %(motor_plant)s
    %(setpoint)s
    %(gains)s
    %(start_values)s
    **options
        ``ka``, ``bandwidth`` [rad/s], ``phase_margin`` [deg], ``v_max`` [V], ``emf_feedforward``,
        ``anti_windup`` and ``sample_time`` [s] (give the communication step for a sampled run: a
        scenario in sampled mode sets it to the step itself).

    Returns
    -------
    BacksteppingCurrentController
    """
    from orchestrate.controllers.dynamic.cascade import make_backstepping_current

    return make_backstepping_current(_gain_table(gains) | dict(options), setpoint, plant, start_values)


@fill_doc(_LAW_DOC)
def backstepping_voltage(plant, setpoint: Pose = (0.0, 0.0, 0.0),
                         gains: DixonGains | Mapping[str, Any] | None = None, *,
                         start_values: Mapping[str, float] | None = None, **options: Any):
    """Voltage-level backstepping (one more backstepping step through the motors' currents), ``motor_driven``.

    Parameters
    ----------
    %(motor_plant)s
    %(setpoint)s
    %(gains)s
    %(start_values)s
    **options
        ``ka``, ``ki`` [V/A] or ``bandwidth`` [rad/s], ``weight``, ``v_max`` [V] and ``sample_time`` [s]
        (the communication step for a sampled run, as a sampled scenario sets it).

    Returns
    -------
    VoltageBacksteppingController
    """
    from orchestrate.controllers.dynamic.voltage_backstepping import make_voltage_backstepping

    return make_voltage_backstepping(_gain_table(gains) | dict(options), setpoint, plant, start_values)


def _baseline_law(name: str, title: str, gains_doc: str, returns: str):
    """The public constructor of the baseline ``name`` (:func:`~orchestrate.controllers.baselines.common.make_baseline`):
    the five baselines take the same arguments, so one body serves them and only their docstrings differ."""
    def law(setpoint: Pose = (0.0, 0.0, 0.0), **gains: float):
        from orchestrate.controllers.baselines.common import make_baseline

        return make_baseline(name, setpoint, **gains)

    law.__name__ = law.__qualname__ = name
    law.__doc__ = f"""{title}

    Parameters
    ----------
    %(setpoint)s
    **gains : float
        {gains_doc}

    Returns
    -------
    {returns}
    """
    return fill_doc(_LAW_DOC)(law)


aicardi = _baseline_law(
    "aicardi", "Aicardi et al.'s polar-coordinate law (a baseline; not Dixon's paper).",
    "``gamma``, ``k``, ``h``, ``lam`` (:class:`~orchestrate.controllers.baselines.aicardi.AicardiGains`).",
    "AicardiRegulator")
canudas_sordalen = _baseline_law(
    "canudas_sordalen", "Canudas de Wit and Sordalen's piecewise-smooth law (a baseline).",
    "Of :class:`~orchestrate.controllers.baselines.canudas_sordalen.CanudasSordalenGains`.",
    "CanudasSordalenRegulator")
mcloskey_murray = _baseline_law(
    "mcloskey_murray", "M'Closkey and Murray's homogeneous time-varying law in chained form (a baseline).",
    "Of :class:`~orchestrate.controllers.baselines.mcloskey_murray.ChainedGains`.", "McCloskeyMurrayRegulator")
teel = _baseline_law(
    "teel", "Teel, Murray and Walsh's sinusoidal time-varying law in chained form (a baseline).",
    "Of :class:`~orchestrate.controllers.baselines.mcloskey_murray.ChainedGains`.", "TeelRegulator")
samson = _baseline_law(
    "samson", "Samson's smooth time-varying law (a baseline).",
    "Of :class:`~orchestrate.controllers.baselines.samson.SamsonGains`.", "SamsonRegulator")
