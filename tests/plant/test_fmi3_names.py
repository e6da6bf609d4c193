"""FMI 3 aliases, arrays, String and Binary variables (issue 22) on hand-written C FMUs
(``tests/plant/fmus_c``: built at test time with gcc against fmpy's FMI headers, not by the
project's tool chain), each run open loop through the adapter and the master and compared with

- its analytic solution (in the C files' headers), and
- fmpy's ``simulate_fmu`` on the same FMU (CVode at rtol 1e-10), an independent importer: its
  column names (fmpy's default record: every output, aliases included; an array as one field,
  whose elements we name ``name[i,j]``, 1-based, row-major), its values, its reading of the
  start values and inputs under alias names and of arrays given as a whole.

Tolerances. The master integrates with its default solver, CVode, at rtol 1e-10 (given: these C
FMUs declare no default tolerance): on the linear models here (time constants >= 0.5 s) its global
error is below 1e-8, so the analytic answers are held to 1e-7 (absolute, signals of order 1-100:
1e-7 relative where larger); fmpy's CVode at rtol 1e-10 is within 1e-8 of the analytic answers
(measured), so the runs agree to the same 1e-7. Alias columns are the same value read through the same value reference: exactly equal.
"""

from __future__ import annotations

import zipfile

import fmpy
import numpy as np
import pytest

from c_fmus import c_fmus  # noqa: F401  (fixture)
from orchestrate.cli import main
from orchestrate.cosim.open_loop import simulate_fmu as _simulate_fmu
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.plant.inspect_fmu import inspect_fmu

FMI = pytest.mark.parametrize("v", ["", "3"], ids=["fmi2", "fmi3"])
TOL = 1e-7          # CVode at rtol 1e-10 on these linear models (module docstring)
REF_RTOL = 1e-10    # fmpy's CVode, and the project's


def simulate_fmu(path, **kw):
    """The project's simulate_fmu at the reference's tolerance (module docstring)."""
    kw.setdefault("relative_tolerance", REF_RTOL)
    return _simulate_fmu(path, **kw)


def _fmpy(fmu, **kw):
    return fmpy.simulate_fmu(str(fmu), output_interval=0.01, relative_tolerance=REF_RTOL, **kw)


def _without_events(ref):
    """fmpy's record on our grid (it has no event rows here: these models have no events)."""
    assert np.all(np.diff(ref["time"]) > 0)
    return ref


# -- aliases -----------------------------------------------------------------------------------------

def _inertia(t, J=1.0, d=0.5, tau=1.0, phi0=0.0):
    """Analytic phi, w, L of alias_inertia.c from rest."""
    w = tau / d * (1 - np.exp(-d * t / J))
    return phi0 + tau / d * (t - J / d * (1 - np.exp(-d * t / J))), w, J * w


#: Alias names per FMI version: FMI 3 <Alias> elements; FMI 2 variables sharing a value reference.
ALIASES = {"3": {"phi": ["J1.phi", "clutch1.flange_a.phi"], "w": ["J1.w"]}, "": {"phi": ["J1.phi"], "w": []}}


@FMI
def test_aliases_are_read_and_written_under_every_name(c_fmus, v):
    """Input column, start values and record under alias names: the input under 'J1.flange_a.tau',
    the inertia under 'J1.J', phi's start under an alias; every alias column equals its variable's."""
    fmu = c_fmus["alias_inertia" + v]
    phi_alias = ALIASES[v]["phi"][-1]
    sv = {"J1.J": 2.0, phi_alias: 0.5}
    res = simulate_fmu(fmu, input={"J1.flange_a.tau": ([0, 4], [1.0, 1.0])}, start_values=sv, output_interval=0.01)
    ref = _without_events(_fmpy(fmu, start_values=sv, input=np.array(
        [(0, 1.0), (4, 1.0)], dtype=[("time", float), ("J1.flange_a.tau", float)])))
    # the record's columns: fmpy's default ones (aliases of outputs included), then the one input
    assert list(res.names) == list(ref.dtype.names) + ["tau"]
    phi, w, L = _inertia(res.time, J=2.0, phi0=0.5)
    for name, exact in (("phi", phi), ("w", w), ("L", L)):
        assert np.max(np.abs(res[name] - exact)) < TOL * max(1.0, np.max(np.abs(exact))), name
        assert np.max(np.abs(res[name] - ref[name])) < TOL * max(1.0, np.max(np.abs(exact))), name
        for alias in ALIASES[v].get(name, []):
            assert np.array_equal(res[alias], res[name]), alias
    assert np.all(res["tau"] == 1.0)


