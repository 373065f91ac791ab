"""The frames of ``blfquad/Quadrotor-v0`` with ``render_mode="rgb_array"`` (envs/quadrotor.py ``render``): a
matplotlib figure on the Agg canvas (no display needed), drawn once and updated per frame, so that gymnasium's
``RecordVideo`` can film an episode.

Two views: from above (x, y) and from the side (x, z). Each shows the reference's path over the episode (grey),
the vehicle's recent path (blue) and its position (a dot), the reference's present point (a cross), and the
barrier tube at the present sample: the box of half-widths Phi_{x,1}, Phi_{y,1}, Phi_{z,1} around the reference
point that the position errors must stay inside (green; red when the vehicle is outside it).
"""

from __future__ import annotations

import numpy as np

from blfquad.scenarios.reference import REF_SIZE, reference

WIDTH_PX, HEIGHT_PX, DPI = 640, 320, 80
PATH_POINTS = 400


class View:
    """The figure of one environment (``rp`` its packed reference, ``h`` its control step, ``n_steps`` the
    episode's length, ``phi0`` the barriers at t = 0: the views reach that far past the reference's path)."""

    def __init__(self, rp: np.ndarray, h: float, n_steps: int, phi0: np.ndarray) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle

        ts = np.linspace(0.0, max(n_steps - 1, 0) * h, PATH_POINTS)
        ref = np.empty(REF_SIZE)
        path = np.empty((PATH_POINTS, 3))
        for j, t in enumerate(ts):
            reference(float(t), rp, ref)
            path[j] = ref[0:3]
        self.fig = Figure(figsize=(WIDTH_PX / DPI, HEIGHT_PX / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        self.axes = self.fig.subplots(1, 2)
        self.planes = ((0, 1), (0, 2))  # (x, y) from above, (x, z) from the side
        self.trails, self.dots, self.refs, self.tubes = [], [], [], []
        names = "xyz"
        for ax, (a, b) in zip(self.axes, self.planes, strict=True):
            ax.plot(path[:, a], path[:, b], color="0.7", lw=1.0, label="reference")
            (trail,) = ax.plot([], [], color="tab:blue", lw=1.0, label="vehicle")
            (dot,) = ax.plot([], [], "o", color="tab:blue", ms=4)
            (cross,) = ax.plot([], [], "x", color="k", ms=6)
            tube = Rectangle((0.0, 0.0), 0.0, 0.0, fill=False, color="tab:green", lw=1.2, label="barrier tube")
            ax.add_patch(tube)
            lo, hi = path.min(axis=0), path.max(axis=0)
            reach = np.where(np.isfinite(phi0[0:3]), phi0[0:3], 0.0)
            pad = np.maximum(0.15 * max(float(np.max(hi - lo)), 0.5), 1.1 * reach)
            ax.set_xlim(lo[a] - pad[a], hi[a] + pad[a])
            ax.set_ylim(lo[b] - pad[b], hi[b] + pad[b])
            ax.set_xlabel(f"{names[a]} [m]")
            ax.set_ylabel(f"{names[b]} [m]")
            self.trails.append(trail)
            self.dots.append(dot)
            self.refs.append(cross)
            self.tubes.append(tube)
        self.axes[0].legend(loc="upper right", fontsize=6)
        self.title = self.fig.suptitle("t = 0.000 s", fontsize=9)
        self.fig.tight_layout()

    def frame(self, t: float, trail: np.ndarray, ref: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """The RGB frame (uint8, HEIGHT_PX x WIDTH_PX x 3) at time ``t``: ``trail`` the recent positions (n x 3),
        ``ref`` the present reference, ``phi`` the barriers Phi_{i,1} (x, y, z first)."""
        pos = trail[-1] if len(trail) else np.full(3, np.nan)
        inside = bool(np.all(np.abs(pos - ref[0:3]) < phi[0:3]))
        for k, (a, b) in enumerate(self.planes):
            self.trails[k].set_data(trail[:, a] if len(trail) else [], trail[:, b] if len(trail) else [])
            self.dots[k].set_data([pos[a]], [pos[b]])
            self.refs[k].set_data([ref[a]], [ref[b]])
            wa, wb = (float(phi[a]), float(phi[b])) if np.all(np.isfinite(phi[[a, b]])) else (0.0, 0.0)
            self.tubes[k].set_bounds(ref[a] - wa, ref[b] - wb, 2.0 * wa, 2.0 * wb)
            self.tubes[k].set_edgecolor("tab:green" if inside else "tab:red")
        self.title.set_text(f"t = {t:.3f} s")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        self.fig.clear()
