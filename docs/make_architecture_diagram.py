"""Draw docs/img/architecture.png, the package's floor plan, from the import rules that
tests/test_architecture.py enforces (its ALLOWED table), so the picture cannot drift from the rule.

    python docs/make_architecture_diagram.py
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: Where each part sits: (column, row), row 0 at the bottom; and what it holds, in a few words.
PLACE = {
    "errors": (0.0, 0, "InputError, CaseFailure"),
    "result": (1.4, 0, "CaseResult, Quantity"),
    "physics": (0.7, 1, "law (Warp), law_np, material,\nstability, tolerances, sizes"),
    "toolpath": (2.5, 1, "paths, G-code"),
    "config": (-1.6, 1.9, "schema, keys, loading"),
    "walls": (0.7, 2.8, "base, plane, cylinder, cone,\nbox, device (Warp)"),
    "engine": (2.5, 3.8, "model, state, contact,\nkernels_*, policy, solver"),
    "scenes": (-0.2, 3.8, "base (Scene, SceneSetup),\nbed, particles, slump, shear, print"),
    "validation": (-1.6, 4.8, "case, limits, sweep"),
    "run": (1.4, 4.8, "simulation, world, schedules,\nguard, writers, deferred"),
    "study": (0.0, 5.8, "runner, jobs, executors, dask,\noutput, convergence, bench"),
    "export": (1.6, 6.3, "VTK"),
    "draw": (2.7, 7.05, "pictures (matplotlib)"),
    "cli": (0.0, 7.5, "warpdfc run | validate | bench\n| export | draw"),
}
WARP = {"physics", "walls", "engine", "run", "study"}


def allowed() -> dict:
    spec = importlib.util.spec_from_file_location("test_architecture", ROOT / "tests" / "test_architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return {k: v for k, v in module.ALLOWED.items() if not k.startswith("__")}


def reduced(rules: dict) -> dict:
    """The arrows left after dropping each one implied by a path through others (the rule allows
    the shortcut too; the picture draws only the steps)."""
    def reaches(a, b, skip):
        seen, todo = set(), [a]
        while todo:
            n = todo.pop()
            for m in rules.get(n, ()):
                if (n, m) == skip or m in seen:
                    continue
                if m == b:
                    return True
                seen.add(m)
                todo.append(m)
        return False

    return {a: {b for b in bs if b in rules and not reaches(a, b, (a, b))} for a, bs in rules.items()}


def main() -> None:
    rules = allowed()
    arrows = reduced(rules)
    fig, ax = plt.subplots(figsize=(11, 9.5))
    w, h = 1.25, 0.55
    for name, (x, y, what) in PLACE.items():
        if name not in rules:
            continue
        color = "#dbe9f6" if name in WARP else "#f3f3f3"
        ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.04", fc=color, ec="#333"))
        ax.text(x, y + 0.1, name, ha="center", va="center", fontsize=11, weight="bold")
        ax.text(x, y - 0.12, what, ha="center", va="center", fontsize=7)
    for a, targets in arrows.items():
        for b in targets:
            if a not in PLACE or b not in PLACE:
                continue
            (xa, ya, _), (xb, yb, _) = PLACE[a], PLACE[b]
            ax.add_patch(FancyArrowPatch((xa, ya - h / 2), (xb, yb + h / 2), arrowstyle="-|>", mutation_scale=12,
                                         color="#555", lw=0.9, connectionstyle="arc3,rad=0.05"))
    ax.set_xlim(-2.6, 3.4)
    ax.set_ylim(-0.6, 8.1)
    ax.axis("off")
    ax.set_title("warpdfc: each part may import those its arrows reach (blue: may use Warp)\n"
                 "the rule is tests/test_architecture.py (ALLOWED); shortcuts the rule allows are not drawn",
                 fontsize=10)
    out = ROOT / "docs" / "img" / "architecture.png"
    fig.savefig(out, dpi=110, bbox_inches="tight")
    print(out)


if __name__ == "__main__":
    main()
