"""Result files: the stroke–temperature curve (CSV), the run summary (JSON), the stroke plot (PNG)
and the fields (XDMF + HDF5 time series for ParaView). Small files are written atomically
(temporary file + rename), so a reader never sees half a file."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["CurveRow", "CURVE_COLUMNS", "CONTACT_COLUMNS", "FIBER_COLUMNS", "write_atomic", "write_curve", "write_json", "plot_stroke",
           "FieldWriter", "coil_lengths", "write_figure"]

CURVE_COLUMNS = ["step", "temperature", "load", "length", "strain_loaded", "strain_initial",
                 "stroke_percent", "rotation_deg", "newton_iterations"]
FIBER_COLUMNS = ["twist_rate", "axial_strain", "torque"]  #: rad/mm, -, N·mm (kind = "fiber")
CONTACT_COLUMNS = ["contact_force", "contact_points", "min_gap"]  #: N, -, mm (contact enabled)


def write_atomic(path: Path, data: str | bytes) -> None:
    path = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclass(frozen=True)
class CurveRow:
    step: int
    temperature: float  #: °C
    load: float  #: N
    length: float  #: mm
    rotation_deg: float  #: reference point's rotation about z, degrees
    newton_iterations: int
    twist_rate: float = math.nan  #: rad/mm between the measuring sections (fiber)
    axial_strain: float = math.nan  #: between the measuring sections (fiber)
    torque: float = math.nan  #: N·mm, moment about z applied by the support at the reference point
    contact_force: float = math.nan  #: N, total contact force (Σ pressure × area)
    contact_points: float = math.nan  #: number of slave points in contact
    min_gap: float = math.nan  #: mm, smallest gap of any slave point (< 0: penetration)


def coil_lengths(rows: list[CurveRow], L0: float, L_loaded: float | None) -> list[dict]:
    """The curve's columns (DESIGN §5): strain relative to the loaded state (length L_loaded at the
    end of step 1; blank while it is unknown) and to the undeformed length L0; stroke =
    contraction relative to the loaded state, in percent."""
    out = []
    for r in rows:
        d = dict(step=r.step, temperature=r.temperature, load=r.load, length=r.length,
                 strain_loaded="", strain_initial=(r.length - L0) / L0, stroke_percent="",
                 rotation_deg=r.rotation_deg, newton_iterations=r.newton_iterations)
        if not math.isnan(r.twist_rate):
            d.update(twist_rate=r.twist_rate, axial_strain=r.axial_strain, torque=r.torque)
        if not math.isnan(r.contact_force):
            d.update(contact_force=r.contact_force, contact_points=int(r.contact_points),
                     min_gap="" if math.isnan(r.min_gap) else r.min_gap)
        if L_loaded is not None:
            s = (r.length - L_loaded) / L_loaded
            d["strain_loaded"], d["stroke_percent"] = s, -100.0 * s
        out.append(d)
    return out


def write_curve(path: Path, table: list[dict]) -> None:
    buf = io.StringIO()
    columns = CURVE_COLUMNS + (FIBER_COLUMNS if table and "twist_rate" in table[0] else []) \
        + (CONTACT_COLUMNS if table and "contact_force" in table[0] else [])
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for d in table:
        w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in d.items()})
    write_atomic(path, buf.getvalue())


def write_json(path: Path, obj: dict) -> None:
    write_atomic(path, json.dumps(obj, indent=2, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def plot_stroke(path: Path, table: list[dict], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    heat = [d for d in table if d["step"] == 2 and d["stroke_percent"] != ""]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.plot([d["temperature"] for d in heat], [d["stroke_percent"] for d in heat], "o-", ms=3)
    ax.set_xlabel("temperature (°C)")
    ax.set_ylabel("stroke (% contraction of the loaded length)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    write_figure(path, fig)


def write_figure(path: Path, fig) -> None:
    """Save a matplotlib figure as PNG, atomically, and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


# XDMF 'Mixed' topology codes (node orders as VTK's)
_XDMF_TYPE = {"tetra10": 0x26, "wedge15": 0x28, "wedge18": 0x29, "hexahedron20": 0x30,
              "hexahedron27": 0x32}


