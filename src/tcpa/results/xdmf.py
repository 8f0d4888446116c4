"""Field files: an XDMF 3 time series with its HDF5 heavy data, for ParaView, and its reading
back as meshio meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import write_atomic

__all__ = ["FieldWriter", "mesh_cells", "meshio_module", "read_fields"]


def mesh_cells(model) -> tuple[list[tuple[str, np.ndarray]], dict[str, list[np.ndarray]]]:
    """A model's cell blocks (meshio type, connectivity) and the cell data the field files
    carry per block: annulus id, core flag and the element's material axis a1."""
    blocks = model.mesh.blocks
    return ([(eb.kind, eb.connectivity) for eb in blocks],
            {"annulus": [eb.annulus.astype(np.int64) for eb in blocks],
             "core": [eb.core.astype(np.int64) for eb in blocks], "a1": model.element_axis()})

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
                present = 0  # the steps there, from step_0 without a gap
                while f"step_{present}" in h5:
                    present += 1
                keep = min(keep, present)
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


_MESHIO_TYPE = {v: k for k, v in _XDMF_TYPE.items()}
_NODES = {"tetra10": 10, "wedge15": 15, "wedge18": 18, "hexahedron20": 20, "hexahedron27": 27}


def _decode_topology(topo: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """The XDMF 'Mixed' topology array back into meshio cell blocks (consecutive cells of one
    type form one block, as the writer lays them out)."""
    kinds, conns, k = [], [], 0
    while k < len(topo):
        kind = _MESHIO_TYPE[int(topo[k])]
        n = _NODES[kind]
        kinds.append(kind)
        conns.append(topo[k + 1: k + 1 + n])
        k += 1 + n
    blocks: list[tuple[str, list]] = []
    for kind, c in zip(kinds, conns):
        if not blocks or blocks[-1][0] != kind:
            blocks.append((kind, []))
        blocks[-1][1].append(c)
    return [(kind, np.array(c, dtype=np.int64)) for kind, c in blocks]


def meshio_module():
    """meshio, with the topological dimension of the 15-node wedge registered: meshio 5.3.5
    lists 'wedge15' among its cell types but not in `topological_dimension`, so a Mesh with
    wedge15 cells (the swept mesh's centre) cannot be built without it."""
    import meshio
    from meshio import _mesh

    _mesh.topological_dimension.setdefault("wedge15", 3)
    return meshio


def read_fields(path: Path) -> list:
    """The fields of a result folder's fields.h5 (next to fields.xdmf) as one meshio.Mesh per
    increment, in the reference configuration, with point data 'displacement' (mm),
    'temperature' (°C) and any contact fields, and the cell data of the file (annulus, core,
    a1)."""
    import h5py

    meshio = meshio_module()
    path = Path(path)
    h5_path = path.with_suffix(".h5") if path.suffix != ".h5" else path
    out = []
    with h5py.File(h5_path, "r") as h5:
        points = h5["mesh/points"][()]
        cells = _decode_topology(h5["mesh/topology"][()])
        sizes = np.cumsum([0] + [len(c) for _, c in cells])
        cell_data = {name: [h5[f"mesh/{name}"][()][a:b] for a, b in zip(sizes[:-1], sizes[1:])]
                     for name in h5["mesh"] if name not in ("points", "topology")}
        steps = sorted((int(k[5:]) for k in h5 if k.startswith("step_")))
        for k in steps:
            g = h5[f"step_{k}"]
            out.append(meshio.Mesh(points, cells, point_data={n: g[n][()] for n in g},
                                   cell_data=cell_data))
    return out
