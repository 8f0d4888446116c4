"""Driving the muscle electrically (docs/drive.md; `tcpa.drive` is this module's `drive`): a lumped heat balance in time, driven by a
current, a voltage or a power, and the mechanical response from the model's stroke–temperature
(or, isometric, force–temperature) curve, computed once.

The mechanics are quasi-static (elastic waves take microseconds, heating seconds), so at every
instant the stroke is the model's at the fiber's temperature, on its heating branch while the
temperature rises and its cooling branch while it falls (`loading.cycle` is set for the run).
The fiber is one lumped temperature T (°C), its heat balance

    (m c + m_h c_h) dT/dt = P_el(T, t) − h A (T − T∞) − ε σ A (T_K⁴ − T∞,K⁴)

with m = ρ V the fiber's mass (V its volume: the cross-section times its length along the
centreline; the cell's is one turn's), A = π d L its lateral surface, m_h c_h the heater's, and
P_el = I² R(T), V²/R(T) or P for a current, voltage or power source, R(T) = R0 (1 + β (T − T0)).
h is given, or from Churchill and Chu's correlations for natural convection in still air
(S. W. Churchill, H. H. S. Chu, Int. J. Heat Mass Transfer 18 (1975) 1049–1053 and 1323–1329):
a horizontal cylinder of the coil's outer diameter D + d (valid for Ra_D ≤ 1e12), or a vertical
surface of the coil's length (all Ra_L), with air's properties at the film temperature
(Incropera et al., Fundamentals of Heat and Mass Transfer, Table A.4, 250–500 K, interpolated).
The Biot number h (d/4) / k says whether lumping holds (Bi < 0.1). The balance is integrated with
SciPy's solve_ivp piece by piece between the waveform's edges (each a discontinuity), with the
electrical energy in and the heat lost integrated alongside, so that the energy balance closes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import Config, ConfigError

__all__ = ["DriveResult", "HeatBalance", "MechanicalResponse", "air_properties", "drive",
           "natural_convection", "run_drive", "sweep"]

SIGMA = 5.670374419e-8  #: W/(m² K⁴), Stefan–Boltzmann
G = 9.80665  #: m/s²
_K = 273.15
# dry air at 1 atm (Incropera et al., Table A.4): T (K), ν (m²/s), k (W/m K), α (m²/s), Pr
_AIR = np.array([
    [250.0, 11.44e-6, 22.3e-3, 15.9e-6, 0.720],
    [300.0, 15.89e-6, 26.3e-3, 22.5e-6, 0.707],
    [350.0, 20.92e-6, 30.0e-3, 29.9e-6, 0.700],
    [400.0, 26.41e-6, 33.8e-3, 38.3e-6, 0.690],
    [450.0, 32.39e-6, 37.3e-3, 47.2e-6, 0.686],
    [500.0, 38.79e-6, 40.7e-3, 56.7e-6, 0.684]])


def air_properties(T_K: float) -> tuple[float, float, float, float]:
    """(ν m²/s, k W/m K, α m²/s, Pr) of air at T_K (K), interpolated in Table A.4 (held at its
    ends outside 250–500 K)."""
    return tuple(float(np.interp(T_K, _AIR[:, 0], _AIR[:, j])) for j in range(1, 5))


def natural_convection(T_s: float, T_inf: float, D: float, L: float, orientation: str) -> float:
    """W/(m² K): Churchill–Chu natural convection from a surface at T_s (°C) to still air at
    T_inf (°C): a horizontal cylinder of diameter D (m), or a vertical surface of height L (m)."""
    Tf = 0.5 * (T_s + T_inf) + _K
    nu, k, alpha, Pr = air_properties(Tf)
    dT = abs(T_s - T_inf)
    length = D if orientation == "horizontal" else L
    Ra = G * (1.0 / Tf) * dT * length ** 3 / (nu * alpha)
    if orientation == "horizontal":
        Nu = (0.60 + 0.387 * Ra ** (1 / 6) / (1 + (0.559 / Pr) ** (9 / 16)) ** (8 / 27)) ** 2
    else:
        Nu = (0.825 + 0.387 * Ra ** (1 / 6) / (1 + (0.492 / Pr) ** (9 / 16)) ** (8 / 27)) ** 2
    return Nu * k / length


@dataclass(frozen=True)
class HeatBalance:
    """The lumped fiber's heat balance (SI units; temperatures °C)."""

    capacity: float  #: J/K, m c + m_h c_h
    area: float  #: m², the fiber's lateral surface
    D_outer: float  #: m, the coil's outer diameter
    length: float  #: m, the coil's length (one turn's pitch for the cell)
    h: float | None  #: W/m²K, given (None: natural convection)
    orientation: str
    emissivity: float
    T_inf: float  #: °C
    source: str
    R0: float  #: Ω at T_R
    beta: float  #: 1/K
    T_R: float  #: °C, where R = R0
    waveform: str
    amplitude: float
    frequency: float
    duty: float
    t_off: float
    table: tuple = ()

    @classmethod
    def from_config(cls, cfg: Config) -> "HeatBalance":
        """From cfg's [drive], its geometry and density: the muscle of geometry.turns turns (the
        periodic cell's too: its response is per turn, its heat balance the whole muscle's), its
        fiber geometry.turns × √((π D)² + p²) long, the coil geometry.turns × p."""
        from .config import resolve

        cfg = resolve(cfg)
        d, g = cfg.drive, cfg.geometry
        fiber_length_mm = g.turns * math.hypot(math.pi * g.coil_diameter, g.pitch)
        coil_length_mm = g.turns * g.pitch
        r = 0.5 * g.fiber_diameter * 1e-3
        volume = math.pi * r * r * fiber_length_mm * 1e-3
        mass = cfg.material.density * volume
        capacity = mass * d.heat_capacity + d.heater_mass * 1e-6 * d.heater_heat_capacity
        area = 2.0 * math.pi * r * fiber_length_mm * 1e-3
        T_inf = d.T_ambient if d.T_ambient is not None else cfg.loading.T0
        h = None if d.convection == "natural" else float(d.convection)
        return cls(capacity, area, (g.coil_diameter + g.fiber_diameter) * 1e-3, coil_length_mm * 1e-3, h,
                   d.orientation, d.emissivity, T_inf, d.source, d.R0, d.beta, cfg.loading.T0, d.waveform,
                   d.amplitude, d.frequency, d.duty, d.t_off if d.t_off is not None else 0.5 * d.duration,
                   tuple(map(tuple, d.table or ())))

    # the drive's value and edges
    def value(self, t: float) -> float:
        """The source's value (A, V or W) at time t (s)."""
        w = self.waveform
        if w == "constant":
            return self.amplitude
        if w == "step":
            return self.amplitude if t < self.t_off else 0.0
        if w == "square":
            phase = (t * self.frequency) % 1.0
            return self.amplitude if phase < self.duty else 0.0
        times = [row[0] for row in self.table]
        k = int(np.searchsorted(times, t, side="right")) - 1
        return float(self.table[k][1]) if k >= 0 else 0.0

    def edges(self, duration: float) -> list[float]:
        """Times (s) in (0, duration) where the drive jumps."""
        if self.waveform == "step":
            e = [self.t_off]
        elif self.waveform == "square":
            n = int(math.ceil(duration * self.frequency)) + 1
            e = [k / self.frequency + off for k in range(n) for off in (0.0, self.duty / self.frequency)]
        elif self.waveform == "table":
            e = [row[0] for row in self.table]
        else:
            e = []
        return sorted(x for x in set(e) if 0.0 < x < duration)

    def resistance(self, T: float) -> float:
        return self.R0 * (1.0 + self.beta * (T - self.T_R))

    def power_in(self, T: float, t: float) -> float:
        """W, the electrical power at temperature T (°C) and time t (s)."""
        return self.power(T, self.value(t))

    def power(self, T: float, v: float) -> float:
        """W, the electrical power of the source's value v (A, V or W) at temperature T (°C)."""
        if self.source == "power":
            return v
        R = self.resistance(T)
        if R <= 0.0:
            raise ConfigError("drive.beta", self.beta, f"makes R(T) = {R:.3g} Ω at T = {T:.4g} °C: it must stay > 0")
        return v * v * R if self.source == "current" else v * v / R

    def h_at(self, T: float) -> float:
        if self.h is not None:
            return self.h
        if T == self.T_inf:
            T = self.T_inf + 1e-3  # the correlation's limit at ΔT → 0
        return natural_convection(T, self.T_inf, self.D_outer, self.length, self.orientation)

    def losses(self, T: float) -> tuple[float, float]:
        """W: (convection, radiation) at T (°C)."""
        conv = self.h_at(T) * self.area * (T - self.T_inf)
        rad = self.emissivity * SIGMA * self.area * ((T + _K) ** 4 - (self.T_inf + _K) ** 4)
        return conv, rad

    def integrate(self, duration: float, T_start: float | None = None, dt_out: float | None = None,
                  rtol: float = 1e-10, atol: float = 1e-12):
        """(t (s), T (°C), E_in (J), Q_conv (J), Q_rad (J)) on an output grid, integrated piecewise
        between the waveform's edges (their times are in the grid)."""
        from scipy.integrate import solve_ivp

        T0 = self.T_inf if T_start is None else T_start
        edges = [0.0] + self.edges(duration) + [duration]
        dt = dt_out or duration / 2000.0
        y = np.array([T0, 0.0, 0.0, 0.0])
        out_t, out_y = [0.0], [y.copy()]
        for a, b in zip(edges[:-1], edges[1:]):
            n = max(2, int(math.ceil((b - a) / dt)) + 1)
            grid = np.linspace(a, b, n)
            mid = 0.5 * (a + b)
            value = self.value(mid)  # the drive on this piece (constant between edges)
            piece = _Piece(self, value)
            sol = solve_ivp(piece.rhs, (a, b), y, method="LSODA", t_eval=grid, rtol=rtol, atol=atol)
            if not sol.success:
                raise RuntimeError(f"drive: the heat balance failed between {a:g} and {b:g} s: {sol.message}")
            out_t.extend(sol.t[1:])
            out_y.extend(sol.y.T[1:])
            y = sol.y[:, -1].copy()
        Y = np.array(out_y)
        return np.array(out_t), Y[:, 0], Y[:, 1], Y[:, 2], Y[:, 3]

    def steady(self) -> float:
        """°C: the steady temperature of the drive's on value (the root of the power balance)."""
        from scipy.optimize import brentq

        piece = _Piece(self, self.amplitude)
        f = lambda T: piece.rhs(0.0, np.array([T, 0, 0, 0]))[0]  # noqa: E731
        lo, hi = self.T_inf, self.T_inf + 10.0
        while f(hi) > 0.0:
            hi = self.T_inf + 2.0 * (hi - self.T_inf)
            if hi > 5000.0:
                raise RuntimeError("drive: no steady temperature below 5000 °C")
        return float(brentq(f, lo, hi, xtol=1e-12, rtol=1e-14))

    def time_constant(self, T: float | None = None) -> float:
        """s: τ = C / (dQ_loss/dT) at T (default: the ambient), the linearised balance's."""
        T = self.T_inf + 1.0 if T is None else T
        dT = 1e-3
        q = lambda x: sum(self.losses(x))  # noqa: E731
        return self.capacity / ((q(T + dT) - q(T - dT)) / (2 * dT))


