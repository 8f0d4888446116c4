"""Pictures of a run: the coil undeformed and heated side by side at true scale (`render_coil`),
with the material axis a1 as streaks on its surface so that the twist and its hand show, and the
fiber's cross-section with its annuli and twist angles (`render_section`). Drawn offscreen with
PyVista (VTK); `tcpa run` writes coil.png with it, `tcpa view DIR` renders a result folder.

Offscreen rendering: VTK picks its OpenGL window class at run time from the environment
variable VTK_DEFAULT_OPENGL_WINDOW. On Linux without a display (no DISPLAY / WAYLAND_DISPLAY)
this module sets it to `vtkEGLRenderWindow` before the first window is made (a value already set
is kept), so VTK renders through EGL straight away instead of first trying X (which prints "bad
X server connection") and falling back. EGL needs `libEGL.so.1` and a driver, e.g. Mesa's
software one (Debian / Ubuntu: `apt-get install libegl1 libgl1-mesa-dri`); `vtkOSOpenGLRenderWindow`
would need libOSMesa instead. PyVista has no setting of its own for this: its `off_screen=True`
only hides the window. A missing or broken OpenGL makes VTK crash the process rather than
raise, so the first render of a process checks it in a child process (0.3 s here) and raises
`RenderUnavailable` where it fails; `tcpa run` then warns and skips coil.png.

The pictures read a result only through its public face (`config`, `curve`, `model`, `fields()`,
`state`), so this module sits between `fem` and `results`.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .results import Result

__all__ = ["COLORS", "RenderUnavailable", "Streaks", "render_coil", "render_section", "surface_streaks",
           "vtk_grid"]

#: what `render_coil` can colour the coil by: the point or cell field, and its scalar bar title
COLORS = {"displacement": "axial displacement u_z (mm)", "annulus": "annulus (1 = centre)",
          "contact_pressure": "contact pressure (MPa)"}

#: VTK's cell type of each mesh block kind (meshio's names); the node orders are VTK's already
VTK_CELL = {"tetra10": 24, "hexahedron20": 25, "wedge15": 26, "hexahedron27": 29, "wedge18": 32}

_PROBE = ("from vtkmodules.vtkRenderingCore import vtkRenderWindow\n"
          "import vtkmodules.vtkRenderingOpenGL2\n"
          "w = vtkRenderWindow(); w.SetOffScreenRendering(1); w.SetSize(8, 8); w.Render()\n"
          "print(w.GetClassName(), int(w.SupportsOpenGL()))\n")


_SAMPLING = {"mean": "taken at each annulus' mid-radius", "outer": "taken at each annulus' outer radius",
             "continuous": "at every quadrature point"}


_CORE = (0.94, 0.88, 0.69)  #: the section's colour of the core (no annulus colour is near it)


class RenderUnavailable(RuntimeError):
    """No working offscreen OpenGL in this process's environment."""


@functools.cache
def _offscreen() -> str:
    """Select the offscreen window class (module docstring) and check, in a child process, that
    VTK can render with it. Returns VTK's window class name; RenderUnavailable otherwise."""
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if sys.platform.startswith("linux") and not display:
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise RenderUnavailable(f"could not check VTK's offscreen rendering: {exc}") from None
    words = p.stdout.split()
    if p.returncode != 0 or len(words) != 2 or words[1] != "1":
        how = f"exit status {p.returncode}" if p.returncode else "no OpenGL support"
        raise RenderUnavailable(
            f"VTK cannot render offscreen here ({how}; VTK_DEFAULT_OPENGL_WINDOW="
            f"{os.environ.get('VTK_DEFAULT_OPENGL_WINDOW', '')!r}): install EGL, e.g. "
            "apt-get install libegl1 libgl1-mesa-dri")
    return words[0]


def _pyvista():
    _offscreen()
    import pyvista

    return pyvista