def test_an_alias_with_its_own_display_unit_carries_the_value_in_the_variable_unit(c_fmus):
    """'J1.phi' displays in deg, but FMI exchanges values in the variable's unit (rad), as fmpy does:
    the alias column is phi in rad; inspect lists the alias with its variable and its display unit."""
    res = simulate_fmu(c_fmus["alias_inertia3"], input={"tau": ([0, 4], [1.0, 1.0])}, output_interval=0.01)
    assert np.array_equal(res["J1.phi"], res["phi"]) and res["phi"][-1] == pytest.approx(_inertia(4.0)[0], abs=TOL)
    rows = {v.name: v for v in inspect_fmu(c_fmus["alias_inertia3"]).variables}
    assert (rows["J1.phi"].alias_of, rows["J1.phi"].display_unit, rows["J1.phi"].unit) == ("phi", "deg", "rad")
    assert rows["phi"].alias_of is None and rows["J1.J"].alias_of == "J" and rows["J1.flange_a.tau"].causality == "input"


def test_an_alias_of_a_state_is_read_from_the_state_vector_and_an_alias_parameter_read_back(c_fmus):
    plant = open_plant(c_fmus["alias_inertia3"], _generic(["J1.flange_a.tau"], ["clutch1.flange_a.phi", "J1.w"]))
    assert plant._out_state_idx.tolist() == [0, 1]          # phi, w: the state vector, no FMU call
    plant.initialize({"J1.J": 3.0, "J1.phi": 0.25})
    assert plant.get_values(["J", "J1.J", "phi"]).tolist() == [3.0, 3.0, 0.25]
    assert plant.start_value("J1.J") == 1.0                  # the declared start, under the alias
    plant.release()


def _generic(inputs, outputs):
    from orchestrate.plant.interface import PlantInterface, RoleMap

    return PlantInterface("generic", tuple(RoleMap(n, n) for n in inputs), tuple(RoleMap(n, n) for n in outputs))