class _Piece:
    """The balance between two edges, the drive held at one value (no jump inside)."""

    def __init__(self, hb: HeatBalance, value: float):
        self.hb, self.v = hb, value

    def rhs(self, t, y):
        hb, T = self.hb, y[0]
        P = hb.power(T, self.v)
        conv, rad = hb.losses(T)
        return [(P - conv - rad) / hb.capacity, P, conv, rad]


@dataclass(frozen=True)
class MechanicalResponse:
    """The model's quasi-static response against temperature: the heating and cooling branches
    of stroke_percent (isotonic) or force (isometric), interpolated."""

    column: str  #: 'stroke_percent' or 'force'
    heat_T: np.ndarray
    heat_y: np.ndarray
    cool_T: np.ndarray
    cool_y: np.ndarray
    T_lo: float
    T_hi: float
    L_loaded: float  #: mm
    load: float  #: N

    @classmethod
    def from_result(cls, result) -> "MechanicalResponse":
        c = result.curve
        iso = result.config.loading.mode == "isometric"
        col = "force" if iso else "stroke_percent"
        loaded = c[c["step"] == 1]
        heat = c[c["step"] == 2]
        cool = c[c["step"] == 3]
        start = loaded.iloc[-1:] if len(loaded) else c.iloc[:1]
        hT = np.concatenate([start["temperature"], heat["temperature"]])
        hy = np.concatenate([start[col], heat[col]])
        if len(cool):
            cT = np.concatenate([heat["temperature"].iloc[-1:], cool["temperature"]])
            cy = np.concatenate([heat[col].iloc[-1:], cool[col]])
        else:
            cT, cy = hT, hy
        o, p = np.argsort(hT, kind="stable"), np.argsort(cT, kind="stable")
        L = float(start["length"].iloc[-1])
        return cls(col, hT[o], hy[o], cT[p], cy[p], float(min(hT.min(), cT.min())),
                   float(max(hT.max(), cT.max())), L, float(result.config.loading.load))

    def at(self, T: np.ndarray) -> np.ndarray:
        """The response along a temperature history: the heating branch where T rises (or
        holds), the cooling branch where it falls; held at the ends outside the model's range."""
        T = np.asarray(T, dtype=float)
        rising = np.r_[True, np.diff(T) >= 0.0]
        up = np.interp(T, self.heat_T, self.heat_y)
        down = np.interp(T, self.cool_T, self.cool_y)
        return np.where(rising, up, down)


