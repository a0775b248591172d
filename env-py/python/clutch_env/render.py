"""Rendering of an engagement as the paper plots it: clamp load against its reference,
bearing and plate travel, engine and disc speeds (and the coil current), over the episode so far.

``rgb_array`` draws off-screen (matplotlib's Agg canvas, no global backend change) and returns
an ``(H, W, 3)`` uint8 image; ``human`` keeps a pyplot window and redraws it. Only the lines are
redrawn per frame (blitting over a kept background), and ``metadata["render_fps"]`` is one
frame per env step of simulated time, so a ``RecordVideo`` plays at the simulation's speed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Plant signals recorded for the figure (``PlantState`` names, SI units).
SIGNALS = ("t", "i_c", "x_c1", "x_c2", "n_c", "omega_e", "omega_c2")

#: Render modes of every front end.
RENDER_MODES = ["human", "rgb_array"]

#: ``metadata["render_fps"]`` of the class (the paper task's 1 ms step); each instance
#: declares its own, :func:`render_fps` of its control period and action repeat.
RENDER_FPS = 1000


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


#: The panels: (y label, [(signal, SI-to-shown scale, style, label)]).
PANELS = (
    ("clamp load [kN]", [("n_c", 1e-3, "-", "$n_c$"), ("n_cd", 1e-3, "--", "$n_{cd}$ desired")]),
    ("travel [mm]", [("x_c1", 1e3, "-", "$x_{c1}$ bearing"), ("x_c2", 1e3, "-", "$x_{c2}$ plate")]),
    ("speed [rad/s]", [("omega_e", 1.0, "-", r"$\omega_e$ engine"), ("omega_c2", 1.0, "-", r"$\omega_{c2}$ disc")]),
    ("current [A]", [("i_c", 1.0, "-", "$i_c$")]),
)

#: Frames per second of simulated time in human mode when a step is shorter (a window
#: cannot show 1000 frames a second); ``rgb_array`` renders every step it is asked for.
HUMAN_FPS = 30


def render_fps(control_period: float, action_repeat: int) -> int:
    """``metadata["render_fps"]``: one frame per env step in simulated time, so that a video
    of one frame per step (``RecordVideo``) plays at the speed of the simulation."""
    return max(1, round(1.0 / (control_period * max(1, action_repeat))))


class Renderer:
    """Draws trajectories in one of :data:`RENDER_MODES`, fast enough for video.

    The figure (axes, labels, grid, legends, title) is drawn once and kept as a background;
    a frame restores it and draws only the lines (Agg blitting), about 5 ms on a laptop
    core. The background is redrawn only when an axis range must grow or the title changes.
    ``x_max``: the end of the time axis (the episode's time limit).
    """

    def __init__(self, render_mode: str, size: tuple[float, float] = (6.4, 7.2), dpi: int = 80,
                 x_max: float = 1.5):
        self.render_mode = render_mode
        self._size, self._dpi, self._x_max = size, dpi, x_max
        self._fig: Any = None
        self._axes: list[Any] = []
        self._lines: list[list[Any]] = []
        self._background: Any = None
        self._title: str | None = None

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
            self._axes = list(self._fig.subplots(len(PANELS), 1, sharex=True))
            for ax, (ylabel, signals) in zip(self._axes, PANELS):
                ax.set_ylabel(ylabel)
                ax.grid(True, alpha=0.3)
                ax.set_xlim(0.0, self._x_max)
                ax.set_ylim(0.0, 1.0)
                self._lines.append([ax.plot([], [], style, label=label, animated=True)[0]
                                    for _, _, style, label in signals])
                ax.legend(loc="upper right", fontsize=7)
            self._axes[-1].set_xlabel("t [s]")
            self._fig.tight_layout()
        return self._fig

    def _fit(self, traj: dict[str, np.ndarray]) -> bool:
        """Sets the lines' data; grows an axis range that the data leave (True: the
        background must be redrawn)."""
        grew = False
        for ax, lines, (_, signals) in zip(self._axes, self._lines, PANELS):
            lo, hi = ax.get_ylim()
            for line, (name, scale, _, _) in zip(lines, signals):
                y = traj[name] * scale
                line.set_data(traj["t"], y)
                finite = y[np.isfinite(y)]
                if finite.size and (finite.min() < lo or finite.max() > hi):
                    lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
                    grew = True
            if grew:
                pad = 0.1 * (hi - lo or 1.0)
                ax.set_ylim(lo - pad if lo < 0 else lo, hi + pad)
        if traj["t"].size and traj["t"][-1] > self._x_max:
            self._x_max = float(traj["t"][-1]) * 1.25
            self._axes[0].set_xlim(0.0, self._x_max)
            grew = True
        return grew

    def render(self, traj: dict[str, np.ndarray], title: str = "") -> np.ndarray | None:
        """The image (``rgb_array``) or ``None`` after updating the window (``human``)."""
        fig = self._figure()
        canvas = fig.canvas
        if self._fit(traj) or title != self._title or self._background is None:
            self._title = title
            self._axes[0].set_title(title, fontsize=9)
            canvas.draw()  # everything but the (animated) lines
            self._background = canvas.copy_from_bbox(fig.bbox)
        else:
            canvas.restore_region(self._background)
        for ax, lines in zip(self._axes, self._lines):
            for line in lines:
                ax.draw_artist(line)
        if self.render_mode == "rgb_array":
            return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        import matplotlib.pyplot as plt

        canvas.blit(fig.bbox)
        # Non-interactive backends (headless runs) have no window to show.
        if plt.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "pgf", "cairo", "template"):
            canvas.flush_events()
            plt.pause(0.001)
        return None

    def close(self) -> None:
        """Closes the figure (idempotent)."""
        if self._fig is not None:
            if self.render_mode == "human":
                import matplotlib.pyplot as plt

                plt.close(self._fig)
            self._fig = None
            self._axes, self._lines, self._background, self._title = [], [], None, None


class BatchRender:
    """The render of a local front: records its native batch after every reset and step and
    draws one env's episode so far."""

    def __init__(self, render_mode: str, native: Any) -> None:
        self.render_mode = render_mode
        self._native = native
        self._recorder = EpisodeRecorder(native.num_envs)
        import json

        self._renderer = Renderer(render_mode, x_max=json.loads(native.config_json)["time_limit"])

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