@FMI
def test_two_names_of_one_variable_given_different_values_are_refused(c_fmus, v, tmp_path, capsys):
    fmu = c_fmus["alias_inertia" + v]
    rc = main(["simulate", str(fmu), "--out", str(tmp_path), "--no-plots", "--start-values", "J", "2", "J1.J", "3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "'J' and 'J1.J' name one variable ('J')" in err[0], err
    # the same value under both names is fine
    assert main(["simulate", str(fmu), "--out", str(tmp_path), "--no-plots", "--start-values", "J", "2", "J1.J", "2"]) == 0
    capsys.readouterr()
    (tmp_path / "in.csv").write_text("time,tau,J1.flange_a.tau\n0,1,1\n4,1,1\n")
    rc = main(["simulate", str(fmu), "--out", str(tmp_path), "--no-plots", "--input-file", str(tmp_path / "in.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "input columns 'tau' and 'J1.flange_a.tau' both drive 'tau'" in err[0], err


def _patched(src, dst, old: str, new: str):
    """A copy of ``src`` with ``old`` replaced by ``new`` in modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode())
            zout.writestr(info, data)
    return dst


def test_a_real_duplicate_value_reference_is_still_refused(c_fmus, tmp_path):
    """Two declared variables (neither an <Alias>) on value reference 0: refused in one line."""
    fmu = _patched(c_fmus["alias_inertia3"], tmp_path / "Dup.fmu", '<Float64 name="d" valueReference="6"',
                   '<Float64 name="ghost" valueReference="0" causality="local"/>\n    <Float64 name="d" valueReference="6"')
    with pytest.raises(PlantError, match="variables 'phi' and 'ghost' share value reference 0 \\(FMI 3 needs unique ones\\)"):
        simulate_fmu(fmu)


# -- arrays ------------------------------------------------------------------------------------------

U0, K0, X0 = np.array([1.0, 2.0, 4.0]), np.array([1.0, 2.0]), np.array([1.0, -1.0])


def _array_gain(t, u=U0, k=K0, x0=X0):
    """Analytic x[i](t), Y[i,j](t) of array_gain.c for a constant u."""
    s = u.sum()
    x = s / k + (x0 - s / k) * np.exp(-np.outer(t, k))        # (len(t), n)
    return x, x[:, :, None] * u[None, None, :]                  # Y[t, i, j] = x[i] u[j]


Y_NAMES = ["Y[1,1]", "Y[1,2]", "Y[1,3]", "Y[2,1]", "Y[2,2]", "Y[2,3]"]


def test_array_outputs_are_columns_per_element_row_major_as_fmpy_reads_them(c_fmus):
    fmu = c_fmus["array_gain3"]
    res = simulate_fmu(fmu, output_interval=0.01)
    assert list(res.names) == ["time", "x[1]", "x[2]", *Y_NAMES, "total", "u[1]", "u[2]", "u[3]"]
    ref = _without_events(_fmpy(fmu))
    assert ref.dtype.names == ("time", "x", "Y", "total") and ref["Y"].shape[1:] == (2, 3)
    x, Y = _array_gain(res.time)
    for i in range(2):
        assert np.max(np.abs(res[f"x[{i + 1}]"] - x[:, i])) < TOL * 10
        assert np.max(np.abs(res[f"x[{i + 1}]"] - ref["x"][:, i])) < TOL * 10
        for j in range(3):
            name = f"Y[{i + 1},{j + 1}]"
            assert np.max(np.abs(res[name] - Y[:, i, j])) < TOL * 50, name
            assert np.max(np.abs(res[name] - ref["Y"][:, i, j])) < TOL * 50, name
    assert np.max(np.abs(res["total"] - ref["total"])) < TOL * 100
    assert [res[f"u[{j}]"][0] for j in (1, 2, 3)] == U0.tolist()   # the array input at its start values


@pytest.mark.parametrize("form", ["elements", "fmpy"])
def test_array_inputs_from_element_columns_or_fmpys_whole_array_column(c_fmus, form):
    """u[2] steps from 2 to 5 at t = 1.5 s (on the grid); the same table as element columns
    'u[1]'..'u[3]' or as fmpy's one column 'u' with the elements separated by spaces; against the
    analytic answer (the sum s of u goes from 7 to 10 with k = (1, 3), a start value given for the
    array as a whole) and against fmpy's Input on a (3,) field."""
    fmu = c_fmus["array_gain3"]
    t = [0.0, 1.5, 1.5, 3.0]
    rows = [(1.0, 2.0, 4.0), (1.0, 2.0, 4.0), (1.0, 5.0, 4.0), (1.0, 5.0, 4.0)]
    table = ({f"u[{j + 1}]": (t, [r[j] for r in rows]) for j in range(3)} if form == "elements"
             else {"u": (t, [" ".join(map(str, r)) for r in rows])})
    res = simulate_fmu(fmu, input=table, start_values={"k": "1 3"}, output_interval=0.01)
    k = np.array([1.0, 3.0])
    before = res.time <= 1.5
    x_a, _ = _array_gain(res.time[before], u=np.array(rows[0]), k=k)
    x_b, Y_b = _array_gain(res.time[~before] - 1.5, u=np.array(rows[2]), k=k, x0=x_a[-1])
    x = np.r_[x_a, x_b]
    assert np.max(np.abs(np.c_[res["x[1]"], res["x[2]"]] - x)) < TOL * 10
    assert np.max(np.abs(res["Y[1,2]"][~before] - Y_b[:, 0, 1])) < TOL * 50
    step = res.time >= 1.5 - 1e-9                    # the row at the step holds the value after it
    assert set(res["u[2]"][~step]) == {2.0} and set(res["u[2]"][step]) == {5.0}
    sig = np.array(list(zip(t, rows)), dtype=[("time", float), ("u", float, (3,))])
    ref = _fmpy(fmu, input=sig, start_values={"k": "1 3"})
    keep = np.r_[ref["time"][1:] != ref["time"][:-1], True]          # fmpy's row after the input event
    assert np.allclose(ref["time"][keep], res.time)
    assert np.max(np.abs(res["x[2]"] - ref["x"][keep][:, 1])) < TOL * 10
    assert np.max(np.abs(res["Y[2,3]"] - ref["Y"][keep][:, 1, 2])) < TOL * 50


def test_array_state_start_values_as_a_whole_and_the_analytic_answer(c_fmus):
    fmu = c_fmus["array_gain3"]
    sv = {"x": [2.0, 0.0], "k": "1 3"}
    res = simulate_fmu(fmu, start_values=sv, output_interval=0.01)
    x, Y = _array_gain(res.time, k=np.array([1.0, 3.0]), x0=np.array([2.0, 0.0]))
    assert np.max(np.abs(np.c_[res["x[1]"], res["x[2]"]] - x)) < 1e-6
    assert np.max(np.abs(res["Y[2,3]"] - Y[:, 1, 2])) < 4e-6 and np.max(np.abs(res["Y[1,2]"] - Y[:, 0, 1])) < 2e-6
    ref = _fmpy(fmu, start_values={"x": "2 0", "k": "1 3"})
    assert np.max(np.abs(res["Y[2,3]"] - ref["Y"][:, 1, 2])) < 4e-6


@pytest.mark.parametrize("args, message", [
    (["--start-values", "k[1]", "3"], "'k[1]' is an element of the array 'k': give the whole array (2 values"),
    (["--start-values", "k", "1 2 3"], "'k' is an array of 2 elements (shape 2): give 2 values in row-major order, got 3"),
    (["--start-values", "n", "3"], "'n' is a structural parameter that sizes 'x', 'der(x)', 'k', 'Y'; it stays at its start value 2"),
    (["--output-variables", "Y[3,1]"], "'Y[3,1]': no such element of 'Y', an array of shape 2x3 (indices start at 1)"),
    (["--output-variables", "total[1]"], "'total[1]': 'total' is not an array"),
])
def test_what_arrays_do_not_support_is_refused_in_one_line(c_fmus, tmp_path, capsys, args, message):
    rc = main(["simulate", str(c_fmus["array_gain3"]), "--out", str(tmp_path), "--no-plots", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0], err


def test_a_structural_parameter_at_its_start_value_is_accepted(c_fmus):
    res = simulate_fmu(c_fmus["array_gain3"], start_values={"n": 2}, stop_time=0.1, output_interval=0.01)
    assert res.status == "completed" and len(res) == 11


def test_an_interface_file_maps_roles_to_array_elements_and_alias_names(c_fmus, built_fmus, tmp_path):
    """array_robot.c: pose and commands are arrays with aliases; under the Dixon regulator it must
    follow the project's own Kinematic ME3 plant (RK4 at the same step on the same unicycle, the
    same C double arithmetic): 1e-12."""
    from orchestrate.controllers.dixon.gains import DixonGains
    from orchestrate.controllers.dixon.regulator import DixonRegulator
    from orchestrate.cosim.master import simulate

    iface = tmp_path / "robot.toml"
    iface.write_text('plant = "kinematic"\n[inputs]\nv = "drive.cmd[1]"\nomega = "cmd[2]"\n'
                     '[outputs]\nx = "chassis.pose[1]"\ny = "q[2]"\ntheta = "q[3]"\n')
    robot = open_plant(c_fmus["array_robot3"], iface)
    own = open_plant(built_fmus["Kinematic"]["ME3"])
    law = dict(gains=DixonGains(k=1.0, alpha0=3.0, alpha1=0.4), goal=(0.5, -0.3, 0.2))
    start = (-1.0, 0.7, 2.5)
    # solver="rk4" on both: the premise is the same arithmetic. Under the default CVode each would
    # run at its FMU's own DefaultExperiment tolerance (the project's 1e-9, none in the C FMU: 1e-5)
    res = simulate(robot, DixonRegulator(law["gains"], law["goal"]), stop_time=5.0, step=0.01,
                   start_values={"chassis.pose": list(start)}, solver="rk4")
    ref = simulate(own, DixonRegulator(law["gains"], law["goal"]), stop_time=5.0, step=0.01, initial_pose=start,
                   solver="rk4")
    for c in ("x", "y", "theta", "v", "omega"):
        assert np.max(np.abs(res[c] - ref[c])) < 1e-12, c
    assert res.errors()["position_err"][-1] < 0.5 * res.errors()["position_err"][0]     # it is regulating


def test_an_interface_role_on_a_whole_array_is_refused_in_one_line(c_fmus, tmp_path):
    iface = tmp_path / "robot.toml"
    iface.write_text('plant = "kinematic"\n[inputs]\nv = "cmd"\nomega = "cmd[2]"\n'
                     '[outputs]\nx = "q[1]"\ny = "q[2]"\ntheta = "q[3]"\n')
    with pytest.raises(PlantError, match="variable 'cmd' for input role 'v' is an array of 2 elements \\(shape 2\\): "
                                         "map the role to one element, e.g. 'cmd\\[1\\]'"):
        open_plant(c_fmus["array_robot3"], iface)


def test_inspect_offers_array_elements_as_candidates(c_fmus):
    report = inspect_fmu(c_fmus["array_robot3"])
    rows = {v.name: v for v in report.variables}
    assert rows["q"].dimensions == (3,) and rows["chassis.pose"].alias_of == "q"
    assert "q[1]" not in rows                   # the table lists the array once ...
    # ... its elements are what a role maps to: q[1], q[2], q[3] through the synonyms of x, y, theta
    assert 'x = "q[1]"' in report.toml and 'theta = "q[3]"' in report.toml


# -- String and Binary ----------------------------------------------------------------------------------

@FMI
def test_string_and_binary_variables_nothing_drives_keep_their_start_values(c_fmus, v):
    """label 'wheel' (a String input), prefix 'robot' (a String parameter), key 0a0b0c (a Binary
    parameter, FMI 3): label_len = prefix_len = 5, key_sum = 33, y = 5 u, s = 5 u t; the String output
    'tag' is left out of the record as fmpy's Recorder leaves it out."""
    fmu = c_fmus["string_io" + v]
    res = simulate_fmu(fmu, output_interval=0.01)
    ref = _without_events(_fmpy(fmu))
    assert list(res.names) == list(ref.dtype.names) + ["u"] and res.meta["left_out"] == ["tag"]
    assert set(res["label_len"]) == set(res["prefix_len"]) == {5.0}
    assert np.all(res["y"] == 5.0) and np.max(np.abs(res["s"] - 5.0 * res.time)) < 1e-12
    if v:
        assert set(res["key_sum"]) == {33.0}
    for name in ref.dtype.names[1:]:
        assert np.max(np.abs(res[name] - ref[name])) < 1e-9, name


@FMI
def test_string_and_binary_start_values_are_set_before_the_run(c_fmus, v):
    fmu = c_fmus["string_io" + v]
    sv = {"label": "hi", "prefix": "abc"} | ({"key": "ff01"} if v else {})
    res = simulate_fmu(fmu, start_values=sv, output_interval=0.01)
    ref = _fmpy(fmu, start_values=sv)
    assert (res["label_len"][-1], res["prefix_len"][-1], res["y"][-1]) == (2, 3, 2.0)
    if v:
        assert res["key_sum"][-1] == 0xff + 0x01
    for name in ref.dtype.names[1:]:
        assert np.max(np.abs(res[name] - ref[name])) < 1e-9, name


@pytest.mark.parametrize("args, message", [
    (["--output-variables", "tag"], "variable 'tag' for output role 'tag' is of type String: the record holds numbers"),
    (["--start-values", "key", "xyz"], "value of Binary 'key': 'xyz' is not hex digits"),
    (["--start-values", "label", "a" * 80], "setting String 'label' failed"),
    (["--input-file", "IN"], "input column 'label': String inputs cannot be driven from a table (it keeps its start "
                             "value 'wheel'"),
])
def test_string_and_binary_misuse_is_refused_in_one_line(c_fmus, tmp_path, capsys, args, message):
    (tmp_path / "in.csv").write_text("time,u,label\n0,1,hello\n1,2,world\n")
    args = [str(tmp_path / "in.csv") if a == "IN" else a for a in args]
    rc = main(["simulate", str(c_fmus["string_io3"]), "--out", str(tmp_path), "--no-plots", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0], err


def test_the_cli_notes_the_string_outputs_it_leaves_out(c_fmus, tmp_path, capsys):
    assert main(["simulate", str(c_fmus["string_io3"]), "--out", str(tmp_path), "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "note: String/Binary outputs not recorded (the record holds numbers): tag" in err
    with open(tmp_path / "result.csv") as f:
        assert f.readline().strip() == "time,s,y,label_len,prefix_len,key_sum,u"


def test_plain_and_aliased_float64_fmus_keep_the_adapter_fast_path(c_fmus, built_fmus):
    """Names and arrays must not cost the common case: a plain Float64 FMU (the project's Kinematic
    plant) and one whose Float64 variables have aliases keep the raw ctypes calls of the adapter
    (no TypedValues, the class's own set_inputs/outputs); an array FMU takes the typed path."""
    from orchestrate.cosim.open_loop import generic_plant
    from orchestrate.plant.adapter import Plant

    for plant in (open_plant(built_fmus["Kinematic"]["ME3"]), generic_plant(c_fmus["alias_inertia3"])):
        assert plant._out_io is None and not plant._in_typed, plant.path.name
        assert plant.set_inputs.__func__ is Plant.set_inputs and plant.outputs.__func__ is Plant.outputs
        plant.release()
    plant = generic_plant(c_fmus["array_gain3"])
    assert plant._out_io is not None and plant._in_typed and plant.nx == 2
    plant.release()


# -- the checking functions on data that must fail --------------------------------------------------------

def test_element_names_resolve_and_bad_ones_fail(c_fmus):
    from orchestrate.plant.variables import VariableNameError, VariableNames, element_names

    md = fmpy.read_model_description(str(c_fmus["array_gain3"]))
    names = VariableNames(md)
    assert element_names(names.get("Y")) == Y_NAMES
    assert names.find("Y[2,3]")[1] == 5 and names.find("Y[ 1 , 2 ]")[1] == 1 and names.find("x")[1] is None
    assert names.canonical("Y[ 2,1]") == "Y[2,1]"
    for bad in ("Y[0,1]", "Y[1]", "Y[1,2,3]", "Y[3,1]", "Y[1,4]", "total[1]"):
        with pytest.raises(VariableNameError):
            names.find(bad)
    for absent in ("nope", "nope[1]", "Y[]", "Y[a]", "Y[-1,1]", ""):
        assert names.find(absent) is None, absent
    aliases = VariableNames(fmpy.read_model_description(str(c_fmus["array_robot3"])))
    assert aliases.canonical("chassis.pose[3]") == "q[3]" and aliases.find("drive.cmd[2]")[1] == 1


def test_values_of_the_wrong_form_fail_in_one_line(c_fmus):
    from orchestrate.plant.typed_io import ValueFormError, start_numbers, value_numbers
    from orchestrate.plant.variables import VariableNames

    names = VariableNames(fmpy.read_model_description(str(c_fmus["array_gain3"])))
    k, total = names.get("k"), names.get("total")
    assert value_numbers(k, "1 3") == value_numbers(k, [1, 3]) == value_numbers(k, np.array([1.0, 3.0])) == [1.0, 3.0]
    assert value_numbers(total, "true") == [1.0] and value_numbers(total, " 2.5 ") == [2.5]
    for bad in ("", "1", "1 2 3", "1 x", [1], [[1, 2], [3]], None):
        with pytest.raises(ValueFormError):
            value_numbers(k, bad)
    for bad in ("abc", None, "1 2", [1, 2]):
        with pytest.raises(ValueFormError):
            value_numbers(total, bad)
    assert start_numbers(k) == [1.0, 2.0] and start_numbers(names.get("Y")) is None
    from attrs import evolve

    with pytest.raises(PlantError, match="variable 'k': start value 'k' is an array of 2 elements"):
        start_numbers(evolve(k, start="1 2 3"))
    assert start_numbers(evolve(k, start="7")) == [7.0, 7.0]           # one start for every element


@pytest.mark.parametrize("table, message", [
    ({"u[1]": ([0, 1], [1.0])}, "times must be non-decreasing and as many as values"),
    ({"u[1]": ([], [])}, "times must be non-decreasing and as many as values"),
    ({"u": ([0, 1], ["1 2 4", "1 2"])}, "input column 'u': 'u' is an array of 3 elements (shape 3): give 3 values"),
    ({"u[2]": ([0, 1], [1.0, "x"])}, "input column 'u[2]': 'x' is not a number"),
    ({"u[4]": ([0], [1.0])}, "'u[4]': no such element of 'u'"),
    ({"k": ([0], ["1 2"])}, "'k' is not an input of the FMU"),
    ({"u": ([0, 1], ["1 2 4", "1 2 4"]), "u[3]": ([0, 1], [1.0, 1.0])}, "input columns 'u' and 'u[3]' both drive 'u[3]'"),
])
def test_input_tables_that_must_fail(c_fmus, table, message):
    from orchestrate.cosim.master import SimulationConfigError

    with pytest.raises((SimulationConfigError, PlantError)) as err:
        simulate_fmu(c_fmus["array_gain3"], input=table, stop_time=0.1)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_array_elements_no_role_writes_keep_their_values(c_fmus):
    """Only u[2] is an input role: the array is written whole at every step, so u[1] and u[3] must keep
    the values the start values gave them (1 -> 3, 4 -> 6), not fall to 0 or back to the declared start."""
    from orchestrate.cosim.master import simulate
    from orchestrate.cosim.open_loop import InputTable

    plant = open_plant(c_fmus["array_gain3"], _generic(["u[2]"], ["x[1]", "x[2]"]))
    block = InputTable(("u[2]",), {"u[2]": ([0, 3], [5.0, 5.0])}, {"u[2]": False}, {})
    res = simulate(plant, block, stop_time=3.0, step=0.01, start_values={"u": "3 2 6", "x": [1.0, -1.0]},
                   relative_tolerance=REF_RTOL)
    x, _ = _array_gain(res.time, u=np.array([3.0, 5.0, 6.0]))
    assert np.max(np.abs(np.c_[res["x[1]"], res["x[2]"]] - x)) < TOL * 10
    plant.initialize({"u": "3 2 6"})
    plant.set_inputs(np.array([5.0]))
    assert plant.get_values(["u[1]", "u[2]", "u[3]"]).tolist() == [3.0, 5.0, 6.0]
    plant.release()
