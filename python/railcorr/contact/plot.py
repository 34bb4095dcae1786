"""Maps of a contact solution as CONTACT users know them (``plot3d``: pn, ptabs+vec, eldiv, srel).

Panels: normal pressure; tangential traction magnitude with its vectors; the element division
(exterior / stick / slip); slip magnitude with the slip vectors. Axes in mm (x rolling direction,
leading edge at +x, on the right), colour bars with units. Uses matplotlib's Agg canvas directly
(no global backend switch), so it works headless.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation

from railcorr.contact.kernel import ContactMesh, NormalResult, TangentialResult, _level_function

__all__ = ["plot_contact", "save_contact_plot"]

_MM = 1e3


def _all_nodes(values: np.ndarray, n_all: int) -> np.ndarray:
    """Inner-node values padded with zeros on the boundary nodes (zero traction there)."""
    out = np.zeros(n_all)
    out[: values.size] = values
    return out


def plot_contact(
    normal: NormalResult,
    tangential: TangentialResult | None = None,
    *,
    title: str | None = None,
    max_vectors: int = 400,
) -> Figure:
    """A figure of the solution: pressure, and with ``tangential`` also traction (vectors),
    stick/slip map and slip. Returns the :class:`~matplotlib.figure.Figure`."""
    mesh = normal.mesh
    lat = mesh.lattice
    n_all = lat.x.size
    tri = Triangulation(lat.x * _MM, lat.y * _MM, lat.triangles)
    level = _level_function(mesh, normal.pressure_Pa, normal.contact)
    panels = 1 if tangential is None else 4
    fig = Figure(
        figsize=(6.0 * min(panels, 2), 4.6 * (1 if panels == 1 else 2)),
        dpi=110,
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1 if panels == 1 else 2, min(panels, 2), k + 1) for k in range(panels)]

    def frame(a: Axes, label: str) -> None:
        a.set_aspect("equal")
        a.set_xlabel("x (rolling direction) [mm]")
        a.set_ylabel("y (lateral) [mm]")
        a.set_title(label, fontsize=9)
        a.triplot(tri, color="0.85", lw=0.2)
        if (level > 0).any() and (level < 0).any():
            # the interpolated patch edge (zero set of the level function used for the area)
            a.tricontour(tri, level, levels=[0.0], colors="k", linewidths=0.8)

    ax = axes[0]
    pc = ax.tripcolor(
        tri, _all_nodes(normal.pressure_Pa, n_all) / 1e6, shading="gouraud", cmap="viridis"
    )
    fig.colorbar(pc, ax=ax, label="normal pressure p_z [MPa]")
    frame(
        ax,
        f"pressure: Fn = {normal.normal_force_N / 1e3:.2f} kN, p_max = "
        f"{normal.max_pressure_Pa / 1e6:.0f} MPa",
    )
    if tangential is not None:
        t = tangential
        sel = np.flatnonzero(normal.contact)
        stride = max(1, int(np.ceil(sel.size / max_vectors)))
        sel = sel[::stride]
        # traction magnitude and vectors (on the wheel)
        ax = axes[1]
        pc = ax.tripcolor(
            tri, _all_nodes(t.traction_Pa, n_all) / 1e6, shading="gouraud", cmap="magma"
        )
        fig.colorbar(pc, ax=ax, label="tangential traction |p_t| [MPa]")
        _vectors(ax, mesh, sel, t.traction_x_Pa, t.traction_y_Pa, "c")
        frame(
            ax,
            f"traction on wheel: Fx = {t.force_x_N / 1e3:.2f} kN, Fy = {t.force_y_N / 1e3:.2f} kN",
        )
        # element division: 0 exterior, 1 stick, 2 slip
        ax = axes[2]
        div = np.zeros(mesh.n_nodes)
        div[normal.contact & t.stick] = 1.0
        div[normal.contact & ~t.stick] = 2.0
        cmap = ListedColormap(["0.92", "#0072B2", "#D55E00"])  # Okabe–Ito: stick, slip
        # hexagonal markers one lattice spacing wide (points² from the axes' size in data units)
        ax.set_xlim(lat.x.min() * _MM, lat.x.max() * _MM)
        span = (lat.x.max() - lat.x.min()) / mesh.element_size_m
        width_pt = ax.get_window_extent().width * 72.0 / fig.dpi
        size = (0.95 * width_pt / max(span, 1.0)) ** 2
        sc = ax.scatter(
            mesh.x * _MM,
            mesh.y * _MM,
            c=div,
            cmap=cmap,
            vmin=-0.5,
            vmax=2.5,
            s=size,
            marker="h",
            linewidths=0,
        )
        cb = fig.colorbar(sc, ax=ax, ticks=[0, 1, 2])
        cb.ax.set_yticklabels(["exterior", "stick", "slip"])
        frame(ax, f"stick/slip: stick fraction {t.stick_fraction:.2f}")
        # slip magnitude with the slip vectors
        ax = axes[3]
        pc = ax.tripcolor(tri, _all_nodes(t.slip_m, n_all) * 1e6, shading="gouraud", cmap="cividis")
        fig.colorbar(pc, ax=ax, label="local shift |S| per step [µm]")
        _vectors(ax, mesh, sel[t.slip_m[sel] > 0.0], t.slip_x_m, t.slip_y_m, "w")
        frame(ax, "slip (local shift S, eq 8)")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _vectors(
    ax: Axes, mesh: ContactMesh, sel: np.ndarray, u: np.ndarray, v: np.ndarray, color: str
) -> None:
    """Arrows (u, v) at the nodes ``sel``; none for an empty selection (quiver would warn)."""
    if sel.size:
        ax.quiver(
            mesh.x[sel] * _MM,
            mesh.y[sel] * _MM,
            u[sel],
            v[sel],
            color=color,
            angles="xy",
            pivot="mid",
            width=0.003,
        )


def save_contact_plot(
    path: str | Path,
    normal: NormalResult,
    tangential: TangentialResult | None = None,
    *,
    title: str | None = None,
) -> None:
    """Write :func:`plot_contact` as a PNG to ``path`` and an SVG beside it (atomically)."""
    from railcorr.plotting import save_figure

    save_figure(plot_contact(normal, tangential, title=title), path, dpi=110)
