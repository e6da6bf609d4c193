"""The Co-Simulation layer restarts after an event with a new initial step, not the step it had before.

``c/wmr_dopri5_events.h`` (``wmr_cs_after_event``): after the event iteration the integration restarts
from the event with a new first stage and the initial step of Hairer, Norsett & Wanner's HINIT (at most
what the controller proposed). The step before the event was chosen for the dynamics before it; where
the event changes their time scale by a factor lambda, that step is lambda times too long, and the error
control must reject it down to the new scale, a factor of at most 5 per rejection: about log5(lambda)
rejections more. The accepted result is the same to the tolerance either way (measured: the model
below at rtol 1e-9 ends within 1.3 rtol of its closed form with the kept step as with the new one),
so what a lost restart changes is the cost, which the FMU reports: with logging on, each doStep logs its
steps, rejections, evaluations and events.

The model relaxes slowly (rate 1) until ``x`` falls below 0.5 (a state event at ``t1 = ln(0.51/0.5)``),
then fast (rate ``lam``) to 0.25. HINIT's first trial after the event is at most ``|x| / |f| = 2 / lam``
(its ``100 h0``), ``h lam <= 2`` whatever ``lam``; the step the error allows is ``h lam = 0.087`` at rtol
1e-9 (measured), so the restart costs ``ceil(log5(2 / 0.087)) = 2`` rejections at any ``lam``; the
stiff phase after it (steps at the explicit stability limit, 9000 of them at ``lam = 1e6``) and the steps
before the event add up to 2 more (measured 0 at ``lam = 1e3``, 2 at ``1e6``). The step before the event is about 0.02 s: kept, it costs ``log5(0.02 lam /
0.087)`` rejections, 3 at ``lam = 1e3`` and 8 at ``1e6`` (measured 5 and 10 in all).

Reference: the closed form ``x = 0.25 + 0.25 exp(-lam (t - t1))`` after the event, and the bound on the
rejections from the step sizes above (the theory of the step control, not the layer's own numbers).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from fmpy import instantiate_fmu

from fmu_testing import open_fmu, write_modelica_package

MODEL = """model Stiffen "relaxes slowly, then (below 0.5) fast to 0.25"
  parameter Real lam = 1000 "rate after the event [1/s]";
  output Real x(start = 0.51) "state";
equation
  der(x) = if x < 0.5 then -lam*(x - 0.25) else -x;
end Stiffen;
"""
T1 = math.log(0.51 / 0.5)
RTOL = 1e-9
#: The doStep runs this long after the event [s]: longer than the step before it (about 0.02 s), so
#: the step kept from before is not cut by the doStep's end.
AFTER = 0.03


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from orchestrate.compiler.cosim_wrap import wrap_cosim
    from orchestrate.compiler.fmu_writer import write_me_fmu
    from orchestrate.compiler.frontend import load_explicit_ode

    root = tmp_path_factory.mktemp("restart")
    lib = write_modelica_package(root, "Ev", {"Stiffen": MODEL})
    objects = root / ".objects"
    me3 = write_me_fmu(load_explicit_ode(lib, "Ev.Stiffen"), root / "Stiffen_ME3.fmu", object_cache=objects)
    return {v: wrap_cosim(me3, root / f"Stiffen_{v}.fmu", fmi_version=int(v[-1]), object_cache=objects)
            for v in ("CS3", "CS2")}


def _one_do_step(path: Path, unzip: Path, lam: float) -> tuple[float, dict[str, int]]:
    """``x`` after one doStep from 0 to ``T1 + AFTER`` (the event inside) and that doStep's logged counts."""
    messages: list[str] = []

    def log(*args):
        messages.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1]))
    fmu = open_fmu(path, unzip)
    fmi3 = fmu.md.fmiVersion.startswith("3")
    slave = instantiate_fmu(str(fmu.unzipdir), fmu.md, fmi_type="CoSimulation", debug_logging=True, logger=log)
    try:
        set_, get = (slave.setFloat64, slave.getFloat64) if fmi3 else (slave.setReal, slave.getReal)
        set_([fmu.vr["lam"]], [lam])
        if fmi3:
            slave.enterInitializationMode(tolerance=RTOL, startTime=0.0)
        else:
            slave.setupExperiment(tolerance=RTOL, startTime=0.0)
            slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, T1 + AFTER)
        x = get([fmu.vr["x"]])[0]
        slave.terminate()
    finally:
        slave.freeInstance()
    counts = [re.search(r": (\d+) steps, (\d+) rejected, (\d+) evaluations, (\d+) events", m) for m in messages
              if "doStep from" in m]
    assert len(counts) == 1 and counts[0], messages
    return x, dict(zip(("steps", "rejected", "evaluations", "events"), map(int, counts[0].groups())))


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
def test_the_restart_after_an_event_takes_the_new_time_scale(fmus, tmp_path, variant):
    rejected = {}
    for lam in (1e3, 1e6):
        x, counts = _one_do_step(fmus[variant], tmp_path / f"{lam:g}", lam)
        assert counts["events"] == 1
        # the closed form at T1 + AFTER (e^-30 and below: 0.25 to 2e-14), within 2 rtol of |x| (measured 1.1)
        assert x == pytest.approx(0.25 + 0.25 * math.exp(-lam * AFTER), rel=2 * RTOL)
        # the stiff phase: one step per h lam <= 3.3 (DP5's stability limit), not fewer
        assert counts["steps"] >= lam * AFTER / 3.3
        rejected[lam] = counts["rejected"]
    # HINIT's restart: 2 rejections at any lam, plus at most 2 elsewhere (measured 2 and 4); a kept step
    # costs log5(1e3) = 4.3 more at 1e6 than at 1e3 (measured 5 and 10)
    assert max(rejected.values()) <= 4, rejected
    assert rejected[1e6] - rejected[1e3] <= 2, rejected