class FieldWriter:
    """XDMF 3 time series with its HDF5 heavy data, written increment by increment: the mesh once,
    then per increment the displacement (point data), the temperature and the cell data (annulus
    id, core flag, material axis a1). The .xdmf text is rewritten atomically after each increment,
    so it always describes complete data. ParaView opens it with its XDMF readers."""

    def __init__(self, path: Path, points: np.ndarray, cells: list[tuple[str, np.ndarray]],
                 cell_data: dict[str, list[np.ndarray]], keep: int = 0,
                 point_fields: tuple[str, ...] = ()):
        """keep > 0 reopens an existing series (a resumed run) and keeps its first `keep`
        increments, dropping any later ones."""
        import h5py

        self.path = Path(path)
        self.point_fields = point_fields  #: extra scalar point data given to add() every increment
        self.h5_path = self.path.with_suffix(".h5")
        self.n_points = len(points)
        self.n_cells = sum(len(c) for _, c in cells)
        topo = np.concatenate([np.hstack([np.full((len(c), 1), _XDMF_TYPE[k]), c]).ravel()
                               for k, c in cells])
        self.cell_data = {k: np.concatenate(v) for k, v in cell_data.items()}
        self.times: list[float] = []
        self.topology_size = len(topo)
        if keep and self.h5_path.exists():
            with h5py.File(self.h5_path, "a") as h5:
                for name in list(h5):
                    if name.startswith("step_") and int(name[5:]) >= keep:
                        del h5[name]
            self.times = [float(k + 1) for k in range(keep)]
            self.write()
            return
        with h5py.File(self.h5_path, "w") as h5:
            h5["mesh/points"] = points
            h5["mesh/topology"] = topo.astype(np.int64)
            for k, v in self.cell_data.items():
                h5[f"mesh/{k}"] = v

    def add(self, time: float, displacement: np.ndarray, temperature: float,
            point_data: dict[str, np.ndarray] | None = None) -> None:
        import h5py

        k = len(self.times)
        with h5py.File(self.h5_path, "a") as h5:
            h5[f"step_{k}/displacement"] = displacement
            h5[f"step_{k}/temperature"] = np.full(self.n_points, temperature)
            for name in self.point_fields:
                h5[f"step_{k}/{name}"] = (point_data or {})[name]
        self.times.append(time)
        self.write()

    def _item(self, name: str, shape: tuple, kind: str = "Float") -> str:
        dims = " ".join(str(s) for s in shape)
        prec = 8
        return (f'<DataItem Dimensions="{dims}" Format="HDF" NumberType="{kind}" Precision="{prec}">'
                f"{self.h5_path.name}:/{name}</DataItem>")

    def write(self) -> None:
        n, m = self.n_points, self.n_cells
        grids = []
        for k, t in enumerate(self.times):
            attrs = [f'<Attribute Name="displacement" AttributeType="Vector" Center="Node">'
                     f'{self._item(f"step_{k}/displacement", (n, 3))}</Attribute>',
                     f'<Attribute Name="temperature" AttributeType="Scalar" Center="Node">'
                     f'{self._item(f"step_{k}/temperature", (n,))}</Attribute>']
            attrs += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">'
                      f'{self._item(f"step_{k}/{name}", (n,))}</Attribute>' for name in self.point_fields]
            for name, v in self.cell_data.items():
                kind = "Int" if v.dtype.kind in "iu" else "Float"
                atype = "Vector" if v.ndim == 2 else "Scalar"
                attrs.append(f'<Attribute Name="{name}" AttributeType="{atype}" Center="Cell">'
                             f'{self._item(f"mesh/{name}", v.shape, kind)}</Attribute>')
            grids.append(
                f'<Grid Name="increment_{k}" GridType="Uniform"><Time Value="{t:.10g}"/>'
                f'<Geometry GeometryType="XYZ">{self._item("mesh/points", (n, 3))}</Geometry>'
                f'<Topology TopologyType="Mixed" NumberOfElements="{m}">'
                f'{self._item("mesh/topology", (self.topology_size,), "Int")}</Topology>'
                + "".join(attrs) + "</Grid>")
        text = ('<?xml version="1.0"?>\n<Xdmf Version="3.0"><Domain>'
                '<Grid Name="tcpa" GridType="Collection" CollectionType="Temporal">\n'
                + "\n".join(grids) + "\n</Grid></Domain></Xdmf>\n")
        write_atomic(self.path, text)