def vtk_grid(model, u: np.ndarray | None = None):
    """The model's mesh as a pyvista.UnstructuredGrid of VTK quadratic cells, at the reference
    nodes (mm) plus u (n_nodes, 3) mm if given, with cell data 'annulus' and 'core'."""
    pv = _pyvista()
    mesh = model.mesh
    points = mesh.nodes if u is None else mesh.nodes + u
    cells = np.concatenate([np.hstack([np.full((len(b.connectivity), 1), b.connectivity.shape[1]),
                                       b.connectivity]).ravel() for b in mesh.blocks])
    types = np.concatenate([np.full(len(b.connectivity), VTK_CELL[b.kind], dtype=np.uint8)
                            for b in mesh.blocks])
    grid = pv.UnstructuredGrid(cells.astype(np.int64), types, np.asarray(points, dtype=float))
    grid.cell_data["annulus"] = np.concatenate([b.annulus for b in mesh.blocks]).astype(np.int32)
    grid.cell_data["core"] = np.concatenate([b.core for b in mesh.blocks]).astype(np.int32)
    return grid


@dataclass(frozen=True)
class Streaks:
    """The material axis a1 drawn on the fiber's outer surface: one streak per element of the
    outermost annulus that has a face on the surface, through that face's centre. `angle` is
    the signed angle from the fiber tangent t to a1 about the outward normal e_ρ,
    atan2(a1 · (t × e_ρ), a1 · t): > 0 for a right-handed (Z) twist, < 0 for a left-handed (S)
    one, the outer annulus' twist angle α in magnitude."""

    centres: np.ndarray  #: (n, 3) mm, on the outer surface (in the configuration asked for)
    directions: np.ndarray  #: (n, 3) unit: a1, carried by the element's mean deformation gradient
    half_length: np.ndarray  #: (n,) mm, half the streak's length (it stays inside its face)
    angle: np.ndarray  #: (n,) degrees, from t to a1 about e_ρ (right-handed twist > 0)

    def segments(self) -> np.ndarray:
        """(2n, 3) mm: each streak's two end points."""
        d = self.half_length[:, None] * self.directions
        return np.stack([self.centres - d, self.centres + d], axis=1).reshape(-1, 3)