@dataclass(frozen=True)
class DriveResult:
    """What `tcpa.drive` returns: drive.csv's table and the summary (docs/drive.md)."""

    table: "object"  #: pandas DataFrame: time, temperature, power, resistance, stroke or force, work_rate
    summary: dict
    response: MechanicalResponse
    balance: HeatBalance


def _run_model(cfg: Config, progress: bool = False):
    """The model's Result with its heating and cooling branches (loading.cycle), no files."""
    from .simulation import simulate

    mech = cfg.replace(**{"loading.cycle": True, "output.xdmf": False, "output.plot": False,
                          "output.render": False})
    return simulate(mech, keep_fields=False, progress=progress)


def drive(cfg: Config, *, result=None, duration: float | None = None, progress: bool = False,
          warn=None) -> DriveResult:
    """Drive cfg's muscle as its [drive] section says: the model's curve (heating and cooling,
    computed here unless result is given), the heat balance in time, the stroke (or force) it
    gives. warn: called with a one-line warning (a temperature beyond the model's range).

    Example:
        >>> cfg = tcpa.Config.default().replace(**{"model.kind": "periodic"})  # doctest: +SKIP
        >>> res = tcpa.drive(cfg)  # doctest: +SKIP
        >>> res.summary["stroke_amplitude_percent"]  # doctest: +SKIP
    """
    import pandas as pd

    t0 = time.perf_counter()
    if result is None:
        result = _run_model(cfg, progress)
    resp = MechanicalResponse.from_result(result)
    hb = HeatBalance.from_config(cfg)
    dur = duration if duration is not None else cfg.drive.duration
    dt_out = min(dur / 2000.0, 1.0 / (50.0 * cfg.drive.frequency)) if cfg.drive.waveform == "square" else dur / 2000.0
    t, T, E, Qc, Qr = hb.integrate(dur, dt_out=dt_out)
    y = resp.at(T)
    if T.max() > resp.T_hi + 1e-9 and warn is not None:
        warn(f"drive: the fiber reaches {T.max():.4g} °C, beyond the model's loading.T_end = {resp.T_hi:g} °C: "
             "the response is held at its T_end value there; raise loading.T_end")
    if T.min() < resp.T_lo - 1e-9 and warn is not None:
        warn(f"drive: the fiber cools to {T.min():.4g} °C, below the model's range from {resp.T_lo:g} °C: "
             "the response is held at its T0 value there")
    P = np.array([hb.power_in(Ti, ti) for Ti, ti in zip(T, t)])
    R = np.array([hb.resistance(Ti) for Ti in T])
    table = {"time": t, "temperature": T, "power": P, "resistance": R, resp.column: y}
    summary: dict = {"source": hb.source, "waveform": hb.waveform, "amplitude": hb.amplitude,
                     "T_ambient_C": hb.T_inf, "heat_capacity_J_per_K": hb.capacity, "area_m2": hb.area,
                     "response": resp.column}
    if resp.column == "stroke_percent":
        dstroke = np.gradient(y, t) if len(t) > 2 else np.zeros_like(t)
        work_rate = resp.load * resp.L_loaded / 100.0 * dstroke * 1e-3  # W: N·mm/s = mW
        table["work_rate"] = work_rate
        lifting = np.clip(work_rate, 0.0, None)
        W_out = float(np.sum(0.5 * (lifting[1:] + lifting[:-1]) * np.diff(t)))
    else:
        table["work_rate"] = np.zeros_like(t)
        W_out = 0.0
    h_mean = hb.h_at(float(np.mean(T))) if hb.h is None else hb.h
    d = cfg.geometry.fiber_diameter * 1e-3
    summary.update({
        "time_constant_s": hb.time_constant(), "h_W_per_m2K": h_mean,
        "biot": h_mean * (d / 4.0) / cfg.drive.conductivity,
        "T_max_C": float(T.max()), "T_min_C": float(T.min()),
        "energy_in_J": float(E[-1]), "heat_convected_J": float(Qc[-1]), "heat_radiated_J": float(Qr[-1]),
        "heat_stored_J": float(hb.capacity * (T[-1] - T[0])),
        "energy_balance_error_J": float(E[-1] - Qc[-1] - Qr[-1] - hb.capacity * (T[-1] - T[0])),
        "work_out_mJ": W_out * 1e3, "efficiency": W_out / float(E[-1]) if E[-1] > 0 else math.nan,
    })
    summary.update(_timing(t, y, hb, dur, resp.column))
    summary["wall_s"] = time.perf_counter() - t0
    return DriveResult(pd.DataFrame(table), summary, resp, hb)


