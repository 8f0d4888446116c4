"""The default case (`tcpa run`, the paper's validation coil) measured: wall time, the time per
Newton iteration split into assembly / factorisation / solve, peak RSS, DOF, and the stroke.

    python bench/validation.py [CONFIG]
"""

from __future__ import annotations

import os
import sys
import tempfile

from tcpa.config import default_config, load_config
from tcpa.simulation import run


def main() -> None:
    cfg = load_config(sys.argv[1]) if len(sys.argv) > 1 else default_config()
    print(f"cores: {os.cpu_count()}")
    with tempfile.TemporaryDirectory() as d:
        res = run(cfg, d, progress=False)
    s = res.summary
    t, m = s["timings_s"], s["mesh"]
    it = max(t["newton_iterations"], 1)
    print(f"mesh: {m['nodes']} nodes, {m['elements']} elements {m['elements_by_type']}, {m['dof']} DOF, "
          f"{m['matrix_nnz']} nonzeros")
    print(f"wall {t['total']:.1f} s: meshing {t['meshing']:.2f}, setup {t['setup']:.2f}, "
          f"assembly {t['assembly']:.1f}, factorisation {t['factorization']:.1f}, "
          f"solves {t['linear_solve']:.1f} s")
    print(f"Newton iterations {t['newton_iterations']}, factorisations {t['factorizations']}, "
          f"increments {s['increments']}")
    print(f"per iteration: assembly {t['assembly'] / it:.3f} s, solve {t['linear_solve'] / it:.3f} s; "
          f"per factorisation {t['factorization'] / max(t['factorizations'], 1):.3f} s")
    print(f"peak RSS {s['peak_rss_mb']:.0f} MB")
    iters = res.curve["newton_iterations"].tolist()
    print(f"Newton iterations per increment: {iters}")
    print(f"stroke at {cfg.loading.T_end:g} °C: {s['final']['stroke_percent']:.4f} %, "
          f"peak {s['peak_stroke_percent']:.4f} %")


if __name__ == "__main__":
    main()
