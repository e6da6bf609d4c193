r"""Kernels of the law (13)-(16): ``+ - * /`` only, on floats or arrays with the same bits.

One scaling of (14)-(16), ``e = z_d``: ``u_a = g J z_d + Omega_1 z_d`` with ``g = k w / delta_d^2``
and ``Omega_1 = k + rho + g w`` (:func:`law_gains`), ``rho = delta_d'/delta_d``. Every path uses it:
the block's signals and ``derivative`` (:mod:`.regulator`), the rates of the command
(``command_derivative``, the voltage law's ``command_jet``), the C kernel ``c/dixon_kernel.c`` (a
transcription, same order of operations) and the Modelica blocks ``WMR.Control.DixonRegulator`` and
``WMR.Control.DixonController``. The phase rate of (15) in polar form, ``z_d = delta_d [cos phi,
sin phi]``, is ``phi' = g + w Omega_1`` (:func:`phase_rate`); the sampled block integrates it over a
step with ``w`` held in closed form (:func:`phase_step`). The radius (17) and ``rho`` are in
:mod:`.radius`.
"""

from __future__ import annotations

from orchestrate.controllers.dixon.transform import Real

__all__ = [
    "law_gains",
    "law_gains_rate",
    "law_inputs",
    "law_inputs_rate",
    "oscillator_vector_rate",
    "phase_rate",
    "phase_step",
]


def law_gains(k: Real, w: Real, rho: Real, inv_dd2: Real) -> tuple[Real, Real]:
    """Coefficients of (14) for ``e = z_d``: ``g = k w / delta_d^2`` and ``Omega_1`` (16).

    Implements: (16)

    Parameters
    ----------
    k : Real
        Gain [1/s].
    w : Real
        Transformed state ``w`` (5) [m].
    rho : Real
        ``delta_d'/delta_d`` [1/s] (:func:`~.radius.radius_terms`), shared by (15) and (16).
    inv_dd2 : Real
        ``1/delta_d^2`` (17).

    Returns
    -------
    g : Real
        ``k w / delta_d^2``, the coefficient of ``J z_d`` in (14).
    om1 : Real
        ``Omega_1 = k + rho + g w`` (16), the coefficient of ``z_d`` in (14).
    """
    g = k * w * inv_dd2
    return g, k + rho + g * w


def law_gains_rate(k: Real, w: Real, rho: Real, inv_dd2: Real, g: Real, w_rate: Real,
                   rho_rate: Real) -> tuple[Real, Real]:
    """Time derivatives of the coefficients :func:`law_gains` returns.

    Parameters
    ----------
    k, w, rho, inv_dd2 : Real
        As for :func:`law_gains`.
    g : Real
        ``g`` of :func:`law_gains` at the same arguments.
    w_rate : Real
        ``w'`` [m/s].
    rho_rate : Real
        ``rho'`` [1/s^2] (:func:`~.radius.radius_rate_terms`).

    Returns
    -------
    g_rate : Real
        ``g' = k w' / delta_d^2 - 2 rho g`` (``(1/delta_d^2)' = -2 rho / delta_d^2``).
    om1_rate : Real
        ``Omega_1' = rho' + g' w + g w'``.
    """
    g_rate = k * w_rate * inv_dd2 - 2.0 * rho * g
    return g_rate, rho_rate + g_rate * w + g * w_rate


def phase_rate(g: Real, om1: Real, w: Real) -> Real:
    """Phase rate of the oscillator (15) in polar form, ``phi' = g + w Omega_1`` [rad/s].

    Implements: (15)

    With ``z_d = delta_d [cos phi, sin phi]``, (15) ``z_d' = rho z_d + (g + w Omega_1) J z_d`` is
    a radial scaling at rate ``rho`` (which ``delta_d`` carries) and a rotation at ``g + w Omega_1``.
    It takes the coefficients :func:`law_gains` returns, so a caller that already has them (the
    command's rate, the jet) does not compute them twice.

    Parameters
    ----------
    g, om1 : Real
        ``g = k w / delta_d^2`` and ``Omega_1`` (16) from :func:`law_gains`.
    w : Real
        Transformed state ``w`` (5) [m], the one given to :func:`law_gains`.

    Returns
    -------
    Real
        ``phi'`` [rad/s].
    """
    return g + w * om1