def _timing(t, y, hb: HeatBalance, duration: float, column: str) -> dict:
    """The times to 90 % of the response's change on heating (from the drive's first switch-on)
    and cooling (from its first switch-off), and the amplitude over the last full period of a
    square wave (the peak-to-peak of the response: stroke_amplitude_percent, or
    force_amplitude_N when held)."""
    out: dict = {}
    off = hb.t_off if hb.waveform == "step" else (hb.duty / hb.frequency if hb.waveform == "square" else None)
    on_end = off if off is not None and off < duration else duration
    sel = t <= on_end + 1e-12
    y0, y1 = y[0], y[sel][-1]
    if y1 != y0:
        k = np.flatnonzero(np.abs(y[sel] - y0) >= 0.9 * abs(y1 - y0))
        out["t90_heating_s"] = float(t[sel][k[0]]) if len(k) else math.nan
    if off is not None and off < duration:
        nxt = 1.0 / hb.frequency if hb.waveform == "square" else duration
        sc = (t >= off - 1e-12) & (t <= nxt + 1e-12)
        ya, yb = y[sc][0], y[sc][-1]
        if ya != yb:
            k = np.flatnonzero(np.abs(y[sc] - ya) >= 0.9 * abs(yb - ya))
            out["t90_cooling_s"] = float(t[sc][k[0]] - off) if len(k) else math.nan
    if hb.waveform == "square":
        period = 1.0 / hb.frequency
        last = t >= duration - period - 1e-12
        if duration >= 2 * period:
            key = "stroke_amplitude_percent" if column == "stroke_percent" else "force_amplitude_N"
            out[key] = float(y[last].max() - y[last].min())
    return out


