"""Rendering of an engagement as the paper plots it: clamp load against its reference,
bearing and plate travel, engine and disc speeds (and the coil current), over the episode so far.

``rgb_array`` draws off-screen (matplotlib's Agg canvas, no global backend change) and returns
an ``(H, W, 3)`` uint8 image; ``human`` keeps a pyplot window and redraws it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Plant signals recorded for the figure (``PlantState`` names, SI units).
SIGNALS = ("t", "i_c", "x_c1", "x_c2", "n_c", "omega_e", "omega_c2")

#: Render modes of every front end.
RENDER_MODES = ["human", "rgb_array"]

#: Frames per second of simulated time in human mode (and ``metadata["render_fps"]``).
RENDER_FPS = 20


class EpisodeRecorder:
    """History of the plotted signals of N envs, each from its last reset."""

    def __init__(self, num_envs: int) -> None:
        self.num_envs = num_envs
        self._rows: list[np.ndarray] = []  # (len(SIGNALS) + 1, N) per step: signals, n_cd
        self._start = np.zeros(num_envs, dtype=np.int64)

    def record(self, columns: np.ndarray, n_cd: np.ndarray, reset: np.ndarray | None = None) -> None:
        """Adds one sample of every env; ``reset`` marks envs whose episode starts with it."""
        if reset is not None:
            self._start[reset] = len(self._rows)
        self._rows.append(np.vstack([columns, n_cd[None, :]]))
        # Keep only what some env still shows.
        first = int(self._start.min())
        if first > 0:
            del self._rows[:first]
            self._start -= first

    def restart_all(self) -> None:
        """Forgets everything (a reset of all envs follows)."""
        self._rows.clear()
        self._start[:] = 0

    def trajectory(self, i: int) -> dict[str, np.ndarray]:
        """The episode so far of env ``i``, by signal name (``n_cd`` NaN without reference)."""
        rows = self._rows[int(self._start[i]) :]
        if not rows:
            return {name: np.zeros(0) for name in (*SIGNALS, "n_cd")}
        data = np.stack([r[:, i] for r in rows], axis=1)
        return {name: data[k] for k, name in enumerate((*SIGNALS, "n_cd"))}


def _draw(fig: Any, traj: dict[str, np.ndarray], title: str) -> None:
    fig.clear()
    ax = fig.subplots(4, 1, sharex=True)
    t = traj["t"]
    ax[0].plot(t, traj["n_c"] / 1e3, label="$n_c$")
    if np.isfinite(traj["n_cd"]).any():
        ax[0].plot(t, traj["n_cd"] / 1e3, "--", label="$n_{cd}$ desired")
    ax[0].set_ylabel("clamp load [kN]")
    ax[1].plot(t, traj["x_c1"] * 1e3, label="$x_{c1}$ bearing")
    ax[1].plot(t, traj["x_c2"] * 1e3, label="$x_{c2}$ plate")
    ax[1].set_ylabel("travel [mm]")
    ax[2].plot(t, traj["omega_e"], label=r"$\omega_e$ engine")
    ax[2].plot(t, traj["omega_c2"], label=r"$\omega_{c2}$ disc")
    ax[2].set_ylabel("speed [rad/s]")
    ax[3].plot(t, traj["i_c"], label="$i_c$")
    ax[3].set_ylabel("current [A]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        if a.get_lines():
            a.legend(loc="best", fontsize=7)
    if title:
        ax[0].set_title(title, fontsize=9)
    fig.tight_layout()


class Renderer:
    """Draws trajectories in one of :data:`RENDER_MODES`."""

    def __init__(self, render_mode: str, size: tuple[float, float] = (6.4, 7.2), dpi: int = 80):
        self.render_mode = render_mode
        self._size, self._dpi = size, dpi
        self._fig: Any = None

    def _figure(self) -> Any:
        if self._fig is None:
            if self.render_mode == "human":
                import matplotlib.pyplot as plt

                self._fig = plt.figure(figsize=self._size, dpi=self._dpi)
            else:
                from matplotlib.backends.backend_agg import FigureCanvasAgg
                from matplotlib.figure import Figure

                self._fig = Figure(figsize=self._size, dpi=self._dpi)
                FigureCanvasAgg(self._fig)
        return self._fig

    def render(self, traj: dict[str, np.ndarray], title: str = "") -> np.ndarray | None:
        """The image (``rgb_array``) or ``None`` after updating the window (``human``)."""
        fig = self._figure()
        _draw(fig, traj, title)
        if self.render_mode == "rgb_array":
            fig.canvas.draw()
            return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
        import matplotlib.pyplot as plt

        fig.canvas.draw_idle()
        # Non-interactive backends (headless runs) have no window to show.
        if plt.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "pgf", "cairo", "template"):
            plt.pause(0.001)
        return None

    def close(self) -> None:
        """Closes the figure (idempotent)."""
        if self._fig is not None:
            if self.render_mode == "human":
                import matplotlib.pyplot as plt

                plt.close(self._fig)
            self._fig = None


class BatchRender:
    """The render of a local front: records its native batch after every reset and step and
    draws one env's episode so far."""

    def __init__(self, render_mode: str, native: Any) -> None:
        self.render_mode = render_mode
        self._native = native
        self._recorder = EpisodeRecorder(native.num_envs)
        self._renderer = Renderer(render_mode)

    def record(self, restarted: np.ndarray | None = None, *, restart_all: bool = False) -> None:
        """Adds the current sample of every env; ``restarted`` marks the envs whose episode
        starts with it (``restart_all``: a reset of every env, forgetting the history)."""
        if restart_all:
            self._recorder.restart_all()
            restarted = np.ones(self._recorder.num_envs, dtype=np.bool_)
        columns = self._native.plant_columns(list(SIGNALS))
        self._recorder.record(columns, self._native.clamp_load_refs(), restarted)

    def draw(self, i: int, title: str) -> np.ndarray | None:
        """Env ``i``'s episode so far (an image in ``rgb_array`` mode)."""
        return self._renderer.render(self._recorder.trajectory(i), title=title)

    def close(self) -> None:
        self._renderer.close()
