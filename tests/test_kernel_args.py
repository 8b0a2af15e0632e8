"""The engine's kernel arguments, read from their source (ast) and from the launches of a few
steps: every argument sits under a group comment (``# Model:``, ``# In:``, ``# State in:``,
``# State out:``, ``# Scratch:``), state and scratch arrays say by their suffix whether the
kernel reads (``_in``) or writes (``_out``) them, an ``_in`` array is never written, and every
launch passes the written arrays, and only those, under ``outputs=``."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

ENGINE = Path(__file__).resolve().parents[1] / "warpdfc" / "engine"
GROUP = re.compile(r"^\s*#\s*(Model|In|State in|State out|Scratch):")
#: The suffix each group asks of its arguments' names (None: neither ``_in`` nor ``_out``).
SUFFIXES = {"Model": None, "In": None, "State in": ("_in",), "State out": ("_out",), "Scratch": ("_in", "_out")}
ATOMICS = {"atomic_add", "atomic_sub", "atomic_max", "atomic_min", "atomic_cas", "atomic_exch"}


def _is_kernel(node: ast.FunctionDef) -> bool:
    for d in node.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        if isinstance(target, ast.Attribute) and target.attr == "kernel":
            return True
    return False


def engine_kernels() -> list[tuple[str, ast.FunctionDef, list[str]]]:
    """(file, kernel definition, the file's lines) of every kernel of the engine."""
    out = []
    for path in sorted(ENGINE.glob("*.py")):
        source = path.read_text()
        lines = source.splitlines()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef) and _is_kernel(node):
                out.append((path.name, node, lines))
    return out


def _base_name(node) -> str | None:
    """The name an indexed expression starts from: ``a_in`` for ``a_in[i]`` or ``a_in.field[s, i]``."""
    while isinstance(node, (ast.Subscript, ast.Attribute)):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


def argument_problems(name: str, node: ast.FunctionDef, lines: list[str]) -> list[str]:
    where = f"{name}:{node.lineno} {node.name}"
    first_body_line = node.body[0].lineno
    groups = [(k + 1, m.group(1)) for k in range(node.lineno, first_body_line)
              if (m := GROUP.match(lines[k]))]
    bad = []
    seen_out = None
    for arg in node.args.args:
        above = [g for line, g in groups if line < arg.lineno]
        if not above:
            bad.append(f"{where}: argument {arg.arg} is under no group comment")
            continue
        group = above[-1]
        wanted = SUFFIXES[group]
        suffixed = arg.arg.endswith(("_in", "_out"))
        if wanted is None and suffixed:
            bad.append(f"{where}: {arg.arg} is in '# {group}:', which takes no _in/_out suffix")
        if wanted is not None and not arg.arg.endswith(wanted):
            bad.append(f"{where}: {arg.arg} is in '# {group}:' but does not end in {' or '.join(wanted)}")
        if arg.arg.endswith("_out"):
            seen_out = seen_out or arg.arg
        elif seen_out:  # launches pass inputs first, then outputs: the written arrays come last
            bad.append(f"{where}: {arg.arg} comes after the written argument {seen_out}")
    reads_only = {a.arg for a in node.args.args if a.arg.endswith("_in")}
    for sub in ast.walk(node):
        targets = []
        if isinstance(sub, ast.Assign):
            targets = sub.targets
        elif isinstance(sub, ast.AugAssign):
            targets = [sub.target]
        elif isinstance(sub, ast.Call) and isinstance(sub.func, ast.Attribute) and sub.func.attr in ATOMICS:
            targets = sub.args[:1]
        for t in targets:
            if isinstance(t, (ast.Subscript, ast.Name)) and _base_name(t) in reads_only:
                bad.append(f"{where}:{sub.lineno}: writes {_base_name(t)}, which its name says is only read")
    return bad


def test_engine_kernels_have_grouped_and_suffixed_arguments():
    kernels = engine_kernels()
    assert len(kernels) >= 12  # neighbours, shift, cull, pair, wall, structure mean, integrate, kick, reduce...
    bad = [p for name, node, lines in kernels for p in argument_problems(name, node, lines)]
    assert not bad, "\n".join(bad)


def test_the_argument_check_fails_where_it_should():
    source = '''
@wp.kernel
def bad(
    # Model:
    mass_in: wp.array(dtype=float),
    # State out:
    force_out: wp.array(dtype=float),
    # State in:
    x_in: wp.array(dtype=float),
    v: wp.array(dtype=float),
):
    x_in[0] = 1.0
    wp.atomic_add(x_in, 0, 1.0)
'''
    lines = source.splitlines()
    node = next(n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.FunctionDef))
    problems = argument_problems("probe.py", node, lines)
    assert any("mass_in" in p and "no _in/_out suffix" in p for p in problems)
    assert any("x_in comes after the written argument force_out" in p for p in problems)
    assert any("v is in '# State in:'" in p for p in problems)
    assert sum("writes x_in" in p for p in problems) == 2