def sweep(cfg: Config, result=None, frequencies=None, cycles: int = 4) -> "object":
    """The square wave's response amplitude against frequency (pandas DataFrame: frequency Hz,
    amplitude, temperature amplitude K, ratio to the lowest frequency's, gain dB) and the −3 dB
    frequency (Hz, NaN if the amplitude never falls by 3 dB): each frequency run from ambient
    until it settles (≥ 8 time constants and `cycles` periods) and measured over its last
    period."""
    import pandas as pd

    if result is None:
        result = _run_model(cfg)
    d = cfg.drive
    fs = np.geomspace(d.sweep_range[0], d.sweep_range[1], d.sweep_points) if frequencies is None else np.asarray(frequencies)
    rows = []
    tau = None
    for f in fs:
        c = cfg.replace(**{"drive.waveform": "square", "drive.frequency": float(f)})
        if tau is None:
            tau = HeatBalance.from_config(c).time_constant()
        dur = max(8.0 * tau, cycles / f)
        dur = math.ceil(dur * f) / f  # whole periods
        r = drive(c, result=result, duration=dur)
        period = 1.0 / f
        t, T, y = r.table["time"].to_numpy(), r.table["temperature"].to_numpy(), r.table[r.response.column].to_numpy()
        last = t >= dur - period - 1e-12
        rows.append({"frequency": float(f), "amplitude": float(y[last].max() - y[last].min()),
                     "temperature_amplitude": float(T[last].max() - T[last].min())})
    tab = pd.DataFrame(rows)
    tab["ratio"] = tab["amplitude"] / tab["amplitude"].iloc[0]
    tab["gain_db"] = 20.0 * np.log10(tab["ratio"])
    f3 = math.nan
    below = np.flatnonzero(tab["ratio"].to_numpy() < 1.0 / math.sqrt(2.0))
    if len(below) and below[0] > 0:
        i = below[0]
        r0, r1 = tab["ratio"].iloc[i - 1], tab["ratio"].iloc[i]
        l0, l1 = math.log(tab["frequency"].iloc[i - 1]), math.log(tab["frequency"].iloc[i])
        x = (1.0 / math.sqrt(2.0) - r0) / (r1 - r0)
        f3 = math.exp(l0 + x * (l1 - l0))
    return tab, f3


