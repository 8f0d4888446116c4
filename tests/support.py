"""Helpers shared by the tests."""

from __future__ import annotations

import numpy as np

from tcpa.fem.assembly import quadrature_block


def assemble_global(block, u, C, Eth, n_nodes, want_tangent=False, gradient_split=False):
    """Plain global assembly of one block (test oracle, no constraints)."""
    from tcpa.fem.kernel import element_forces

    ne, nen = block.conn.shape
    fe = np.empty((ne, 3 * nen))
    Ke = np.empty((ne, 3 * nen, 3 * nen)) if want_tangent else np.empty((1, 1, 1))
    element_forces(u, block.conn, block.dN, block.wdet, C, Eth, want_tangent, fe, Ke, gradient_split)
    f = np.zeros(3 * n_nodes)
    dofs = (3 * block.conn[:, :, None] + np.arange(3)).reshape(ne, -1)
    np.add.at(f, dofs, fe)
    return f, fe, Ke


def blocks_of(mesh, integration="full"):
    return [quadrature_block(b.kind, b.connectivity, mesh.nodes, mesh.node_param, integration)
            for b in mesh.blocks]


#: Newton converged far below the defaults (rtol 1e-6, utol 1e-5 mm), for the tests that follow
#: it to more digits than those promise: as Solver fields, and as dotted Config keys.
TIGHT_NEWTON = {"rtol": 1e-8, "utol": 1e-7}
TIGHT_NEWTON_KEYS = {f"solver.{k}": v for k, v in TIGHT_NEWTON.items()}

#: The coarse coil the system tests run: half a turn of the validation coil, 8 layers per turn
#: (640 elements, 2 s a run); each test adds its loading (and anything else) on top.
COARSE_COIL = {"geometry": {"turns": 0.5},
               "mesh": {"around": 8, "per_turn": 8, "integration": "reduced"}}


def coarse_toml(extra: str = "", **loading) -> str:
    """The coarse coil as a TOML document, with the given [loading] keys and extra TOML text
    (more tables) after it."""
    import tomli_w

    doc = {**COARSE_COIL, "loading": loading}
    return tomli_w.dumps(doc) + ("\n" + extra if extra else "")


def directional_differences(problem, structure, state, v, h: float):
    """Central differences along the reduced direction v (step h) of a problem's residual and
    energy at state: (d residual, d energy), to compare with the tangent and the residual."""
    plus = problem.evaluate(structure.update(state, v, h), False)
    minus = problem.evaluate(structure.update(state, v, -h), False)
    return (plus.residual - minus.residual) / (2 * h), (plus.energy - minus.energy) / (2 * h)


def assert_map_equals_local(map_file, folder, local_dir) -> None:
    """Run the map file locally (one worker) into local_dir and assert that folder's map.csv (a
    map run elsewhere) has the same rows in every column before the wall time."""
    import subprocess
    import sys
    from pathlib import Path

    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "map", str(map_file), "-o", str(local_dir),
                        "--workers", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    a = (Path(folder) / "map.csv").read_text().splitlines()
    b = (Path(local_dir) / Path(folder).name / "map.csv").read_text().splitlines()
    k = a[0].split(",").index("wall_s")
    assert [x.split(",")[:k] for x in a] == [x.split(",")[:k] for x in b]
