"""The validation coil (full 5-turn model, 0.1 N) driven by a current in still air: its time
constant, the steady current for 10 % stroke, the stroke amplitude of square waves of that
current at 0.05, 0.2 and 1 Hz, and the efficiency.

    python bench/drive.py [--periodic]

Inputs (printed): a silver-plated heater of R0 = 10 Ω at 23 °C with β = 0.0038 1/K (silver's
temperature coefficient), natural convection of a vertical coil in air at 23 °C (Churchill–Chu),
emissivity 0.9, nylon 6,6's 1700 J/kg K and 1140 kg/m³, no heater mass.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from scipy.optimize import brentq

import tcpa
from tcpa.heating import HeatBalance, drive


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periodic", action="store_true", help="the periodic cell instead of the 5-turn coil")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    inputs = {"drive.source": "current", "drive.R0": 10.0, "drive.beta": 0.0038, "drive.convection": "natural",
              "drive.orientation": "vertical", "drive.emissivity": 0.9, "drive.waveform": "square",
              "drive.duty": 0.5}
    cfg = tcpa.Config.default().replace(**inputs, **{"output.xdmf": False, "loading.cycle": True,
                                                     "model.kind": "periodic" if args.periodic else "coil"})
    print("inputs:", {k.split(".")[1]: v for k, v in inputs.items()}, "load 0.1 N,", cfg.model.kind)
    t0 = time.perf_counter()
    result = tcpa.simulate(cfg, keep_fields=False)
    print(f"model curve (heating and cooling): {time.perf_counter() - t0:.1f} s")
    c = result.curve
    heat = c[c["step"] == 2]
    T_h, s_h = heat["temperature"].to_numpy(), heat["stroke_percent"].to_numpy()
    k = int(np.flatnonzero(s_h >= 10.0)[0])
    T10 = float(np.interp(10.0, s_h[k - 1: k + 1], T_h[k - 1: k + 1]))
    hb = HeatBalance.from_config(cfg)
    tau = hb.time_constant()
    print(f"heat capacity {hb.capacity:.4g} J/K, area {hb.area * 1e6:.4g} mm², time constant at ambient "
          f"{tau:.4g} s, at {T10:.4g} °C {hb.time_constant(T10):.4g} s")

    def steady(current: float) -> float:
        return HeatBalance.from_config(cfg.replace(**{"drive.amplitude": current})).steady()

    I10 = brentq(lambda i: steady(i) - T10, 1e-4, 2.0, xtol=1e-10)
    print(f"10 % stroke at {T10:.4g} °C: steady current {I10 * 1e3:.4g} mA "
          f"({I10 ** 2 * hb.resistance(T10) * 1e3:.4g} mW)")
    for f in (0.05, 0.2, 1.0):
        dur = math.ceil(max(8.0 * tau, 4.0 / f) * f) / f
        r = drive(cfg.replace(**{"drive.amplitude": I10, "drive.frequency": f}), result=result, duration=dur)
        s = r.summary
        last = r.table[r.table["time"] >= dur - 1.0 / f - 1e-9]
        print(f"square wave {f:g} Hz of {I10 * 1e3:.4g} mA: stroke amplitude {s['stroke_amplitude_percent']:.4g} % "
              f"(the last period: {last['temperature'].min():.4g} to {last['temperature'].max():.4g} °C, stroke "
              f"{last['stroke_percent'].min():.4g} to {last['stroke_percent'].max():.4g} %), efficiency {s['efficiency']:.3g} ({s['work_out_mJ']:.4g} mJ out of {s['energy_in_J']:.4g} J "
              f"in {dur:g} s)")


if __name__ == "__main__":
    main()