def run_drive(cfg: Config, out_dir: str | Path, with_sweep: bool = False, progress: bool = False,
              warn=None) -> DriveResult:
    """`tcpa drive`: drive.csv, drive.png, drive.json (the summary) and the resolved config in
    out_dir; with_sweep adds sweep.csv and the −3 dB frequency."""
    import json

    from .config import resolve, to_toml
    from .results import write_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = _run_model(cfg, progress)
    res = drive(cfg, result=result, warn=warn)
    write_atomic(out / "drive.csv", res.table.to_csv(index=False, float_format="%.10g"))
    summary = dict(res.summary)
    if with_sweep:
        tab, f3 = sweep(cfg, result)
        write_atomic(out / "sweep.csv", tab.to_csv(index=False, float_format="%.10g"))
        summary["minus_3dB_frequency_Hz"] = f3
    write_atomic(out / "drive.json", json.dumps(summary, indent=2, allow_nan=True))
    write_atomic(out / "config.resolved.toml", to_toml(resolve(cfg)))
    _plot(res, out / "drive.png")
    return res


def _plot(res: DriveResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = res.table
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.plot(t["time"], t["temperature"], c="C3", label="temperature")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("temperature (°C)", color="C3")
    ax2 = ax.twinx()
    col = res.response.column
    ax2.plot(t["time"], t[col], c="C0", label=col)
    ax2.set_ylabel("stroke (%)" if col == "stroke_percent" else "force (N)", color="C0")
    s = res.summary
    ax.set_title(f"{s['source']} drive, {s['waveform']}, amplitude {s['amplitude']:g}; "
                 f"τ = {s['time_constant_s']:.3g} s, efficiency {s['efficiency']:.3g}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