def launch_problems(launches) -> list[str]:
    """For each recorded ``(kernel, inputs, outputs)``: inputs bind to arguments that are not
    written (no ``_out``), outputs to written ones (``_out``)."""
    bad = []
    for kernel, inputs, outputs in launches:
        names = [a.label for a in kernel.adj.args]
        for k, name in enumerate(names[:len(inputs)]):
            if name.endswith("_out"):
                bad.append(f"{kernel.key}: written argument {name} passed under inputs= (position {k})")
        for name in names[len(inputs):len(inputs) + len(outputs)]:
            if not name.endswith("_out"):
                bad.append(f"{kernel.key}: argument {name}, not written, passed under outputs=")
    return bad


def _record(monkeypatch, run, *args, **kwargs):
    """``(run(*args, **kwargs), launches)``: the result and the ``(kernel, inputs, outputs)`` it
    launched."""
    import warp as wp

    launches = []
    real = wp.launch

    def recording(kernel, dim=None, inputs=(), outputs=(), *rest, **options):
        launches.append((kernel, list(inputs), list(outputs)))
        return real(kernel, dim, inputs, outputs, *rest, **options)

    monkeypatch.setattr(wp, "launch", recording)
    try:
        result = run(*args, **kwargs)
    finally:
        monkeypatch.setattr(wp, "launch", real)
    return result, launches


def _steps(solver):
    solver.advance(3)
    solver.compute_forces()


#: A material with every contact extension, so that every quantity of the history is in use.
ALL = {"E_Nm": 5e4, "E_Na": 1e8, "alpha_a": 0.25, "beta": 0.5, "kappa0": 100, "sigma_t": 800.0, "tau0": 100.0,
       "eta_inf": 20.0, "n": 1.0, "A_thix": 3.0, "rest_strain": 2e-6, "static_friction": {"mu": 0.3, "k_t": 5e5},
       "rolling": {"k": 1e-4, "damping_ratio": 0.5, "mu": 0.1},
       "thixotropy": {"T": 5.0, "m": 0.0, "beta_f": 2.0, "lambda0": 0.0}}


@pytest.mark.parametrize("options", [{}, {"walls_in_pair": False, "series_log": False}])
def test_solver_launches_put_written_arrays_under_outputs(monkeypatch, options):
    """Every launch of a step and of a list build (pair, walls, structure mean, integration,
    velocity Verlet, shifted grid of two worlds), with the CPU's kernels and with CUDA's."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.validation.sweep import validate_config

    launches = []
    for solver_keys in ({"integrator": "velocity_verlet"}, {"viscous": "implicit"}):
        cfg = validate_config({"name": "args", "scene": {"kind": "bed", "particles": 60}, "material": ALL,
                               "solver": {"duration": 1e-4, **solver_keys},
                               "output": {"interval": 1e-4, "fields": []}})
        sim, made = _record(monkeypatch, Simulation, [cfg, cfg], device="cpu",
                            solver_options={**options, "use_graph": False})
        _, stepped = _record(monkeypatch, _steps, sim.solver)
        launches += made + stepped
    keys = {k.func.__name__ for k, _, _ in launches}
    assert {"build_neighbours", "shift_positions_kernel", "cull_walls", "pair_forces", "structure_mean_kernel",
            "integrate", "verlet_kick"} <= keys
    assert ("wall_forces" in keys) == (options.get("walls_in_pair") is False)
    bad = launch_problems(launches)
    assert not bad, "\n".join(bad)


def test_the_launch_check_fails_where_it_should():
    import warp as wp

    @wp.kernel
    def probe(a_in: wp.array(dtype=float), b_out: wp.array(dtype=float)):
        i = wp.tid()
        b_out[i] = a_in[i]

    arrays = [np.zeros(1), np.zeros(1)]
    written_in = f"{probe.key}: written argument b_out passed under inputs= (position 1)"
    read_out = f"{probe.key}: argument a_in, not written, passed under outputs="
    assert launch_problems([(probe, arrays, [])]) == [written_in]
    assert launch_problems([(probe, [], arrays)]) == [read_out]
    assert launch_problems([(probe, arrays[:1], arrays[1:])]) == []
