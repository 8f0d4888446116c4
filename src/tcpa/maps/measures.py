"""One design's measures (docs/maps.md, "Measures"), computed where the design runs (a Dask
worker or here). Never raises for a design that fails: its result says so.

    stroke_percent      isotonic stroke at T_end (%, of the loaded length; per turn for the cell)
    stroke_percent_<T>C the same at a chosen temperature (interpolated along the heating curve)
    touch_temperature   °C, the first heating increment whose turns carry contact force (empty: they
                        never touch up to T_end, or contact is off)
    blocked_force       N, the design held at its loaded length and heated: the largest force
                        over the heating minus the passive force (the load)
    blocked_stress      MPa, blocked_force / the fiber's cross-section π r_f²
    work                mJ, load × (loaded length − hot length) (the cell: per turn)
    specific_work       J/kg, work per fiber mass (one turn's for the cell)
    stiffness           N/mm, passive axial stiffness at T0, unloaded: 1 / (f (K⁻¹)_ii) with i
                        the length's unknown (the cell: per turn, N per mm of pitch)
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["axial_stiffness", "evaluate_design", "isotonic_measures"]


def axial_stiffness(model, T: float, state=None, load: float = 0.0) -> float:
    """N/mm: the model's axial stiffness (SolidModel.axial_dof) at the uniform temperature T (°C)
    and an equilibrium state under the load (N): by default the unloaded reference state, the
    equilibrium at T0 only; at another temperature pass the converged state there (a Result's
    `state`)."""
    from scipy.sparse.linalg import spsolve

    i, f = model.axial_dof
    problem = model.problem(T, load)
    ev = problem.evaluate(model.initial_state() if state is None else state, True)
    K = problem.structure.matrix(ev.tangent).tocsc()
    e = np.zeros(K.shape[0])
    e[i] = 1.0
    return float(1.0 / (f * spsolve(K, e)[i]))


def isotonic_measures(result, temperatures=()) -> dict:
    """The measures of an isotonic run's Result (its curve and summary's performance)."""
    c = result.curve
    heat = c[c["step"] == 2]
    perf = result.summary.get("performance", {})
    out = {"stroke_percent": float(heat["stroke_percent"].iloc[-1]) if len(heat) else math.nan}
    for T in temperatures:
        T_h, s_h = heat["temperature"].to_numpy(), heat["stroke_percent"].to_numpy()
        order = np.argsort(T_h, kind="stable")
        out[f"stroke_percent_{T:g}C"] = float(np.interp(T, T_h[order], s_h[order])) if len(heat) else math.nan
    touch = heat[heat["contact_force"] > 0] if "contact_force" in heat else heat.iloc[:0]
    out["touch_temperature"] = float(touch["temperature"].iloc[0]) if len(touch) else math.nan
    out["work"] = float(perf.get("work_mJ", math.nan))
    out["specific_work"] = float(perf.get("specific_work_J_per_kg", math.nan))
    return out


def evaluate_design(doc: dict, measures: tuple[str, ...], temperatures: tuple[float, ...] = (),
                    threads: int = 0) -> dict:
    """Run one design's config document: isotonic, then (for the blocked force) isometric at its
    loaded length, and the passive stiffness; return {status: 'done' | 'failed', measures,
    wall_s, error?}."""
    from ..studies.execute import pin_threads

    pin_threads(threads)
    from ..config import config_from_dict
    from ..simulation import simulate
    from ..solve.stepping import StepFailure

    t0 = time.perf_counter()
    out: dict = {}
    try:
        cfg = config_from_dict(doc).replace(**{"output.xdmf": False, "output.plot": False,
                                               "output.render": False})
        res = simulate(cfg, keep_fields=False)
        out.update(isotonic_measures(res, temperatures))
        if "stiffness" in measures:
            out["stiffness"] = axial_stiffness(res.model, cfg.loading.T0)
        if "blocked_force" in measures or "blocked_stress" in measures:
            loaded = res.curve[res.curve["step"] == 1]
            L0 = res.model.length
            L = float(loaded["length"].iloc[-1]) if len(loaded) else L0
            held = cfg.replace(**{"loading.mode": "isometric", "loading.load": 0.0,
                                  "loading.prestrain": L / L0 - 1.0})
            iso = simulate(held, keep_fields=False)
            perf = iso.summary["performance"]
            out["blocked_force"] = float(perf["peak_blocked_force_N"])
            out["blocked_stress"] = out["blocked_force"] / res.model.cross_section
    except StepFailure as exc:
        return {"status": "failed", "measures": out, "wall_s": time.perf_counter() - t0,
                "error": f"did not converge: {exc}"}
    except Exception as exc:  # noqa: BLE001 - a design's failure is its row's, not the map's
        return {"status": "failed", "measures": out, "wall_s": time.perf_counter() - t0,
                "error": f"{type(exc).__name__}: {exc}"}
    return {"status": "done", "measures": {k: v for k, v in out.items()
                                           if k in measures or k.startswith("stroke_percent_")},
            "wall_s": time.perf_counter() - t0}