def surface_streaks(model, u: np.ndarray | None = None) -> Streaks:
    """The a1 streaks of the model's outermost annulus (`Streaks`), on the reference surface or,
    with u (n_nodes, 3) mm, on the deformed one. A surface node lies at r_f from the centreline;
    the streak sits at its face's centre projected onto the surface; in the deformed
    configuration a1, the tangent and the face are carried by the affine fit x = F X + c to the
    element's nodes (its mean deformation gradient F)."""
    mesh, cl = model.mesh, model.centerline
    r_f = model.config.geometry.fiber_radius
    X = mesh.nodes
    u = np.zeros_like(X) if u is None else np.asarray(u, dtype=float)
    q = cl.closest_param(X, mesh.node_param)
    rho = np.linalg.norm(X - cl.point(q), axis=1)
    on_surface = rho > r_f * (1.0 - 1e-3)
    outer = max(int(b.annulus[~b.core].max()) for b in mesh.blocks if (~b.core).any())
    cols = {k: [] for k in ("centre", "a1", "t", "n", "ext_t", "ext_phi")}
    for b, a1 in zip(mesh.blocks, model.element_axis()):
        conn = b.connectivity
        surf = on_surface[conn]
        pick = (b.annulus == outer) & ~b.core & (surf.sum(axis=1) >= 6)  # a face, not an edge
        if not pick.any():
            continue
        conn, surf, a1 = conn[pick], surf[pick], a1[pick]
        w = surf / surf.sum(axis=1, keepdims=True)
        Xe, xe = X[conn], X[conn] + u[conn]
        Xf = np.einsum("en,eni->ei", w, Xe)  # the face's node mean: a chord below the surface
        qf = cl.closest_param(Xf, np.einsum("en,en->e", w, mesh.node_param[conn]))
        c = cl.point(qf)
        t = cl.frame(qf)[0]
        e_rho = Xf - c - np.einsum("ei,ei->e", Xf - c, t)[:, None] * t
        e_rho /= np.linalg.norm(e_rho, axis=1, keepdims=True)
        on = c + r_f * e_rho  # the face centre on the exact surface
        e_phi = np.cross(t, e_rho)
        dX = Xe - Xf[:, None]
        ext_t = np.where(surf, np.einsum("eni,ei->en", dX, t), np.nan)
        ext_p = np.where(surf, np.einsum("eni,ei->en", dX, e_phi), np.nan)
        # the element's mean deformation gradient: least squares x - x̄ = F (X - X̄)
        Xc = Xe - Xe.mean(axis=1, keepdims=True)
        xc = xe - xe.mean(axis=1, keepdims=True)
        F = np.einsum("eni,enj->eij", xc, Xc) @ np.linalg.inv(np.einsum("eni,enj->eij", Xc, Xc))
        xf = np.einsum("en,eni->ei", w, xe)
        cols["centre"].append(xf + np.einsum("eij,ej->ei", F, on - Xf))
        cols["a1"].append(np.einsum("eij,ej->ei", F, a1))
        cols["t"].append(np.einsum("eij,ej->ei", F, t))
        cols["n"].append(np.einsum("eji,ej->ei", np.linalg.inv(F), e_rho))  # normals: F^-T
        cols["ext_t"].append(np.nanmax(ext_t, axis=1) - np.nanmin(ext_t, axis=1))
        cols["ext_phi"].append(np.nanmax(ext_p, axis=1) - np.nanmin(ext_p, axis=1))
    if not cols["centre"]:
        raise ValueError("the mesh has no element faces on the fiber's outer surface")
    cat = {k: np.concatenate(v) for k, v in cols.items()}
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
    a, t, n = unit(cat["a1"]), unit(cat["t"]), unit(cat["n"])
    angle = np.degrees(np.arctan2(np.einsum("ei,ei->e", a, np.cross(t, n)), np.einsum("ei,ei->e", a, t)))
    psi = np.radians(angle)
    with np.errstate(divide="ignore"):
        fit = np.minimum(cat["ext_t"] / np.abs(np.cos(psi)), cat["ext_phi"] / np.abs(np.sin(psi)))
    return Streaks(cat["centre"] + 0.03 * r_f * n, a, 0.42 * fit, angle)


def _increments(result) -> list[tuple[float, np.ndarray, dict, int | None]]:
    """(temperature °C, displacement (n_nodes, 3) mm, other point data, curve row or None) of
    each increment the result holds: its fields (in memory or fields.h5), else its final state."""
    meshes = result.fields()
    if meshes:
        rows = len(result.curve) == len(meshes)
        out = []
        for i, m in enumerate(meshes):
            pd = dict(m.point_data)
            T = float(np.asarray(pd.pop("temperature"))[0])
            out.append((T, np.asarray(pd.pop("displacement")), pd, i if rows else None))
        return out
    if result.state is not None and len(result.curve):
        return [(float(result.curve["temperature"].iloc[-1]), result.state.u, {}, len(result.curve) - 1)]
    raise ValueError("the result holds no converged increment to render")


def _title(cfg, model) -> str:
    g, tw, ld = cfg.geometry, cfg.twist, cfg.loading
    hand = "right" if cfg.fiber_twist_sign > 0 else "left"
    twist = f"surface twist {tw.surface_angle:g}° {hand}-handed, {tw.partitions} annuli"
    test = (f"P {ld.load:g} N" if ld.mode == "isotonic" else f"isometric, prestrain {100 * ld.prestrain:g} %")
    if model.kind == "fiber":
        return f"straight fiber d {g.fiber_diameter:g} mm; {twist}; {test}"
    what = f"{g.turns:g} turns" if model.kind == "coil" else f"{cfg.periodic.angle:g}° periodic cell"
    return (f"D {g.coil_diameter:g}, d {g.fiber_diameter:g}, p {g.pitch:g} mm, {what}, {g.handedness}-handed "
            f"coil; {twist} ({tw.chirality}); {test}")


