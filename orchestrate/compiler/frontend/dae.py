"""The flat DAE in CasADi SX symbols, the contract between the translation and the solve."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass
class Dae:
    """The flat DAE in CasADi SX, names without the wrapper prefix."""

    states: list[str]
    state_syms: list[ca.SX]
    der_syms: list[ca.SX]
    algebraics: list[str]
    alg_syms: list[ca.SX]
    params: dict[str, ca.SX]
    param_bindings: dict[str, ca.SX | float]
    param_final: dict[str, bool]
    residuals: list[ca.SX]
    residual_text: list[str]
    time: ca.SX
    starts: dict[str, object] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    comments: dict[str, str] = field(default_factory=dict)
    init_residuals: list[ca.SX] = field(default_factory=list)
    init_text: list[str] = field(default_factory=list)
    fixed_states: set[str] = field(default_factory=set)   # start(fixed = true): not an initial unknown
    nominals: dict[str, float] = field(default_factory=dict)   # the declared nominal values


def column(items: list[ca.SX]) -> ca.SX:
    """``items`` as one column (an empty 0x1 column for none)."""
    return ca.vertcat(*items) if items else ca.SX(0, 1)