def law_inputs(a: Real, b: Real, e1: Real, e2: Real, k: Real, z1: Real, z2: Real) -> tuple[Real, Real]:
    """The law (13)-(14): ``u = a J e + b e - k z`` with ``J e = [-e2, e1]`` (11).

    Implements: (13), (14)

    Parameters
    ----------
    a, b : Real
        ``g, Omega_1`` from :func:`law_gains`, so that ``a J z_d + b z_d = u_a`` (14).
    e1, e2 : Real
        The oscillator ``z_d`` (15).
    k : Real
        Gain [1/s].
    z1, z2 : Real
        Transformed state (5) [rad, m].

    Returns
    -------
    u1, u2 : Real
        Transformed input [rad/s, m/s]; the velocity commands are (38)
        (:func:`~.transform.u_to_velocities`).
    """
    return -a * e2 + b * e1 - k * z1, a * e1 + b * e2 - k * z2


def law_inputs_rate(g: Real, g_rate: Real, om1: Real, om1_rate: Real, zd1: Real, zd2: Real,
                    zd1_rate: Real, zd2_rate: Real, k: Real, z1_rate: Real, z2_rate: Real) -> tuple[Real, Real]:
    """Time derivative of (13)-(14), :func:`law_inputs` with the gains of :func:`law_gains`.

    Parameters
    ----------
    g, g_rate, om1, om1_rate : Real
        From :func:`law_gains` and :func:`law_gains_rate`.
    zd1, zd2, zd1_rate, zd2_rate : Real
        ``z_d`` (15) and ``z_d'`` (:func:`oscillator_vector_rate`).
    k : Real
        Gain [1/s].
    z1_rate, z2_rate : Real
        ``z'`` [rad/s, m/s].

    Returns
    -------
    u1_rate, u2_rate : Real
        ``u' = g' J z_d + g J z_d' + Omega_1' z_d + Omega_1 z_d' - k z'``.
    """
    u1r = -g_rate * zd2 - g * zd2_rate + om1_rate * zd1 + om1 * zd1_rate - k * z1_rate
    u2r = g_rate * zd1 + g * zd1_rate + om1_rate * zd2 + om1 * zd2_rate - k * z2_rate
    return u1r, u2r


def oscillator_vector_rate(rho: Real, phi_rate: Real, zd1: Real, zd2: Real) -> tuple[Real, Real]:
    """The oscillator (15): ``z_d' = rho z_d + phi' J z_d``.

    Parameters
    ----------
    rho : Real
        ``delta_d'/delta_d`` [1/s].
    phi_rate : Real
        ``phi'`` from :func:`phase_rate` [rad/s].
    zd1, zd2 : Real
        ``z_d``.

    Returns
    -------
    zd1_rate, zd2_rate : Real
        Components of ``z_d'``.
    """
    return rho * zd1 - phi_rate * zd2, rho * zd2 + phi_rate * zd1


def phase_step(k: Real, w: Real, h: Real, d_ln_dd2: Real, integral: Real) -> Real:
    r"""``\int_t^{t+h} phi' ds`` with ``w`` held: ``w (k h + d_ln_dd2 / 2) + k w (1 + w^2) integral`` [rad].

    ``phi' = g + w Omega_1 = w (k + rho) + k w (1 + w^2) / delta_d^2`` (:func:`phase_rate`) with
    ``\int rho ds = ln(delta_d(t+h)/delta_d(t))``.

    Parameters
    ----------
    k : Real
        Gain [1/s].
    w : Real
        Held transformed state [m].
    h : Real
        Step [s].
    d_ln_dd2 : Real
        ``ln(delta_d(t+h)^2 / delta_d(t)^2)`` (:func:`~.radius.step_terms`).
    integral : Real
        ``\int_t^{t+h} ds / delta_d^2`` (:func:`~.radius.step_terms`).

    Returns
    -------
    Real
        The phase increment [rad].
    """
    return w * (k * h + 0.5 * d_ln_dd2) + k * w * (1.0 + w * w) * integral