def render_coil(result: "Result", path: str | Path | None = None, at: float | None = None,
                color: str = "displacement", window: tuple[int, int] = (1600, 800)) -> np.ndarray:
    """The coil undeformed (left) and heated (right), side by side at one true scale, seen from
    -y (the coil axis z up, parallel projection, a length bar in mm).

    The heated coil is the reference nodes plus the displacement of the increment whose
    temperature is nearest `at` (°C; the first such in a heating-and-cooling cycle), by default
    the last increment. color: 'displacement' (the heated coil's u_z, mm, blue down / red up,
    the undeformed coil grey), 'annulus' (both) or 'contact_pressure' (MPa, the heated coil;
    where the run has contact). Black streaks on the outermost annulus are the material axis a1
    (`surface_streaks`): their slant against the fiber shows the twist and its hand.

    Args:
        result: a tcpa.Result (in memory, or `tcpa.load`-ed from a folder).
        path: write the picture there as PNG (atomically) if given.
        window: (width, height) pixels.

    Returns:
        The picture, (height, width, 3) uint8 RGB.
    """
    if color not in COLORS:
        raise ValueError(f"color = {color!r}: must be one of {', '.join(COLORS)}")
    pv = _pyvista()
    incs = _increments(result)
    k = len(incs) - 1 if at is None else int(np.argmin([abs(T - at) for T, *_ in incs]))
    T, u, pd, row = incs[k]
    if color == "contact_pressure" and "contact_pressure" not in pd:
        raise ValueError("color = 'contact_pressure': this result has no contact pressure field "
                         "(contact off, or only the final state stored)")
    cfg, model = result.config, result.model
    r_f = cfg.geometry.fiber_radius
    cold, hot = vtk_grid(model), vtk_grid(model, u)
    box = np.array(cold.bounds).reshape(3, 2)
    hb = np.array(hot.bounds).reshape(3, 2)
    width = max(box[0, 1] - box[0, 0], hb[0, 1] - hb[0, 0])
    z_lo, z_hi = min(box[2, 0], hb[2, 0]), max(box[2, 1], hb[2, 1])
    margin = 0.04 * (z_hi - z_lo) + 2.0 * r_f
    z_ruler, z_label = z_lo - margin, z_hi + margin
    # one scale for both: the taller coil fills the height under the title, the pair the width
    # left of the scalar bar, the heated one centred in the right half where that leaves room
    aspect = window[0] / window[1]
    half = 0.5 * (z_label - z_ruler) / 0.78
    shift = max(1.35 * width, 0.45 * 2 * half * aspect)
    half = max(half, (shift + width) / (0.80 * 2 * aspect))
    shift = max(1.35 * width, min(shift, 0.45 * 2 * half * aspect))
    hot.points += [shift, 0.0, 0.0]
    if color == "displacement":
        hot.point_data["value"] = u[:, 2]
    elif color == "contact_pressure":
        # NaN off the contact surface: no pressure there
        hot.point_data["value"] = np.nan_to_num(np.asarray(pd["contact_pressure"], dtype=float), nan=0.0)
    else:
        cold.cell_data["value"] = cold.cell_data["annulus"]
        hot.cell_data["value"] = hot.cell_data["annulus"]

    font = _font()
    p = pv.Plotter(off_screen=True, window_size=list(window))
    try:
        p.set_background("white")
        scale = window[1] / 800.0
        bar = dict(title=COLORS[color], vertical=True, position_x=0.88, position_y=0.18, height=0.6,
                   width=0.03, color="black", title_font_size=_points(16, scale),
                   label_font_size=_points(14, scale), fmt="%.3g")
        surface = dict(smooth_shading=True, split_sharp_edges=True)
        if color == "annulus":
            n = int(max(cold.cell_data["annulus"].max(), 1))
            style = dict(scalars="value", cmap="tab10" if n <= 10 else "tab20", n_colors=n,
                         clim=(0.5, n + 0.5), annotations={k: str(k) for k in range(1, n + 1)},
                         scalar_bar_args={**bar, "n_labels": 0})
            p.add_mesh(_surface(cold), show_scalar_bar=False, **surface, **style)
        else:
            values = hot.point_data["value"]
            if color == "displacement":
                m = float(np.abs(values).max()) or 1.0
                style = dict(scalars="value", cmap="coolwarm", clim=(-m, m), scalar_bar_args=bar)
            else:  # from the undeformed coil's grey (no contact) to dark red
                from matplotlib.colors import LinearSegmentedColormap

                cmap = LinearSegmentedColormap.from_list("contact", ["#c8c8c8", "#d62728", "#67000d"])
                style = dict(scalars="value", cmap=cmap, clim=(0.0, float(values.max()) or 1.0),
                             scalar_bar_args=bar)
            p.add_mesh(_surface(cold), color="#c8c8c8", **surface)
        p.add_mesh(_surface(hot), **surface, **style)
        lw = max(1.5, 2.5 * scale)
        for streaks, dx in ((surface_streaks(model), 0.0), (surface_streaks(model, u), shift)):
            seg = streaks.segments() + [dx, 0.0, 0.0]
            lines = np.column_stack([np.full(len(seg) // 2, 2), np.arange(len(seg)).reshape(-1, 2)]).ravel()
            p.add_mesh(pv.PolyData(seg, lines=lines), color="black", line_width=lw)

        # a length bar under the undeformed coil: the largest 1-2-5 length within its width
        ruler = 10.0 ** math.floor(math.log10(width))
        ruler *= 5 if 5 * ruler <= width else 2 if 2 * ruler <= width else 1
        a = np.array([box[0, 0], box[1, 0], z_ruler])
        p.add_mesh(pv.Line(a, a + [ruler, 0.0, 0.0]), color="black", line_width=2 * lw)
        heated = f"{'heated to' if T > cfg.loading.T0 else 'at'} {T:g} °C"
        if row is not None and "stroke_percent" in result.curve and math.isfinite(
                float(result.curve["stroke_percent"].iloc[row])):
            heated += f": stroke {float(result.curve['stroke_percent'].iloc[row]):.2f} %"
        if color == "contact_pressure" and not hot.point_data["value"].max() > 0:
            heated += " (no contact)"
        labels = [(a + [0.5 * ruler, 0.0, 0.1 * margin], f"{ruler:g} mm"),
                  ([box[0].mean(), box[1, 0], z_label], f"undeformed, {cfg.loading.T0:g} °C"),
                  ([hb[0].mean() + shift, box[1, 0], z_label], heated)]
        p.add_point_labels(np.array([x for x, _ in labels], dtype=float), [t for _, t in labels],
                           font_size=_points(17, scale), text_color="black", shape_opacity=0.0,
                           show_points=False, always_visible=True, justification_horizontal="center",
                           font_file=font)
        p.add_text(_title(cfg, model) + "\nblack streaks: the material axis a1 on the outer annulus",
                   position="upper_edge", font_size=_points(11, scale), color="black", font_file=font)

        p.enable_parallel_projection()
        mid = 0.5 * (box[0].mean() + hb[0].mean() + shift)
        centre = np.array([mid + 0.06 * 2 * half * aspect, 0.5 * (box[1, 0] + box[1, 1]),
                           0.5 * (z_ruler + z_label) + 0.06 * 2 * half])
        depth = 10.0 * (z_hi - z_lo + shift + width)
        p.camera.focal_point = centre
        p.camera.position = centre - [0.0, depth, 0.0]
        p.camera.up = (0.0, 0.0, 1.0)
        p.camera.parallel_scale = half
        p.camera.clipping_range = (1e-3 * depth, 2.0 * depth)
        image = p.screenshot(return_img=True)
    finally:
        p.close()
    if path is not None:
        _write_png(Path(path), image)
    return image


def _points(size: float, scale: float) -> int:
    """A font size for the picture's scale (its height / 800 px), at least 6 points."""
    return max(6, int(size * scale))


def _surface(grid):
    """The grid's outer surface, its quadratic faces subdivided twice (curved, for shading)."""
    return grid.extract_surface(nonlinear_subdivision=2, algorithm="dataset_surface")


def _font() -> str:
    """A TrueType font with Greek letters and the degree sign (matplotlib's DejaVu Sans): VTK's
    built-in fonts have no α."""
    import matplotlib

    return str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf")


def _write_png(path: Path, image: np.ndarray) -> None:
    """image (h, w, 3) uint8 as a PNG at path, written to a temporary name first."""
    import matplotlib.image

    tmp = path.with_name(f".{path.name}.tmp")
    matplotlib.image.imsave(tmp, image, format="png")
    os.replace(tmp, path)


def render_section(result: "Result", path: str | Path | None = None,
                   window: tuple[int, int] = (1200, 800)) -> np.ndarray:
    """The fiber's cross-section at its first end face (centreline parameter 0: the coil's
    bottom end), seen along the fiber with the tangent t towards the viewer, n to the right and
    the binormal b up: its elements coloured by annulus, the legend giving each annulus' twist
    angle α as the model's material frames hold it (a range where it varies within an annulus),
    and arrows for a1's in-plane part sin α e_φ: counterclockwise for a right-handed twist.
    Writes a PNG at path if given; returns the picture, (height, width, 3) uint8."""
    pv = _pyvista()
    model = result.model
    cfg = model.config
    mesh, cl = model.mesh, model.centerline
    r_f = cfg.geometry.fiber_radius
    c0, (t, n, b) = cl.point(0.0), cl.frame(0.0)
    surf = _surface(vtk_grid(model))
    # the end face: the surface cells lying in the normal plane at the centreline's start
    in_plane = np.abs((surf.points - c0) @ t) < 1e-6 * r_f
    corners = surf.faces.reshape(-1, 4)[:, 1:]  # the subdivided surface is all triangles
    face = surf.extract_cells(np.flatnonzero(in_plane[corners].all(axis=1))).extract_surface(
        algorithm="dataset_surface")
    if face.n_cells == 0:
        raise ValueError("the mesh has no end face at the centreline's start to draw")
    d = face.points - c0
    face.points = np.column_stack([d @ n, d @ b, np.zeros(len(d))])

    partitions = cfg.twist.partitions
    # the twist angle per annulus, from the model's frames (degrees)
    alpha: dict[int, tuple[float, float]] = {}
    for eb, fr, qb in zip(mesh.blocks, model.frames, model.blocks):
        a = np.degrees(fr.alpha.reshape(qb.shape))
        for k in np.unique(eb.annulus[~eb.core]):
            sel = a[(eb.annulus == k) & ~eb.core]
            lo, hi = alpha.get(int(k), (np.inf, -np.inf))
            alpha[int(k)] = (min(lo, float(sel.min())), max(hi, float(sel.max())))

    font = _font()
    p = pv.Plotter(off_screen=True, window_size=list(window))
    try:
        p.set_background("white")
        scale = window[1] / 800.0
        cmap = "tab10" if partitions <= 10 else "tab20"
        core = face.cell_data["core"] > 0
        if (~core).any():
            p.add_mesh(face.extract_cells(np.flatnonzero(~core)), scalars="annulus", cmap=cmap,
                       n_colors=partitions, clim=(0.5, partitions + 0.5), show_scalar_bar=False,
                       lighting=False)
        if core.any():
            p.add_mesh(face.extract_cells(np.flatnonzero(core)), color=_CORE, lighting=False)
        # the annulus boundaries r = k r_f / n outside the core, and the core's
        phi = np.linspace(0.0, 2 * math.pi, 181)
        radii = [k * r_f / partitions for k in range(1, partitions + 1)]
        for r in sorted({cfg.core.radius, *(r for r in radii if r > cfg.core.radius)} - {0.0}):
            ring = r * np.column_stack([np.cos(phi), np.sin(phi), np.full_like(phi, 0.01)])
            p.add_mesh(pv.lines_from_points(ring), color="black", line_width=1.5 * scale)
        colors = pv.LookupTable(cmap=cmap, n_values=partitions, scalar_range=(0.5, partitions + 0.5))
        entries = []
        for k in sorted(alpha):
            lo, hi = alpha[k]
            txt = f"{lo:.1f}°" if hi - lo < 0.05 else f"{lo:.1f}–{hi:.1f}°"
            entries.append([f"annulus {k}: α = {txt}", colors.map_value(float(k))[:3]])
        if core.any():
            entries.append([f"core: {cfg.core.material}, r < {cfg.core.radius:g} mm", _CORE])
        # the legend, drawn beside the disk: a swatch and a line per entry
        step = min(0.16, 2.1 / len(entries)) * r_f
        ys = (0.5 * (len(entries) - 1) - np.arange(len(entries))) * step
        for y, (_, rgb) in zip(ys, entries):
            p.add_mesh(pv.Plane(center=(1.2 * r_f, y, 0.0), i_size=0.55 * step, j_size=0.55 * step),
                       color=rgb, lighting=False)
        p.add_point_labels(np.column_stack([np.full(len(ys), 1.2 * r_f + 0.6 * step), ys, np.zeros(len(ys))]),
                           [label for label, _ in entries],
                           font_size=_points(20 * step / (0.16 * r_f), scale),
                           text_color="black", shape_opacity=0.0, show_points=False, always_visible=True,
                           justification_horizontal="left", justification_vertical="center", font_file=font)
        # a1's in-plane part s sin α e_φ at the annuli's mid-radius (at most 5 of them, the
        # outermost among them), length ∝ sin α
        s = cfg.fiber_twist_sign
        w = r_f / partitions
        shown = sorted(alpha)[::-1][::-(-len(alpha) // 5)]
        starts, vecs = [], []
        for k, (lo, hi) in ((k, alpha[k]) for k in shown):
            length = 0.5 * r_f * math.sin(math.radians(0.5 * (lo + hi)))
            for ph in np.linspace(0.0, 2 * math.pi, 8, endpoint=False) + math.pi / 8:
                e_r = np.array([math.cos(ph), math.sin(ph), 0.02])
                e_p = np.array([-math.sin(ph), math.cos(ph), 0.0])
                starts.append((k - 0.5) * w * e_r - 0.5 * s * length * e_p)
                vecs.append(s * length * e_p)
        if starts:
            p.add_arrows(np.array(starts), np.array(vecs), mag=1.0, color="black")
        hand = "right-handed: counterclockwise" if s > 0 else "left-handed: clockwise"
        p.add_text(f"the fiber's cross-section at its first end face: radius {r_f:g} mm, "
                   f"{partitions} annuli\n"
                   f"twist angle α(r) = atan(r / r_f · tan {cfg.twist.surface_angle:g}°), "
                   f"{_SAMPLING[cfg.twist.sampling]}\n"
                   f"seen with the fiber tangent t towards the viewer; arrows: a1's in-plane part "
                   f"sin α e_φ ({hand})",
                   position="upper_edge", font_size=_points(9, scale), color="black", font_file=font)
        p.view_xy()
        p.enable_parallel_projection()
        p.camera.focal_point = (0.62 * r_f, 0.08 * r_f, 0.0)
        p.camera.position = (0.62 * r_f, 0.08 * r_f, 10.0 * r_f)
        p.camera.up = (0.0, 1.0, 0.0)
        p.camera.parallel_scale = 1.25 * r_f
        image = p.screenshot(return_img=True)
    finally:
        p.close()
    if path is not None:
        _write_png(Path(path), image)
    return image
