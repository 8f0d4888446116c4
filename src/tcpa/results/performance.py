"""What muscle designers compare (docs/model.md, "Load modes"): the work an isotonic test does
against its load and its specific work per kilogram of fiber, or an isometric test's passive and
blocked force; with a cooling step, how far the cycle closes."""

from __future__ import annotations


__all__ = ["performance"]


def performance(curve, mode: str, load: float, T_end: float, area: float, fiber_mass_kg: float) -> dict:
    """The test's figures from its curve (see curve.csv's columns). area: mm², the fiber's
    cross-section; fiber_mass_kg: kg, its mass. Values of a run that stopped early are those of
    its last heating increment (`reached_T_end` says which)."""
    loaded = curve[curve["step"] == 1]
    heat = curve[curve["step"] == 2]
    cool = curve[curve["step"] == 3]
    out: dict = {"mode": mode, "fiber_mass_mg": fiber_mass_kg * 1e6,
                 "reached_T_end": bool(len(heat)) and abs(float(heat["temperature"].iloc[-1]) - T_end) < 1e-9}
    if not len(loaded):
        return out
    L_loaded = float(loaded["length"].iloc[-1])
    if mode == "isotonic":
        out.update(load_N=load, length_loaded_mm=L_loaded)
        if len(heat):
            L_hot = float(heat["length"].iloc[-1])
            work = load * (L_loaded - L_hot)  # N·mm = mJ
            out.update(length_hot_mm=L_hot, work_mJ=work,
                       specific_work_J_per_kg=work * 1e-3 / fiber_mass_kg)
    else:
        passive = float(loaded["force"].iloc[-1])
        out.update(passive_force_N=passive, passive_stress_MPa=passive / area)
        if len(heat):
            k = int(heat["force"].to_numpy().argmax())
            peak = float(heat["force"].iloc[k])
            out.update(peak_force_N=peak, peak_stress_MPa=peak / area,
                       peak_temperature_C=float(heat["temperature"].iloc[k]),
                       peak_blocked_force_N=peak - passive,
                       force_at_T_end_N=float(heat["force"].iloc[-1]))
    if len(cool):
        end = cool.iloc[-1]
        out.update(cycle_closed_at_C=float(end["temperature"]),
                   cycle_length_change_mm=float(end["length"]) - L_loaded,
                   cycle_force_change_N=float(end["force"]) - float(loaded["force"].iloc[-1]))
    return out
