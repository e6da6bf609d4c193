"""Initial equations: the states an ``initial equation`` section determines, solved at ``t = 0``."""

from __future__ import annotations

import math

import casadi as ca

from .dae import Dae, column
from .parameters import ParameterSubstitution


class InitialSystem:
    """The ``initial equation`` section: which states it determines, solved at ``t = 0``.

    The unknowns are the states that appear in an initial equation (as ``x`` or ``der(x)``);
    every other state starts at its start value (``fixed = true`` in Modelica's terms). The
    derivatives and algebraics are replaced by their solved expressions, so ``der(x) = 0``
    means a steady state of the ODE. The system is solved by Newton's method from the start
    values at the default parameter values -- the FMU's state start values are the solution,
    and the parameters it depends on are not settable (see :meth:`parameters_used`), so the
    start value of the FMU is never stale. An initial equation that depends on an input is
    refused (the FMU cannot re-solve its initial state when the input's value changes).
    """

    def __init__(self, dae: Dae, solution: dict[str, ca.SX], params: ParameterSubstitution,
                 input_syms: list[ca.SX], inputs: list[str], fail):
        self._dae, self._fail, self._params = dae, fail, params
        derived = [*dae.der_syms, *dae.alg_syms]
        values = [solution[f"der({n})"] for n in dae.states] + [solution[n] for n in dae.algebraics]
        res = params.substitute(dae.init_residuals)
        res = list(ca.substitute([ca.SX(r) for r in res], derived, values)) if derived else res
        res = list(ca.substitute([ca.SX(r) for r in res], [dae.time], [ca.SX(0.0)]))
        self.residuals = res
        for r, text in zip(res, dae.init_text):
            for u, name in zip(input_syms, inputs):
                if ca.depends_on(r, u):
                    fail(f"unsupported construct: initial equation '{text}' depends on the input '{name}' "
                         f"(the FMU cannot re-solve its initial state when an input changes)")
        raw = [ca.SX(r) for r in dae.init_residuals]
        self.unknowns = [i for i, (x, dx) in enumerate(zip(dae.state_syms, dae.der_syms))
                         if any(ca.depends_on(r, x) or ca.depends_on(r, dx) for r in raw)]
        for i in self.unknowns:
            if dae.states[i] in dae.fixed_states:
                fail(f"unsupported construct: state '{dae.states[i]}' has a fixed start value (fixed = true) and "
                     f"appears in the initial equations (over-determined)")
        if len(self.unknowns) != len(res):
            names = ", ".join(dae.states[i] for i in self.unknowns) or "no state"
            fail(f"unsupported construct: {len(res)} initial equation(s) ('{dae.init_text[0]}' ...) for "
                 f"{len(self.unknowns)} state(s) they mention ({names}); the front end needs one "
                 f"initial equation per state it determines")

    def parameters_used(self, settable: list[str]) -> list[str]:
        """The settable parameters the initial state depends on."""
        return [n for n, s in zip(settable, self._params.symbols)
                if any(ca.depends_on(r, s) for r in self.residuals)]

    def solve(self) -> dict[str, float]:
        """``{state: initial value}`` of the states the initial equations determine."""
        dae = self._dae
        x0 = [self._params.evaluate(dae.starts.get(n, 0.0), f"the start value of '{n}'") for n in dae.states]
        known = [i for i in range(len(dae.states)) if i not in self.unknowns]
        r = column(self.residuals)
        if known:    # the states no initial equation mentions keep their start values
            r = ca.substitute(r, column([dae.state_syms[i] for i in known]), ca.DM([x0[i] for i in known]))
        unknown = column([dae.state_syms[i] for i in self.unknowns])
        f = ca.Function("init", [unknown, column(self._params.symbols)], [r, ca.jacobian(r, unknown)])
        pv = ca.DM(self._params.defaults) if self._params.defaults else ca.DM(0, 1)
        z = ca.DM([x0[i] for i in self.unknowns])
        for _ in range(50):
            val, jac = f(z, pv)
            if float(ca.norm_inf(val)) <= 1e-13 * (1.0 + float(ca.norm_inf(z))):
                break
            step = ca.solve(jac, val) if float(abs(ca.det(jac))) > 0 else ca.DM.nan(z.shape)
            if not all(math.isfinite(float(v)) for v in ca.vertsplit(step)):
                self._fail(f"unsupported construct: the initial equations ('{dae.init_text[0]}' ...) are "
                           f"singular for {', '.join(dae.states[i] for i in self.unknowns)}")
            z = z - step
        else:
            self._fail(f"the initial equations ('{dae.init_text[0]}' ...) do not converge (Newton, 50 steps)")
        return {dae.states[i]: float(z[k]) for k, i in enumerate(self.unknowns)}
